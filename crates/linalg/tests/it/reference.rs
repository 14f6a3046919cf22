//! The documented order of operations written out with plain indices and no dispatch, tiles
//! or chunk iterators: what every SIMD level must reproduce bit for bit.

use linalg::{GROUP_ROWS, LANES};

/// `dot` as its docs define it.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len();
    let full = n / LANES * LANES;
    let mut s = [0.0f64; LANES];
    for i in 0..full {
        s[i % LANES] += a[i] * b[i];
    }
    for i in full..n {
        s[i - full] += a[i] * b[i];
    }
    ((s[0] + s[4]) + (s[2] + s[6])) + ((s[1] + s[5]) + (s[3] + s[7]))
}

/// The reflector of `[x0; v]`: `v` becomes its tail, `(α, τ)` returned; `None` for `H = I`.
fn reflector(x0: f64, v: &mut [f64]) -> Option<(f64, f64)> {
    let sq = dot(v, v);
    let norm = if sq.is_nan() {
        f64::NAN
    } else if sq.is_normal() && (x0 * x0 + sq).is_normal() {
        (x0 * x0 + sq).sqrt()
    } else {
        let mut tail = 0.0f64;
        for x in v.iter() {
            tail = tail.max(x.abs());
        }
        if tail == 0.0 {
            return None;
        }
        let big = tail.max(x0.abs());
        let q: Vec<f64> = v.iter().map(|x| x / big).collect();
        let q0 = x0 / big;
        big * (q0 * q0 + dot(&q, &q)).sqrt()
    };
    let alpha = -norm.copysign(x0);
    let tau = (alpha - x0) / alpha;
    let d = x0 - alpha;
    let k = 1.0 / d;
    for x in v.iter_mut() {
        if k.is_finite() {
            *x *= k;
        } else {
            *x /= d;
        }
    }
    Some((alpha, tau))
}

/// Merges `rows` rows (`b[c][i]`) into the `w × w` triangle `r[c][i]`.
fn merge(r: &mut [Vec<f64>], b: &mut [Vec<f64>]) {
    let w = r.len();
    for j in 0..w {
        let mut v = b[j].clone();
        let Some((alpha, tau)) = reflector(r[j][j], &mut v) else {
            continue;
        };
        r[j][j] = alpha;
        for c in j + 1..w {
            let s = tau * (r[c][j] + dot(&v, &b[c]));
            r[c][j] -= s;
            for i in 0..v.len() {
                b[c][i] -= s * v[i];
            }
        }
        b[j] = v;
    }
}

/// The triangle of `columns` pushed as one sequence of rows from zero, then finished:
/// column-major `w × w`.
pub fn triangle(columns: &[Vec<f64>]) -> Vec<f64> {
    let w = columns.len();
    let m = columns.first().map_or(0, Vec::len);
    let mut r = vec![vec![0.0; w]; w];
    let mut lo = 0;
    while lo < m {
        let hi = (lo + GROUP_ROWS).min(m);
        // A short group is padded with zero rows to a multiple of LANES.
        let padded = (hi - lo).next_multiple_of(LANES);
        let mut b: Vec<Vec<f64>> = columns
            .iter()
            .map(|c| {
                let mut g = c[lo..hi].to_vec();
                g.resize(padded, 0.0);
                g
            })
            .collect();
        merge(&mut r, &mut b);
        lo = hi;
    }
    r.concat()
}

/// `triangle(a)` merged with `triangle(b)`: `b`'s triangle stacked as `w` rows.
pub fn merged(a: &[Vec<f64>], b: &[Vec<f64>]) -> Vec<f64> {
    let w = a.len();
    let ra = triangle(a);
    let rb = triangle(b);
    let mut r: Vec<Vec<f64>> = ra.chunks(w).map(<[f64]>::to_vec).collect();
    let padded = w.next_multiple_of(LANES);
    let mut stacked: Vec<Vec<f64>> = rb
        .chunks(w)
        .enumerate()
        .map(|(c, col)| {
            (0..padded)
                .map(|i| if i <= c { col[i] } else { 0.0 })
                .collect()
        })
        .collect();
    merge(&mut r, &mut stacked);
    r.concat()
}
