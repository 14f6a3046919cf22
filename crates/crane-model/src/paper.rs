//! Experiment plans that regenerate the paper's data sets deterministically from a seed.
//!
//! * [`simulation_plan`] (§3.2): 16 simulated runs of the force-driven crane, 12 for training
//!   with `(l, m)` spread over `[0.5, 3] m × [10, 50] kg`, 4 for testing at
//!   [`TEST_POINTS`], all four driven by one shared input sequence. Input: band-limited
//!   Gaussian white noise.
//! * [`stand_plan`] (§4): 16 runs of the emulated stand, 12 for training over
//!   `[0.6, 2] m × [10, 50] kg`, tests as above, driven by PLC step sequences, each passed
//!   through the emulator's raw log and read back by the adapter.
//!
//! The training points are a maximin Latin hypercube: each of the 12 equal strata of each
//! range holds exactly one run, and of 100 random such designs drawn from the seed the one
//! whose closest two points are farthest apart is used, so that every corner of the range
//! (a heavy load on a short rope, say) has a run nearby.
//!
//! # Amplitudes (the paper gives none)
//!
//! Chosen so that the sway reaches about 0.1–0.25 rad and the trolley travels a few metres,
//! where the nonlinear terms matter (checked by a test over several seeds):
//!
//! * simulation: noise band 0.1–1 Hz, 40 N RMS. The band's upper edge lies above the sway
//!   frequencies of all rope lengths (0.29–0.71 Hz); its lower edge keeps the trolley from
//!   drifting tens of metres, as a 0.01 Hz component of a force would.
//! * stand: levels of 30–100 % of the rated speed (0.946 m/s), held 1.5–5 s, a third of
//!   the segments stops, on a usable track of ±2 m around the start; the first 2 s at rest
//!   for the sway zero.
//!
//! Random streams: one ChaCha8 stream per purpose, `rng_streams::stream(seed, &[purpose])`
//! (the workspace's one derivation): purpose `i` for training run `i`'s input, 100 for the
//! shared test input, 200 for the design of the training points, `300 + i` for the stand
//! noise of run `i`.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::dataset::{DataSet, Role};
use crate::error::{Error, Result};
use crate::excitation::{BandSpec, StepSpec, band_limited_noise, step_sequence};
use crate::plant::{CraneParams, Plant};
use crate::run::Run;
use crate::stand::{Emulator, RATED_SPEED, read_log_str};

/// The `(l, m)` of the four test runs (m, kg), shared by both plans.
pub const TEST_POINTS: [(f64, f64); 4] = [(0.9, 10.0), (0.9, 40.0), (1.3, 40.0), (1.7, 10.0)];

/// Number of training runs in both plans.
pub const TRAIN_RUNS: usize = 12;

const INPUT_TEST_STREAM: u64 = 100;
const DESIGN_STREAM: u64 = 200;
const NOISE_STREAM: u64 = 300;

/// The stream of one purpose: the workspace's one derivation of random streams,
/// [`rng_streams::stream`], with the purpose as a one-element path.
fn stream(seed: u64, purpose: u64) -> ChaCha8Rng {
    rng_streams::stream(seed, &[purpose])
}

/// How many random Latin hypercubes the design picks its training points from.
const DESIGN_CANDIDATES: usize = 100;

/// How the training runs' `(l, m)` points are drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Design {
    /// A maximin Latin hypercube: of 100 random Latin hypercubes, the one
    /// whose closest pair of points (in the unit square) is farthest apart (the default). A
    /// single random hypercube can pair short ropes with light loads and long ropes with
    /// heavy ones; a model trained on it never sees a heavy load on a short rope, which is
    /// two of the four test cases.
    #[default]
    Maximin,
    /// One random Latin hypercube (the first candidate of the maximin draw), to check that
    /// a result does not depend on a favourable design.
    Plain,
}

