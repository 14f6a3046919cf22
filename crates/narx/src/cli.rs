//! What the two command-line tools, `crane-predictor` and `narx`, share: the FROLS flags of
//! `fit --method frols` and the check of run lengths against the lags and the horizon.
//!
//! Public only because a binary sees no `pub(crate)` item of its library; it is not part of
//! the curated surface (nothing is re-exported from it) and may change with the tools.

use anyhow::{Result, bail};
use mggp::narx::frols::{FrolsConfig, StopCriterion, TermScore};

/// Which prefix of the FROLS selection path `fit --method frols` keeps (`--criterion`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CriterionArg {
    /// Akaike's information criterion.
    Aic,
    /// The Bayesian information criterion.
    Bic,
    /// The final prediction error.
    Fpe,
    /// The law of iterated logarithm criterion.
    Lilc,
    /// Every term up to `--max-terms`.
    Cap,
}

impl From<CriterionArg> for StopCriterion {
    fn from(c: CriterionArg) -> StopCriterion {
        match c {
            CriterionArg::Aic => StopCriterion::Aic,
            CriterionArg::Bic => StopCriterion::Bic,
            CriterionArg::Fpe => StopCriterion::Fpe,
            CriterionArg::Lilc => StopCriterion::Lilc,
            CriterionArg::Cap => StopCriterion::TermCap,
        }
    }
}

/// How the FROLS selection scores a candidate term (`--score`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ScoreArg {
    /// The error reduction ratio of the one-step prediction (classical FROLS).
    Err,
    /// The free-run (simulation) error of the model with the term added (SEMP's forward
    /// selection): slower, but never picks a model that diverges when run free; uncoupled
    /// models only.
    Simulation,
}

impl From<ScoreArg> for TermScore {
    fn from(s: ScoreArg) -> TermScore {
        match s {
            ScoreArg::Err => TermScore::OneStepErr,
            ScoreArg::Simulation => TermScore::SimulationError,
        }
    }
}

/// The FROLS flags both tools' `fit` takes (`--degree`, `--max-terms`, `--criterion`), as
/// given: only `--method frols` reads them, so a tool refuses them with another method. The
/// field docs are the flags' help.
#[derive(Clone, Copy, Debug, Default, clap::Args)]
pub struct FrolsFlags {
    /// FROLS: largest monomial degree of the candidate terms [default: 3].
    #[arg(long)]
    pub degree: Option<usize>,
    /// FROLS: length of the selection path, the most terms a model keeps [default: 30].
    #[arg(long)]
    pub max_terms: Option<usize>,
    /// FROLS: which prefix of the selection path is kept [default: aic].
    #[arg(long, value_enum)]
    pub criterion: Option<CriterionArg>,
    /// FROLS: how each selection step scores a candidate term [default: err].
    #[arg(long, value_enum)]
    pub score: Option<ScoreArg>,
    /// FROLS: every regressor also offers the factor sqrt(|x|) to the monomials (e.g.
    /// u(k-1)*sqrt(y(k-1)), a tank's Torricelli outflow) [default: off].
    #[arg(long)]
    pub sqrt_factors: bool,
    /// FROLS with --score simulation: run free in windows of this many samples, each
    /// restarted from the measured outputs (for lightly damped oscillations, e.g. the
    /// objective's horizon) [default: one free run per run].
    #[arg(long)]
    pub simulation_window: Option<usize>,
}

impl FrolsFlags {
    /// Whether any of the flags is given.
    pub fn any(self) -> bool {
        self.degree.is_some()
            || self.max_terms.is_some()
            || self.criterion.is_some()
            || self.score.is_some()
            || self.sqrt_factors
            || self.simulation_window.is_some()
    }

    /// The FROLS settings: the flags given, [`FrolsConfig::default`]'s for the rest (the
    /// criterion: AIC).
    pub fn config(self) -> FrolsConfig {
        let d = FrolsConfig::default();
        FrolsConfig {
            degree: self.degree.unwrap_or(d.degree),
            max_terms: self.max_terms.unwrap_or(d.max_terms),
            criterion: self.criterion.unwrap_or(CriterionArg::Aic).into(),
            score: self.score.map_or(d.score, TermScore::from),
            sqrt_factors: self.sqrt_factors,
            simulation_window: self.simulation_window,
            ..d
        }
    }
}

