//! The `R` factor of a tall matrix, accumulated from its rows: [`Triangle`].
//!
//! `Triangle::new(w)` holds an upper-triangular `w × w` matrix `R`, initially zero. Rows are
//! pushed in any number of calls; they are collected into groups of [`GROUP_ROWS`] rows
//! (counted from the start, or from the last [`Triangle::finish`] or merge; the last,
//! shorter group padded with zero rows to a multiple of [`LANES`](crate::LANES)), and each
//! group `B` is merged into `R` by Householder reflections of the stacked matrix `[R; B]`:
//! for column `j`, a reflector built from `R[j, j]` and the group's column `j` (LAPACK's
//! `dlarfg`, [`crate::kernels::reflector`]) maps it onto `R[j, j]` and is applied to the
//! columns after `j` of row `j` of `R` and of `B` (LAPACK's `tpqrt` for a triangular-
//! pentagonal pair, unblocked). After all rows, `[R; 0] = Qᵀ·A` for an orthogonal `Q`: `R` is
//! the triangle of a Householder QR of `A`, backward stable, computed in `O(w²)` memory
//! whatever the number of rows. With the right-hand side as `A`'s last column, `R`'s last
//! column holds `Qᵀb` and `|R[w−1, w−1]|` the least-squares residual norm.
//!
//! Triangles of separate row ranges combine with [`Triangle::merge`] (stacking the other's
//! `R` as `w` more rows): a tall matrix can be factored by ranges on several threads and the
//! ranges merged in a fixed order.
//!
//! **Bits.** The result is a function of the rows pushed, their grouping (which depends on
//! the row count between flushes only) and the order of merges: not of the chunks the rows
//! arrive in, not of the CPU (every dot product has the fixed order of
//! [`crate::kernels::dot`]; the merge of a group runs as one dispatched pass, see
//! [`crate::simd`]), not of the thread.

use crate::kernels::{LANES, dots, reflector, sub_scaled};
use crate::simd::{Isa, SimdLevel};

/// Rows per group merged into a [`Triangle`] at once. A group of a 40-column matrix (40 KiB)
/// stays in a core's L1 cache while its 40 reflectors pass over it; smaller groups spend more
/// of their time on the reflectors' own bookkeeping. Part of the result's definition: a
/// different value gives different rounding.
pub const GROUP_ROWS: usize = 128;

/// The upper-triangular `R` of a Householder QR of a tall matrix, accumulated from its rows.
///
/// Rows pushed in any number of calls are collected into groups of [`GROUP_ROWS`] (the last,
/// shorter group padded with zero rows to a multiple of [`LANES`](crate::LANES)), and each
/// group `B` is merged into `R` by Householder reflections of the stacked `[R; B]`, column by
/// column (LAPACK's `tpqrt`, unblocked): `O(w²)` memory whatever the number of rows,
/// backward stable. With the right-hand side `b` as the last column, `R`'s last column holds
/// `Qᵀb` and `|R[w−1, w−1]|` the least-squares residual norm. [`Triangle::merge`] combines
/// the triangles of separate row ranges.
///
/// **Bits.** The result depends on the rows, their grouping (the row counts between flushes)
/// and the order of merges only: not on the chunks the rows arrive in, the CPU's
/// [`SimdLevel`] or the thread.
///
/// # Examples
/// The least-squares line through four points from the triangle of `[1 t y]`:
/// ```
/// use linalg::Triangle;
/// let ones = [1.0; 4];
/// let t = [0.0, 1.0, 2.0, 3.0];
/// let y = [1.0, 3.0, 5.0, 7.5];
/// let mut tri = Triangle::new(3);
/// tri.push_rows(&[&ones[..2], &t[..2], &y[..2]]); // rows may come in any chunks
/// tri.push_rows(&[&ones[2..], &t[2..], &y[2..]]);
/// let r = tri.finish();
/// // R·[a, b] = Qᵀy (the first two entries of the last column).
/// let b = r[2 * 3 + 1] / r[3 + 1];
/// let a = (r[2 * 3] - r[3] * b) / r[0];
/// assert!((b - 2.15).abs() < 1e-12 && (a - 0.9).abs() < 1e-12);
/// // |R[2, 2]| is the norm of the residual.
/// let sse: f64 = t.iter().zip(&y).map(|(t, y)| (y - a - b * t).powi(2)).sum();
/// assert!((r[2 * 3 + 2].abs() - sse.sqrt()).abs() < 1e-12);
/// ```
#[derive(Clone, Debug)]
pub struct Triangle {
    width: usize,
    /// `R`, column-major: `r[c·width + i]`.
    r: Vec<f64>,
    /// The pending group, column-major with `GROUP_ROWS` rows per column.
    group: Vec<f64>,
    filled: usize,
    rows: usize,
    finite: Vec<bool>,
    /// The other triangle's rows during a merge (allocated by the first merge).
    stacked: Vec<f64>,
    isa: Isa,
}

