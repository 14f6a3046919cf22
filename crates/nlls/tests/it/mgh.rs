//! The Moré–Garbow–Hillstrom (1981) test problems, from their standard starting points.
//!
//! J. J. Moré, B. S. Garbow, K. E. Hillstrom, "Testing unconstrained optimization software",
//! ACM TOMS 7(1), 17–41, 1981 (problem numbers below are theirs). The paper prints minimum
//! sums of squares `f* = Σ fᵢ²` to six digits; where more digits are quoted they are the
//! values used by the GNU Scientific Library's `multifit_nlinear/test_*.c` suite (which
//! agree with the paper's six). Each problem is solved twice by `nlls` (forward and central
//! differences) and once by the `levenberg-marquardt` crate (a MINPACK port) as an oracle.
//!
//! Tolerances: relative 1e-6 on `f*` where `f* > 0` is known to more than six digits,
//! relative 5e-6 (half a unit in the sixth printed digit) where only the paper's six
//! digits are available, and absolute `f ≤ 1e-20`… see `ZERO_ABS` where `f* = 0`.

// The minima are quoted with the digits their sources print.
#![allow(clippy::excessive_precision)]

use nlls::LeastSquaresProblem;

/// Sums of squares below this count as reaching a zero optimum.
pub const ZERO_ABS: f64 = 1e-18;

/// A published minimum of the sum of squares `Σ fᵢ²`.
#[derive(Clone, Copy, Debug)]
pub struct Minimum {
    pub f: f64,
    /// Relative tolerance on `f` (ignored when `f = 0`, where `ZERO_ABS` applies).
    pub rel: f64,
}

const fn zero() -> Minimum {
    Minimum { f: 0.0, rel: 0.0 }
}
const fn digits16(f: f64) -> Minimum {
    Minimum { f, rel: 1e-6 }
}
const fn digits6(f: f64) -> Minimum {
    Minimum { f, rel: 5e-6 }
}

/// One MGH problem: residual function, sizes, standard start and accepted minima (the global
/// one first; further entries are published local minima that the standard start is known
/// to reach).
pub struct Mgh {
    pub name: &'static str,
    pub n: usize,
    pub m: usize,
    pub start: Vec<f64>,
    pub minima: Vec<Minimum>,
    pub f: fn(&[f64], &mut [f64]),
}

impl LeastSquaresProblem for Mgh {
    fn num_params(&self) -> usize {
        self.n
    }
    fn num_residuals(&self) -> usize {
        self.m
    }
    fn residuals(&self, p: &[f64], out: &mut [f64]) {
        (self.f)(p, out);
    }
}

impl Mgh {
    /// Whether a sum of squares reaches one of the accepted minima; returns its index.
    pub fn matches(&self, sum_sq: f64) -> Option<usize> {
        self.minima.iter().position(|min| {
            if min.f == 0.0 {
                sum_sq <= ZERO_ABS
            } else {
                ((sum_sq - min.f) / min.f).abs() <= min.rel
            }
        })
    }
}

// ---- residual functions (MGH numbering) -------------------------------------------------

/// (1) Rosenbrock.
fn rosenbrock(x: &[f64], f: &mut [f64]) {
    f[0] = 10.0 * (x[1] - x[0] * x[0]);
    f[1] = 1.0 - x[0];
}

/// (2) Freudenstein and Roth.
fn freudenstein_roth(x: &[f64], f: &mut [f64]) {
    f[0] = -13.0 + x[0] + ((5.0 - x[1]) * x[1] - 2.0) * x[1];
    f[1] = -29.0 + x[0] + ((x[1] + 1.0) * x[1] - 14.0) * x[1];
}

/// (3) Powell badly scaled.
fn powell_badly_scaled(x: &[f64], f: &mut [f64]) {
    f[0] = 1e4 * x[0] * x[1] - 1.0;
    f[1] = (-x[0]).exp() + (-x[1]).exp() - 1.0001;
}

/// (4) Brown badly scaled.
fn brown_badly_scaled(x: &[f64], f: &mut [f64]) {
    f[0] = x[0] - 1e6;
    f[1] = x[1] - 2e-6;
    f[2] = x[0] * x[1] - 2.0;
}

/// (5) Beale.
fn beale(x: &[f64], f: &mut [f64]) {
    let y = [1.5, 2.25, 2.625];
    for i in 0..3 {
        f[i] = y[i] - x[0] * (1.0 - x[1].powi(i as i32 + 1));
    }
}

