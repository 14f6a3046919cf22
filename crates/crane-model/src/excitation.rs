//! Input signals for identification experiments, all seeded: band-limited Gaussian noise,
//! PRBS, multisine and step sequences that respect the track limits.
//!
//! The noise and the multisine are built on the record's DFT grid (`f_j = j / (N·ts)`), so they
//! are exactly zero-mean and exactly band-limited over the record, and periodic with it.

use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::run::MAX_SAMPLES;

/// Largest number of terms (samples × DFT bins) [`band_limited_noise`] and [`multisine`]
/// synthesise: the sum over bins costs one multiply-add per sample and bin, 1.8–2.9 ns each
/// on the project's shared 2-core machine (measured 2026-12-17), so this bounds a request to
/// about ten seconds. The paper's plans need 2000 samples × 195 bins; with their 0.03–1 Hz
/// band at 0.1 s the limit allows records up to about 200,000 samples.
pub const MAX_SYNTHESIS_TERMS: u64 = 4_000_000_000;

/// Refuses a record longer than [`MAX_SAMPLES`] before anything is allocated.
fn check_samples(what: &str, samples: usize) -> Result<()> {
    if samples > MAX_SAMPLES {
        return Err(Error::invalid(
            format!("{what} samples"),
            format!("at most MAX_SAMPLES = {MAX_SAMPLES}, got {samples}"),
        ));
    }
    Ok(())
}

/// Band and level of a band-limited signal ([`band_limited_noise`], [`multisine`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BandSpec {
    /// Number of samples `N`.
    pub samples: usize,
    /// Sample time in s.
    pub ts: f64,
    /// Lowest frequency in Hz (inclusive, > 0).
    pub f_low: f64,
    /// Highest frequency in Hz (inclusive, at most the Nyquist frequency `1 / (2 ts)`).
    pub f_high: f64,
    /// RMS (= standard deviation, the mean being zero) of the signal over the record.
    pub std: f64,
}

impl BandSpec {
    /// The DFT bins `j` with `f_low <= j / (N ts) <= f_high`, excluding DC.
    fn bins(&self) -> Result<std::ops::RangeInclusive<usize>> {
        let BandSpec {
            samples,
            ts,
            f_low,
            f_high,
            std,
        } = *self;
        check_samples("band specification", samples)?;
        let ok = samples >= 2
            && ts.is_finite()
            && ts > 0.0
            && f_low.is_finite()
            && f_high.is_finite()
            && f_low > 0.0
            && f_low <= f_high
            && f_high <= 0.5 / ts * (1.0 + 1e-12)
            && std.is_finite()
            && std >= 0.0;
        if !ok {
            return Err(Error::invalid(
                "band specification",
                format!(
                    "samples >= 2, ts > 0, 0 < f_low <= f_high <= 1/(2 ts), std >= 0 (all finite), got {self:?}"
                ),
            ));
        }
        let span = samples as f64 * ts;
        let lo = ((f_low * span) * (1.0 - 1e-12)).ceil().max(1.0) as usize;
        let hi = ((f_high * span) * (1.0 + 1e-12))
            .floor()
            .min((samples / 2) as f64) as usize;
        if lo > hi {
            return Err(Error::invalid(
                "band specification",
                format!(
                    "a band holding at least one DFT bin (resolution {} Hz), got {f_low}–{f_high} Hz",
                    1.0 / span
                ),
            ));
        }
        let terms = (samples as u64).saturating_mul((hi - lo + 1) as u64);
        if terms > MAX_SYNTHESIS_TERMS {
            return Err(Error::invalid(
                "band specification",
                format!(
                    "at most MAX_SYNTHESIS_TERMS = {MAX_SYNTHESIS_TERMS} samples × DFT bins, got \
                     {samples} samples × {} bins = {terms} (fewer samples or a narrower band)",
                    hi - lo + 1
                ),
            ));
        }
        Ok(lo..=hi)
    }
}

/// Sums `a_j cos(2π j k / N) + b_j sin(2π j k / N)` over `bins`, then scales to RMS `std`.
fn synthesise(
    samples: usize,
    bins: std::ops::RangeInclusive<usize>,
    coef: &[(f64, f64)],
    std: f64,
) -> Vec<f64> {
    // cos/sin of 2π i / N: the phase j·k is reduced modulo N, so every term is exact to one
    // rounding whatever the record length.
    let table: Vec<(f64, f64)> = (0..samples)
        .map(|i| (std::f64::consts::TAU * i as f64 / samples as f64).sin_cos())
        .collect();
    let mut out = vec![0.0; samples];
    for (j, &(a, b)) in bins.zip(coef) {
        let mut idx = 0usize;
        for v in out.iter_mut() {
            let (s, c) = table[idx];
            *v += a * c + b * s;
            idx += j;
            if idx >= samples {
                idx -= samples;
            }
        }
    }
    let rms = (out.iter().map(|v| v * v).sum::<f64>() / samples as f64).sqrt();
    if rms > 0.0 {
        let k = std / rms;
        out.iter_mut().for_each(|v| *v *= k);
    }
    out
}