/// A Latin hypercube of `n` points on `[l0, l1] × [m0, m1]` by `design`.
fn latin_hypercube(
    rng: &mut ChaCha8Rng,
    n: usize,
    l: (f64, f64),
    m: (f64, f64),
    design: Design,
) -> Vec<(f64, f64)> {
    let candidates = match design {
        Design::Maximin => DESIGN_CANDIDATES,
        Design::Plain => 1,
    };
    let mut best: Vec<(f64, f64)> = Vec::new();
    let mut best_gap = f64::NEG_INFINITY;
    for _ in 0..candidates {
        let unit = random_latin_hypercube(rng, n);
        let gap = min_distance(&unit);
        // Strictly greater: the first of equally spread candidates wins, so the choice is
        // reproducible.
        if gap > best_gap {
            best_gap = gap;
            best = unit;
        }
    }
    best.into_iter()
        .map(|(a, b)| (l.0 + a * (l.1 - l.0), m.0 + b * (m.1 - m.0)))
        .collect()
}

/// A random Latin hypercube of `n` points in the unit square: each of the `n` equal strata
/// of each axis holds one point, the pairing and the position inside a stratum random.
fn random_latin_hypercube(rng: &mut ChaCha8Rng, n: usize) -> Vec<(f64, f64)> {
    let mut perm: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        perm.swap(i, rng.random_range(0..=i));
    }
    (0..n)
        .map(|i| {
            let a = (i as f64 + rng.random::<f64>()) / n as f64;
            let b = (perm[i] as f64 + rng.random::<f64>()) / n as f64;
            (a, b)
        })
        .collect()
}

/// The smallest distance between two of the points (infinity for fewer than two).
fn min_distance(points: &[(f64, f64)]) -> f64 {
    let mut gap = f64::INFINITY;
    for (i, p) in points.iter().enumerate() {
        for q in &points[i + 1..] {
            gap = gap.min((p.0 - q.0).hypot(p.1 - q.1));
        }
    }
    gap
}

fn check_range(what: &str, r: (f64, f64)) -> Result<()> {
    if r.0.is_finite() && r.1.is_finite() && r.0 > 0.0 && r.0 <= r.1 {
        Ok(())
    } else {
        Err(Error::invalid(
            what,
            format!("finite 0 < low <= high, got {r:?}"),
        ))
    }
}

fn test_name(prefix: &str, (l, m): (f64, f64)) -> String {
    format!("{prefix}-test-l{l}-m{m}")
}

/// The simulation plan's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationPlan {
    /// Samples per run (default 2000).
    pub samples: usize,
    /// Sample time, s (default 0.1).
    pub ts: f64,
    /// Lower edge of the noise band, Hz (default 0.1).
    pub f_low: f64,
    /// Upper edge of the noise band, Hz (default 1).
    pub f_high: f64,
    /// RMS of the input force, N (default 40).
    pub force_std: f64,
    /// Crane parameters; `l` and `m` are set per run (default Table 1).
    pub crane: CraneParams,
    /// Rope length range of the training runs, m (default 0.5–3).
    pub l_range: (f64, f64),
    /// Payload mass range of the training runs, kg (default 10–50).
    pub m_range: (f64, f64),
    /// How the training points are drawn (default [`Design::Maximin`]).
    #[serde(default)]
    pub design: Design,
}

impl Default for SimulationPlan {
    fn default() -> Self {
        Self {
            samples: 2000,
            ts: 0.1,
            f_low: 0.03,
            f_high: 1.0,
            force_std: 30.0,
            crane: CraneParams::table1(1.0, 30.0),
            l_range: (0.5, 3.0),
            m_range: (10.0, 50.0),
            design: Design::Maximin,
        }
    }
}

impl SimulationPlan {
    /// The input spectrum.
    pub fn band(&self) -> BandSpec {
        BandSpec {
            samples: self.samples,
            ts: self.ts,
            f_low: self.f_low,
            f_high: self.f_high,
            std: self.force_std,
        }
    }