impl Triangle {
    /// A zero `width × width` triangle, its kernels at this thread's
    /// [`crate::simd_level`] (the same bits at every level).
    pub fn new(width: usize) -> Triangle {
        Triangle {
            width,
            r: vec![0.0; width * width],
            group: vec![0.0; GROUP_ROWS * width],
            filled: 0,
            rows: 0,
            finite: vec![true; width],
            stacked: Vec::new(),
            isa: Isa::current(),
        }
    }

    /// A triangle that starts from the upper triangle of `r` (column-major `width × width`;
    /// entries below the diagonal are ignored), as if its rows had been pushed. No rows are
    /// counted.
    ///
    /// # Panics
    /// If `r.len() != width²`.
    #[track_caller]
    pub fn from_upper(width: usize, r: &[f64]) -> Triangle {
        assert_eq!(r.len(), width * width, "from_upper: r is not width × width");
        let mut t = Triangle::new(width);
        t.set_upper(r);
        t
    }

    /// Starts again from the upper triangle of `r` (as [`Triangle::from_upper`], keeping the
    /// buffers: no allocation).
    ///
    /// # Panics
    /// If `r.len() != width²`.
    #[track_caller]
    pub fn set_upper(&mut self, r: &[f64]) {
        let w = self.width;
        assert_eq!(r.len(), w * w, "set_upper: r is not width × width");
        self.clear();
        for c in 0..w {
            self.r[c * w..c * w + c + 1].copy_from_slice(&r[c * w..c * w + c + 1]);
            self.finite[c] = r[c * w..c * w + c + 1].iter().all(|v| v.is_finite());
        }
    }

    /// The number of columns `w`.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows pushed so far (merged triangles count their rows).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The level the kernels run at.
    pub fn simd_level(&self) -> SimdLevel {
        self.isa.level()
    }

    /// Whether every value pushed into column `j` so far was finite (a NaN or an infinity
    /// poisons the columns after it: callers drop such a column and start again).
    ///
    /// # Panics
    /// If `j >= width`.
    pub fn column_finite(&self, j: usize) -> bool {
        self.finite[j]
    }

    /// Appends rows: `columns[c]` holds column `c`'s entries of the new rows, every slice of
    /// the same length (zero rows is allowed).
    ///
    /// # Panics
    /// If there are not `width` slices or they differ in length.
    #[track_caller]
    pub fn push_rows(&mut self, columns: &[&[f64]]) {
        assert_eq!(
            columns.len(),
            self.width,
            "push_rows: {} columns for a triangle of width {}",
            columns.len(),
            self.width
        );
        let len = columns.first().map_or(0, |c| c.len());
        self.push_rows_by(len, |c| columns[c]);
    }

    /// As [`Triangle::push_rows`], column `c` of the `len` new rows being `column(c)` (so no
    /// list of slices need be built).
    ///
    /// # Panics
    /// If a column's length is not `len`.
    #[track_caller]
    pub fn push_rows_by<'c>(&mut self, len: usize, column: impl Fn(usize) -> &'c [f64]) {
        let w = self.width;
        for c in 0..w {
            assert_eq!(
                column(c).len(),
                len,
                "push_rows: column {c} has {} rows, expected {len}",
                column(c).len()
            );
        }
        let mut at = 0;
        while at < len {
            let take = (GROUP_ROWS - self.filled).min(len - at);
            for c in 0..w {
                let src = &column(c)[at..at + take];
                let dst = &mut self.group[c * GROUP_ROWS + self.filled..][..take];
                dst.copy_from_slice(src);
                if self.finite[c] {
                    self.finite[c] = all_finite(src);
                }
            }
            self.filled += take;
            at += take;
            if self.filled == GROUP_ROWS {
                self.flush();
            }
        }
        self.rows += len;
    }

    /// Merges `other` (of the same width) into this triangle: the result is that of pushing
    /// `other`'s `R` as `w` rows after this triangle's rows. Both are flushed first.
    ///
    /// # Panics
    /// If the widths differ.
    #[track_caller]
    pub fn merge(&mut self, other: &mut Triangle) {
        assert_eq!(
            self.width, other.width,
            "merge: triangles of different widths"
        );
        self.flush();
        other.flush();
        let w = self.width;
        let ld = w.next_multiple_of(LANES);
        let b = &mut self.stacked;
        b.clear();
        b.resize(ld * w, 0.0);
        for c in 0..w {
            b[c * ld..c * ld + c + 1].copy_from_slice(&other.r[c * w..c * w + c + 1]);
        }
        self.isa.run(Merge {
            r: &mut self.r,
            w,
            b,
            ld,
            rows: ld,
        });
        for (f, g) in self.finite.iter_mut().zip(&other.finite) {
            *f &= g;
        }
        self.rows += other.rows;
    }

    /// Merges the pending rows (fewer than a group) into `R` and returns it: column-major
    /// `w × w` (`r[c·w + i]`), zero below the diagonal. Rows pushed afterwards start a new
    /// group.
    pub fn finish(&mut self) -> &[f64] {
        self.flush();
        &self.r
    }

    /// `R` as of the last [`Triangle::finish`] or merge (pending rows not included).
    pub fn r(&self) -> &[f64] {
        &self.r
    }

    /// Back to zero rows, keeping the width and the buffers.
    pub fn clear(&mut self) {
        self.r.fill(0.0);
        self.filled = 0;
        self.rows = 0;
        self.finite.fill(true);
    }

    fn flush(&mut self) {
        if self.filled == 0 {
            return;
        }
        // A short group is padded with zero rows to a multiple of LANES, so every kernel
        // runs on whole chunks of eight (zero rows change no sum).
        let rows = self.filled.next_multiple_of(LANES);
        for c in 0..self.width {
            self.group[c * GROUP_ROWS + self.filled..c * GROUP_ROWS + rows].fill(0.0);
        }
        self.filled = 0;
        self.isa.run(Merge {
            r: &mut self.r,
            w: self.width,
            b: &mut self.group,
            ld: GROUP_ROWS,
            rows,
        });
    }
}

