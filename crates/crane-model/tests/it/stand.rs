//! The stand adapter against hand-written logs and the emulator.

use crane_model::stand::{
    Emulator, RepairPolicy, StandConfig, read_log, read_log_str, unwrap_step,
};
use crane_model::{Error, Problem};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const HEADER: &str = "t,command,x_counts,alpha_counts\n";

fn config() -> StandConfig {
    StandConfig {
        sway_zero_samples: 2,
        ..StandConfig::default()
    }
}

/// Reads `log` and checks the error position and kind.
fn check(log: &str, line: usize, column: usize, kind: fn(&Problem) -> bool) {
    check_with(&config(), log, line, column, kind);
}

fn check_with(
    config: &StandConfig,
    log: &str,
    line: usize,
    column: usize,
    kind: fn(&Problem) -> bool,
) {
    match read_log_str(log, "lab.csv", config) {
        Err(Error::Parse {
            file,
            line: l,
            column: c,
            problem,
        }) => {
            assert_eq!(file, "lab.csv");
            assert_eq!((l, c), (line, column), "{problem} in {log:?}");
            assert!(kind(&problem), "unexpected problem {problem} in {log:?}");
        }
        other => panic!("expected a parse error for {log:?}, got {other:?}"),
    }
}

#[test]
fn every_bad_log_is_an_error_naming_line_and_column() {
    let ok = "0,0,10,5\n0.1,0,10,5\n";
    check("", 1, 1, |p| matches!(p, Problem::Empty { .. }));
    check("# only a comment\n", 1, 1, |p| {
        matches!(p, Problem::Empty { .. })
    });
    check(HEADER, 1, 1, |p| matches!(p, Problem::Empty { .. }));
    check(
        "t,command,x_counts\n0,0,1\n",
        1,
        4,
        |p| matches!(p, Problem::MissingColumn { name } if name == "alpha_counts"),
    );
    check(
        "t,command,x_counts,alpha_counts,temp\n",
        1,
        5,
        |p| matches!(p, Problem::UnknownColumn { name, .. } if name == "temp"),
    );
    check("t,command,t,x_counts,alpha_counts\n", 1, 3, |p| {
        matches!(p, Problem::DuplicateColumn { .. })
    });
    check(&format!("{HEADER}{ok}0.2,0,10\n"), 4, 4, |p| {
        matches!(
            p,
            Problem::FieldCount {
                found: 3,
                expected: 4
            }
        )
    });
    check(&format!("{HEADER}{ok}0.2,0,10,5,9\n"), 4, 5, |p| {
        matches!(p, Problem::FieldCount { found: 5, .. })
    });
    check(&format!("{HEADER}{ok}0.2,fast,10,5\n"), 4, 2, |p| {
        matches!(p, Problem::BadValue { .. })
    });
    check(&format!("{HEADER}{ok}0.2,NaN,10,5\n"), 4, 2, |p| {
        matches!(p, Problem::BadValue { .. })
    });
    check(&format!("{HEADER}{ok}inf,0,10,5\n"), 4, 1, |p| {
        matches!(p, Problem::BadValue { .. })
    });
    check(&format!("{HEADER}{ok}0.2,0,,5\n"), 4, 3, |p| {
        matches!(p, Problem::BadValue { .. })
    });
    check(&format!("{HEADER}{ok}0.2,0,10.5,5\n"), 4, 3, |p| {
        matches!(p, Problem::BadValue { .. })
    });
    check(&format!("{HEADER}{ok}0.2,0,10,4294967296\n"), 4, 4, |p| {
        matches!(p, Problem::BadValue { .. })
    });
    check(&format!("{HEADER}{ok}0.1,0,10,5\n"), 4, 1, |p| {
        matches!(p, Problem::TimeBackwards { .. })
    });
    check(&format!("{HEADER}{ok}0.05,0,10,5\n"), 4, 1, |p| {
        matches!(p, Problem::TimeBackwards { .. })
    });
    check(&format!("{HEADER}{ok}0.25,0,10,5\n"), 4, 1, |p| {
        matches!(p, Problem::TimeJitter { .. })
    });
    check(&format!("{HEADER}{ok}0.3,0,10,5\n"), 4, 1, |p| {
        matches!(p, Problem::MissingSamples { missing: 1, .. })
    });
    check(&format!("{HEADER}{ok}0.5,0,10,5\n"), 4, 1, |p| {
        matches!(p, Problem::MissingSamples { missing: 3, .. })
    });
    // 1.5 m/s · 0.1 s over 0.3927 mm per count: at most 382 counts per sample.
    check(&format!("{HEADER}{ok}0.2,0,400,5\n"), 4, 3, |p| {
        matches!(
            p,
            Problem::CounterJump {
                jump: 390,
                max: 382
            }
        )
    });
    check(&format!("{HEADER}{ok}0.2,0,10,4000\n"), 4, 4, |p| {
        matches!(p, Problem::CounterJump { .. })
    });
    check(
        &format!("{HEADER}0,0,10,5\n0.1,0,10,40\n0.2,0,10,40\n"),
        2,
        4,
        |p| matches!(p, Problem::NotAtRest { spread: 35, .. }),
    );
    check(&format!("{HEADER}0,0,10,5\n"), 2, 1, |p| {
        matches!(
            p,
            Problem::TooShort {
                found: 1,
                expected: 2
            }
        )
    });
    // Drifting time stamps: each step within tolerance of ts, the sum not.
    let drift: String = (0..10)
        .map(|k| format!("{},0,10,5\n", k as f64 * 0.115))
        .collect();
    check(&format!("{HEADER}{drift}"), 4, 1, |p| {
        matches!(p, Problem::TimeJitter { .. })
    });
}