    /// Generates the 16 runs: `sim-train-01` … `sim-train-12`, then
    /// `sim-test-l0.9-m10`, `sim-test-l0.9-m40`, `sim-test-l1.3-m40`, `sim-test-l1.7-m10`.
    ///
    /// # Errors
    /// [`Error::Invalid`] for bad settings, [`Error::Integration`] if a simulation fails.
    pub fn generate(&self, seed: u64) -> Result<DataSet> {
        check_range("simulation l_range", self.l_range)?;
        check_range("simulation m_range", self.m_range)?;
        let band = self.band();
        let mut set = DataSet::new("simulation");
        let points = latin_hypercube(
            &mut stream(seed, DESIGN_STREAM),
            TRAIN_RUNS,
            self.l_range,
            self.m_range,
            self.design,
        );
        let simulate = |name: String, (l, m): (f64, f64), u: &[f64]| -> Result<Run> {
            let plant = Plant::new(CraneParams {
                rope_length: l,
                payload_mass: m,
                ..self.crane
            })?;
            plant.simulate_run(&name, u, self.ts)
        };
        for (i, &p) in points.iter().enumerate() {
            let u = band_limited_noise(&mut stream(seed, i as u64), &band)?;
            set.push(
                Role::Train,
                simulate(format!("sim-train-{:02}", i + 1), p, &u)?,
            )?;
        }
        let u = band_limited_noise(&mut stream(seed, INPUT_TEST_STREAM), &band)?;
        for p in TEST_POINTS {
            set.push(Role::Test, simulate(test_name("sim", p), p, &u)?)?;
        }
        Ok(set)
    }
}

/// The stand plan's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StandPlan {
    /// Samples per run (default 2000); the sample time is the emulator's `config.ts`.
    pub samples: usize,
    /// The emulated stand (default [`Emulator::default`]).
    pub emulator: Emulator,
    /// Step sequence of the PLC, in raw command units (per-mille of rated speed);
    /// `samples` and `ts` are overridden from the plan.
    pub steps: StepSpec,
    /// Rope length range of the training runs, m (default 0.6–2).
    pub l_range: (f64, f64),
    /// Payload mass range of the training runs, kg (default 10–50).
    pub m_range: (f64, f64),
    /// How the training points are drawn (default [`Design::Maximin`]).
    #[serde(default)]
    pub design: Design,
}

impl Default for StandPlan {
    fn default() -> Self {
        let emulator = Emulator::default();
        Self {
            samples: 2000,
            steps: StepSpec {
                samples: 2000,
                ts: emulator.config.ts,
                rest: 20,
                hold_min: 15,
                hold_max: 50,
                amplitude_min: 100.0,
                amplitude_max: 300.0,
                stop_probability: 1.0 / 3.0,
                speed_gain: RATED_SPEED / 1000.0,
                x_min: -2.0,
                x_max: 2.0,
            },
            emulator,
            l_range: (0.6, 2.0),
            m_range: (10.0, 50.0),
            design: Design::Maximin,
        }
    }
}

impl StandPlan {
    /// Generates the 16 runs (`stand-train-01` … `stand-train-12`, then
    /// `stand-test-l0.9-m10` …): for each, a PLC step sequence (rounded to whole command
    /// units, as a PLC register holds them), the emulator's raw log, and the adapter's reading
    /// of it.
    ///
    /// # Errors
    /// [`Error::Invalid`] for bad settings, [`Error::Integration`] if a simulation fails,
    /// [`Error::Parse`] if the adapter rejects an emulated log (a bug in the configuration).
    pub fn generate(&self, seed: u64) -> Result<DataSet> {
        check_range("stand l_range", self.l_range)?;
        check_range("stand m_range", self.m_range)?;
        let spec = StepSpec {
            samples: self.samples,
            ts: self.emulator.config.ts,
            ..self.steps
        };
        let commands = |rng: &mut ChaCha8Rng| -> Result<Vec<f64>> {
            Ok(step_sequence(rng, &spec)?
                .into_iter()
                .map(f64::round)
                .collect())
        };
        let mut set = DataSet::new("stand");
        let points = latin_hypercube(
            &mut stream(seed, DESIGN_STREAM),
            TRAIN_RUNS,
            self.l_range,
            self.m_range,
            self.design,
        );
        let record = |set: &mut DataSet,
                      role,
                      index: usize,
                      name: String,
                      (l, m): (f64, f64),
                      cmd: &[f64]| {
            let mut rng = stream(seed, NOISE_STREAM + index as u64);
            let e = self.emulator.emulate(&mut rng, &name, l, m, cmd)?;
            let log = read_log_str(&e.log, &format!("{name}.log"), &self.emulator.config)?;
            set.push(role, log.into_run(&name, l, m)?)
        };
        for (i, &p) in points.iter().enumerate() {
            let cmd = commands(&mut stream(seed, i as u64))?;
            record(
                &mut set,
                Role::Train,
                i,
                format!("stand-train-{:02}", i + 1),
                p,
                &cmd,
            )?;
        }
        let cmd = commands(&mut stream(seed, INPUT_TEST_STREAM))?;
        for (j, p) in TEST_POINTS.into_iter().enumerate() {
            record(
                &mut set,
                Role::Test,
                TRAIN_RUNS + j,
                test_name("stand", p),
                p,
                &cmd,
            )?;
        }
        Ok(set)
    }
}

