//! Property tests of the input generators, against a brute-force DFT.

use crane_model::excitation::{
    BandSpec, PrbsSpec, StepSpec, band_limited_noise, multisine, prbs, step_sequence,
};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// |X_j|² of a brute-force DFT.
fn power(u: &[f64], j: usize) -> f64 {
    let n = u.len() as f64;
    let (mut re, mut im) = (0.0, 0.0);
    for (k, v) in u.iter().enumerate() {
        let ph = std::f64::consts::TAU * (j * k) as f64 / n;
        re += v * ph.cos();
        im -= v * ph.sin();
    }
    re * re + im * im
}

fn check_band(u: &[f64], spec: &BandSpec) {
    let n = spec.samples;
    assert_eq!(u.len(), n);
    let mean = u.iter().sum::<f64>() / n as f64;
    let rms = (u.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    assert!(mean.abs() < 1e-9 * spec.std.max(1.0), "mean {mean}");
    assert!(
        (rms - spec.std).abs() < 1e-9 * spec.std.max(1.0),
        "rms {rms}"
    );
    let total: f64 = (0..=n / 2).map(|j| power(u, j)).sum();
    for j in 0..=n / 2 {
        let f = j as f64 / (n as f64 * spec.ts);
        let inside = f >= spec.f_low * (1.0 - 1e-9) && f <= spec.f_high * (1.0 + 1e-9);
        if !inside {
            assert!(
                power(u, j) < 1e-20 * total.max(1e-300),
                "bin {j} ({f} Hz) outside the band has power"
            );
        }
    }
}

fn band() -> impl Strategy<Value = BandSpec> {
    (
        16usize..300,
        0.05f64..0.5,
        0.0f64..1.0,
        0.0f64..1.0,
        0.1f64..100.0,
    )
        .prop_map(|(n, ts, a, b, std)| {
            let nyq = 0.5 / ts;
            let res = 1.0 / (n as f64 * ts);
            let f_low = res + a * (nyq - res) * 0.5;
            let f_high = f_low + b * (nyq - f_low) + res; // at least one bin
            BandSpec {
                samples: n,
                ts,
                f_low,
                f_high: f_high.min(nyq),
                std,
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn noise_is_zero_mean_band_limited_and_scaled(spec in band(), seed in any::<u64>()) {
        let u = band_limited_noise(&mut ChaCha8Rng::seed_from_u64(seed), &spec).unwrap();
        check_band(&u, &spec);
        let again = band_limited_noise(&mut ChaCha8Rng::seed_from_u64(seed), &spec).unwrap();
        prop_assert_eq!(u, again);
    }

    #[test]
    fn multisine_is_band_limited_with_flat_spectrum(spec in band(), seed in any::<u64>()) {
        let u = multisine(&mut ChaCha8Rng::seed_from_u64(seed), &spec).unwrap();
        check_band(&u, &spec);
        let n = spec.samples;
        let inband: Vec<f64> = (1..=n / 2)
            .filter(|&j| { let f = j as f64 / (n as f64 * spec.ts); f >= spec.f_low * (1.0 - 1e-9) && f <= spec.f_high * (1.0 + 1e-9) })
            .filter(|&j| 2 * j != n) // the Nyquist bin holds only the cosine part
            .map(|j| power(&u, j))
            .collect();
        if let (Some(lo), Some(hi)) = (inband.iter().cloned().reduce(f64::min), inband.iter().cloned().reduce(f64::max)) {
            prop_assert!((hi - lo) <= 1e-6 * hi, "flat amplitude spectrum: {} .. {}", lo, hi);
        }
    }

    #[test]
    fn prbs_is_binary_and_balanced(order in 2u32..=12, hold in 1usize..4, amp in 0.1f64..10.0, seed in any::<u64>()) {
        let period = (1usize << order) - 1;
        let spec = PrbsSpec { samples: period * hold, order, hold, amplitude: amp };
        let u = prbs(&mut ChaCha8Rng::seed_from_u64(seed), &spec).unwrap();
        prop_assert!(u.iter().all(|v| (v.abs() - amp).abs() < 1e-12));
        let sum: f64 = u.iter().sum();
        // A maximal-length sequence has one more 1 than 0 per period.
        prop_assert!((sum.abs() - amp * hold as f64).abs() < 1e-9 * amp * period as f64, "sum {}", sum);
    }

    #[test]
    fn steps_keep_the_predicted_position_on_the_track(
        seed in any::<u64>(), hold_min in 1usize..20, extra in 0usize..30, amp in 0.1f64..2.0,
        x_min in -5.0f64..0.0, x_max in 0.01f64..5.0, stop in 0.0f64..1.0,
    ) {
        let spec = StepSpec {
            samples: 500, ts: 0.1, rest: 10, hold_min, hold_max: hold_min + extra,
            amplitude_min: 0.0, amplitude_max: amp, stop_probability: stop, speed_gain: 1.0, x_min, x_max,
        };
        let u = step_sequence(&mut ChaCha8Rng::seed_from_u64(seed), &spec).unwrap();
        prop_assert_eq!(u.len(), 500);
        prop_assert!(u[..10].iter().all(|v| v.to_bits() == 0));
        prop_assert!(u.iter().all(|v| v.abs() <= amp * (1.0 + 1e-12)));
        let mut pos = 0.0;
        for v in &u {
            pos += v * 0.1;
            prop_assert!(pos >= x_min - 1e-9 && pos <= x_max + 1e-9, "position {} outside [{}, {}]", pos, x_min, x_max);
        }
        // Levels change only at segment boundaries at least hold_min apart (after the rest).
        let mut last_change = 10usize;
        for k in 11..500 {
            if u[k].to_bits() != u[k - 1].to_bits() {
                prop_assert!(k - last_change >= hold_min);
                last_change = k;
            }
        }
    }
}
