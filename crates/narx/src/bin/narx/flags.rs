//! What the flags of `narx fit` mean: the function set, the lags and dead times of the
//! channels (the specification), the FROLS candidate count, the lag grid of an ensemble. Each
//! parse checks its documented limit before anything is built and quotes bad text short.

use std::collections::BTreeMap;

use anyhow::{Context as _, Result, bail};
use gp_core::Symbol;
use mggp::narx::{Channel, Coupling, LagGrid, NarxSpec, RunConstant};
use narx::cli::short;
use narx::{MAX_LAG, MAX_LAGS_PER_CHANNEL};

/// The most FROLS candidate terms per output, `C(regressors + degree, degree)`: each is
/// scored against every row at every step of the selection.
pub const MAX_CANDIDATES: u128 = 1_000_000;

/// A function of `--functions` by its name ([`Symbol::name`], the names the text of a gene
/// uses).
pub fn parse_function(name: &str) -> Result<Symbol> {
    let name = name.trim();
    match Symbol::FUNCTIONS.iter().find(|f| f.name() == name) {
        Some(f) => Ok(*f),
        None => bail!(
            "--functions: unknown function `{}`, expected add, sub, mul, aq, neg, square, sqrt, \
             sin, cos, tanh, exp or log",
            short(name)
        ),
    }
}

/// Lags `1..5`, `3` (1..3) or `1,2,5`: each in `1..=`[`MAX_LAG`], at most
/// [`MAX_LAGS_PER_CHANNEL`] of them (checked before any list is built).
pub fn parse_lags(text: &str) -> Result<Vec<usize>> {
    let shown = short(text);
    let bad = || {
        format!(
            "lags `{shown}`: expected `A..B`, `N` (1..N) or `A,B,C` with lags 1..={MAX_LAG}, at \
             most {MAX_LAGS_PER_CHANNEL} of them"
        )
    };
    let lag = |t: &str| -> Result<usize> {
        t.trim()
            .parse::<usize>()
            .ok()
            .filter(|l| (1..=MAX_LAG).contains(l))
            .with_context(bad)
    };
    let lags: Vec<usize> = if let Some((a, b)) = text.split_once("..") {
        let (a, b) = (lag(a)?, lag(b.trim().trim_start_matches('='))?);
        if a > b || b - a >= MAX_LAGS_PER_CHANNEL {
            bail!(bad());
        }
        (a..=b).collect()
    } else if text.contains(',') {
        let parts: Vec<&str> = text.split(',').collect();
        if parts.len() > MAX_LAGS_PER_CHANNEL {
            bail!(bad());
        }
        parts.into_iter().map(lag).collect::<Result<_>>()?
    } else {
        let n = lag(text)?;
        if n > MAX_LAGS_PER_CHANNEL {
            bail!(bad());
        }
        (1..=n).collect()
    };
    Ok(lags)
}

/// `NAME=VALUE` of `flag`, both trimmed.
pub fn key_value<'a>(arg: &'a str, flag: &str) -> Result<(&'a str, &'a str)> {
    arg.split_once('=')
        .map(|(k, v)| (k.trim(), v.trim()))
        .with_context(|| {
            let shown: String = arg.chars().take(60).collect();
            format!("{flag} `{shown}`: expected NAME=VALUE")
        })
}

/// The specification the channel flags give: `--lags NAME=...` (default 1..3), `--delay
/// NAME=N` (an input's lags shifted to start at N), `--constant`, `--coupled`.
pub fn build_spec(
    inputs: &[String],
    outputs: &[String],
    constants: &[String],
    lags: &[String],
    delays: &[String],
    coupled: bool,
) -> Result<NarxSpec> {
    let mut lag_of: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for l in lags {
        let (name, value) = key_value(l, "--lags")?;
        if !inputs.iter().chain(outputs).any(|c| c == name) {
            bail!(
                "--lags {}: `{}` is neither an --input nor an --output",
                short(l),
                short(name)
            );
        }
        lag_of.insert(name, parse_lags(value)?);
    }
    for d in delays {
        let (name, value) = key_value(d, "--delay")?;
        if !inputs.iter().any(|c| c == name) {
            bail!("--delay {}: `{}` is not an --input", short(d), short(name));
        }
        let n: usize = value
            .parse()
            .ok()
            .filter(|&n| (1..=MAX_LAG).contains(&n))
            .with_context(|| {
                format!(
                    "--delay {}: expected a dead time of 1..={MAX_LAG} samples",
                    short(d)
                )
            })?;
        let l = lag_of.entry(name).or_insert_with(|| (1..=3).collect());
        let first = l.iter().copied().min().unwrap_or(1);
        // Lags and dead time are at most MAX_LAG each: the shifted lags stay below
        // 2·MAX_LAG = MAX_SPEC_LAG, what a model file holds.
        for v in l.iter_mut() {
            *v = *v - first + n;
        }
    }
    let channel = |n: &String| {
        Channel::new(
            n.clone(),
            lag_of
                .get(n.as_str())
                .cloned()
                .unwrap_or_else(|| (1..=3).collect()),
        )
    };
    Ok(NarxSpec::new(
        inputs.iter().map(channel).collect(),
        outputs.iter().map(channel).collect(),
        constants
            .iter()
            .map(|c| RunConstant::new(c.clone()))
            .collect(),
        if coupled {
            Coupling::Coupled
        } else {
            Coupling::Uncoupled
        },
    )?)
}

