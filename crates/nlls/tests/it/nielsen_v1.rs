//! `LevenbergMarquardt::nielsen_v1()` keeps the default solver of the version before the
//! trust region (commit 6814cea): its parameters, cost, termination and every counter on
//! seven MGH problems from the standard starts are recorded here bit for bit, and the test
//! forces every SIMD level this CPU supports ([`linalg::with_simd_level`]) and compares each
//! with the one recording.
//!
//! Until the least squares moved to `linalg` (fixed order of operations, the same bits on
//! every CPU) they ran on faer, whose kernels round differently at each dispatch level, so
//! the test carried two recordings (faer's AVX2 and AVX-512 kernels). The recording below is
//! that of the `linalg` kernels; against the AVX2 recording of 6814cea (in git history) the
//! final costs of six problems agree to a relative 4e-12 or better (rosenbrock and
//! brown_badly_scaled bit for bit, meyer 43.97292758562319 against 43.9729275858134) with
//! the iteration counts within five. Watson, whose forward-difference steps are swallowed by
//! rounding once x₀ approaches 0 (the stall `may_retry` handles in the default solver,
//! which `nielsen_v1` does not retry), took 21 iterations on faer's AVX2 kernels and 30 on
//! its AVX-512 ones to reach the optimum ½·2.28767e-3; on these kernels the same trajectory
//! stalls after 11 iterations at 1.3029e-3 with x₀ ≈ −1.6e-62, 14% above it. That is the
//! version's own fragility on this problem (it changed with every rounding before), not the
//! solve: every step's least squares agrees with faer's to rounding (`nlls` unit tests).

use nlls::{LevenbergMarquardt, Termination};

use crate::mgh::problems;

type Recorded = (
    &'static str,
    Termination,
    usize,
    usize,
    usize,
    u64,
    &'static [u64],
);

const RECORDED: &[Recorded] = &[
    (
        "rosenbrock",
        Termination::Step,
        21,
        58,
        18,
        0x3980000000000000,
        &[0x3feffffffffffffc, 0x3feffffffffffff8],
    ),
    (
        "brown_badly_scaled",
        Termination::Step,
        22,
        55,
        16,
        0x3be0000000010000,
        &[0x412e847ffffffffe, 0x3ec0c6f7a0b5ed8c],
    ),
    (
        "bard",
        Termination::Cost,
        9,
        37,
        9,
        0x3f70d2f62afab1b8,
        &[0x3fb518dbc3142887, 0x3ff220ea75c32170, 0x4002bfe3411ee5d0],
    ),
    (
        "meyer",
        Termination::Cost,
        143,
        576,
        143,
        0x4045fc88e42138ef,
        &[0x3f76fa21d8e961c7, 0x40b825589729f072, 0x40759393f7ac56d8],
    ),
    (
        "kowalik_osborne",
        Termination::Cost,
        15,
        68,
        13,
        0x3f2427168309de16,
        &[
            0x3fc8ade5c30e9f0b,
            0x3fc87bf16e7e9ca7,
            0x3fbf80a23242d062,
            0x3fc16a7dfb7a5c87,
        ],
    ),
    (
        "osborne2",
        Termination::Cost,
        15,
        159,
        13,
        0x3f948ceef16eb9a2,
        &[
            0x3ff4f5aa9a69ff89,
            0x3fdb9e93ca2374ac,
            0x3fe446f4e54ebf5f,
            0x3fe32e88ef0568ab,
            0x3fe82244d752d517,
            0x3fecefeea9c4bb6d,
            0x3ff5da5d7b3e466b,
            0x40134b77b6c8f25f,
            0x40033081b0fb0c03,
            0x40124687101dc65b,
            0x4016b38cb70246bd,
        ],
    ),
    (
        "watson",
        Termination::Cost,
        11,
        78,
        11,
        0x3f5558ab57e29c36,
        &[
            0xb31bba8020000000,
            0x3ff037dce6e5e863,
            0xbfcf4554218daea5,
            0x3ff5faf6a023b136,
            0xbffaf86084bc7b68,
            0x3ff191cdf8f1dd29,
        ],
    ),
];

#[test]
fn nielsen_v1_gives_the_recorded_bits_at_every_simd_level() {
    let all = problems();
    for level in linalg::SimdLevel::supported() {
        for &(name, termination, iterations, nfev, njev, cost, x_bits) in RECORDED {
            let problem = all.iter().find(|p| p.name == name).unwrap();
            let mut x = problem.start.clone();
            let report = linalg::with_simd_level(level, || {
                LevenbergMarquardt::nielsen_v1()
                    .minimize(problem, &mut x)
                    .unwrap()
            });
            let bits: Vec<u64> = x.iter().map(|v| v.to_bits()).collect();
            assert_eq!(bits, x_bits, "{name} at {level}: parameters");
            assert_eq!(report.final_cost.to_bits(), cost, "{name} at {level}: cost");
            assert_eq!(
                (
                    report.termination,
                    report.iterations,
                    report.residual_evaluations,
                    report.jacobian_evaluations
                ),
                (termination, iterations, nfev, njev),
                "{name} at {level}: counters"
            );
        }
    }
}