/// (6) Jennrich and Sampson, m = 10.
fn jennrich_sampson(x: &[f64], f: &mut [f64]) {
    for (i, fi) in f.iter_mut().enumerate() {
        let i = (i + 1) as f64;
        *fi = 2.0 + 2.0 * i - ((i * x[0]).exp() + (i * x[1]).exp());
    }
}

/// (7) Helical valley.
fn helical_valley(x: &[f64], f: &mut [f64]) {
    let tau = std::f64::consts::TAU;
    let theta = if x[0] > 0.0 {
        (x[1] / x[0]).atan() / tau
    } else if x[0] < 0.0 {
        (x[1] / x[0]).atan() / tau + 0.5
    } else {
        0.25 * x[1].signum()
    };
    f[0] = 10.0 * (x[2] - 10.0 * theta);
    f[1] = 10.0 * ((x[0] * x[0] + x[1] * x[1]).sqrt() - 1.0);
    f[2] = x[2];
}

/// (8) Bard.
fn bard(x: &[f64], f: &mut [f64]) {
    const Y: [f64; 15] = [
        0.14, 0.18, 0.22, 0.25, 0.29, 0.32, 0.35, 0.39, 0.37, 0.58, 0.73, 0.96, 1.34, 2.10, 4.39,
    ];
    for (i, fi) in f.iter_mut().enumerate() {
        let u = (i + 1) as f64;
        let v = 16.0 - u;
        let w = u.min(v);
        *fi = Y[i] - (x[0] + u / (v * x[1] + w * x[2]));
    }
}

/// (9) Gaussian.
fn gaussian(x: &[f64], f: &mut [f64]) {
    const Y: [f64; 15] = [
        0.0009, 0.0044, 0.0175, 0.0540, 0.1295, 0.2420, 0.3521, 0.3989, 0.3521, 0.2420, 0.1295,
        0.0540, 0.0175, 0.0044, 0.0009,
    ];
    for (i, fi) in f.iter_mut().enumerate() {
        let t = (8.0 - (i + 1) as f64) / 2.0;
        *fi = x[0] * (-x[1] * (t - x[2]).powi(2) / 2.0).exp() - Y[i];
    }
}

/// (10) Meyer.
fn meyer(x: &[f64], f: &mut [f64]) {
    const Y: [f64; 16] = [
        34780.0, 28610.0, 23650.0, 19630.0, 16370.0, 13720.0, 11540.0, 9744.0, 8261.0, 7030.0,
        6005.0, 5147.0, 4427.0, 3820.0, 3307.0, 2872.0,
    ];
    for (i, fi) in f.iter_mut().enumerate() {
        let t = 45.0 + 5.0 * (i + 1) as f64;
        *fi = x[0] * (x[1] / (t + x[2])).exp() - Y[i];
    }
}

/// (12) Box three-dimensional, m = 10.
fn box_3d(x: &[f64], f: &mut [f64]) {
    for (i, fi) in f.iter_mut().enumerate() {
        let t = 0.1 * (i + 1) as f64;
        *fi = (-t * x[0]).exp() - (-t * x[1]).exp() - x[2] * ((-t).exp() - (-10.0 * t).exp());
    }
}

/// (13) Powell singular.
fn powell_singular(x: &[f64], f: &mut [f64]) {
    f[0] = x[0] + 10.0 * x[1];
    f[1] = 5f64.sqrt() * (x[2] - x[3]);
    f[2] = (x[1] - 2.0 * x[2]).powi(2);
    f[3] = 10f64.sqrt() * (x[0] - x[3]).powi(2);
}

/// (14) Wood.
fn wood(x: &[f64], f: &mut [f64]) {
    f[0] = 10.0 * (x[1] - x[0] * x[0]);
    f[1] = 1.0 - x[0];
    f[2] = 90f64.sqrt() * (x[3] - x[2] * x[2]);
    f[3] = 1.0 - x[2];
    f[4] = 10f64.sqrt() * (x[1] + x[3] - 2.0);
    f[5] = (x[1] - x[3]) / 10f64.sqrt();
}

/// (15) Kowalik and Osborne.
fn kowalik_osborne(x: &[f64], f: &mut [f64]) {
    const Y: [f64; 11] = [
        0.1957, 0.1947, 0.1735, 0.1600, 0.0844, 0.0627, 0.0456, 0.0342, 0.0323, 0.0235, 0.0246,
    ];
    const U: [f64; 11] = [
        4.0, 2.0, 1.0, 0.5, 0.25, 0.167, 0.125, 0.1, 0.0833, 0.0714, 0.0625,
    ];
    for (i, fi) in f.iter_mut().enumerate() {
        let u = U[i];
        *fi = Y[i] - x[0] * (u * u + u * x[1]) / (u * u + u * x[2] + x[3]);
    }
}

