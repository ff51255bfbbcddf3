//! The compile-time plan of a sparse Newton solve: from the structure of
//! `J = ∂F/∂w + (α/Δt) ∂F/∂ẇ`, a row permutation that puts structural non-zeros on the
//! diagonal (a maximum matching: DAE Newton matrices have zero diagonal entries, e.g. the
//! servo-constraint rows in the input columns), a fill-reducing symmetric ordering (minimum
//! degree on the symmetrized pattern), and the filled pattern of the LU factors without
//! pivoting. The runtime factors along this plan and falls back to dense LU with partial
//! pivoting when a pivot is numerically too small (the safeguard).

use std::collections::BTreeSet;

use servo_runtime::OwnedPlan;

/// The plan is the runtime's [`OwnedPlan`] (indices of the permuted matrix C, where
/// `C[a][b] = J[row_perm[a]][col_perm[b]]`): what the tape holds and what generated code
/// writes out as constants.
/// Below this dimension the Newton matrix is factored densely (with partial pivoting): the
/// dense LU is cheap there, and its pivoting is the more robust choice for the small,
/// ill-conditioned high-index forms of the seed.
pub const SPARSE_FROM: usize = 16;

/// The plan the generated code and the tape use: [`plan`] from [`SPARSE_FROM`] unknowns on.
pub fn plan_for(n: usize, dw: &[(u16, u16)], dwdot: &[(u16, u16)]) -> Option<OwnedPlan> {
    if n < SPARSE_FROM {
        None
    } else {
        plan(n, dw, dwdot)
    }
}

/// The plan, or `None` when the pattern is structurally singular (no perfect matching).
pub fn plan(n: usize, dw: &[(u16, u16)], dwdot: &[(u16, u16)]) -> Option<OwnedPlan> {
    let mut rows: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); n];
    for &(r, c) in dw.iter().chain(dwdot) {
        rows[r as usize].insert(c as usize);
    }
    // Maximum matching (augmenting paths): row_of[c] = the row matched to column c.
    let mut row_of: Vec<Option<usize>> = vec![None; n];
    for r in 0..n {
        let mut seen = vec![false; n];
        if !augment(r, &rows, &mut row_of, &mut seen) {
            return None;
        }
    }
    // B[i] = row matched to column i: its diagonal is structurally non-zero.
    let b_rows: Vec<BTreeSet<usize>> = (0..n)
        .map(|i| rows[row_of[i].expect("perfect matching")].clone())
        .collect();
    // Minimum degree on the symmetrized pattern of B.
    let mut adj: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); n];
    for (i, r) in b_rows.iter().enumerate() {
        for &j in r {
            if i != j {
                adj[i].insert(j);
                adj[j].insert(i);
            }
        }
    }
    let mut order = Vec::with_capacity(n);
    let mut alive = vec![true; n];
    for _ in 0..n {
        let v = (0..n)
            .filter(|v| alive[*v])
            .min_by_key(|v| (adj[*v].len(), *v))?;
        let nb: Vec<usize> = adj[v].iter().copied().collect();
        for &a in &nb {
            adj[a].remove(&v);
            for &b in &nb {
                if a != b {
                    adj[a].insert(b);
                }
            }
        }
        adj[v].clear();
        alive[v] = false;
        order.push(v);
    }
    let mut pos = vec![0usize; n];
    for (p, &v) in order.iter().enumerate() {
        pos[v] = p;
    }
    // C = B permuted symmetrically by `order`; symbolic LU without pivoting, row by row.
    let c_rows: Vec<BTreeSet<usize>> = order
        .iter()
        .map(|&v| b_rows[v].iter().map(|&j| pos[j]).collect())
        .collect();
    let mut filled: Vec<Vec<usize>> = Vec::with_capacity(n);
    for (a, row) in c_rows.iter().enumerate() {
        let mut set: BTreeSet<usize> = row.clone();
        set.insert(a);
        let mut k = 0;
        while let Some(&kk) = set.range(k..a).next() {
            // Row a gains the U part of row kk.
            let upper: Vec<usize> = filled[kk].iter().copied().filter(|j| *j > kk).collect();
            set.extend(upper);
            k = kk + 1;
        }
        filled.push(set.into_iter().collect());
    }
    let mut row_ptr = vec![0u32];
    let mut cols = Vec::new();
    let mut diag = Vec::with_capacity(n);
    for (a, r) in filled.iter().enumerate() {
        for &j in r {
            if j == a {
                diag.push(cols.len() as u32);
            }
            cols.push(j as u16);
        }
        row_ptr.push(cols.len() as u32);
    }
    let row_perm: Vec<u16> = order
        .iter()
        .map(|&v| row_of[v].expect("matched") as u16)
        .collect();
    let col_perm: Vec<u16> = order.iter().map(|&v| v as u16).collect();
    // Where each original entry (r, c) lands: row a with row_perm[a] = r, column pos[c].
    let mut row_pos = vec![0usize; n];
    for (a, &r) in row_perm.iter().enumerate() {
        row_pos[r as usize] = a;
    }
    let place = |&(r, c): &(u16, u16)| -> u32 {
        let a = row_pos[r as usize];
        let b = pos[c as usize];
        let (lo, hi) = (row_ptr[a] as usize, row_ptr[a + 1] as usize);
        let at = cols[lo..hi]
            .binary_search(&(b as u16))
            .expect("entry in the filled pattern");
        (lo + at) as u32
    };
    Some(OwnedPlan {
        dw_pos: dw.iter().map(place).collect(),
        dwdot_pos: dwdot.iter().map(place).collect(),
        row_perm,
        col_perm,
        row_ptr,
        cols,
        diag,
    })
}

fn augment(
    r: usize,
    rows: &[BTreeSet<usize>],
    row_of: &mut [Option<usize>],
    seen: &mut [bool],
) -> bool {
    for &c in &rows[r] {
        if seen[c] {
            continue;
        }
        seen[c] = true;
        if row_of[c].is_none_or(|r2| augment(r2, rows, row_of, seen)) {
            row_of[c] = Some(r);
            return true;
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The chain f = 2 original Newton matrix pattern (Eq. 4.76): the output row has no entry
    /// in the input's column, so the identity order has a zero diagonal; the plan must still
    /// give a structurally non-zero diagonal, and its fill must stay small.
    #[test]
    fn plans_a_dae_newton_matrix() {
        let dw = [
            (0, 2),
            (1, 3),
            (2, 0),
            (2, 1),
            (3, 0),
            (3, 1),
            (3, 4),
            (4, 0),
        ];
        let dwdot = [(0, 0), (1, 1), (2, 2), (3, 3)];
        let p = plan(5, &dw, &dwdot).expect("a plan");
        for a in 0..5 {
            assert_eq!(p.cols[p.diag[a] as usize] as usize, a);
        }
        // Every original entry lands where its row and column were permuted.
        for (e, &(r, c)) in dw.iter().enumerate() {
            let at = p.dw_pos[e] as usize;
            let a = p.row_ptr.iter().rposition(|s| (*s as usize) <= at).unwrap();
            assert_eq!(p.row_perm[a], r);
            assert_eq!(p.col_perm[p.cols[at] as usize], c);
        }
        assert!(p.cols.len() <= 25);
    }

    #[test]
    fn structurally_singular_patterns_have_no_plan() {
        // Two rows reaching only column 0.
        assert!(plan(2, &[(0, 0), (1, 0)], &[]).is_none());
    }
}