/// Refuses a FROLS degree whose candidate set, `C(r + degree, degree)` monomials over an
/// output's `r` regressors (with the constant), exceeds [`MAX_CANDIDATES`].
pub fn check_candidates(spec: &NarxSpec, degree: usize) -> Result<()> {
    for o in 0..spec.outputs().len() {
        let r = spec.regressors(o).len() as u128;
        // C(r + i, i) = C(r + i - 1, i - 1) · (r + i) / i, exact at every step.
        let mut count: Option<u128> = Some(1);
        for i in 1..=degree as u128 {
            count = count
                .and_then(|c| c.checked_mul(r + i))
                .map(|c| c / i)
                .filter(|&c| c <= MAX_CANDIDATES);
        }
        if count.is_none() {
            bail!(
                "--degree {degree}: the {} regressors of output {} give more than \
                 {MAX_CANDIDATES} candidate terms; lower the degree or the lags",
                r,
                spec.outputs()[o].name
            );
        }
    }
    Ok(())
}

/// `--ensemble-lags` as a grid (`None` when not given).
pub fn parse_lag_grid(args: &[String]) -> Result<Option<LagGrid>> {
    if args.is_empty() {
        return Ok(None);
    }
    let counts = args
        .iter()
        .map(|arg| {
            let (name, range) = key_value(arg, "--ensemble-lags")?;
            let number = |t: &str| {
                t.trim().parse::<usize>().with_context(|| {
                    format!(
                        "--ensemble-lags {}: `{}` is not a lag count",
                        short(arg),
                        short(t)
                    )
                })
            };
            let (a, b) = match range.split_once("..") {
                Some((a, b)) => (number(a)?, number(b.trim_start_matches('='))?),
                None => {
                    let n = number(range)?;
                    (n, n)
                }
            };
            Ok((name.to_string(), a..=b))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Some(LagGrid::new(counts)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lags_parse_and_are_bounded() {
        assert_eq!(parse_lags("1..3").unwrap(), [1, 2, 3]);
        assert_eq!(parse_lags("2..=4").unwrap(), [2, 3, 4]);
        assert_eq!(parse_lags("3").unwrap(), [1, 2, 3]);
        assert_eq!(parse_lags(" 1, 2 ,5").unwrap(), [1, 2, 5]);
        assert_eq!(parse_lags("9991..10000").unwrap().len(), 10);
        for bad in [
            "",
            "0",
            "0..2",
            "3..1",
            "1..10001",
            "1..1001",
            "1001",
            "1,,2",
            "x",
            "-1",
            "1..2..3",
            "18446744073709551615",
            "1..18446744073709551615",
        ] {
            assert!(parse_lags(bad).is_err(), "{bad:?}");
        }
        let many = (1..=1001)
            .map(|l| l.to_string())
            .collect::<Vec<_>>()
            .join(",");
        assert!(parse_lags(&many).is_err());
    }

    /// The candidate count against a brute-force count of the monomials.
    #[test]
    fn candidate_counts_are_binomials() {
        let spec = |lags: usize| {
            NarxSpec::new(
                vec![Channel::new("u", 1..=lags)],
                vec![Channel::new("y", [1])],
                vec![],
                Coupling::Uncoupled,
            )
            .unwrap()
        };
        // u(k-1..k-9) and y(k-1): 10 regressors; C(10 + 5, 5) = 3003 with the constant.
        assert_eq!(
            mggp::narx::frols::candidate_monomials(10, 5, true).len(),
            3003
        );
        assert!(check_candidates(&spec(9), 5).is_ok());
        // 303 regressors at degree 3: C(306, 3) = 4 728 720 > 10^6.
        let e = check_candidates(&spec(302), 3).unwrap_err().to_string();
        assert!(
            e.contains("the 303 regressors of output y give more than 1000000"),
            "{e}"
        );
        // C(102, 2) = 5151 is fine; degree 8 over 65 535 regressors overflows no integer.
        assert!(check_candidates(&spec(100), 2).is_ok());
        assert!(check_candidates(&spec(10_000), 8).is_err());
    }

    proptest::proptest! {
        /// Any text: lags within the documented limits, or an error quoting it short.
        #[test]
        fn any_lag_text_is_bounded(text in "\\PC{0,60}|[0-9]{1,25}(\\.\\.=?[0-9]{1,25})?") {
            match parse_lags(&text) {
                Ok(l) => {
                    proptest::prop_assert!(!l.is_empty() && l.len() <= MAX_LAGS_PER_CHANNEL);
                    proptest::prop_assert!(l.iter().all(|v| (1..=MAX_LAG).contains(v)));
                }
                Err(e) => proptest::prop_assert!(e.to_string().len() < 300),
            }
        }
    }
}
