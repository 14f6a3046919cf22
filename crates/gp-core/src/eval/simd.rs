//! Run-time choice of the instruction set the batched evaluator's loops are compiled for.
//!
//! The evaluator's kernels are plain element-wise loops over slices that call the scalar
//! definitions of [`crate::functions`]. Each pass ([`super::Evaluator::eval_into`], the
//! forward-mode derivative pass and the reverse sweep) is wrapped in one [`pulp::WithSimd`]
//! operation whose body and every kernel it calls are `#[inline(always)]`, so the compiler
//! builds one copy of the whole chunk loop per level, inside a function with that level's
//! target features enabled, and vectorises it at that width: 2 `f64` lanes at the SSE2
//! baseline of x86-64, 4 with AVX2, 8 with AVX-512. The level is chosen once per evaluation
//! call (not per node or per chunk), from a token detected when the evaluator was made.
//!
//! **Bit-identity.** Every level computes exactly what the scalar code computes, lane by
//! lane: the loops are the same source, vectorisation only changes how many rows one
//! instruction handles, `+ − × ÷ sqrt` are correctly rounded in every IEEE 754 vector unit, and
//! Rust never contracts `a * b + c` into a fused multiply–add (it has no fast-math flags), so
//! enabling the FMA feature with AVX2 changes no bit. Functions LLVM cannot vectorise (`sin`,
//! `cos`, `tanh`, `exp`, `ln`) stay scalar calls per lane to the one definition in
//! [`crate::functions`] and the standard library. NaNs are canonicalised as before.

use std::fmt;
use std::sync::OnceLock;

use pulp::WithSimd;

/// The environment variable that forces a [`SimdLevel`] for every [`super::Evaluator`] made
/// with [`super::Evaluator::new`] or [`super::Evaluator::with_chunk_size`]: one of `scalar`,
/// `baseline` (also `sse2`), `avx2`, `avx512`, or `auto` (the default: the best level the
/// CPU supports). It is read once per process.
///
/// # Examples
/// ```sh
/// GP_CORE_SIMD=baseline cargo bench -p benches --bench gp_core_operon  # the SSE2 path
/// ```
pub const SIMD_ENV: &str = "GP_CORE_SIMD";

/// An instruction-set level the batched [`super::Evaluator`] can run its loops at.
///
/// Results are bit-identical at every level (see the
/// [module docs](super#simd-levels-and-bit-identity)); only speed
/// differs. Levels are ordered from the narrowest to the widest.
///
/// # Examples
/// ```
/// use gp_core::eval::{Evaluator, SimdLevel};
/// use gp_core::{Symbol, Tree};
/// let t = Tree::from_postfix(&[Symbol::Var(0), Symbol::Var(1), Symbol::Aq]).unwrap();
/// let (x, y) = ([3.0, -1.0, 0.5], [2.0, 0.0, -4.0]);
/// let mut want = [0.0; 3];
/// Evaluator::new().with_simd_level(SimdLevel::Scalar).eval_into(&t, &[&x, &y], &mut want);
/// for level in SimdLevel::supported() {
///     let mut got = [0.0; 3];
///     Evaluator::new().with_simd_level(level).eval_into(&t, &[&x, &y], &mut got);
///     assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{level}");
/// }
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[non_exhaustive]
pub enum SimdLevel {
    /// One row at a time: the kernels run on chunks of a single row, so every operation is
    /// a scalar instruction. The reference the vector levels are tested against; slow.
    Scalar,
    /// What the compilation target guarantees without run-time detection: SSE2 (2 `f64`
    /// lanes) on x86-64, NEON on aarch64, scalar code elsewhere. The fallback on any CPU.
    Baseline,
    /// x86-64 with AVX2 (and FMA, BMI, LZCNT, which the kernels never ask for): 4 lanes.
    Avx2,
    /// x86-64 with AVX-512 F, BW, CD, DQ and VL: 8 lanes.
    Avx512,
}

impl SimdLevel {
    /// Every level, narrowest first.
    pub const ALL: [SimdLevel; 4] = [
        SimdLevel::Scalar,
        SimdLevel::Baseline,
        SimdLevel::Avx2,
        SimdLevel::Avx512,
    ];

    /// The lower-case name used by [`SIMD_ENV`] and [`fmt::Display`].
    ///
    /// # Examples
    /// ```
    /// use gp_core::eval::SimdLevel;
    /// assert_eq!(SimdLevel::Avx512.name(), "avx512");
    /// assert_eq!(SimdLevel::from_name(SimdLevel::Avx2.name()), Some(SimdLevel::Avx2));
    /// ```
    pub const fn name(self) -> &'static str {
        match self {
            SimdLevel::Scalar => "scalar",
            SimdLevel::Baseline => "baseline",
            SimdLevel::Avx2 => "avx2",
            SimdLevel::Avx512 => "avx512",
        }
    }

    /// The level with this name (case-insensitive; `sse2` is accepted for `baseline`), or
    /// `None`.
    ///
    /// # Examples
    /// ```
    /// use gp_core::eval::SimdLevel;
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

    /// Whether this CPU can run the level ([`SimdLevel::Scalar`] and
    /// [`SimdLevel::Baseline`] always can).
    ///
    /// # Examples
    /// ```
    /// use gp_core::eval::SimdLevel;
    /// assert!(SimdLevel::Baseline.is_supported());
    /// ```
    pub fn is_supported(self) -> bool {
        Isa::new(self).is_some()
    }

    /// The widest level this CPU supports.
    ///
    /// # Examples
    /// ```
    /// use gp_core::eval::SimdLevel;
    /// assert!(SimdLevel::detect() >= SimdLevel::Baseline);
    /// ```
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
    /// use gp_core::eval::SimdLevel;
    /// let levels = SimdLevel::supported();
    /// assert_eq!(levels[..2], [SimdLevel::Scalar, SimdLevel::Baseline]);
    /// ```
    pub fn supported() -> Vec<SimdLevel> {
        SimdLevel::ALL
            .into_iter()
            .filter(|l| l.is_supported())
            .collect()
    }

    /// The level new evaluators use: the one [`SIMD_ENV`] names, or [`SimdLevel::detect`]
    /// when it is unset, empty or `auto`. Read once per process.
    ///
    /// # Panics
    /// If [`SIMD_ENV`] names no level, or a level this CPU does not support: a forced level
    /// is a deliberate choice (a measurement, a cross-check), and silently running another
    /// one would make its result mean something else.
    ///
    /// # Examples
    /// ```
    /// use gp_core::eval::{Evaluator, SimdLevel};
    /// assert_eq!(Evaluator::new().simd_level(), SimdLevel::from_env());
    /// ```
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
                    "{SIMD_ENV}={value}: expected one of auto, scalar, baseline (or sse2), avx2, \
                     avx512"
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

/// A detected instruction set: the token that proves the level's features are present.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Isa {
    /// [`SimdLevel::Scalar`] and [`SimdLevel::Baseline`]: no extra target features.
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
            SimdLevel::Scalar | SimdLevel::Baseline => Some(Isa::Baseline),
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx2 => pulp::x86::V3::try_new().map(Isa::Avx2),
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx512 => pulp::x86::V4::try_new().map(Isa::Avx512),
            #[cfg(not(target_arch = "x86_64"))]
            SimdLevel::Avx2 | SimdLevel::Avx512 => None,
        }
    }

    /// Runs `op` compiled for this instruction set. `op.with_simd` must be
    /// `#[inline(always)]`, and so must everything it calls in its hot loops, or the target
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
