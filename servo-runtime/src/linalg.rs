//! Dense LU with partial pivoting on caller-owned slices (no allocation, no panics on
//! singular or non-finite input: those are values).

// Index loops read like the linear algebra they implement.
#![allow(clippy::needless_range_loop)]

#[cfg(feature = "std")]
extern crate alloc;

/// Why a factorization failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Singular {
    /// No usable pivot in this column (all candidates zero or below the threshold).
    Pivot {
        /// The column.
        column: usize,
        /// The largest candidate's magnitude.
        magnitude: f64,
    },
    /// A non-finite entry.
    NonFinite,
}

/// Factor the row-major n×n `a` in place (L below the diagonal with unit diagonal, U above
/// it, and on it the reciprocals of U's diagonal, the pivots), recording row swaps in `piv`.
/// A pivot no larger than `n ε` times the matrix's largest entry (or exactly zero) counts as
/// singular: below that, elimination is noise; so does one whose reciprocal overflows.
///
/// Reciprocal pivots (as LAPACK's `dgetf2` scales by one): the elimination and the solve
/// multiply, so a solve has no division on its dependency chain (each unknown of the back
/// substitution waited for a division of the one before), at one more rounding per entry.
pub fn lu_factor(a: &mut [f64], n: usize, piv: &mut [usize]) -> Result<(), Singular> {
    lu_factor_inline(a, n, piv)
}

/// [`lu_factor`], inlined where it is called: with a compile-time `n` (`FixedEuler`) the
/// loops get constant bounds.
#[inline(always)]
pub(crate) fn lu_factor_inline(a: &mut [f64], n: usize, piv: &mut [usize]) -> Result<(), Singular> {
    // The largest magnitude, and no non-finite entry, in one pass.
    let mut scale = 0.0f64;
    for x in &a[..n * n] {
        if !x.is_finite() {
            return Err(Singular::NonFinite);
        }
        scale = scale.max(x.abs());
    }
    for k in 0..n {
        let (mut p, mut best) = (k, 0.0);
        for r in k..n {
            let v = a[r * n + k].abs();
            if v > best {
                best = v;
                p = r;
            }
        }
        if best == 0.0 || best <= n as f64 * f64::EPSILON * scale {
            return Err(Singular::Pivot {
                column: k,
                magnitude: best,
            });
        }
        piv[k] = p;
        if p != k {
            let (top, bottom) = a.split_at_mut(p * n);
            top[k * n..(k + 1) * n].swap_with_slice(&mut bottom[..n]);
        }
        // The rows below the pivot row, as slices (no index arithmetic or bounds checks in
        // the inner loop; the same operations in the same order).
        let (upper, lower) = a[..n * n].split_at_mut((k + 1) * n);
        let pivot_row = &mut upper[k * n..];
        let inverse = 1.0 / pivot_row[k];
        if !inverse.is_finite() {
            return Err(Singular::Pivot {
                column: k,
                magnitude: best,
            });
        }
        pivot_row[k] = inverse;
        for row in lower.chunks_exact_mut(n) {
            let l = row[k] * inverse;
            row[k] = l;
            if l != 0.0 {
                for (x, u) in row[k + 1..].iter_mut().zip(&pivot_row[k + 1..]) {
                    *x -= l * u;
                }
            }
        }
    }
    Ok(())
}

/// The power of two s with `s x ∈ [1, 2)` (`x` finite and positive; 1 otherwise): a scale
/// that multiplies without rounding. Inline: `FixedEuler`'s factorization calls it once a row.
#[inline]
pub fn reciprocal_power_of_two(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    // A normal x = m · 2^e (m in [1, 2)) has the biased exponent e + 1023 in bits 52..63;
    // 2^−e is normal for e in −1022..=1022: its biased exponent is 1023 − e.
    let biased = (x.to_bits() >> 52) as i64;
    if (2..=2045).contains(&biased) {
        f64::from_bits(((2046 - biased) as u64) << 52)
    } else {
        // Subnormal x, or 2^−e beyond the normal range: let libm handle the edges.
        libm::ldexp(1.0, -libm::ilogb(x))
    }
}

/// Scale each row of the dense n×n `a` by a power of two so that its largest entry lies in
/// [1, 2), the scale of row r into `row_scale[r]` (1 for a zero row, which the LU then
/// reports). With the columns already scaled by the unknowns' index weights this is the
/// structural scaling of an index-k Newton matrix (Hairer & Wanner VII.8): its entries are
/// then O(1) whatever Δt, so the pivots are compared at one scale.
pub fn equilibrate_rows(a: &mut [f64], n: usize, row_scale: &mut [f64]) {
    equilibrate_rows_inline(a, n, row_scale)
}

