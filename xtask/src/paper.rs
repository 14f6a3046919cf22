//! The paper's published numbers, stored once in `fixtures/paper/tables.json`, for the
//! side-by-side columns of `REPORT.md`.

use std::collections::BTreeMap;

use anyhow::{Context, Result, bail};
use serde::Deserialize;

/// The fixture as committed.
const TABLES: &str = include_str!("../../fixtures/paper/tables.json");

/// One (l, m) test case of Tables 5 and 9.
#[derive(Clone, Copy, Debug, Deserialize)]
pub struct TestCase {
    /// Rope length in metres.
    pub l: f64,
    /// Payload mass in kilograms.
    pub m: f64,
}

/// NMSE (Theil) and R² columns of one output, keyed `mggp_10`, `arx_10`, `mggp_20`, `arx_20`,
/// each with one value per test case.
#[derive(Clone, Debug, Deserialize)]
pub struct OutputStatistics {
    /// Theil's inequality coefficient (the paper's "NMSE", eq. 11).
    pub nmse: BTreeMap<String, Vec<f64>>,
    /// Coefficient of determination (eq. 12).
    pub r2: BTreeMap<String, Vec<f64>>,
}

/// The ARX coefficients of Tables 4 and 8.
#[derive(Clone, Copy, Debug, Deserialize)]
pub struct ArxCoefficients {
    /// Input coefficient of u(k−1).
    pub b1: f64,
    /// Input coefficient of u(k−2).
    pub b2: f64,
    /// Output coefficient of y(k−1).
    pub a1: f64,
    /// Output coefficient of y(k−2).
    pub a2: f64,
}

/// Both outputs' values of one quantity.
#[derive(Clone, Debug, Deserialize)]
pub struct PerOutput<T> {
    /// Trolley position.
    pub x: T,
    /// Sway angle.
    pub alpha: T,
}

/// One study (simulation or stand).
#[derive(Clone, Debug, Deserialize)]
pub struct Study {
    /// The chosen equations as printed in the paper.
    pub equations: PerOutput<String>,
    /// Gene weights θ1.. (Tables 3 and 7).
    pub mggp_weights: PerOutput<Vec<f64>>,
    /// ARX coefficients (Tables 4 and 8).
    pub arx: PerOutput<ArxCoefficients>,
    /// NMSE and R² per test case (Tables 5 and 9).
    pub statistics: PerOutput<OutputStatistics>,
}

/// Everything the fixture holds.
#[derive(Clone, Debug, Deserialize)]
pub struct PaperTables {
    /// Where the numbers come from.
    pub source: String,
    /// The four test cases, in table order.
    pub test_cases: Vec<TestCase>,
    /// Section 3 (Tables 3–5).
    pub simulation: Study,
    /// Section 4 (Tables 7–9).
    pub stand: Study,
}

impl PaperTables {
    /// Parses and checks the committed fixture.
    pub fn load() -> Result<PaperTables> {
        let tables: PaperTables = serde_json::from_str(TABLES)
            .context("fixtures/paper/tables.json does not match the expected layout")?;
        for (name, study) in [("simulation", &tables.simulation), ("stand", &tables.stand)] {
            for (output, stats) in [
                ("x", &study.statistics.x),
                ("alpha", &study.statistics.alpha),
            ] {
                for (metric, columns) in [("nmse", &stats.nmse), ("r2", &stats.r2)] {
                    for key in COLUMNS {
                        match columns.get(key) {
                            Some(v) if v.len() == tables.test_cases.len() => {}
                            Some(v) => bail!(
                                "fixtures/paper/tables.json: {name}.statistics.{output}.{metric}.{key} has {} values, expected {}",
                                v.len(),
                                tables.test_cases.len()
                            ),
                            None => bail!(
                                "fixtures/paper/tables.json: {name}.statistics.{output}.{metric} lacks column {key}"
                            ),
                        }
                    }
                }
            }
        }
        Ok(tables)
    }

    /// The study by name (`sim` or `stand`).
    pub fn study(&self, name: &str) -> &Study {
        if name == "stand" {
            &self.stand
        } else {
            &self.simulation
        }
    }
}

/// Column keys of the statistics tables, in the paper's order.
pub const COLUMNS: [&str; 4] = ["mggp_10", "arx_10", "mggp_20", "arx_20"];

/// Mean and sample standard deviation (n − 1), as the paper reports them.
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (mean, 0.0);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixture_loads_and_matches_the_papers_quoted_means() {
        let t = PaperTables::load().unwrap();
        assert_eq!(t.test_cases.len(), 4);
        // The text of §3.2 quotes mean ± std of the sway NMSE: 0.0586 ± 0.0021 (MGGP, 10
        // steps) and 0.2387 ± 0.0933 (ARX, 10 steps); the fixture must reproduce them.
        let sway = &t.simulation.statistics.alpha.nmse;
        let (m, s) = mean_std(&sway["mggp_10"]);
        assert!(
            (m - 0.0586).abs() < 1e-4 && (s - 0.0021).abs() < 1e-4,
            "{m} {s}"
        );
        let (m, s) = mean_std(&sway["arx_10"]);
        assert!(
            (m - 0.2387).abs() < 1e-4 && (s - 0.0933).abs() < 1e-4,
            "{m} {s}"
        );
        // §4: stand sway ARX 0.3277 ± 0.0289 at 10 steps.
        let (m, s) = mean_std(&t.stand.statistics.alpha.nmse["arx_10"]);
        assert!(
            (m - 0.3277).abs() < 1e-4 && (s - 0.0289).abs() < 1e-4,
            "{m} {s}"
        );
    }
}
