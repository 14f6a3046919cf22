//! The 27 NIST StRD nonlinear regression problems (fixtures/nist-strd, see its README): the
//! fixtures against their own certified values, the default solver against the certified
//! parameters from both NIST starts, and the statistics against the certified standard
//! deviations.
//!
//! Accuracy is measured as NIST does, by the log relative error
//! `LRE = −log₁₀(|b − c| / |c|)` of each parameter `b` against its certified value `c`
//! (capped at 11, the certified digits); a solve "reaches d digits" when its smallest LRE is
//! at least d.

use std::path::PathBuf;

use nlls::{LeastSquaresProblem, LevenbergMarquardt, Report};

/// One NIST problem: model, data and certified values.
pub struct Nist {
    pub name: String,
    pub start1: Vec<f64>,
    pub start2: Vec<f64>,
    pub certified: Vec<f64>,
    /// Certified standard deviations; `None` where the fixture has `-`.
    pub std_dev: Option<Vec<f64>>,
    pub rss: f64,
    /// Response.
    pub y: Vec<f64>,
    /// Predictors, one vector per observation.
    pub x: Vec<Vec<f64>>,
    model: Model,
}

#[derive(Clone, Copy, Debug)]
enum Model {
    Misra1a,
    Misra1b,
    Misra1c,
    Misra1d,
    Chwirut,
    DanWood,
    Lanczos,
    Gauss,
    Kirby2,
    Rational3,
    Nelson,
    Mgh17,
    Roszman1,
    Enso,
    Mgh09,
    Mgh10,
    BoxBod,
    Rat42,
    Rat43,
    Eckerle4,
    Bennett5,
}

fn model_of(name: &str) -> Model {
    match name {
        "Misra1a" => Model::Misra1a,
        "Misra1b" => Model::Misra1b,
        "Misra1c" => Model::Misra1c,
        "Misra1d" => Model::Misra1d,
        "Chwirut1" | "Chwirut2" => Model::Chwirut,
        "DanWood" => Model::DanWood,
        "Lanczos1" | "Lanczos2" | "Lanczos3" => Model::Lanczos,
        "Gauss1" | "Gauss2" | "Gauss3" => Model::Gauss,
        "Kirby2" => Model::Kirby2,
        "Hahn1" | "Thurber" => Model::Rational3,
        "Nelson" => Model::Nelson,
        "MGH17" => Model::Mgh17,
        "Roszman1" => Model::Roszman1,
        "ENSO" => Model::Enso,
        "MGH09" => Model::Mgh09,
        "MGH10" => Model::Mgh10,
        "BoxBOD" => Model::BoxBod,
        "Rat42" => Model::Rat42,
        "Rat43" => Model::Rat43,
        "Eckerle4" => Model::Eckerle4,
        "Bennett5" => Model::Bennett5,
        other => panic!("no model for NIST problem {other}"),
    }
}