/// [`equilibrate_rows`], inlined where it is called (see [`lu_factor_inline`]).
#[inline(always)]
pub(crate) fn equilibrate_rows_inline(a: &mut [f64], n: usize, row_scale: &mut [f64]) {
    for r in 0..n {
        let row = &mut a[r * n..(r + 1) * n];
        let max = row.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let scale = reciprocal_power_of_two(max);
        row_scale[r] = scale;
        if scale != 1.0 {
            row.iter_mut().for_each(|x| *x *= scale);
        }
    }
}

/// Solve `A x = b` in place with the factors of [`lu_factor`] (multiplying by the stored
/// reciprocal pivots).
#[inline]
pub fn lu_solve(lu: &[f64], n: usize, piv: &[usize], b: &mut [f64]) {
    for k in 0..n {
        let p = piv[k];
        if p != k {
            b.swap(k, p);
        }
    }
    for r in 0..n {
        let mut s = b[r];
        for c in 0..r {
            s -= lu[r * n + c] * b[c];
        }
        b[r] = s;
    }
    for r in (0..n).rev() {
        let mut s = b[r];
        for c in r + 1..n {
            s -= lu[r * n + c] * b[c];
        }
        b[r] = s * lu[r * n + r];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_pivoting_system() {
        // [0 2 1; 1 1 1; 2 1 0] x = [7, 6, 4] has x = [1, 2, 3] (by hand).
        let mut a = [0.0, 2.0, 1.0, 1.0, 1.0, 1.0, 2.0, 1.0, 0.0];
        let mut piv = [0; 3];
        lu_factor(&mut a, 3, &mut piv).unwrap();
        let mut b = [7.0, 6.0, 4.0];
        lu_solve(&a, 3, &piv, &mut b);
        for (x, e) in b.iter().zip([1.0, 2.0, 3.0]) {
            assert!((x - e).abs() < 1e-14);
        }
    }

    /// Rows 1e-9 and 1e9 apart, each becomes [1, 2) in its largest entry, exactly.
    #[test]
    fn equilibrates_rows_by_powers_of_two() {
        let mut a = [3e-9, 1e-9, -5e9, 2e9];
        let mut scale = [0.0; 2];
        equilibrate_rows(&mut a, 2, &mut scale);
        assert!((1.0..2.0).contains(&a[0].abs()) && (1.0..2.0).contains(&a[2].abs()));
        assert_eq!(a[1] / a[0], 1e-9 / 3e-9);
        assert_eq!(scale[0].log2().fract(), 0.0);
        assert_eq!(reciprocal_power_of_two(0.0), 1.0);
        assert_eq!(reciprocal_power_of_two(0.25), 4.0);
        assert_eq!(reciprocal_power_of_two(0.3), 4.0);
    }

    /// The exponent-bit path equals libm's ldexp(1, −ilogb(x)) everywhere, across the whole
    /// range: subnormals, the smallest and largest normals, and values between.
    #[test]
    fn reciprocal_powers_of_two_match_libm() {
        let mut xs = std::vec![
            f64::MIN_POSITIVE,
            f64::MIN_POSITIVE * 2.0,
            f64::MIN_POSITIVE / 2.0,
            5e-324,
            f64::MAX,
            f64::MAX / 2.0,
            1.0,
            1.5,
            2.0,
            0.999_999_999_999_999_9,
        ];
        let mut x = 1e-310;
        while x < 1e308 {
            xs.push(x);
            x *= 1.37;
        }
        for x in xs {
            let expected = libm::ldexp(1.0, -libm::ilogb(x));
            assert_eq!(reciprocal_power_of_two(x), expected, "x = {x:e}");
        }
    }

    #[test]
    fn singular_and_non_finite_are_errors() {
        let mut a = [1.0, 2.0, 2.0, 4.0];
        let mut piv = [0; 2];
        assert!(matches!(
            lu_factor(&mut a, 2, &mut piv),
            Err(Singular::Pivot { column: 1, .. })
        ));
        let mut b = [1.0, f64::NAN, 0.0, 1.0];
        assert_eq!(lu_factor(&mut b, 2, &mut piv), Err(Singular::NonFinite));
    }
}

/// A sparse LU plan computed at compile time (see servo-model's `sparse.rs`): the permuted
/// matrix `C[a][b] = J[row_perm[a]][col_perm[b]]` has the filled pattern `row_ptr`/`cols`
/// (sorted per row), `diag[a]` is the position of `C[a][a]`, and the Jacobian entries land
/// at `dw_pos` / `dwdot_pos`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SparsePlan<'a> {
    /// Row of J for each row of C.
    pub row_perm: &'a [u16],
    /// Column of J for each column of C.
    pub col_perm: &'a [u16],
    /// Row starts (n + 1).
    pub row_ptr: &'a [u32],
    /// Column of each stored entry.
    pub cols: &'a [u16],
    /// Position of each diagonal entry.
    pub diag: &'a [u32],
    /// Position of each ∂F/∂w pattern entry.
    pub dw_pos: &'a [u32],
    /// Position of each ∂F/∂ẇ pattern entry.
    pub dwdot_pos: &'a [u32],
}

