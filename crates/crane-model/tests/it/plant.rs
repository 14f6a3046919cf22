//! Accuracy of the plant integration against invariants, analytic values and an independent
//! fixed-step RK4 reference.

use crane_model::{CraneParams, Integrator, Plant, State, Tolerance, excitation};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn noise(seed: u64, samples: usize) -> Vec<f64> {
    let spec = excitation::BandSpec {
        samples,
        ts: 0.1,
        f_low: 0.03,
        f_high: 1.0,
        std: 30.0,
    };
    excitation::band_limited_noise(&mut ChaCha8Rng::seed_from_u64(seed), &spec).unwrap()
}

/// Largest sample difference relative to the channel's largest magnitude.
fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

#[test]
fn energy_is_conserved_without_friction_and_input() {
    for (l, m) in [(0.5, 10.0), (1.7, 50.0), (3.0, 25.0)] {
        let p = CraneParams::table1(l, m).frictionless();
        let s0 = State {
            x: 0.0,
            alpha: 0.4,
            dx: 0.3,
            dalpha: -0.5,
        };
        let plant = Plant::new(p).unwrap().with_initial(s0).unwrap();
        let traj = plant.simulate(&vec![0.0; 2000], 0.1).unwrap();
        let e0 = p.energy(&s0);
        for k in 0..traj.x.len() {
            let e = p.energy(&traj.state(k));
            assert!(
                ((e - e0) / e0).abs() < 1e-8,
                "l={l} m={m} k={k}: {e} vs {e0}"
            );
        }
        // Momentum (M + m) ẋ + m l α̇ cos α is conserved too (no horizontal force).
        let mom = |s: &State| (p.trolley_mass + m) * s.dx + m * l * s.dalpha * s.alpha.cos();
        let last = traj.state(traj.x.len() - 1);
        assert!((mom(&last) - mom(&s0)).abs() < 1e-8 * mom(&s0).abs().max(1.0));
    }
}

#[test]
fn friction_dissipates_energy() {
    let p = CraneParams::table1(1.0, 20.0);
    let s0 = State {
        x: 0.0,
        alpha: 0.2,
        dx: 1.0,
        dalpha: 0.0,
    };
    let traj = Plant::new(p)
        .unwrap()
        .with_initial(s0)
        .unwrap()
        .simulate(&vec![0.0; 2000], 0.1)
        .unwrap();
    let energies: Vec<f64> = (0..2000).map(|k| p.energy(&traj.state(k))).collect();
    // dE/dt = −F_fr(ẋ) ẋ <= 0.
    assert!(
        energies.windows(2).all(|w| w[1] <= w[0] * (1.0 + 1e-9)),
        "energy never grows without input"
    );
    assert!(energies[1999] < 0.5 * energies[0]);
}

#[test]
fn small_angle_frequency_matches_the_linearised_value() {
    for (l, m) in [(0.5, 50.0), (0.9, 10.0), (3.0, 40.0)] {
        let p = CraneParams::table1(l, m).frictionless();
        let ts = 0.01;
        let plant = Plant::new(p)
            .unwrap()
            .with_initial(State {
                alpha: 1e-3,
                ..State::default()
            })
            .unwrap();
        let traj = plant.simulate(&vec![0.0; 20_000], ts).unwrap();
        // Upward zero crossings of α, linearly interpolated.
        let a = &traj.alpha;
        let crossings: Vec<f64> = (1..a.len())
            .filter(|&k| a[k - 1] < 0.0 && a[k] >= 0.0)
            .map(|k| ts * ((k - 1) as f64 + a[k - 1] / (a[k - 1] - a[k])))
            .collect();
        let periods = (crossings.len() - 1) as f64;
        let omega =
            std::f64::consts::TAU * periods / (crossings[crossings.len() - 1] - crossings[0]);
        let expected = (9.81 * (500.0 + m) / (500.0 * l)).sqrt();
        assert!(
            ((omega - expected) / expected).abs() < 1e-5,
            "l={l} m={m}: {omega} vs {expected}"
        );
        assert!((p.sway_frequency() - expected).abs() < 1e-12);
    }
}

#[test]
fn halving_the_tolerance_changes_samples_by_less_than_1e_9() {
    let u = noise(7, 2000);
    for (l, m) in [(0.5, 10.0), (1.7, 40.0), (3.0, 50.0)] {
        let plant = Plant::new(CraneParams::table1(l, m)).unwrap();
        let tol = plant.tolerance();
        let a = plant.simulate(&u, 0.1).unwrap();
        let half = Tolerance {
            rtol: tol.rtol / 2.0,
            atol: tol.atol / 2.0,
            ..tol
        };
        let b = plant
            .clone()
            .with_tolerance(half)
            .unwrap()
            .simulate(&u, 0.1)
            .unwrap();
        for (name, x, y) in [
            ("x", &a.x, &b.x),
            ("alpha", &a.alpha, &b.alpha),
            ("dx", &a.dx, &b.dx),
        ] {
            let d = rel_diff(x, y);
            assert!(d < 1e-9, "l={l} m={m} {name}: {d:e}");
        }
    }
}