/// The NIST model `f(x; b)` (the response for Nelson is `log y`, see [`Nist::residuals`]).
fn eval(model: Model, b: &[f64], x: &[f64]) -> f64 {
    use std::f64::consts::PI;
    let t = x[0];
    match model {
        Model::Misra1a | Model::BoxBod => b[0] * (1.0 - (-b[1] * t).exp()),
        Model::Misra1b => b[0] * (1.0 - (1.0 + b[1] * t / 2.0).powi(-2)),
        Model::Misra1c => b[0] * (1.0 - (1.0 + 2.0 * b[1] * t).powf(-0.5)),
        Model::Misra1d => b[0] * b[1] * t / (1.0 + b[1] * t),
        Model::Chwirut => (-b[0] * t).exp() / (b[1] + b[2] * t),
        Model::DanWood => b[0] * t.powf(b[1]),
        Model::Lanczos => {
            b[0] * (-b[1] * t).exp() + b[2] * (-b[3] * t).exp() + b[4] * (-b[5] * t).exp()
        }
        Model::Gauss => {
            b[0] * (-b[1] * t).exp()
                + b[2] * (-(t - b[3]).powi(2) / (b[4] * b[4])).exp()
                + b[5] * (-(t - b[6]).powi(2) / (b[7] * b[7])).exp()
        }
        Model::Kirby2 => (b[0] + b[1] * t + b[2] * t * t) / (1.0 + b[3] * t + b[4] * t * t),
        Model::Rational3 => {
            (b[0] + b[1] * t + b[2] * t * t + b[3] * t * t * t)
                / (1.0 + b[4] * t + b[5] * t * t + b[6] * t * t * t)
        }
        Model::Nelson => b[0] - b[1] * t * (-b[2] * x[1]).exp(),
        Model::Mgh17 => b[0] + b[1] * (-t * b[3]).exp() + b[2] * (-t * b[4]).exp(),
        Model::Roszman1 => b[0] - b[1] * t - (b[2] / (t - b[3])).atan() / PI,
        Model::Enso => {
            let w = 2.0 * PI * t;
            b[0] + b[1] * (w / 12.0).cos()
                + b[2] * (w / 12.0).sin()
                + b[4] * (w / b[3]).cos()
                + b[5] * (w / b[3]).sin()
                + b[7] * (w / b[6]).cos()
                + b[8] * (w / b[6]).sin()
        }
        Model::Mgh09 => b[0] * (t * t + t * b[1]) / (t * t + t * b[2] + b[3]),
        Model::Mgh10 => b[0] * (b[1] / (t + b[2])).exp(),
        Model::Rat42 => b[0] / (1.0 + (b[1] - b[2] * t).exp()),
        Model::Rat43 => b[0] / (1.0 + (b[1] - b[2] * t).exp()).powf(1.0 / b[3]),
        Model::Eckerle4 => b[0] / b[1] * (-0.5 * ((t - b[2]) / b[1]).powi(2)).exp(),
        Model::Bennett5 => b[0] * (b[1] + t).powf(-1.0 / b[2]),
    }
}

impl LeastSquaresProblem for Nist {
    fn num_params(&self) -> usize {
        self.certified.len()
    }
    fn num_residuals(&self) -> usize {
        self.y.len()
    }
    fn residuals(&self, b: &[f64], out: &mut [f64]) {
        for ((o, y), x) in out.iter_mut().zip(&self.y).zip(&self.x) {
            let response = match self.model {
                Model::Nelson => y.ln(),
                _ => *y,
            };
            *o = eval(self.model, b, x) - response;
        }
    }
}

/// Parses one fixture file; errors name the file, line and field.
fn parse(path: &std::path::Path) -> Result<Nist, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut fields: std::collections::HashMap<String, Vec<String>> = Default::default();
    let (mut y, mut x) = (Vec::new(), Vec::new());
    let mut in_data = false;
    for (number, line) in text.lines().enumerate() {
        let at = || format!("{}:{}", path.display(), number + 1);
        if line.starts_with('#') || line.trim().is_empty() {
            continue;
        }
        let words: Vec<&str> = line.split_whitespace().collect();
        if in_data {
            let values = words
                .iter()
                .map(|w| w.parse::<f64>())
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| format!("{}: data value: {e}", at()))?;
            if values.len() < 2 {
                return Err(format!("{}: expected y and at least one x", at()));
            }
            y.push(values[0]);
            x.push(values[1..].to_vec());
            continue;
        }
        if words[0] == "data" {
            in_data = true;
        }
        fields.insert(
            words[0].to_string(),
            words[1..].iter().map(|w| w.to_string()).collect(),
        );
    }
    let numbers = |key: &str| -> Result<Vec<f64>, String> {
        let values = fields
            .get(key)
            .ok_or_else(|| format!("{}: missing field `{key}`", path.display()))?;
        values
            .iter()
            .map(|v| v.parse::<f64>())
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| format!("{}: field `{key}`: {e}", path.display()))
    };
    let name = fields
        .get("name")
        .and_then(|v| v.first().cloned())
        .ok_or_else(|| format!("{}: missing field `name`", path.display()))?;
    let std_dev = match fields.get("std_dev").map(|v| v.as_slice()) {
        Some([dash]) if dash == "-" => None,
        _ => Some(numbers("std_dev")?),
    };
    let nist = Nist {
        model: model_of(&name),
        start1: numbers("start1")?,
        start2: numbers("start2")?,
        certified: numbers("certified")?,
        std_dev,
        rss: numbers("rss")?[0],
        name,
        y,
        x,
    };
    let n = nist.certified.len();
    if nist.start1.len() != n
        || nist.start2.len() != n
        || nist.std_dev.as_ref().is_some_and(|s| s.len() != n)
    {
        return Err(format!(
            "{}: starts, certified values and std_dev must all have {n} entries",
            path.display()
        ));
    }
    Ok(nist)
}

