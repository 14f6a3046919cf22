//! The results of a prediction: every start and horizon, or one series per output.

use serde::{Deserialize, Serialize};

use super::Starts;
use crate::narx::data::NarxRun;

/// Iterated predictions for every start and horizon.
#[derive(Clone, Debug, PartialEq)]
pub struct HorizonPrediction {
    pub(super) starts: Starts,
    pub(super) slots: usize,
    /// `[segment][h][slot][i]`.
    pub(super) values: Vec<f64>,
    pub(super) offsets: Vec<usize>,
}

impl HorizonPrediction {
    /// The starts predicted from.
    pub fn starts(&self) -> &Starts {
        &self.starts
    }

    /// The prediction of model `slot` for time `s + h − 1` from start number `start` (in the
    /// order of [`Starts::iter`]), for horizon `h` in `1..=P`. NaN when diverged.
    ///
    /// # Panics
    /// If an index is out of range.
    #[track_caller]
    pub fn get(&self, slot: usize, start: usize, h: usize) -> f64 {
        assert!(
            slot < self.slots && h >= 1 && h <= self.starts.horizon,
            "index out of range"
        );
        let seg = self.offsets.partition_point(|&o| o <= start) - 1;
        let s = self.starts.segments[seg];
        let i = start - self.offsets[seg];
        let base = self.offsets[seg] * self.starts.horizon * self.slots;
        self.values[base + ((h - 1) * self.slots + slot) * s.len + i]
    }
}

/// A predicted series aligned with a run: `values[slot][i]` predicts the sample at time
/// `first + i`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PredictedSeries {
    /// Time index of the first predicted sample.
    pub first: usize,
    /// Output channel of each model, aligned with `values`.
    pub outputs: Vec<usize>,
    /// One series per model; NaN where the prediction diverged.
    pub values: Vec<Vec<f64>>,
}

impl PredictedSeries {
    /// The measured samples the series predicts, for model `slot`.
    ///
    /// # Panics
    /// If the run is shorter than the series.
    #[track_caller]
    pub fn measured<'r>(&self, run: &'r NarxRun, slot: usize) -> &'r [f64] {
        &run.outputs[self.outputs[slot]][self.first..self.first + self.values[slot].len()]
    }

    /// Number of predicted samples.
    pub fn len(&self) -> usize {
        self.values.first().map_or(0, Vec::len)
    }

    /// Whether nothing was predicted.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}
