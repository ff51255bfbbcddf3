//! Dynamic dummy pivoting (Mattsson & Söderlind 1993) for the index-1 forms by minimal
//! extension ([`DummyDerivatives`]): which differential unknowns the hidden constraints H fix,
//! picked where ∂H/∂(picked) is best conditioned at the current state, and picked again when
//! the current pick degrades.
//!
//! **The pick.** The rows of ∂F/∂w that are hidden constraints, restricted to the candidates,
//! form A (n_h × n_c), each row scaled to a largest entry of 1 (so a constraint's scale does
//! not count). Gaussian elimination with complete pivoting picks n_h columns; the smallest
//! pivot is the pick's quality (0 when A has lower rank: no pick makes the form regular).
//!
//! **When to switch.** After every step, the current pick's quality (its columns of A by the
//! same elimination) is compared with the best pick's; below [`SWITCH_RATIO`] of it, the best
//! pick replaces it. The gap between the two is the hysteresis that keeps a pick from
//! chattering where two are equally good (a pendulum at 45°).

use crate::dae::DummyDerivatives;

/// No slot (an unknown whose derivative comes from the discretization).
pub(crate) const NONE: usize = usize::MAX;

/// A pick is replaced when its quality falls below this fraction of the best pick's: with
/// the rope of a crane's load as the hidden constraint, at about 76° from the pick's best
/// angle.
pub const SWITCH_RATIO: f64 = 0.25;

/// The best pick at the Jacobian `dw` (dense row-major n×n): the candidates (unknown indices)
/// into `pick` (n_h), in the order the elimination picked them; returns its quality. `work`
/// holds at least n_h·n_c reals, `cols` at least n_c entries.
pub(crate) fn best_pick(
    dw: &[f64],
    n: usize,
    d: &DummyDerivatives<'_>,
    work: &mut [f64],
    cols: &mut [usize],
    pick: &mut [usize],
) -> f64 {
    let (nh, nc) = (d.hidden.len(), d.candidates.len());
    load(dw, n, d, d.candidates.iter().map(|c| *c as usize), nc, work);
    for (j, c) in cols.iter_mut().enumerate().take(nc) {
        *c = j;
    }
    let quality = eliminate(&mut work[..nh * nc], nh, nc, &mut cols[..nc]);
    for (p, c) in pick.iter_mut().zip(&cols[..nh]) {
        *p = d.candidates[*c] as usize;
    }
    quality
}

/// The quality of `pick` (candidate unknown indices, one per slot) at `dw`, by the
/// elimination of [`best_pick`] on its columns alone (rows scaled over all candidates, so the
/// two qualities compare).
pub(crate) fn pick_quality(
    dw: &[f64],
    n: usize,
    d: &DummyDerivatives<'_>,
    pick: &[usize],
    work: &mut [f64],
    cols: &mut [usize],
) -> f64 {
    let nh = d.hidden.len();
    // Row scales over every candidate, then the picked columns.
    let (scales, rest) = work.split_at_mut(nh);
    for (r, scale) in scales.iter_mut().enumerate() {
        let row = d.hidden[r] as usize * n;
        let max = d
            .candidates
            .iter()
            .fold(0.0f64, |m, c| m.max(dw[row + *c as usize].abs()));
        *scale = if max > 0.0 && max.is_finite() {
            1.0 / max
        } else {
            0.0
        };
    }
    for r in 0..nh {
        let row = d.hidden[r] as usize * n;
        for (j, c) in pick.iter().enumerate() {
            rest[r * nh + j] = dw[row + c] * scales[r];
        }
    }
    for (j, c) in cols.iter_mut().enumerate().take(nh) {
        *c = j;
    }
    eliminate(&mut rest[..nh * nh], nh, nh, &mut cols[..nh])
}

/// Make `current` (slot → candidate) the set `best`: a candidate in both keeps its slot, the
/// others take the freed slots. Returns whether the set changed.
pub(crate) fn reassign(current: &mut [usize], best: &[usize]) -> bool {
    let mut changed = false;
    for c in current.iter_mut() {
        if !best.contains(c) {
            *c = NONE;
            changed = true;
        }
    }
    for b in best {
        if !current.contains(b)
            && let Some(free) = current.iter().position(|c| *c == NONE)
        {
            current[free] = *b;
        }
    }
    changed
}

