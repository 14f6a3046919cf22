//! Which start times a horizon prediction uses: segments of consecutive starts, all of them or a
//! deterministic subsample.

use rand::RngExt;
use serde::{Deserialize, Serialize};

use crate::narx::data::{NarxRun, RowIndex};
use crate::narx::error::NarxError;

/// The path tag of the start subsample's stream ([`StartSelection::Subsample`]): ASCII
/// `"SUBSAMPL"`, a one-element path, so its path differs from every `[generation, slot]` path
/// of the engine even when the two seeds are equal.
const SUBSAMPLE_STREAM: u64 = u64::from_be_bytes(*b"SUBSAMPL");

/// Consecutive start times `first, first + 1, …, first + len − 1` of run `run`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Segment {
    /// Index of the run.
    pub run: usize,
    /// First start time (the first predicted sample).
    pub first: usize,
    /// Number of starts.
    pub len: usize,
}

/// Which start times a horizon prediction or objective uses.
///
/// Written `"all"`, `{"subsample": {…}}`, `"first"` (the capitalised names are read too).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StartSelection {
    /// Every start `s` with `max_lag ≤ s ≤ n − P` in every run (eq. 4).
    #[default]
    #[serde(alias = "All")]
    All,
    /// A deterministic subsample: the starts are cut into segments of `segment_len`
    /// consecutive starts, and `ceil(fraction · segments)` of them (at least one) are drawn
    /// without replacement by the ChaCha8 stream `gp_core::rng::stream(seed, &[SUBSAMPLE_STREAM])`
    /// (the workspace's one derivation of streams, with a tag of its own), then kept in time
    /// order.
    /// Contiguous segments keep the evaluation batched and copy-free.
    #[serde(alias = "Subsample")]
    Subsample {
        /// Starts per segment (≥ 1).
        segment_len: usize,
        /// Fraction of segments kept, in `(0, 1]`.
        fraction: f64,
        /// Seed of the draw.
        seed: u64,
    },
    /// The first start of every run (`s = max_lag`) only: with the horizon `P = n − max_lag`
    /// of the shortest run, a free-run simulation of every run (truncated to the shortest).
    #[serde(alias = "First")]
    First,
}

/// The start times of a horizon prediction, as segments, with the horizon `P`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Starts {
    pub(super) segments: Vec<Segment>,
    pub(super) total: usize,
    pub(super) horizon: usize,
}

impl Starts {
    /// Every start `s` with `max_lag ≤ s ≤ n − horizon` of every run (so all `horizon`
    /// predictions of a start lie in its run), selected by `selection`, in segments of at most
    /// `block_len` starts.
    ///
    /// # Errors
    /// [`NarxError::InvalidConfig`] for `horizon == 0`, `block_len == 0` or a bad subsample;
    /// [`NarxError::NoData`] when no run has a start.
    pub fn new(
        runs: &[NarxRun],
        max_lag: usize,
        horizon: usize,
        selection: StartSelection,
        block_len: usize,
    ) -> Result<Starts, NarxError> {
        if horizon == 0 {
            return Err(NarxError::InvalidConfig {
                name: "horizon",
                value: "0".into(),
                expected: "at least 1",
            });
        }
        if block_len == 0 {
            return Err(NarxError::InvalidConfig {
                name: "block_len",
                value: "0".into(),
                expected: "at least 1",
            });
        }
        let mut segments = Vec::new();
        let piece = match selection {
            StartSelection::All | StartSelection::First => block_len,
            StartSelection::Subsample {
                segment_len,
                fraction,
                ..
            } => {
                if segment_len == 0 {
                    return Err(NarxError::InvalidConfig {
                        name: "segment_len",
                        value: "0".into(),
                        expected: "at least 1",
                    });
                }
                if !(fraction > 0.0 && fraction <= 1.0) {
                    return Err(NarxError::InvalidConfig {
                        name: "fraction",
                        value: fraction.to_string(),
                        expected: "in (0, 1]",
                    });
                }
                segment_len.min(block_len)
            }
        };
        for (ri, r) in runs.iter().enumerate() {
            let n = r.len();
            if n < max_lag.saturating_add(horizon) {
                continue;
            }
            let last = match selection {
                StartSelection::First => max_lag,
                _ => n - horizon, // inclusive
            };
            let mut s = max_lag;
            while s <= last {
                let len = piece.min(last + 1 - s);
                segments.push(Segment {
                    run: ri,
                    first: s,
                    len,
                });
                s += len;
            }
        }
        if segments.is_empty() {
            return Err(NarxError::NoData {
                reason: format!(
                    "no run has {} samples, needed for lags up to {max_lag} and a horizon of {horizon}",
                    max_lag.saturating_add(horizon)
                ),
            });
        }
        if let StartSelection::Subsample { fraction, seed, .. } = selection {
            let keep =
                ((fraction * segments.len() as f64).ceil() as usize).clamp(1, segments.len());
            let mut rng = gp_core::rng::stream(seed, &[SUBSAMPLE_STREAM]);
            // Partial Fisher–Yates over indices, then back to time order.
            let mut idx: Vec<usize> = (0..segments.len()).collect();
            for i in 0..keep {
                let j = rng.random_range(i..idx.len());
                idx.swap(i, j);
            }
            let mut chosen = idx[..keep].to_vec();
            chosen.sort_unstable();
            segments = chosen.into_iter().map(|i| segments[i]).collect();
        }
        let total = segments.iter().map(|s| s.len).sum();
        Ok(Starts {
            segments,
            total,
            horizon,
        })
    }

    /// The segments, in order.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Number of starts.
    pub fn len(&self) -> usize {
        self.total
    }

    /// Whether there are no starts (never true for a built set).
    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// The horizon `P`.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// Every start as (run, start time), in order.
    pub fn iter(&self) -> impl Iterator<Item = RowIndex> + '_ {
        self.segments
            .iter()
            .flat_map(|s| (s.first..s.first + s.len).map(move |k| RowIndex { run: s.run, k }))
    }
}