/// Band-limited Gaussian white noise: independent standard-normal cosine and sine
/// coefficients on every DFT bin in `[f_low, f_high]`, nothing outside; scaled so the
/// record's RMS is `std`. Zero mean by construction (no DC bin).
///
/// The paper (§3.2) excites the simulation with "band-limited Gaussian white noise with zero
/// mean"; the band and level are ours (see [`crate::paper`]).
///
/// ```
/// use crane_model::excitation::{band_limited_noise, BandSpec};
/// use rand::SeedableRng;
///
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
/// let spec = BandSpec { samples: 2000, ts: 0.1, f_low: 0.02, f_high: 1.0, std: 30.0 };
/// let u = band_limited_noise(&mut rng, &spec)?;
/// let rms = (u.iter().map(|v| v * v).sum::<f64>() / 2000.0).sqrt();
/// assert!((rms - 30.0).abs() < 1e-9);
/// # Ok::<(), crane_model::Error>(())
/// ```
///
/// # Errors
/// [`Error::Invalid`] if the specification is out of range (`samples` at most
/// [`MAX_SAMPLES`]), the band holds no DFT bin or more than [`MAX_SYNTHESIS_TERMS`] terms
/// would be summed.
pub fn band_limited_noise<R: Rng + ?Sized>(rng: &mut R, spec: &BandSpec) -> Result<Vec<f64>> {
    let bins = spec.bins()?;
    let coef: Vec<(f64, f64)> = bins
        .clone()
        .map(|_| {
            let a: f64 = StandardNormal.sample(rng);
            let b: f64 = StandardNormal.sample(rng);
            (a, b)
        })
        .collect();
    Ok(synthesise(spec.samples, bins, &coef, spec.std))
}

/// A multisine: equal amplitudes on every DFT bin in `[f_low, f_high]`, independent uniform
/// random phases (a random-phase multisine, Pintelon & Schoukens, *System Identification: A
/// Frequency Domain Approach*, 2012, §5.2); scaled so the record's RMS is `std`.
///
/// # Errors
/// As [`band_limited_noise`].
pub fn multisine<R: Rng + ?Sized>(rng: &mut R, spec: &BandSpec) -> Result<Vec<f64>> {
    let bins = spec.bins()?;
    let coef: Vec<(f64, f64)> = bins
        .clone()
        .map(|_| {
            let phase = rng.random::<f64>() * std::f64::consts::TAU;
            // cos(θ + φ) = cos φ cos θ − sin φ sin θ.
            (phase.cos(), -phase.sin())
        })
        .collect();
    Ok(synthesise(spec.samples, bins, &coef, spec.std))
}

/// Feedback taps (1-based stage numbers) of maximal-length Fibonacci LFSRs for orders 2–20
/// (Xilinx application note XAPP052, table 3); the period `2ⁿ − 1` is tested for each.
const TAPS: [&[u32]; 19] = [
    &[2, 1],
    &[3, 2],
    &[4, 3],
    &[5, 3],
    &[6, 5],
    &[7, 6],
    &[8, 6, 5, 4],
    &[9, 5],
    &[10, 7],
    &[11, 9],
    &[12, 6, 4, 1],
    &[13, 4, 3, 1],
    &[14, 5, 3, 1],
    &[15, 14],
    &[16, 15, 13, 4],
    &[17, 14],
    &[18, 11],
    &[19, 6, 2, 1],
    &[20, 17],
];

/// A pseudo-random binary sequence.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrbsSpec {
    /// Number of samples.
    pub samples: usize,
    /// LFSR order `n` (2–20): the bit sequence repeats after `2ⁿ − 1` bits.
    pub order: u32,
    /// Samples each bit is held (>= 1): sets the bandwidth, about `1 / (hold·ts)` Hz.
    pub hold: usize,
    /// The signal is `±amplitude`.
    pub amplitude: f64,
}

/// The bits of a maximal-length LFSR of `order`, from a non-zero `state`.
pub(crate) fn lfsr_bits(order: u32, mut state: u32, count: usize) -> Vec<bool> {
    let taps = TAPS[(order - 2) as usize];
    let mask = (1u32 << order) - 1;
    state &= mask;
    assert!(state != 0, "an LFSR state must be non-zero");
    (0..count)
        .map(|_| {
            let out = state & (1 << (order - 1)) != 0;
            let fb = taps
                .iter()
                .fold(0, |acc, &t| acc ^ ((state >> (t - 1)) & 1));
            state = ((state << 1) | fb) & mask;
            out
        })
        .collect()
}

