//! Run-time choice of the instruction set the row-block kernels are compiled for, and how to
//! force one (tests, benches).
//!
//! The kernels ([`crate::kernels`]) are element-wise loops over fixed groups of
//! [`LANES`](crate::kernels::LANES) accumulators. A pass that is worth vectorising (merging a
//! group of rows into a [`crate::Triangle`]) is one [`pulp::WithSimd`] operation whose body
//! and every kernel it calls are `#[inline(always)]`, so the compiler builds one copy per
//! level inside a function with that level's target features and vectorises the same source
//! at that width. The accumulators are the same eight sums at every level, each updated in
//! the same order, `+ − × ÷ sqrt` are correctly rounded everywhere and Rust never contracts
//! `a * b + c` into a fused multiply–add, so every level gives the same bits; the level only
//! decides how many of the eight lanes one instruction handles.

use std::cell::Cell;
use std::fmt;
use std::sync::OnceLock;

use pulp::WithSimd;

/// The environment variable that forces a [`SimdLevel`] for the whole process: `baseline`
/// (also `sse2`), `avx2`, `avx512`, or `auto` (the default: the widest level the CPU has).
/// Read once. Results do not depend on it; it exists to measure each level.
pub const SIMD_ENV: &str = "LINALG_SIMD";

/// An instruction-set level the kernels can run at; results are bit-identical at every
/// level, only speed differs. Levels are ordered from the narrowest to the widest.
///
/// # Examples
/// ```
/// use linalg::{SimdLevel, Triangle, with_simd_level};
/// let (x, y) = ([1.0, 2.0, 4.0, 7.0], [0.5, -1.0, 3.0, 2.0]);
/// let mut r = Vec::new();
/// for level in SimdLevel::supported() {
///     let mut t = with_simd_level(level, || Triangle::new(2));
///     t.push_rows(&[&x, &y]);
///     r.push(t.finish().iter().map(|v| v.to_bits()).collect::<Vec<_>>());
/// }
/// assert!(r.windows(2).all(|w| w[0] == w[1]));
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[non_exhaustive]
pub enum SimdLevel {
    /// What the compilation target guarantees without run-time detection: SSE2 (2 `f64`
    /// lanes) on x86-64, NEON on aarch64, scalar code elsewhere.
    Baseline,
    /// x86-64 with AVX2 (and FMA, which the kernels never use): 4 lanes.
    Avx2,
    /// x86-64 with AVX-512 F, BW, CD, DQ and VL: 8 lanes.
    Avx512,
}

impl SimdLevel {
    /// Every level, narrowest first.
    pub const ALL: [SimdLevel; 3] = [SimdLevel::Baseline, SimdLevel::Avx2, SimdLevel::Avx512];

    /// The lower-case name used by [`SIMD_ENV`] and [`fmt::Display`].
    pub const fn name(self) -> &'static str {
        match self {
            SimdLevel::Baseline => "baseline",
            SimdLevel::Avx2 => "avx2",
            SimdLevel::Avx512 => "avx512",
        }
    }

    /// The level with this name (case-insensitive; `sse2` is `baseline`), or `None`.
    ///
    /// # Examples
    /// ```
    /// use linalg::SimdLevel;
    /// assert_eq!(SimdLevel::from_name("AVX2"), Some(SimdLevel::Avx2));
    /// assert_eq!(SimdLevel::from_name("sse2"), Some(SimdLevel::Baseline));
    /// assert_eq!(SimdLevel::from_name("mmx"), None);
    /// ```
    pub fn from_name(name: &str) -> Option<SimdLevel> {
        let name = name.trim().to_ascii_lowercase();
        match name.as_str() {
            "sse2" => Some(SimdLevel::Baseline),
            _ => SimdLevel::ALL.into_iter().find(|l| l.name() == name),
        }
    }

    /// Whether this CPU can run the level ([`SimdLevel::Baseline`] always can).
    pub fn is_supported(self) -> bool {
        Isa::new(self).is_some()
    }

    /// The widest level this CPU supports.
    pub fn detect() -> SimdLevel {
        SimdLevel::ALL
            .into_iter()
            .rev()
            .find(|l| l.is_supported())
            .unwrap_or(SimdLevel::Baseline)
    }

    /// Every level this CPU supports, narrowest first.
    ///
    /// # Examples
    /// ```
    /// use linalg::SimdLevel;
    /// assert_eq!(SimdLevel::supported()[0], SimdLevel::Baseline);
    /// ```
    pub fn supported() -> Vec<SimdLevel> {
        SimdLevel::ALL
            .into_iter()
            .filter(|l| l.is_supported())
            .collect()
    }

    /// The process-wide level: the one [`SIMD_ENV`] names, or [`SimdLevel::detect`] when it
    /// is unset, empty or `auto`. Read once.
    ///
    /// # Panics
    /// If [`SIMD_ENV`] names no level or one this CPU does not support: a forced level is a
    /// deliberate choice (a measurement), and silently running another would mislead it.
    #[track_caller]
    pub fn from_env() -> SimdLevel {
        static LEVEL: OnceLock<Result<SimdLevel, String>> = OnceLock::new();
        let level = LEVEL.get_or_init(|| {
            let Ok(value) = std::env::var(SIMD_ENV) else {
                return Ok(SimdLevel::detect());
            };
            let value = value.trim();
            if value.is_empty() || value.eq_ignore_ascii_case("auto") {
                return Ok(SimdLevel::detect());
            }
            match SimdLevel::from_name(value) {
                Some(l) if l.is_supported() => Ok(l),
                Some(l) => Err(format!(
                    "{SIMD_ENV}={value}: this CPU does not support {l} (the widest it supports \
                     is {})",
                    SimdLevel::detect()
                )),
                None => Err(format!(
                    "{SIMD_ENV}={value}: expected one of auto, baseline (or sse2), avx2, avx512"
                )),
            }
        });
        match level {
            Ok(l) => *l,
            Err(message) => panic!("{message}"),
        }
    }
}