/// Eqs. 7–8 with eq. 9, solved by Cramer's rule on the 2×2 mass matrix, written separately
/// from the crate's closed form.
fn reference_rhs(p: &CraneParams, y: [f64; 4], u: f64) -> [f64; 4] {
    let [_, a, v, w] = y;
    let (mm, m, l, g) = (p.trolley_mass, p.payload_mass, p.rope_length, p.g);
    let fr = p.coulomb * (v / p.xi).tanh() + p.viscous * v + p.quadratic * v.abs() * v;
    // [[M+m, m l cos a], [m l cos a, m l²]] · [ẍ, ä] = [u − fr + m l w² sin a, −m g l sin a]
    let (a11, a12, a21, a22) = (mm + m, m * l * a.cos(), m * l * a.cos(), m * l * l);
    let (b1, b2) = (u - fr + m * l * w * w * a.sin(), -m * g * l * a.sin());
    let det = a11 * a22 - a12 * a21;
    [
        v,
        w,
        (b1 * a22 - a12 * b2) / det,
        (a11 * b2 - a21 * b1) / det,
    ]
}

#[test]
fn agrees_with_a_fine_fixed_step_rk4_reference() {
    let samples = 300;
    let u = noise(11, samples);
    for (l, m) in [(0.5, 10.0), (2.0, 50.0)] {
        let p = CraneParams::table1(l, m);
        let s0 = State {
            x: 0.1,
            alpha: 0.05,
            dx: 0.0,
            dalpha: 0.1,
        };
        let traj = Plant::new(p)
            .unwrap()
            .with_initial(s0)
            .unwrap()
            .simulate(&u, 0.1)
            .unwrap();
        let substeps = 1000;
        let h = 0.1 / substeps as f64;
        let mut y = [s0.x, s0.alpha, s0.dx, s0.dalpha];
        let mut reference = vec![y];
        for &uk in &u[..samples - 1] {
            for _ in 0..substeps {
                let add =
                    |y: [f64; 4], k: [f64; 4], c: f64| std::array::from_fn(|i| y[i] + c * k[i]);
                let k1 = reference_rhs(&p, y, uk);
                let k2 = reference_rhs(&p, add(y, k1, h / 2.0), uk);
                let k3 = reference_rhs(&p, add(y, k2, h / 2.0), uk);
                let k4 = reference_rhs(&p, add(y, k3, h), uk);
                y = std::array::from_fn(|i| {
                    y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                });
            }
            reference.push(y);
        }
        let xr: Vec<f64> = reference.iter().map(|y| y[0]).collect();
        let ar: Vec<f64> = reference.iter().map(|y| y[1]).collect();
        assert!(
            rel_diff(&traj.x, &xr) < 1e-8,
            "x: {:e}",
            rel_diff(&traj.x, &xr)
        );
        assert!(
            rel_diff(&traj.alpha, &ar) < 1e-8,
            "alpha: {:e}",
            rel_diff(&traj.alpha, &ar)
        );
    }
}

#[test]
fn a_constant_force_reaches_the_friction_balance_speed() {
    // Steady state: u = F_fr(v). With u = 200 N: 4.4 + 0.05 v + 0.45 v² = 200, v ≈ 20.8 m/s,
    // reached with a time constant of about (M + m) / (0.45 v) ≈ 54 s. The undamped sway
    // excited by the start makes the speed ripple, so average over the last 100 periods.
    let p = CraneParams::table1(1.0, 10.0);
    let traj = Plant::new(p)
        .unwrap()
        .simulate(&vec![200.0; 10_000], 0.1)
        .unwrap();
    let v = traj.dx[8000..].iter().sum::<f64>() / 2000.0;
    let expected = (-0.05 + (0.05f64 * 0.05 + 4.0 * 0.45 * (200.0 - 4.4)).sqrt()) / 0.9;
    assert!(
        (v - expected).abs() < 1e-4,
        "speed {v}, expected {expected}"
    );
}

#[test]
fn dop853_and_dopri5_trajectories_agree() {
    // Two different embedded pairs, each at a tolerance that meets the halving criterion:
    // the sampled trajectories agree to 1e-9 of each channel's peak (measured: ≤ 6.9e-10 for α
    // at l = 0.5 m, where DOPRI5's own error dominates).
    let u = noise(7, 2000);
    for (l, m) in [(0.5, 10.0), (1.7, 40.0), (3.0, 50.0)] {
        let plant = Plant::new(CraneParams::table1(l, m)).unwrap();
        assert_eq!(plant.tolerance().integrator, Integrator::Dop853);
        let a = plant.simulate(&u, 0.1).unwrap();
        let b = plant
            .clone()
            .with_tolerance(Tolerance::dopri5())
            .unwrap()
            .simulate(&u, 0.1)
            .unwrap();
        // DOP853 does the same job with far fewer steps (12 vs 6 right-hand sides each).
        assert!(
            a.stats.accepted * 4 < b.stats.accepted,
            "{:?} vs {:?}",
            a.stats,
            b.stats
        );
        for (name, x, y) in [
            ("x", &a.x, &b.x),
            ("alpha", &a.alpha, &b.alpha),
            ("dx", &a.dx, &b.dx),
            ("dalpha", &a.dalpha, &b.dalpha),
        ] {
            let d = rel_diff(x, y);
            assert!(d < 1e-9, "l={l} m={m} {name}: {d:e}");
        }
    }
}