/// A PRBS of `±amplitude` from a maximal-length LFSR whose initial state is drawn from `rng`.
///
/// # Errors
/// [`Error::Invalid`] if the order is outside 2–20, `hold` is 0, the amplitude is not
/// finite or `samples` is beyond [`MAX_SAMPLES`].
pub fn prbs<R: Rng + ?Sized>(rng: &mut R, spec: &PrbsSpec) -> Result<Vec<f64>> {
    check_samples("PRBS", spec.samples)?;
    if !(2..=20).contains(&spec.order) || spec.hold == 0 || !spec.amplitude.is_finite() {
        return Err(Error::invalid(
            "PRBS specification",
            format!("order 2–20, hold >= 1, finite amplitude, got {spec:?}"),
        ));
    }
    let mask = (1u32 << spec.order) - 1;
    let state = loop {
        let s = rng.next_u32() & mask;
        if s != 0 {
            break s;
        }
    };
    let bits = lfsr_bits(spec.order, state, spec.samples.div_ceil(spec.hold));
    Ok((0..spec.samples)
        .map(|k| {
            if bits[k / spec.hold] {
                spec.amplitude
            } else {
                -spec.amplitude
            }
        })
        .collect())
}

/// A step sequence of varying amplitude and hold time, as a PLC runs on the stand, that keeps
/// the predicted trolley position inside the track.
///
/// The position is predicted by integrating `speed_gain · u` (the command is a speed
/// reference). A drive's lag and dead time turn the true position into a weighted average of
/// past predicted positions, so it stays inside the same interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepSpec {
    /// Number of samples.
    pub samples: usize,
    /// Sample time in s.
    pub ts: f64,
    /// Leading samples at zero command (the payload at rest, for zeroing the sway).
    pub rest: usize,
    /// Shortest hold of one level, in samples (>= 1).
    pub hold_min: usize,
    /// Longest hold of one level, in samples (>= `hold_min`).
    pub hold_max: usize,
    /// Smallest non-zero step level magnitude (>= 0).
    pub amplitude_min: f64,
    /// Largest step level magnitude (>= `amplitude_min`, > 0).
    pub amplitude_max: f64,
    /// Probability that a segment is a stop (level 0), letting the residual sway show.
    pub stop_probability: f64,
    /// Speed per unit command (m/s per unit) used to predict the position.
    pub speed_gain: f64,
    /// Lower end of the usable track in m (the start position 0 must lie inside).
    pub x_min: f64,
    /// Upper end of the usable track in m.
    pub x_max: f64,
}

