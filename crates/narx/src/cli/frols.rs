//! The FROLS flags both command lines' `fit` takes (`--degree`, `--max-terms`,
//! `--criterion`, `--score`, `--sqrt-factors`, `--simulation-window`).

use anyhow::{Result, bail};
use mggp::narx::frols::{FrolsConfig, StopCriterion, TermScore};

use super::with_default;

/// The largest `--max-terms`: each term is a step of the selection over every candidate.
pub const MAX_TERMS: usize = 10_000;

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

impl CriterionArg {
    /// The flag's value of a stop criterion (`cap` for the term cap and any other).
    pub fn of(c: StopCriterion) -> CriterionArg {
        match c {
            StopCriterion::Aic => CriterionArg::Aic,
            StopCriterion::Bic => CriterionArg::Bic,
            StopCriterion::Fpe => CriterionArg::Fpe,
            StopCriterion::Lilc => CriterionArg::Lilc,
            _ => CriterionArg::Cap,
        }
    }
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

impl ScoreArg {
    /// The flag's value of a term score.
    pub fn of(s: TermScore) -> ScoreArg {
        match s {
            TermScore::SimulationError => ScoreArg::Simulation,
            _ => ScoreArg::Err,
        }
    }
}

/// A value's name on the command line.
fn value_name(v: impl clap::ValueEnum) -> String {
    v.to_possible_value()
        .map_or_else(String::new, |p| p.get_name().to_string())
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
    /// FROLS: largest monomial degree of the candidate terms.
    #[arg(long, help = with_default(
        "FROLS: largest monomial degree of the candidate terms",
        FrolsConfig::default().degree,
    ))]
    pub degree: Option<usize>,
    /// FROLS: length of the selection path, the most terms a model keeps.
    #[arg(long, help = with_default(
        "FROLS: length of the selection path, the most terms a model keeps",
        FrolsConfig::default().max_terms,
    ))]
    pub max_terms: Option<usize>,
    /// FROLS: which prefix of the selection path is kept.
    #[arg(long, value_enum, help = with_default(
        "FROLS: which prefix of the selection path is kept",
        value_name(CriterionArg::of(FrolsConfig::default().criterion)),
    ))]
    pub criterion: Option<CriterionArg>,
    /// FROLS: how each selection step scores a candidate term.
    #[arg(long, value_enum, help = with_default(
        "FROLS: how each selection step scores a candidate term",
        value_name(ScoreArg::of(FrolsConfig::default().score)),
    ))]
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

    /// [`FrolsFlags::config`], checked: [`FrolsConfig::validate`] and at most
    /// [`MAX_TERMS`] terms.
    ///
    /// # Errors
    /// The configuration's error, or `--max-terms N: expected at most 10000`.
    pub fn checked_config(self) -> Result<FrolsConfig> {
        let c = self.config();
        c.validate()?;
        if c.max_terms > MAX_TERMS {
            bail!("--max-terms {}: expected at most {MAX_TERMS}", c.max_terms);
        }
        Ok(c)
    }

    /// The FROLS settings: the flags given, [`FrolsConfig::default`]'s for the rest.
    pub fn config(self) -> FrolsConfig {
        let d = FrolsConfig::default();
        FrolsConfig {
            degree: self.degree.unwrap_or(d.degree),
            max_terms: self.max_terms.unwrap_or(d.max_terms),
            criterion: self.criterion.map_or(d.criterion, StopCriterion::from),
            score: self.score.map_or(d.score, TermScore::from),
            sqrt_factors: self.sqrt_factors,
            simulation_window: self.simulation_window,
            ..d
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
