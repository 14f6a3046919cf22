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

/// On-CPU time of the calling thread (the first field of `/proc/thread-self/schedstat`, in
/// nanoseconds), or `None` where that file does not exist (non-Linux).
///
/// On a shared machine wall-clock time mostly measures waiting for a core; benches that
/// report a per-core figure time their loop with this through `iter_custom`.
pub fn thread_cpu_time() -> Option<Duration> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns = text.split_whitespace().next()?.parse().ok()?;
    Some(Duration::from_nanos(ns))
}