/// Generates a [`StepSpec`] sequence; it starts with `rest` zeros and ends at the end of the
/// record (the last segment may be cut short).
///
/// A level that would leave the track is first tried in the opposite direction and, if that
/// also leaves it, shrunk to stop at the track end.
///
/// # Errors
/// [`Error::Invalid`] if the specification is inconsistent (see the field docs) or
/// `samples` is beyond [`MAX_SAMPLES`].
pub fn step_sequence<R: Rng + ?Sized>(rng: &mut R, spec: &StepSpec) -> Result<Vec<f64>> {
    let s = spec;
    check_samples("step sequence", s.samples)?;
    let finite = [
        s.ts,
        s.amplitude_min,
        s.amplitude_max,
        s.stop_probability,
        s.speed_gain,
        s.x_min,
        s.x_max,
    ]
    .iter()
    .all(|v| v.is_finite());
    let ok = finite
        && s.ts > 0.0
        && s.hold_min >= 1
        && s.hold_max >= s.hold_min
        && s.amplitude_min >= 0.0
        && s.amplitude_max > 0.0
        && s.amplitude_max >= s.amplitude_min
        && (0.0..=1.0).contains(&s.stop_probability)
        && s.speed_gain > 0.0
        && s.x_min <= 0.0
        && 0.0 <= s.x_max
        && s.x_min < s.x_max;
    if !ok {
        return Err(Error::invalid(
            "step specification",
            format!("consistent fields (see StepSpec), got {spec:?}"),
        ));
    }
    let mut out = vec![0.0; s.samples];
    let mut pos = 0.0;
    let mut k = s.rest.min(s.samples);
    while k < s.samples {
        let hold = rng.random_range(s.hold_min..=s.hold_max).min(s.samples - k);
        let level = if rng.random_bool(s.stop_probability) {
            0.0
        } else {
            let mag = s.amplitude_min + rng.random::<f64>() * (s.amplitude_max - s.amplitude_min);
            if rng.random_bool(0.5) { mag } else { -mag }
        };
        let travel = |a: f64| s.speed_gain * a * hold as f64 * s.ts;
        let inside = |a: f64| (s.x_min..=s.x_max).contains(&(pos + travel(a)));
        let level = if inside(level) {
            level
        } else if inside(-level) {
            -level
        } else {
            // Stop at the track end on the side the level points to.
            let bound = if level > 0.0 { s.x_max } else { s.x_min };
            (bound - pos) / (s.speed_gain * hold as f64 * s.ts)
        };
        pos = (pos + travel(level)).clamp(s.x_min, s.x_max);
        out[k..k + hold].iter_mut().for_each(|v| *v = level);
        k += hold;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn every_lfsr_has_the_maximal_period() {
        for order in 2..=20u32 {
            let period = (1usize << order) - 1;
            let bits = lfsr_bits(order, 1, 2 * period);
            assert_eq!(
                bits[..period],
                bits[period..],
                "order {order} repeats after 2^n - 1"
            );
            // No shorter period: the state sequence visits every non-zero state exactly once,
            // which shows as exactly 2^(n-1) ones per period.
            let ones = bits[..period].iter().filter(|b| **b).count();
            assert_eq!(ones, 1 << (order - 1), "order {order}");
            for p in (1..period).filter(|p| period.is_multiple_of(*p)) {
                assert!(
                    (0..period).any(|i| bits[i] != bits[i + p]),
                    "order {order} has period {p}"
                );
            }
        }
    }

    #[test]
    fn prbs_holds_each_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let u = prbs(
            &mut rng,
            &PrbsSpec {
                samples: 100,
                order: 7,
                hold: 4,
                amplitude: 2.0,
            },
        )
        .unwrap();
        assert_eq!(u.len(), 100);
        for c in u.chunks(4) {
            assert!(c.iter().all(|v| v.to_bits() == c[0].to_bits()));
            assert!((c[0].abs() - 2.0).abs() < 1e-15);
        }
    }

    #[test]
    fn huge_records_are_refused_before_allocating() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let band = BandSpec {
            samples: usize::MAX,
            ts: 0.1,
            f_low: 0.1,
            f_high: 1.0,
            std: 1.0,
        };
        let e = band_limited_noise(&mut rng, &band).unwrap_err().to_string();
        assert!(e.contains("at most MAX_SAMPLES = 10000000"), "{e}");
        // The longest record with the paper's band would take hours: refused up front.
        let long = BandSpec {
            samples: MAX_SAMPLES,
            f_low: 0.03,
            ..band
        };
        let e = band_limited_noise(&mut rng, &long).unwrap_err().to_string();
        assert!(e.contains("MAX_SYNTHESIS_TERMS"), "{e}");
        assert!(multisine(&mut rng, &band).is_err());
        let p = PrbsSpec {
            samples: MAX_SAMPLES + 1,
            order: 5,
            hold: 1,
            amplitude: 1.0,
        };
        assert!(prbs(&mut rng, &p).is_err());
        let mut steps = crate::paper::StandPlan::default().steps;
        steps.samples = usize::MAX;
        assert!(step_sequence(&mut rng, &steps).is_err());
        let plan = crate::paper::SimulationPlan {
            samples: usize::MAX,
            ..Default::default()
        };
        assert!(
            plan.generate(1)
                .unwrap_err()
                .to_string()
                .contains("MAX_SAMPLES")
        );
        let plan = crate::paper::StandPlan {
            samples: usize::MAX,
            ..Default::default()
        };
        assert!(
            plan.generate(1)
                .unwrap_err()
                .to_string()
                .contains("MAX_SAMPLES")
        );
    }

    #[test]
    fn bad_specifications_are_rejected() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let band = BandSpec {
            samples: 100,
            ts: 0.1,
            f_low: 0.1,
            f_high: 1.0,
            std: 1.0,
        };
        for bad in [
            BandSpec { f_low: 0.0, ..band },
            BandSpec {
                f_high: 6.0,
                ..band
            },
            BandSpec {
                f_low: 2.0,
                f_high: 1.0,
                ..band
            },
            BandSpec {
                std: f64::NAN,
                ..band
            },
            BandSpec {
                f_low: 0.11,
                f_high: 0.12,
                ..band
            }, // no bin (resolution 0.1 Hz)
        ] {
            assert!(band_limited_noise(&mut rng, &bad).is_err(), "{bad:?}");
            assert!(multisine(&mut rng, &bad).is_err(), "{bad:?}");
        }
        assert!(
            prbs(
                &mut rng,
                &PrbsSpec {
                    samples: 10,
                    order: 21,
                    hold: 1,
                    amplitude: 1.0
                }
            )
            .is_err()
        );
        assert!(
            prbs(
                &mut rng,
                &PrbsSpec {
                    samples: 10,
                    order: 5,
                    hold: 0,
                    amplitude: 1.0
                }
            )
            .is_err()
        );
    }
}