/// The 27 problems in NIST's order of difficulty (lower, average, higher).
pub const NAMES: [&str; 27] = [
    "Misra1a", "Chwirut2", "Chwirut1", "Lanczos3", "Gauss1", "Gauss2", "DanWood", "Misra1b",
    "Kirby2", "Hahn1", "Nelson", "MGH17", "Lanczos1", "Lanczos2", "Gauss3", "Misra1c", "Misra1d",
    "Roszman1", "ENSO", "MGH09", "Thurber", "BoxBOD", "Rat42", "MGH10", "Eckerle4", "Rat43",
    "Bennett5",
];

/// `fixtures/nist-strd` of the workspace, found from the compiling crate's directory
/// upwards (this file is also compiled into the `nlls` bench, from `benches/`).
fn fixture_dir() -> PathBuf {
    let mut dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    loop {
        let candidate = dir.join("fixtures/nist-strd");
        if candidate.is_dir() {
            return candidate;
        }
        assert!(
            dir.pop(),
            "fixtures/nist-strd not found above {}",
            env!("CARGO_MANIFEST_DIR")
        );
    }
}

/// Loads every fixture (panics with the parse error: the fixtures are part of the repo).
pub fn problems() -> Vec<Nist> {
    let dir = fixture_dir();
    NAMES
        .iter()
        .map(|name| parse(&dir.join(format!("{name}.txt"))).unwrap_or_else(|e| panic!("{e}")))
        .collect()
}

/// The smallest log relative error over the parameters, capped at 11.
pub fn digits(b: &[f64], certified: &[f64]) -> f64 {
    b.iter()
        .zip(certified)
        .map(|(b, c)| {
            let rel = ((b - c) / c).abs();
            if rel == 0.0 {
                11.0
            } else {
                (-rel.log10()).min(11.0)
            }
        })
        .fold(11.0, f64::min)
}

/// Solves from a start; returns the digits reached and the report.
pub fn solve(problem: &Nist, start: &[f64], lm: &LevenbergMarquardt) -> (f64, Vec<f64>, Report) {
    let mut b = start.to_vec();
    let report = lm.minimize(problem, &mut b).unwrap();
    (digits(&b, &problem.certified), b, report)
}

fn rss(problem: &Nist, b: &[f64]) -> f64 {
    let mut r = vec![0.0; problem.y.len()];
    problem.residuals(b, &mut r);
    r.iter().map(|v| v * v).sum()
}

#[test]
fn certified_parameters_reproduce_the_certified_rss() {
    for p in problems() {
        let s = rss(&p, &p.certified);
        if p.name == "Lanczos1" {
            // An exact fit (certified 1.4e-25): 11-digit parameters give about 4e-21.
            assert!(s <= 1e-19, "{}: {s:e}", p.name);
        } else {
            approx::assert_relative_eq!(s, p.rss, max_relative = 1e-9);
        }
    }
}