impl fmt::Display for SimdLevel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

thread_local! {
    /// The level [`with_simd_level`] forces on this thread, if any.
    static FORCED: Cell<Option<SimdLevel>> = const { Cell::new(None) };
}

/// The level kernels started on this thread run at: the one [`with_simd_level`] forces, else
/// [`SimdLevel::from_env`].
pub fn simd_level() -> SimdLevel {
    FORCED.with(Cell::get).unwrap_or_else(SimdLevel::from_env)
}

/// Runs `f` with every kernel started on this thread (directly or by objects such as a
/// [`crate::Triangle`] made inside `f`) at `level`; the previous setting is restored
/// afterwards, also when `f` panics. Work `f` hands to other threads runs at their own level.
/// Results are the same at every level: this is for tests and measurements.
///
/// # Panics
/// If this CPU does not support `level`.
///
/// # Examples
/// ```
/// use linalg::{SimdLevel, simd_level, with_simd_level};
/// assert_eq!(with_simd_level(SimdLevel::Baseline, simd_level), SimdLevel::Baseline);
/// ```
#[track_caller]
pub fn with_simd_level<R>(level: SimdLevel, f: impl FnOnce() -> R) -> R {
    assert!(
        level.is_supported(),
        "with_simd_level: this CPU does not support {level}"
    );
    struct Restore(Option<SimdLevel>);
    impl Drop for Restore {
        fn drop(&mut self) {
            FORCED.with(|c| c.set(self.0));
        }
    }
    let _restore = Restore(FORCED.with(|c| c.replace(Some(level))));
    f()
}

/// A detected instruction set: the token that proves the level's features are present.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Isa {
    /// [`SimdLevel::Baseline`]: no extra target features.
    Baseline,
    #[cfg(target_arch = "x86_64")]
    Avx2(pulp::x86::V3),
    #[cfg(target_arch = "x86_64")]
    Avx512(pulp::x86::V4),
}

impl Isa {
    /// The token of `level`, if the CPU supports it.
    pub(crate) fn new(level: SimdLevel) -> Option<Isa> {
        match level {
            SimdLevel::Baseline => Some(Isa::Baseline),
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx2 => pulp::x86::V3::try_new().map(Isa::Avx2),
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx512 => pulp::x86::V4::try_new().map(Isa::Avx512),
            #[cfg(not(target_arch = "x86_64"))]
            SimdLevel::Avx2 | SimdLevel::Avx512 => None,
        }
    }

    /// The token of this thread's [`simd_level`].
    pub(crate) fn current() -> Isa {
        Isa::new(simd_level()).expect("simd_level returns a supported level")
    }

    /// The level of this token.
    pub(crate) fn level(self) -> SimdLevel {
        match self {
            Isa::Baseline => SimdLevel::Baseline,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2(_) => SimdLevel::Avx2,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512(_) => SimdLevel::Avx512,
        }
    }

    /// Runs `op` compiled for this instruction set. `op.with_simd` must be
    /// `#[inline(always)]`, and so must everything its hot loops call, or the target
    /// features do not reach them.
    #[inline(always)]
    pub(crate) fn run<Op: WithSimd>(self, op: Op) -> Op::Output {
        match self {
            Isa::Baseline => op.with_simd(pulp::Scalar::new()),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2(simd) => pulp::Simd::vectorize(simd, op),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512(simd) => pulp::Simd::vectorize(simd, op),
        }
    }
}