/// The paper's simulation data set (§3.2) from `seed`, with the default [`SimulationPlan`].
///
/// # Panics
/// Never: the default plan is valid and its simulations succeed (tested).
pub fn simulation_plan(seed: u64) -> DataSet {
    SimulationPlan::default()
        .generate(seed)
        .expect("the default simulation plan is valid")
}

/// The paper's stand data set (§4), emulated, from `seed`, with the default [`StandPlan`].
///
/// # Panics
/// Never: the default plan is valid and its logs read back (tested).
pub fn stand_plan(seed: u64) -> DataSet {
    StandPlan::default()
        .generate(seed)
        .expect("the default stand plan is valid")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plain_design_is_the_first_candidate_and_still_a_latin_hypercube() {
        for seed in 0..20 {
            let (l, m) = ((0.5, 3.0), (10.0, 50.0));
            let plain = latin_hypercube(
                &mut stream(seed, DESIGN_STREAM),
                TRAIN_RUNS,
                l,
                m,
                Design::Plain,
            );
            let first = random_latin_hypercube(&mut stream(seed, DESIGN_STREAM), TRAIN_RUNS);
            for (p, f) in plain.iter().zip(&first) {
                assert!((p.0 - (l.0 + f.0 * (l.1 - l.0))).abs() < 1e-12);
                assert!((p.1 - (m.0 + f.1 * (m.1 - m.0))).abs() < 1e-12);
            }
            // One point per stratum of each axis.
            for axis in 0..2 {
                let mut strata: Vec<usize> = first
                    .iter()
                    .map(|p| ((if axis == 0 { p.0 } else { p.1 }) * TRAIN_RUNS as f64) as usize)
                    .collect();
                strata.sort_unstable();
                assert_eq!(strata, (0..TRAIN_RUNS).collect::<Vec<_>>());
            }
        }
        let plan = SimulationPlan {
            design: Design::Plain,
            ..SimulationPlan::default()
        };
        let json = serde_json::to_string(&plan).unwrap();
        assert!(json.contains("\"design\":\"plain\""), "{json}");
        assert_eq!(serde_json::from_str::<SimulationPlan>(&json).unwrap(), plan);
    }

    #[test]
    fn the_design_is_the_most_spread_of_its_candidates() {
        for seed in 0..20 {
            let (l, m) = ((0.5, 3.0), (10.0, 50.0));
            let design = latin_hypercube(
                &mut stream(seed, DESIGN_STREAM),
                TRAIN_RUNS,
                l,
                m,
                Design::Maximin,
            );
            let unit: Vec<(f64, f64)> = design
                .iter()
                .map(|&(a, b)| ((a - l.0) / (l.1 - l.0), (b - m.0) / (m.1 - m.0)))
                .collect();
            // Brute force: draw the candidates again from the same stream.
            let mut rng = stream(seed, DESIGN_STREAM);
            let gaps: Vec<f64> = (0..DESIGN_CANDIDATES)
                .map(|_| min_distance(&random_latin_hypercube(&mut rng, TRAIN_RUNS)))
                .collect();
            let widest = gaps.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            assert!((min_distance(&unit) - widest).abs() < 1e-12, "seed {seed}");
            // A random hypercube is usually far less spread.
            let median = {
                let mut g = gaps.clone();
                g.sort_by(f64::total_cmp);
                g[g.len() / 2]
            };
            assert!(widest > median, "seed {seed}");
        }
    }

    #[test]
    fn min_distance_by_hand() {
        assert!(min_distance(&[]).is_infinite());
        assert!(min_distance(&[(0.5, 0.5)]).is_infinite());
        let d = min_distance(&[(0.0, 0.0), (1.0, 1.0), (0.3, 0.4)]);
        assert!((d - 0.5).abs() < 1e-15);
    }
}
