//! The FROLS model as a candidate of the final front (`IdentifyConfig::frols_candidate`): the
//! front is never worse than FROLS on the training objective, and the choice can take it; the
//! hybrids (`IdentifyConfig::frols_hybrids`) fuse its terms with evolved genes.

use mggp::narx::frols::{FrolsConfig, fit_frols};
use mggp::narx::identify::{Identification, IdentifyConfig};
use mggp::narx::{Channel, Coupling, HorizonFitness, NarxRun, NarxSpec, StartSelection};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Three runs of `len` samples of a system `y(k) = step(u, y, k, rng)` (from `k = 2`, zero
/// before) driven by uniform inputs in `[−amplitude, amplitude)`; `rng` serves any noise.
fn simulated_runs(
    seed: u64,
    len: usize,
    amplitude: f64,
    step: impl Fn(&[f64], &[f64], usize, &mut ChaCha8Rng) -> f64,
) -> Vec<NarxRun> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..3)
        .map(|r| {
            let u: Vec<f64> = (0..len)
                .map(|_| rng.random_range(-amplitude..amplitude))
                .collect();
            let mut y = vec![0.0; len];
            for k in 2..len {
                y[k] = step(&u, &y, k, &mut rng);
            }
            NarxRun {
                name: format!("run{r}"),
                inputs: vec![u],
                outputs: vec![y],
                constants: vec![],
            }
        })
        .collect()
}

/// A NARX system with a cubic term and output noise, which the random population of a tiny
/// budget does not find: `y(k) = 0.1 − 0.605 y(k−1) − 0.163 y(k−2)² + 0.588 u(k−1)
/// − 0.24 u(k−2) + 0.05 u(k−1)² y(k−1) + e(k)`.
fn runs(seed: u64) -> Vec<NarxRun> {
    simulated_runs(seed, 400, 1.0, |u, y, k, rng| {
        0.1 - 0.605 * y[k - 1] - 0.163 * y[k - 2] * y[k - 2] + 0.588 * u[k - 1] - 0.24 * u[k - 2]
            + 0.05 * u[k - 1] * u[k - 1] * y[k - 1]
            + 0.01 * rng.random_range(-1.0..1.0)
    })
}

#[test]
fn the_front_is_never_worse_than_frols_on_the_training_objective() {
    let spec = NarxSpec::new(
        vec![Channel::new("u", 1..=3)],
        vec![Channel::new("y", 1..=3)],
        vec![],
        Coupling::Uncoupled,
    )
    .unwrap();
    let train = runs(7);
    let mut config = IdentifyConfig::default();
    config.mggp.population_size = 24;
    config.mggp.generations = 2;
    config.horizon.horizon = 10;
    config.frols_candidate = Some(FrolsConfig::default());
    let found = Identification::new(&spec, &train, 0, &config)
        .run()
        .unwrap();
    let best = found
        .front
        .iter()
        .map(|m| m.horizon_mse)
        .fold(f64::INFINITY, f64::min);

    let frols = fit_frols(&spec, &train, &FrolsConfig::default().validate().unwrap()).unwrap();
    let mut objective = config.horizon.clone();
    objective.starts = StartSelection::All;
    let frols_mse =
        HorizonFitness::new(&spec, &train, 0, objective).screen(frols.outputs()[0].model());
    assert!(frols_mse.is_finite());
    assert!(
        best <= frols_mse * (1.0 + 1e-9),
        "front {best} vs FROLS {frols_mse}"
    );

    // Without the FROLS candidate the same tiny budget stays well above it: the test
    // measures what the seeds bring, not what the budget finds.
    config.frols_candidate = None;
    let plain = Identification::new(&spec, &train, 0, &config)
        .run()
        .unwrap();
    let plain_best = plain
        .front
        .iter()
        .map(|m| m.horizon_mse)
        .fold(f64::INFINITY, f64::min);
    assert!(
        plain_best > 1.5 * frols_mse,
        "plain {plain_best} vs FROLS {frols_mse}"
    );
}

/// A saturating system no cubic polynomial fits over the input's range:
/// `y(k) = 0.5 y(k−1) + 2 u(k−1)/√(1 + u(k−1)²) + 0.1 u(k−2)` with `u` in `[−4, 4]`.
fn saturating_runs(seed: u64) -> Vec<NarxRun> {
    simulated_runs(seed, 300, 4.0, |u, y, k, _| {
        0.5 * y[k - 1] + 2.0 * u[k - 1] / (1.0 + u[k - 1] * u[k - 1]).sqrt() + 0.1 * u[k - 2]
    })
}