#[test]
fn bad_fixture_lines_are_named_in_the_error() {
    let dir = std::env::temp_dir().join(format!("nlls-nist-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("Bad.txt");
    std::fs::write(
        &file,
        "name Misra1a\nstart1 1 2\nstart2 1 2\ncertified 1 2\nstd_dev 1 2\nrss 1\ndata y x\n1 x\n",
    )
    .unwrap();
    let err = parse(&file).err().unwrap();
    assert!(
        err.contains("Bad.txt:8") && err.contains("data value"),
        "{err}"
    );
    std::fs::write(
        &file,
        "name Misra1a\nstart1 1 2\nstart2 1\ncertified 1 2\nrss 1\n",
    )
    .unwrap();
    let err = parse(&file).err().unwrap();
    assert!(
        err.contains("2 entries") || err.contains("std_dev"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Problems the defaults do not bring to 6 digits, with the digits measured here (start 1,
/// start 2); none of these is hidden: the test fails if the list is not exactly the set of
/// problems below 6 digits.
///
/// BoxBOD from start 1 (b = 1, 1): the first steps send b₂ to 111, where
/// `exp(−b₂x) < 1e-48` for every observation; the model is then the constant b₁, the best
/// one (b₁ = 172.5, the mean of y) makes the gradient vanish to rounding, and the solve
/// stops on it (a stationary plateau, LRE −2.3). This solver with MINPACK's own settings
/// (forward differences, √ε tolerances, `explore.rs`) stops at the same point.
const BELOW_SIX: &[(&str, [f64; 2])] = &[("BoxBOD", [-2.30, 8.48])];

#[test]
fn defaults_reach_six_digits_on_the_certified_problems_from_both_starts() {
    let lm = LevenbergMarquardt::default();
    let mut below = Vec::new();
    let mut table = Vec::new();
    for p in problems() {
        let (d1, _, r1) = solve(&p, &p.start1, &lm);
        let (d2, _, r2) = solve(&p, &p.start2, &lm);
        table.push(format!(
            "{:>9}: {d1:5.2} digits ({:?}, {} evaluations)  {d2:5.2} digits ({:?}, {} evaluations)",
            p.name,
            r1.termination,
            r1.residual_evaluations,
            r2.termination,
            r2.residual_evaluations
        ));
        if d1 < 6.0 || d2 < 6.0 {
            below.push(p.name.clone());
        }
        if let Some((_, recorded)) = BELOW_SIX.iter().find(|(n, _)| *n == p.name) {
            // The digits written down above are the ones measured.
            assert!(
                (d1 - recorded[0]).abs() < 0.05 && (d2 - recorded[1]).abs() < 0.05,
                "{}: measured {d1:.2}, {d2:.2}; recorded {recorded:?}",
                p.name
            );
        }
    }
    let table = table.join("\n");
    let expected: Vec<&str> = BELOW_SIX.iter().map(|(n, _)| *n).collect();
    assert_eq!(below, expected, "problems below 6 digits:\n{table}");
    let start1_ok = 27 - BELOW_SIX.iter().filter(|(_, d)| d[0] < 6.0).count();
    let start2_ok = 27 - BELOW_SIX.iter().filter(|(_, d)| d[1] < 6.0).count();
    assert!(
        start1_ok >= 25 && start2_ok >= 25,
        "{start1_ok}, {start2_ok}\n{table}"
    );
}

/// Standard errors at the solution against NIST's certified standard deviations: from the
/// second start (the first leaves BoxBOD on its plateau), for every problem whose fixture
/// has them (all but Gauss1). NIST's values are `σ·√diag((JᵀJ)⁻¹)` with `σ² = RSS/(m − n)`,
/// the same formula as [`nlls::statistics`]; the agreement is limited by the accuracy of the
/// parameters and of the central-difference Jacobian.
#[test]
fn standard_errors_match_the_certified_standard_deviations() {
    let lm = LevenbergMarquardt::default().with_statistics(true);
    let mut failed = Vec::new();
    let mut table = Vec::new();
    for p in problems() {
        let Some(certified_sd) = &p.std_dev else {
            continue;
        };
        let (d, _, report) = solve(&p, &p.start2, &lm);
        assert!(d >= 6.0, "{}: {d:.2} digits", p.name);
        let stats = report.statistics.expect("statistics were asked for");
        assert_eq!(stats.rank, p.certified.len(), "{}: rank", p.name);
        let sd_digits = digits(&stats.standard_errors, certified_sd);
        table.push(format!("{:>9}: {sd_digits:5.2}", p.name));
        // Lanczos1 is an exact fit (RSS 1.4e-25): σ comes from residuals at rounding
        // level, so only its first digits are meaningful (3.8 measured).
        let need = if p.name == "Lanczos1" { 3.5 } else { SD_DIGITS };
        if sd_digits < need {
            failed.push(format!("{}: {sd_digits:.2} < {need}", p.name));
        }
    }
    assert_eq!(table.len(), 26);
    println!("standard-error digits:\n{}", table.join("\n"));
    assert!(failed.is_empty(), "{failed:?}\n{}", table.join("\n"));
}

/// Correct digits required of every standard error (NIST certifies 11; measured here:
/// 6.4 at least, Lanczos3, see the bench record).
const SD_DIGITS: f64 = 6.0;