#[test]
fn good_logs_convert_with_the_documented_formulas() {
    let log = "# l: 1.2\n# m: 20\n\
               alpha_counts,t,x_counts,command\n\
               4294967295,0,7,0\n4294967295,0.1,7,0\n3,0.21,167,-250\n";
    let c = StandConfig {
        sway_zero_samples: 2,
        command_offset: 0.5,
        ..StandConfig::default()
    };
    let out = read_log_str(log, "lab.csv", &c).unwrap();
    let per_count_x = std::f64::consts::PI * 0.2 / 1600.0;
    let per_count_a = std::f64::consts::TAU / 8000.0;
    assert!((out.x[2] - 160.0 * per_count_x).abs() < 1e-15);
    assert!(
        (out.alpha[2] - 4.0 * per_count_a).abs() < 1e-15,
        "wrapped from 2^32 - 1 to 3: +4 counts"
    );
    assert!((out.u[2] - (-250.0 * c.command_scale + 0.5)).abs() < 1e-15);
    assert_eq!(out.meta_f64("l"), Some(1.2));
    let run = out.into_run("lab-1", 1.2, 20.0).unwrap();
    assert_eq!(run.len(), 3);
    // Sign conventions flip the coordinates.
    let mut flipped = c.clone();
    flipped.position_encoder.sign = -1;
    flipped.sway_encoder.sign = -1;
    let back = read_log_str(log, "lab.csv", &flipped).unwrap();
    assert!((back.x[2] + 160.0 * per_count_x).abs() < 1e-15);
    assert!((back.alpha[2] + 4.0 * per_count_a).abs() < 1e-15);
}