#[test]
fn hybrids_fuse_the_frols_terms_with_evolved_genes() {
    let spec = NarxSpec::new(
        vec![Channel::new("u", 1..=2)],
        vec![Channel::new("y", 1..=2)],
        vec![],
        Coupling::Uncoupled,
    )
    .unwrap();
    let train = saturating_runs(3);
    let mut config = IdentifyConfig::default();
    config.mggp.population_size = 40;
    config.mggp.generations = 6;
    config.mggp.seed = 2;
    config.horizon.horizon = 5;
    config.frols_candidate = Some(FrolsConfig::default());
    let without = Identification::new(&spec, &train, 0, &config)
        .run()
        .unwrap();
    config.frols_hybrids = 2;
    let with = Identification::new(&spec, &train, 0, &config)
        .run()
        .unwrap();
    let best = |f: &[mggp::narx::identify::FrontMember]| {
        f.iter()
            .map(|m| m.horizon_mse)
            .fold(f64::INFINITY, f64::min)
    };
    // The evolution is the same (same seed): the hybrids can only add to the front.
    assert!(best(&with.front) <= best(&without.front));

    let frols = fit_frols(&spec, &train, &FrolsConfig::default().validate().unwrap()).unwrap();
    let frols_genes = frols.outputs()[0].model().genes();
    let hybrid = with
        .front
        .iter()
        .find(|m| {
            let g = m.model.genes();
            g.len() > frols_genes.len() && frols_genes.iter().all(|f| g.contains(f))
        })
        .expect("a hybrid of the FROLS terms and evolved genes on the front");
    assert_eq!(hybrid.origin, mggp::narx::identify::Origin::Hybrid);
    assert!(
        without
            .front
            .iter()
            .all(|m| m.origin != mggp::narx::identify::Origin::Hybrid)
    );
    // Neither identifier alone fits the saturation this well.
    assert!(
        hybrid.horizon_mse < 0.5 * best(&without.front),
        "hybrid {} vs best without {}",
        hybrid.horizon_mse,
        best(&without.front)
    );

    // A hybrid needs the FROLS model.
    config.frols_candidate = None;
    let err = config.validate().unwrap_err().to_string();
    assert!(err.contains("frols_hybrids"), "{err}");
}

/// A coupled pair the FROLS candidate fits exactly and a tiny evolution does not:
/// `a(k) = 0.5 a(k−1) + u(k−1)`, `b(k) = 0.3 b(k−1) + 0.2 a(k−1)² − 0.1 b(k−2) u(k−1)²`.
#[test]
fn a_chosen_frols_model_is_not_the_partner_of_the_next_evolution() {
    use mggp::narx::identify::{Origin, identify_system, partner_index};
    let spec = NarxSpec::new(
        vec![Channel::new("u", 1..=2)],
        vec![Channel::new("a", 1..=2), Channel::new("b", 1..=2)],
        vec![],
        Coupling::Coupled,
    )
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let train: Vec<NarxRun> = (0..3)
        .map(|r| {
            let u: Vec<f64> = (0..300).map(|_| rng.random_range(-1.0..1.0)).collect();
            let (mut a, mut b) = (vec![0.0; 300], vec![0.0; 300]);
            for k in 2..300 {
                a[k] = 0.5 * a[k - 1] + u[k - 1];
                b[k] = 0.3 * b[k - 1] + 0.2 * a[k - 1] * a[k - 1]
                    - 0.1 * b[k - 2] * u[k - 1] * u[k - 1];
            }
            NarxRun {
                name: format!("run{r}"),
                inputs: vec![u],
                outputs: vec![a, b],
                constants: vec![],
            }
        })
        .collect();
    let mut config = IdentifyConfig::default();
    config.mggp.population_size = 16;
    config.mggp.generations = 2;
    config.horizon.horizon = 5;
    config.frols_candidate = Some(FrolsConfig::default());
    let system = identify_system(&spec, &train, &[], &config, &[], None).unwrap();
    let b = &system.outputs[1];
    assert_ne!(
        b.chosen().origin,
        Origin::Evolved,
        "FROLS or a hybrid is chosen for b"
    );
    let partner = partner_index(&b.front, b.chosen, config.selection);
    assert_eq!(b.front[partner].origin, Origin::Evolved);
    // a's last evolution ran with b's evolved choice, the stored pair has b's chosen model.
    let a = &system.outputs[0];
    assert_eq!(a.partners.len(), 1);
    assert_eq!(a.partners[0].1.genes(), b.front[partner].model.genes());
    assert_eq!(system.models[1].genes(), b.chosen().model.genes());
}