/// (16) Brown and Dennis, m = 20.
fn brown_dennis(x: &[f64], f: &mut [f64]) {
    for (i, fi) in f.iter_mut().enumerate() {
        let t = (i + 1) as f64 / 5.0;
        *fi = (x[0] + t * x[1] - t.exp()).powi(2) + (x[2] + x[3] * t.sin() - t.cos()).powi(2);
    }
}

/// (17) Osborne 1.
fn osborne1(x: &[f64], f: &mut [f64]) {
    const Y: [f64; 33] = [
        0.844, 0.908, 0.932, 0.936, 0.925, 0.908, 0.881, 0.850, 0.818, 0.784, 0.751, 0.718, 0.685,
        0.658, 0.628, 0.603, 0.580, 0.558, 0.538, 0.522, 0.506, 0.490, 0.478, 0.467, 0.457, 0.448,
        0.438, 0.431, 0.424, 0.420, 0.414, 0.411, 0.406,
    ];
    for (i, fi) in f.iter_mut().enumerate() {
        let t = 10.0 * i as f64;
        *fi = Y[i] - (x[0] + x[1] * (-t * x[3]).exp() + x[2] * (-t * x[4]).exp());
    }
}

/// (18) Biggs EXP6, m = 13.
fn biggs_exp6(x: &[f64], f: &mut [f64]) {
    for (i, fi) in f.iter_mut().enumerate() {
        let t = 0.1 * (i + 1) as f64;
        let y = (-t).exp() - 5.0 * (-10.0 * t).exp() + 3.0 * (-4.0 * t).exp();
        *fi = x[2] * (-t * x[0]).exp() - x[3] * (-t * x[1]).exp() + x[5] * (-t * x[4]).exp() - y;
    }
}

/// (19) Osborne 2.
fn osborne2(x: &[f64], f: &mut [f64]) {
    const Y: [f64; 65] = [
        1.366, 1.191, 1.112, 1.013, 0.991, 0.885, 0.831, 0.847, 0.786, 0.725, 0.746, 0.679, 0.608,
        0.655, 0.616, 0.606, 0.602, 0.626, 0.651, 0.724, 0.649, 0.649, 0.694, 0.644, 0.624, 0.661,
        0.612, 0.558, 0.533, 0.495, 0.500, 0.423, 0.395, 0.375, 0.372, 0.391, 0.396, 0.405, 0.428,
        0.429, 0.523, 0.562, 0.607, 0.653, 0.672, 0.708, 0.633, 0.668, 0.645, 0.632, 0.591, 0.559,
        0.597, 0.625, 0.739, 0.710, 0.729, 0.720, 0.636, 0.581, 0.428, 0.292, 0.162, 0.098, 0.054,
    ];
    for (i, fi) in f.iter_mut().enumerate() {
        let t = i as f64 / 10.0;
        *fi = Y[i]
            - (x[0] * (-t * x[4]).exp()
                + x[1] * (-(t - x[8]).powi(2) * x[5]).exp()
                + x[2] * (-(t - x[9]).powi(2) * x[6]).exp()
                + x[3] * (-(t - x[10]).powi(2) * x[7]).exp());
    }
}

/// (20) Watson, n = 6, m = 31.
fn watson(x: &[f64], f: &mut [f64]) {
    let n = x.len();
    for (i, fi) in f.iter_mut().take(29).enumerate() {
        let t = (i + 1) as f64 / 29.0;
        let mut s1 = 0.0;
        let mut dx = 1.0;
        for (j, xj) in x.iter().enumerate().skip(1) {
            s1 += j as f64 * xj * dx;
            dx *= t;
        }
        let mut s2 = 0.0;
        let mut dx = 1.0;
        for xj in x.iter().take(n) {
            s2 += xj * dx;
            dx *= t;
        }
        *fi = s1 - s2 * s2 - 1.0;
    }
    f[29] = x[0];
    f[30] = x[1] - x[0] * x[0] - 1.0;
}