#[test]
fn configuration_files_are_checked() {
    let c = StandConfig::default();
    let back = StandConfig::from_json(&c.to_json(), "c.json").unwrap();
    assert_eq!(back, c);
    let err =
        StandConfig::from_json("{\n  \"ts\": 0.1,\n  \"colour\": 1\n}", "c.json").unwrap_err();
    assert!(matches!(err, Error::Parse { line: 3, .. }), "{err}");
    assert!(StandConfig::from_json(r#"{ "ts": -0.1 }"#, "c.json").is_err());
    // 8-bit counters cannot tell a 382-count step from wrap-around.
    let err = StandConfig::from_json(r#"{ "counter_bits": 8 }"#, "c.json").unwrap_err();
    assert!(err.to_string().contains("wrap-around"), "{err}");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("stand.json");
    std::fs::write(
        &path,
        r#"{ "repair": "interpolate_one", "ts_tolerance": 0.01 }"#,
    )
    .unwrap();
    let loaded = StandConfig::load(&path).unwrap();
    assert_eq!(loaded.repair, RepairPolicy::InterpolateOne);
}

fn emulated_log(seed: u64, samples: usize) -> (String, crane_model::Run) {
    let emulator = Emulator::default();
    let spec = crane_model::paper::StandPlan::default().steps;
    let spec = crane_model::excitation::StepSpec {
        samples,
        rest: 20,
        ..spec
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cmd: Vec<f64> = crane_model::excitation::step_sequence(&mut rng, &spec)
        .unwrap()
        .into_iter()
        .map(f64::round)
        .collect();
    let e = emulator.emulate(&mut rng, "e", 1.0, 20.0, &cmd).unwrap();
    (e.log, e.truth)
}

#[test]
fn one_missing_sample_is_repaired_only_when_asked_and_reported() {
    let (log, truth) = emulated_log(5, 200);
    let mut lines: Vec<&str> = log.lines().collect();
    let header = lines.iter().position(|l| !l.starts_with('#')).unwrap();
    let dropped = header + 1 + 100; // sample 100
    lines.remove(dropped);
    let holed = lines.join("\n") + "\n";
    check_with(&StandConfig::default(), &holed, dropped + 1, 1, |p| {
        matches!(p, Problem::MissingSamples { missing: 1, .. })
    });
    let repair = StandConfig {
        repair: RepairPolicy::InterpolateOne,
        ..StandConfig::default()
    };
    let out = read_log_str(&holed, "lab.csv", &repair).unwrap();
    assert_eq!(out.x.len(), 200);
    assert_eq!(out.repairs.len(), 1);
    assert_eq!(
        (out.repairs[0].sample, out.repairs[0].line),
        (100, dropped + 1)
    );
    let q = repair.metres_per_count();
    assert!((out.x[100] - 0.5 * (out.x[99] + out.x[101])).abs() <= 0.5 * q + 1e-12);
    assert!((out.x[100] - truth.x[100]).abs() < 0.01);
    // Two missing samples in a row stay an error.
    lines.remove(dropped);
    check_with(&repair, &(lines.join("\n") + "\n"), dropped + 1, 1, |p| {
        matches!(p, Problem::MissingSamples { missing: 2, .. })
    });
}

#[test]
fn read_log_names_the_file() {
    let (log, _) = emulated_log(1, 50);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.csv");
    std::fs::write(&path, log.replace(",0,", ",zero,")).unwrap();
    let err = read_log(&path, &StandConfig::default()).unwrap_err();
    assert!(
        err.to_string().starts_with(&path.display().to_string()),
        "{err}"
    );
    assert!(matches!(
        read_log(&dir.path().join("none.csv"), &StandConfig::default()),
        Err(Error::Io { .. })
    ));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn unwrapping_undoes_wrap_around_at_any_width(
        bits in 2u32..=63, start in any::<u64>(), steps in proptest::collection::vec(any::<i64>(), 1..50),
    ) {
        let modulus = 1i128 << bits;
        let half = (modulus / 2) as i64;
        let mut raw = (start as i128 % modulus) as i64;
        let mut truth = 0i64;
        let mut acc = 0i64;
        for s in steps {
            let s = (i128::from(s).rem_euclid(2 * i128::from(half)) - i128::from(half)) as i64; // in [−2^(b−1), 2^(b−1))
            let next = ((i128::from(raw) + i128::from(s)).rem_euclid(modulus)) as i64;
            acc = acc.wrapping_add(unwrap_step(raw, next, bits));
            truth = truth.wrapping_add(s);
            raw = next;
        }
        prop_assert_eq!(acc, truth);
    }

    #[test]
    fn the_adapter_inverts_the_emulator_within_one_count(
        seed in any::<u64>(), bits in 12u32..=40, jitter in 0.0f64..0.02, l in 0.6f64..2.0, m in 10.0f64..50.0,
    ) {
        let mut emulator = Emulator { position_noise: 0.0, sway_noise: 0.0, time_jitter: jitter, ..Emulator::default() };
        emulator.config.counter_bits = bits;
        let spec = crane_model::excitation::StepSpec { samples: 300, ..crane_model::paper::StandPlan::default().steps };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let cmd: Vec<f64> = crane_model::excitation::step_sequence(&mut rng, &spec).unwrap().into_iter().map(f64::round).collect();
        let e = emulator.emulate(&mut rng, "p", l, m, &cmd).unwrap();
        let out = read_log_str(&e.log, "p.log", &emulator.config).unwrap();
        let (qx, qa) = (emulator.config.metres_per_count(), emulator.config.radians_per_count());
        for k in 0..300 {
            prop_assert!((out.x[k] - e.truth.x[k]).abs() <= qx * (1.0 + 1e-9), "x at {}: {} vs {}", k, out.x[k], e.truth.x[k]);
            prop_assert!((out.alpha[k] - e.truth.alpha[k]).abs() <= qa * (1.0 + 1e-9), "alpha at {}", k);
            prop_assert!((out.u[k] - e.truth.u[k]).abs() < 1e-12);
        }
        prop_assert!(out.repairs.is_empty());
    }
}

/// The error `read_log_str` gives for `log` under `config`, as text.
fn message(config: &StandConfig, log: &str) -> String {
    read_log_str(log, "lab.csv", config)
        .unwrap_err()
        .to_string()
}

#[test]
fn counters_of_63_bits_wrap_without_overflow() {
    let config = StandConfig {
        counter_bits: 63,
        sway_zero_samples: 2,
        ..StandConfig::default()
    };
    let top = i64::MAX; // 2^63 − 1, the largest 63-bit count
    // The position counter wraps from its top to 0 and on (+1 and +5 counts); the sway
    // counter starts at the bottom of the two's-complement range.
    let log = format!(
        "{HEADER}0,0,{},{}\n0.1,0,{top},{}\n0.2,0,4,{}\n",
        top - 1,
        -(1i64 << 62),
        -(1i64 << 62),
        -(1i64 << 62) + 3
    );
    let out = read_log_str(&log, "lab.csv", &config).unwrap();
    let q = config.metres_per_count();
    assert!((out.x[1] - q).abs() < 1e-15);
    assert!((out.x[2] - 6.0 * q).abs() < 1e-15);
    // A count above the 63-bit range is named with the column and the range.
    let e = message(&config, &format!("{HEADER}0,0,{top}0,0\n"));
    assert!(
        e.contains("column `x_counts`: `92233720368547758070` is not an integer count in"),
        "{e}"
    );
    // The emulator writes 63-bit logs the adapter reads back.
    let emulator = Emulator {
        config: StandConfig {
            counter_bits: 63,
            ..StandConfig::default()
        },
        ..Emulator::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let e = emulator
        .emulate(&mut rng, "e", 1.0, 20.0, &[0.0; 30])
        .unwrap();
    read_log_str(&e.log, "e.log", &emulator.config).unwrap();
}

#[test]
fn swapped_rows_are_not_missing_samples() {
    let e = message(
        &config(),
        &format!("{HEADER}0,0,10,5\n0.1,0,10,5\n0.3,0,10,5\n0.2,0,10,5\n"),
    );
    assert!(
        e.starts_with(
            "lab.csv:4:1: time 0.3 s comes before 0.2 s on the next line: rows out of order"
        ),
        "{e}"
    );
    // A real gap of one sample says how to accept it; a longer one says the repair cannot.
    let e = message(
        &config(),
        &format!("{HEADER}0,0,10,5\n0.1,0,10,5\n0.3,0,10,5\n"),
    );
    assert!(e.contains("1 missing sample(s) before this row"), "{e}");
    assert!(e.contains("\"repair\": \"interpolate_one\""), "{e}");
    let e = message(
        &config(),
        &format!("{HEADER}0,0,10,5\n0.1,0,10,5\n0.4,0,10,5\n"),
    );
    assert!(e.contains("fills single missing samples only"), "{e}");
}

#[test]
fn repairs_say_what_was_done() {
    let config = StandConfig {
        repair: RepairPolicy::InterpolateOne,
        ..config()
    };
    let out = read_log_str(
        &format!("{HEADER}0,0,10,5\n0.1,0,10,5\n0.3,7,14,5\n"),
        "lab.csv",
        &config,
    )
    .unwrap();
    assert_eq!(
        out.repairs[0].to_string(),
        "line 4: sample 2 at t = 0.2 s was missing; filled with the counters interpolated \
         halfway between its neighbours and the command held from the sample before"
    );
}

#[test]
fn truncated_logs_are_detected() {
    let e = message(&config(), &format!("{HEADER}0,0,10,5\n0.1,0,10,5\n0.2,0,1"));
    assert!(
        e.starts_with("lab.csv:4:3: the last line `0.2,0,1` has no final newline"),
        "{e}"
    );
}

#[test]
fn configuration_errors_name_the_file_and_the_field() {
    let check = |json: &str, expected: &str| {
        let e = StandConfig::from_json(json, "stand.json")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(expected),
            "{e:?} does not start with {expected:?}"
        );
    };
    check(
        "{\n  \"command_scale\": 0\n}",
        "stand.json:2:3: field `command_scale`: expected finite and not 0",
    );
    // Only `ts` is given: the default ts_tolerance (0.02 s) no longer fits, and `ts` is blamed.
    check(
        "{ \"ts\": 0.01 }",
        "stand.json:1:3: field `ts`: expected a value that the default `ts_tolerance` fits: \
         `ts_tolerance` must be in [0, ts/2) = [0, 0.005) s, got 0.02 (set `ts_tolerance` too)",
    );
    // Both given: the tolerance is the culprit.
    check(
        "{ \"ts\": 0.01,\n  \"ts_tolerance\": 0.02 }",
        "stand.json:2:3: field `ts_tolerance`: expected in [0, ts/2)",
    );
    check(
        "{ \"sway_encoder\": { \"ppr\": 0, \"quadrature\": 4, \"sign\": 1 } }",
        "stand.json:1:3: field `sway_encoder.ppr`: expected at least 1",
    );
    check(
        "{ \"counter_bits\": 8 }",
        "stand.json:1:3: field `counter_bits`: expected a value that the default `max_speed` fits",
    );
    let long = "x".repeat(100_000);
    let e = StandConfig::from_json(&format!("{{ \"{long}\": 1 }}"), "stand.json").unwrap_err();
    assert!(e.to_string().len() < 600, "{}", e.to_string().len());
    // validate() names the field too.
    let e = StandConfig {
        command_scale: 0.0,
        ..StandConfig::default()
    }
    .validate()
    .unwrap_err();
    assert!(e.to_string().contains("field `command_scale`"), "{e}");
}