impl SparsePlan<'_> {
    /// Stored entries (the values array's length).
    pub fn nnz(&self) -> usize {
        self.cols.len()
    }
}

/// The storage of a [`SparsePlan`]: what the compiler's planner produces, what the tape
/// holds and what generated code writes out as constants.
#[cfg(feature = "std")]
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OwnedPlan {
    /// See [`SparsePlan::row_perm`].
    pub row_perm: alloc::vec::Vec<u16>,
    /// See [`SparsePlan::col_perm`].
    pub col_perm: alloc::vec::Vec<u16>,
    /// See [`SparsePlan::row_ptr`].
    pub row_ptr: alloc::vec::Vec<u32>,
    /// See [`SparsePlan::cols`].
    pub cols: alloc::vec::Vec<u16>,
    /// See [`SparsePlan::diag`].
    pub diag: alloc::vec::Vec<u32>,
    /// See [`SparsePlan::dw_pos`].
    pub dw_pos: alloc::vec::Vec<u32>,
    /// See [`SparsePlan::dwdot_pos`].
    pub dwdot_pos: alloc::vec::Vec<u32>,
}

#[cfg(feature = "std")]
impl OwnedPlan {
    /// The plan as the factorization reads it.
    pub fn as_plan(&self) -> SparsePlan<'_> {
        SparsePlan {
            row_perm: &self.row_perm,
            col_perm: &self.col_perm,
            row_ptr: &self.row_ptr,
            cols: &self.cols,
            diag: &self.diag,
            dw_pos: &self.dw_pos,
            dwdot_pos: &self.dwdot_pos,
        }
    }
}

/// Factor `vals` (the entries of C in the plan's layout) in place without pivoting: L below
/// the diagonal (unit diagonal implied), U above it and the reciprocal pivots on it (see
/// [`lu_factor`]). A pivot no larger than `1e-10` times its row's largest original entry (or
/// one whose reciprocal overflows) counts as singular, so the caller can fall back to dense
/// LU with partial pivoting (the safeguard of a static pivot order).
pub fn sparse_lu_factor(plan: &SparsePlan<'_>, vals: &mut [f64]) -> Result<(), Singular> {
    let n = plan.diag.len();
    for a in 0..n {
        let (lo, hi) = (plan.row_ptr[a] as usize, plan.row_ptr[a + 1] as usize);
        let row_max = vals[lo..hi].iter().fold(0.0f64, |m, x| m.max(x.abs()));
        if !row_max.is_finite() {
            return Err(Singular::NonFinite);
        }
        let d = plan.diag[a] as usize;
        // Eliminate the L part of row a with the earlier rows' U parts.
        for e in lo..d {
            let k = plan.cols[e] as usize;
            let l = vals[e] * vals[plan.diag[k] as usize];
            vals[e] = l;
            if l == 0.0 {
                continue;
            }
            // Merge row k's U part into row a (both sorted).
            let (klo, khi) = (plan.diag[k] as usize + 1, plan.row_ptr[k + 1] as usize);
            let mut p = e + 1;
            for q in klo..khi {
                let j = plan.cols[q];
                while plan.cols[p] < j {
                    p += 1;
                }
                vals[p] -= l * vals[q];
            }
        }
        let pivot = vals[d];
        let inverse = 1.0 / pivot;
        if pivot.abs() <= 1e-10 * row_max || pivot == 0.0 || !inverse.is_finite() {
            return Err(Singular::Pivot {
                column: plan.col_perm[a] as usize,
                magnitude: pivot.abs(),
            });
        }
        vals[d] = inverse;
    }
    Ok(())
}

/// Solve `J x = b` with the factors of [`sparse_lu_factor`]: `b` (in J's row order) is
/// overwritten with x (in J's column order); `work` needs n entries.
pub fn sparse_lu_solve(plan: &SparsePlan<'_>, vals: &[f64], b: &mut [f64], work: &mut [f64]) {
    let n = plan.diag.len();
    for a in 0..n {
        work[a] = b[plan.row_perm[a] as usize];
    }
    for a in 0..n {
        let (lo, d) = (plan.row_ptr[a] as usize, plan.diag[a] as usize);
        let mut s = work[a];
        for e in lo..d {
            s -= vals[e] * work[plan.cols[e] as usize];
        }
        work[a] = s;
    }
    for a in (0..n).rev() {
        let (d, hi) = (plan.diag[a] as usize, plan.row_ptr[a + 1] as usize);
        let mut s = work[a];
        for e in d + 1..hi {
            s -= vals[e] * work[plan.cols[e] as usize];
        }
        work[a] = s * vals[d];
    }
    for a in 0..n {
        b[plan.col_perm[a] as usize] = work[a];
    }
}