/// Rows `hidden` of `dw` at the columns `columns` (nc of them) into `work` (row-major), each
/// row scaled to a largest entry of 1.
fn load(
    dw: &[f64],
    n: usize,
    d: &DummyDerivatives<'_>,
    columns: impl Iterator<Item = usize> + Clone,
    nc: usize,
    work: &mut [f64],
) {
    for (r, h) in d.hidden.iter().enumerate() {
        let row = *h as usize * n;
        let out = &mut work[r * nc..(r + 1) * nc];
        for (o, c) in out.iter_mut().zip(columns.clone()) {
            *o = dw[row + c];
        }
        let max = out.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if max > 0.0 && max.is_finite() {
            out.iter_mut().for_each(|v| *v /= max);
        }
    }
}

/// Gaussian elimination with complete pivoting on the rows × cols matrix `a` (rows ≤ cols),
/// permuting `cols` so that its first `rows` entries are the pivot columns; returns the
/// smallest pivot's magnitude (0 if some step finds none, NaN-safe: a NaN entry is never a
/// pivot).
fn eliminate(a: &mut [f64], rows: usize, ncols: usize, cols: &mut [usize]) -> f64 {
    let mut smallest = f64::INFINITY;
    // Row order and the columns' positions in `a` follow the permutations.
    for k in 0..rows {
        let (mut pr, mut pc, mut best) = (k, k, 0.0f64);
        for r in k..rows {
            for c in k..ncols {
                let v = a[r * ncols + c].abs();
                if v > best {
                    (pr, pc, best) = (r, c, v);
                }
            }
        }
        if best == 0.0 {
            return 0.0;
        }
        smallest = smallest.min(best);
        if pr != k {
            for c in 0..ncols {
                a.swap(k * ncols + c, pr * ncols + c);
            }
        }
        if pc != k {
            for r in 0..rows {
                a.swap(r * ncols + k, r * ncols + pc);
            }
            cols.swap(k, pc);
        }
        let pivot = a[k * ncols + k];
        for r in k + 1..rows {
            let l = a[r * ncols + k] / pivot;
            if l != 0.0 {
                for c in k..ncols {
                    a[r * ncols + c] -= l * a[k * ncols + c];
                }
            }
        }
    }
    if rows == 0 { 1.0 } else { smallest }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pendulum's rope x² + y² = l² as the one hidden constraint over the candidates
    /// (x, y): its gradient row (2x, 2y) scaled to (x, y)/max(|x|, |y|). Hanging nearly
    /// vertical (x = 0.1, y = −1) the pick is y with quality 1 and x has quality 0.1.
    #[test]
    fn picks_the_coordinate_the_constraint_fixes_best() {
        let n = 3;
        // Unknowns (x, y, λ); row 0 is the hidden constraint.
        let dw = [0.2, -2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let d = DummyDerivatives {
            candidates: &[0, 1],
            hidden: &[0],
            slots: &[2],
            initial: &[],
        };
        let (mut work, mut cols, mut pick) = ([0.0; 8], [0; 4], [NONE; 1]);
        let q = best_pick(&dw, n, &d, &mut work, &mut cols, &mut pick);
        assert_eq!((pick[0], q), (1, 1.0));
        let qx = pick_quality(&dw, n, &d, &[0], &mut work, &mut cols);
        assert!((qx - 0.1).abs() < 1e-15, "{qx}");
    }

    /// Two hidden constraints over three candidates, rank 1 in the first two: the pick must
    /// take the third.
    #[test]
    fn complete_pivoting_avoids_a_dependent_pair() {
        let n = 3;
        let dw = [1.0, 1.0, 0.0, 2.0, 2.0, 1.0, 0.0, 0.0, 0.0];
        let d = DummyDerivatives {
            candidates: &[0, 1, 2],
            hidden: &[0, 1],
            slots: &[],
            initial: &[],
        };
        let (mut work, mut cols, mut pick) = ([0.0; 9], [0; 3], [NONE; 2]);
        let q = best_pick(&dw, n, &d, &mut work, &mut cols, &mut pick);
        assert!(q > 0.4, "{q}");
        assert!(pick.contains(&2), "{pick:?}");
        let q01 = pick_quality(&dw, n, &d, &[0, 1], &mut work, &mut cols);
        assert!(q01 < 1e-15, "{q01}");
    }

    #[test]
    fn reassign_keeps_the_slots_of_candidates_kept() {
        let mut current = [4, 7, 9];
        assert!(reassign(&mut current, &[9, 5, 4]));
        assert_eq!(current, [4, 5, 9]);
        assert!(!reassign(&mut current, &[5, 9, 4]));
    }
}