fn all_finite(v: &[f64]) -> bool {
    // A value is not finite exactly when its exponent bits are all ones. An integer `or`
    // reduction (unlike a float sum, or `all` with its early exit) vectorises.
    const EXPONENT: u64 = 0x7ff0_0000_0000_0000;
    v.iter()
        .fold(0u64, |bad, x| bad | u64::from(!x.to_bits() & EXPONENT == 0))
        == 0
}

/// Merges the first `rows` rows of `b` (column-major, `ld` rows per column, destroyed) into
/// the upper-triangular `r` (`w × w`): see the module docs.
struct Merge<'a> {
    r: &'a mut [f64],
    w: usize,
    b: &'a mut [f64],
    ld: usize,
    rows: usize,
}

impl pulp::WithSimd for Merge<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        // The tile only decides how many dot products share a pass over the reflector; each
        // has its own eight sums, so it never changes a bit. AVX-512's 32 registers hold
        // eight products' sums (one register each), AVX2's 16 four (two each); the
        // baseline's scalar sums, two.
        match S::F64_LANES {
            8.. => merge_rows::<S, 4>(simd, self.r, self.w, self.b, self.ld, self.rows),
            4 => merge_rows::<S, 4>(simd, self.r, self.w, self.b, self.ld, self.rows),
            _ => merge_rows::<S, 2>(simd, self.r, self.w, self.b, self.ld, self.rows),
        }
    }
}

/// The merge of a group into `R` (LAPACK's `tpqrt`, unblocked), trailing columns updated `T`
/// at a time.
#[inline(always)]
fn merge_rows<S: pulp::Simd, const T: usize>(
    simd: S,
    r: &mut [f64],
    w: usize,
    b: &mut [f64],
    ld: usize,
    rows: usize,
) {
    const { assert!(T >= 1 && T <= LANES) };
    for j in 0..w {
        let (head, tail) = b.split_at_mut((j + 1) * ld);
        let v = &mut head[j * ld..j * ld + rows];
        let Some((alpha, tau)) = reflector(r[j * w + j], v) else {
            continue;
        };
        r[j * w + j] = alpha;
        let v = &*v;
        let mut c = j + 1;
        while c + T <= w {
            let cols: [&[f64]; T] = std::array::from_fn(|t| &tail[(c + t - j - 1) * ld..][..rows]);
            let d = dots::<S, T>(simd, v, cols);
            for (t, dt) in d.into_iter().enumerate() {
                let at = (c + t) * w + j;
                let s = tau * (r[at] + dt);
                r[at] -= s;
                sub_scaled(&mut tail[(c + t - j - 1) * ld..][..rows], s, v);
            }
            c += T;
        }
        while c < w {
            let [dt] = dots::<S, 1>(simd, v, [&tail[(c - j - 1) * ld..][..rows]]);
            let at = c * w + j;
            let s = tau * (r[at] + dt);
            r[at] -= s;
            sub_scaled(&mut tail[(c - j - 1) * ld..][..rows], s, v);
            c += 1;
        }
    }
}