/// Names the runs too short for lags up to `lags` and a horizon of `horizon` (they give no
/// start of the horizon objective): a warning on standard error for each set with some
/// (ending in `unused`, what the tool does with them), and an error when every run of a set
/// is too short. `sets` are (what, runs) with each run as (its name as the message shows it,
/// its number of samples), e.g. `("training", ...)`; a set without runs is no error.
///
/// # Errors
///
/// When every run of a set with runs is too short: the set, the lags, the horizon, the
/// samples needed and (at most five of) the runs' names.
pub fn check_run_lengths(
    sets: &[(&str, Vec<(String, usize)>)],
    lags: usize,
    horizon: usize,
    unused: &str,
) -> Result<()> {
    let needed = lags.saturating_add(horizon);
    for (what, runs) in sets {
        let short: Vec<&(String, usize)> = runs.iter().filter(|r| r.1 < needed).collect();
        if short.is_empty() {
            continue;
        }
        // At most a few names: a message stays short whatever the data.
        const SHOWN: usize = 5;
        let mut names = short
            .iter()
            .take(SHOWN)
            .map(|(name, len)| format!("{name} ({len} samples)"))
            .collect::<Vec<_>>()
            .join(", ");
        if short.len() > SHOWN {
            names += &format!(" and {} more", short.len() - SHOWN);
        }
        if short.len() == runs.len() {
            bail!(
                "every {what} run is too short for lags up to {lags} and a horizon of \
                 {horizon} (at least {needed} samples needed): {names}"
            );
        }
        eprintln!(
            "warning: {} {what} run(s) too short for lags up to {lags} and a horizon of \
             {horizon} (at least {needed} samples) {unused}: {names}",
            short.len()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn runs(lens: &[usize]) -> Vec<(String, usize)> {
        lens.iter()
            .enumerate()
            .map(|(i, &n)| (format!("r{i}"), n))
            .collect()
    }

    #[test]
    fn every_short_run_of_a_set_is_an_error_naming_at_most_five() {
        let e = check_run_lengths(&[("training", runs(&[3; 7]))], 2, 3, "are not used")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "every training run is too short for lags up to 2 and a horizon of 3 (at least 5 \
             samples needed): r0 (3 samples), r1 (3 samples), r2 (3 samples), r3 (3 samples), \
             r4 (3 samples) and 2 more"
        );
    }

    #[test]
    fn some_short_runs_or_none_pass() {
        let sets = [("training", runs(&[4, 5, 100])), ("validation", runs(&[]))];
        check_run_lengths(&sets, 2, 3, "are not used").unwrap();
        // The sum saturates: no run is long enough, and the message says so.
        let e = check_run_lengths(&[("validation", runs(&[9]))], usize::MAX, 1, "x")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("every validation run"), "{e}");
        assert!(
            e.contains(&format!("at least {} samples", usize::MAX)),
            "{e}"
        );
    }

    #[test]
    fn frols_flags_fill_in_the_defaults() {
        let d = FrolsConfig::default();
        let none = FrolsFlags::default();
        assert!(!none.any());
        let c = none.config();
        assert_eq!((c.degree, c.max_terms), (d.degree, d.max_terms));
        assert_eq!(c.criterion, StopCriterion::Aic);
        let given = FrolsFlags {
            degree: Some(d.degree + 1),
            max_terms: None,
            criterion: Some(CriterionArg::Cap),
            score: None,
            sqrt_factors: false,
            simulation_window: None,
        };
        assert!(given.any());
        let c = given.config();
        assert_eq!((c.degree, c.max_terms), (d.degree + 1, d.max_terms));
        assert_eq!(c.criterion, StopCriterion::TermCap);
        assert_eq!(c.score, TermScore::OneStepErr);
        let sim = FrolsFlags {
            score: Some(ScoreArg::Simulation),
            ..FrolsFlags::default()
        };
        assert!(sim.any());
        assert_eq!(sim.config().score, TermScore::SimulationError);
        assert!(!sim.config().sqrt_factors);
        let roots = FrolsFlags {
            sqrt_factors: true,
            ..FrolsFlags::default()
        };
        assert!(roots.any() && roots.config().sqrt_factors);
        let window = FrolsFlags {
            simulation_window: Some(20),
            ..FrolsFlags::default()
        };
        assert!(window.any());
        assert_eq!(window.config().simulation_window, Some(20));
        for (arg, want) in [
            (CriterionArg::Bic, StopCriterion::Bic),
            (CriterionArg::Fpe, StopCriterion::Fpe),
            (CriterionArg::Lilc, StopCriterion::Lilc),
        ] {
            assert_eq!(StopCriterion::from(arg), want);
        }
    }
}