/// The 19 problems, with their published minima.
pub fn problems() -> Vec<Mgh> {
    vec![
        Mgh {
            name: "rosenbrock",
            n: 2,
            m: 2,
            start: vec![-1.2, 1.0],
            minima: vec![zero()],
            f: rosenbrock,
        },
        // Standard start reaches either the global zero at (5, 4) or the published local
        // minimum f = 48.9842... at (11.41..., -0.8968...); both are accepted.
        Mgh {
            name: "freudenstein_roth",
            n: 2,
            m: 2,
            start: vec![0.5, -2.0],
            minima: vec![zero(), digits16(48.984_253_679_240_0)],
            f: freudenstein_roth,
        },
        Mgh {
            name: "powell_badly_scaled",
            n: 2,
            m: 2,
            start: vec![0.0, 1.0],
            minima: vec![zero()],
            f: powell_badly_scaled,
        },
        Mgh {
            name: "brown_badly_scaled",
            n: 2,
            m: 3,
            start: vec![1.0, 1.0],
            minima: vec![zero()],
            f: brown_badly_scaled,
        },
        Mgh {
            name: "beale",
            n: 2,
            m: 3,
            start: vec![1.0, 1.0],
            minima: vec![zero()],
            f: beale,
        },
        Mgh {
            name: "jennrich_sampson",
            n: 2,
            m: 10,
            start: vec![0.3, 0.4],
            minima: vec![digits16(1.243_621_823_556_148e2)],
            f: jennrich_sampson,
        },
        Mgh {
            name: "helical_valley",
            n: 3,
            m: 3,
            start: vec![-1.0, 0.0, 0.0],
            minima: vec![zero()],
            f: helical_valley,
        },
        // Local minimum 17.4286... at (0.8406..., -inf, -inf) is published too.
        Mgh {
            name: "bard",
            n: 3,
            m: 15,
            start: vec![1.0, 1.0, 1.0],
            minima: vec![
                digits16(8.214_877_306_578_963e-3),
                digits16(17.428_693_333_333_33),
            ],
            f: bard,
        },
        Mgh {
            name: "gaussian",
            n: 3,
            m: 15,
            start: vec![0.4, 1.0, 0.0],
            minima: vec![digits16(1.127_932_769_618_719_85e-8)],
            f: gaussian,
        },
        Mgh {
            name: "meyer",
            n: 3,
            m: 16,
            start: vec![0.02, 4000.0, 250.0],
            minima: vec![digits16(8.794_585_517_053_883e1)],
            f: meyer,
        },
        Mgh {
            name: "box_3d",
            n: 3,
            m: 10,
            start: vec![0.0, 10.0, 20.0],
            minima: vec![zero()],
            f: box_3d,
        },
        Mgh {
            name: "powell_singular",
            n: 4,
            m: 4,
            start: vec![3.0, -1.0, 0.0, 1.0],
            minima: vec![zero()],
            f: powell_singular,
        },
        Mgh {
            name: "wood",
            n: 4,
            m: 6,
            start: vec![-3.0, -1.0, -3.0, -1.0],
            minima: vec![zero()],
            f: wood,
        },
        // Local minimum 1.02734...e-3 at (+inf, -14.07..., -inf, -inf) is published too.
        Mgh {
            name: "kowalik_osborne",
            n: 4,
            m: 11,
            start: vec![0.25, 0.39, 0.415, 0.39],
            minima: vec![
                digits16(3.075_056_038_492_370e-4),
                digits16(1.027_343_048_695_492_52e-3),
            ],
            f: kowalik_osborne,
        },
        Mgh {
            name: "brown_dennis",
            n: 4,
            m: 20,
            start: vec![25.0, 5.0, -5.0, -1.0],
            minima: vec![digits6(85822.2)],
            f: brown_dennis,
        },
        Mgh {
            name: "osborne1",
            n: 5,
            m: 33,
            start: vec![0.5, 1.5, -1.0, 0.01, 0.02],
            minima: vec![digits16(5.464_894_697_482_687e-5)],
            f: osborne1,
        },
        // m = 13: the paper gives f = 5.65565e-3 as the minimum reached for m = 13 and also
        // the zero at (1, 10, 1, 5, 4, 3); both are accepted.
        Mgh {
            name: "biggs_exp6",
            n: 6,
            m: 13,
            start: vec![1.0, 2.0, 1.0, 1.0, 1.0, 1.0],
            minima: vec![zero(), digits6(5.65565e-3)],
            f: biggs_exp6,
        },
        Mgh {
            name: "osborne2",
            n: 11,
            m: 65,
            start: vec![1.3, 0.65, 0.65, 0.7, 0.6, 3.0, 5.0, 7.0, 2.0, 4.5, 5.5],
            minima: vec![digits6(4.01377e-2)],
            f: osborne2,
        },
        Mgh {
            name: "watson",
            n: 6,
            m: 31,
            start: vec![0.0; 6],
            minima: vec![digits16(2.287_670_053_552_372e-3)],
            f: watson,
        },
    ]
}
