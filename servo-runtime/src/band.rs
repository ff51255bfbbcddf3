//! Banded LU with partial pivoting, for the block-bidiagonal systems of a boundary value
//! problem in time (one block row per step): the cost is linear in the number of rows, about
//! rows · kl · (kl + ku) flops, and the storage rows · (2 kl + ku + 1).

// Band code indexes rows and columns together.
#![allow(clippy::needless_range_loop)]

extern crate alloc;

use alloc::vec;
use alloc::vec::Vec;

use crate::linalg::Singular;

/// A square matrix with `kl` sub- and `ku` superdiagonals, stored by rows with room for the
/// fill that row interchanges bring (kl more superdiagonals), factored in place.
#[derive(Debug, Clone)]
pub struct BandMatrix {
    rows: usize,
    kl: usize,
    ku: usize,
    width: usize,
    data: Vec<f64>,
    pivots: Vec<usize>,
}

impl BandMatrix {
    /// A zero matrix of `rows` rows with the given bandwidths.
    pub fn zeros(rows: usize, kl: usize, ku: usize) -> BandMatrix {
        let width = 2 * kl + ku + 1;
        BandMatrix {
            rows,
            kl,
            ku,
            width,
            data: vec![0.0; rows * width],
            pivots: vec![0; rows],
        }
    }

    /// The number of rows (and columns).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Set every entry to zero (to assemble again).
    pub fn clear(&mut self) {
        self.data.fill(0.0);
    }

    fn at(&self, r: usize, c: usize) -> usize {
        r * self.width + (c + self.kl - r)
    }

    /// Whether (r, c) is inside the band as assembled (−kl ≤ c − r ≤ ku).
    pub fn in_band(&self, r: usize, c: usize) -> bool {
        r < self.rows && c < self.rows && c + self.kl >= r && c <= r + self.ku
    }

    /// Add `v` to entry (r, c), which must be inside the band ([`Self::in_band`]).
    pub fn add(&mut self, r: usize, c: usize, v: f64) {
        debug_assert!(self.in_band(r, c), "({r}, {c}) outside the band");
        let i = self.at(r, c);
        self.data[i] += v;
    }

    /// Factor in place (LINPACK's banded LU: each multiplier stays where it was computed,
    /// the interchanges are replayed on the right-hand side). A pivot that is zero or below
    /// `n ε` times its column's largest entry counts as singular.
    pub fn factor(&mut self) -> Result<(), Singular> {
        let (n, kl, ku) = (self.rows, self.kl, self.ku);
        let scale = self
            .data
            .iter()
            .fold(0.0f64, |m, v| if v.abs() > m { v.abs() } else { m });
        if !scale.is_finite() {
            return Err(Singular::NonFinite);
        }
        for j in 0..n {
            let last_row = (j + kl).min(n - 1);
            let last_col = (j + kl + ku).min(n - 1);
            let mut p = j;
            let mut best = self.data[self.at(j, j)].abs();
            for i in j + 1..=last_row {
                let v = self.data[self.at(i, j)].abs();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            // NaN-safe: a NaN pivot is no pivot.
            if best.is_nan() || best <= (n as f64) * f64::EPSILON * scale {
                return Err(Singular::Pivot {
                    column: j,
                    magnitude: best,
                });
            }
            self.pivots[j] = p;
            if p != j {
                for c in j..=last_col {
                    let (a, b) = (self.at(j, c), self.at(p, c));
                    self.data.swap(a, b);
                }
            }
            let pivot = self.data[self.at(j, j)];
            for i in j + 1..=last_row {
                let ij = self.at(i, j);
                let l = self.data[ij] / pivot;
                self.data[ij] = l;
                if l != 0.0 {
                    for c in j + 1..=last_col {
                        let (ic, jc) = (self.at(i, c), self.at(j, c));
                        self.data[ic] -= l * self.data[jc];
                    }
                }
            }
        }
        Ok(())
    }

    /// Solve `A x = b` in place with the factors of [`Self::factor`].
    pub fn solve(&self, b: &mut [f64]) {
        let (n, kl, ku) = (self.rows, self.kl, self.ku);
        for j in 0..n {
            let p = self.pivots[j];
            if p != j {
                b.swap(j, p);
            }
            let bj = b[j];
            if bj != 0.0 {
                for i in j + 1..=(j + kl).min(n - 1) {
                    b[i] -= self.data[self.at(i, j)] * bj;
                }
            }
        }
        for j in (0..n).rev() {
            let mut s = b[j];
            for c in j + 1..=(j + kl + ku).min(n - 1) {
                s -= self.data[self.at(j, c)] * b[c];
            }
            b[j] = s / self.data[self.at(j, j)];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{lu_factor, lu_solve};

    /// A banded matrix that needs row interchanges (small diagonal), solved against the dense
    /// LU of the same matrix.
    #[test]
    fn it_solves_as_the_dense_lu_does() {
        let (n, kl, ku) = (23, 3, 2);
        let mut band = BandMatrix::zeros(n, kl, ku);
        let mut dense = vec![0.0; n * n];
        let mut seed = 7u64;
        for r in 0..n {
            for c in r.saturating_sub(kl)..=(r + ku).min(n - 1) {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let mut v = ((seed >> 33) % 1000) as f64 / 500.0 - 1.0;
                if r == c {
                    v *= 1e-3;
                }
                band.add(r, c, v);
                dense[r * n + c] = v;
            }
        }
        let b: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let mut x = b.clone();
        band.factor().unwrap();
        band.solve(&mut x);
        let mut y = b.clone();
        let mut piv = vec![0; n];
        lu_factor(&mut dense, n, &mut piv).unwrap();
        lu_solve(&dense, n, &piv, &mut y);
        for (a, e) in x.iter().zip(&y) {
            assert!((a - e).abs() < 1e-9 * (1.0 + e.abs()), "{a} against {e}");
        }
    }

    #[test]
    fn a_singular_band_is_refused() {
        let mut band = BandMatrix::zeros(4, 1, 1);
        band.add(0, 0, 1.0);
        band.add(1, 1, 1.0);
        band.add(3, 3, 1.0);
        assert!(matches!(
            band.factor(),
            Err(Singular::Pivot { column: 2, .. })
        ));
    }
}
