//! Shared helpers of the MGGP engine tests.

use gp_core::PrimitiveSet;
use mggp::{Dataset, Model};

/// Coefficient of determination R² = 1 − SSE/SST (eq. 12 of the paper).
pub fn r_squared(y: &[f64], yhat: &[f64]) -> f64 {
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let sse: f64 = y.iter().zip(yhat).map(|(a, b)| (a - b) * (a - b)).sum();
    let sst: f64 = y.iter().map(|a| (a - mean) * (a - mean)).sum();
    1.0 - sse / sst
}

/// A regression problem on a grid of inputs.
pub struct Problem {
    pub columns: Vec<Vec<f64>>,
    pub target: Vec<f64>,
    pub ps: PrimitiveSet,
}

impl Problem {
    /// `f` sampled on `rows` points of `[lo, hi]` per variable (a lattice for two variables).
    pub fn new(vars: usize, rows: usize, lo: f64, hi: f64, f: impl Fn(&[f64]) -> f64) -> Problem {
        let names: Vec<String> = (0..vars).map(|v| format!("x{v}")).collect();
        let mut columns = vec![Vec::new(); vars];
        let mut target = Vec::new();
        let side = if vars == 1 {
            rows
        } else {
            (rows as f64).sqrt().ceil() as usize
        };
        let at = |i: usize| lo + (hi - lo) * i as f64 / (side - 1) as f64;
        let total = if vars == 1 { side } else { side * side };
        for k in 0..total {
            let row: Vec<f64> = if vars == 1 {
                vec![at(k)]
            } else {
                vec![at(k % side), at(k / side)]
            };
            for (c, v) in columns.iter_mut().zip(&row) {
                c.push(*v);
            }
            target.push(f(&row));
        }
        Problem {
            columns,
            target,
            ps: PrimitiveSet::new(names),
        }
    }

    pub fn refs(&self) -> Vec<&[f64]> {
        self.columns.iter().map(Vec::as_slice).collect()
    }

    pub fn r2(&self, model: &Model) -> f64 {
        r_squared(&self.target, &model.predict(&self.refs()))
    }
}

/// Runs `body` with the problem's data set.
pub fn with_data<T>(p: &Problem, body: impl FnOnce(Dataset<'_>) -> T) -> T {
    let refs = p.refs();
    body(Dataset {
        columns: &refs,
        target: &p.target,
    })
}
