//! Shared configuration for the workspace's criterion benchmarks.
//!
//! Every bench target calls [`config`] so figures are comparable across crates. Record the
//! figures quoted in docs under `docs/bench-records/` with the machine and date.

use std::time::Duration;

use criterion::Criterion;

/// The criterion configuration all benches share: short warm-up, a few seconds of
/// measurement, enough samples for a stable median on a 2-core machine.
pub fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(30)
}
