//! The index of each unknown of a compiled form, by Pryce's signature method (Σ-method; J. D.
//! Pryce, BIT 41, 2001) on the Jacobian patterns.
//!
//! The signature matrix of `F(t, w, ẇ, k) = 0` has `σ_rj = 1` where ẇ_j appears in row r,
//! `0` where only w_j does, and `−∞` elsewhere. A transversal maximizing Σσ gives the
//! smallest offsets `c_r, d_j ≥ 0` with `d_j − c_r ≥ σ_rj`, equality on the transversal:
//! equation r is differentiated c_r times and unknown j then appears to order d_j. Unknown j
//! has the index `max(1, max_r c_r − d_j + 1)` (Hairer & Wanner VII.1: 1 for the states and
//! the algebraic unknowns F fixes directly, 2 for the velocities of an index-3 form, 3 for its
//! inputs). The integrators weight Newton updates by `Δt^(index − 1)`, because an error ε in
//! the positions reappears as ε/Δt^(index − 1) in an index-k unknown (Hairer & Wanner VII.3,
//! VII.8).

/// The cost of a forbidden entry of the assignment problem: above any transversal of
/// allowed entries (n ≤ 2¹⁶ unknowns, costs 0 or 1), and small enough that the potentials,
/// sums of at most n such costs, stay far from overflow.
const FORBIDDEN: i64 = 1 << 40;

/// The index of each of the `n` unknowns, from the (row, column) patterns of ∂F/∂w and ∂F/∂ẇ;
/// `None` when F is structurally singular (no transversal), and then no unknown can be
/// weighted by its index.
pub(crate) fn unknown_indices(
    n: usize,
    dw: &[(u16, u16)],
    dwdot: &[(u16, u16)],
) -> Option<Vec<u8>> {
    if n == 0 {
        return Some(Vec::new());
    }
    // σ as i64, FORBIDDEN for −∞.
    let mut sigma = vec![i64::MIN; n * n];
    for &(r, c) in dw {
        let e = &mut sigma[r as usize * n + c as usize];
        *e = (*e).max(0);
    }
    for &(r, c) in dwdot {
        sigma[r as usize * n + c as usize] = 1;
    }
    let transversal = max_transversal(n, &sigma)?;
    let (c, d) = offsets(n, &sigma, &transversal)?;
    let c_max = c.iter().copied().max().unwrap_or(0);
    d.iter()
        .map(|&dj| u8::try_from((c_max - dj + 1).max(1)).ok())
        .collect()
}

/// A transversal (row r ↦ column `t[r]`) of finite entries maximizing Σ σ, by the Hungarian
/// method (shortest augmenting paths with potentials) on the costs `1 − σ`; `None` if every
/// transversal meets a forbidden entry.
fn max_transversal(n: usize, sigma: &[i64]) -> Option<Vec<usize>> {
    let cost = |r: usize, c: usize| -> i64 {
        let s = sigma[r * n + c];
        if s == i64::MIN { FORBIDDEN } else { 1 - s }
    };
    // 1-based rows and columns, 0 the virtual start (the classical formulation).
    let (mut u, mut v) = (vec![0i64; n + 1], vec![0i64; n + 1]);
    let mut row_of = vec![0usize; n + 1];
    let mut way = vec![0usize; n + 1];
    for r in 1..=n {
        row_of[0] = r;
        let mut col = 0usize;
        let mut min_to = vec![i64::MAX; n + 1];
        let mut used = vec![false; n + 1];
        loop {
            used[col] = true;
            let row = row_of[col];
            let (mut delta, mut next) = (i64::MAX, 0usize);
            for j in 1..=n {
                if used[j] {
                    continue;
                }
                let reduced = cost(row - 1, j - 1) - u[row] - v[j];
                if reduced < min_to[j] {
                    min_to[j] = reduced;
                    way[j] = col;
                }
                if min_to[j] < delta {
                    delta = min_to[j];
                    next = j;
                }
            }
            for j in 0..=n {
                if used[j] {
                    u[row_of[j]] += delta;
                    v[j] -= delta;
                } else {
                    min_to[j] -= delta;
                }
            }
            col = next;
            if row_of[col] == 0 {
                break;
            }
        }
        loop {
            let previous = way[col];
            row_of[col] = row_of[previous];
            col = previous;
            if col == 0 {
                break;
            }
        }
    }
    let mut transversal = vec![0usize; n];
    for j in 1..=n {
        transversal[row_of[j] - 1] = j - 1;
    }
    transversal
        .iter()
        .enumerate()
        .all(|(r, &c)| sigma[r * n + c] != i64::MIN)
        .then_some(transversal)
}

/// The smallest offsets for a maximal transversal, by Pryce's fixed-point iteration
/// (`d_j = max_r σ_rj + c_r`, `c_r = d_{t(r)} − σ_{r,t(r)}`, from c = 0); `None` if it does
/// not settle within its bound (it settles for a maximal transversal).
fn offsets(n: usize, sigma: &[i64], transversal: &[usize]) -> Option<(Vec<i64>, Vec<i64>)> {
    let mut c = vec![0i64; n];
    let mut d = vec![0i64; n];
    for _ in 0..=n + 1 {
        for (j, dj) in d.iter_mut().enumerate() {
            *dj = (0..n)
                .filter(|&r| sigma[r * n + j] != i64::MIN)
                .map(|r| sigma[r * n + j] + c[r])
                .max()
                .unwrap_or(0);
        }
        let next: Vec<i64> = (0..n)
            .map(|r| d[transversal[r]] - sigma[r * n + transversal[r]])
            .collect();
        if next == c {
            return Some((c, d));
        }
        c = next;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hessenberg index 3, by hand: x' = v, m v' = u + g(x) λ … written as the crane's
    /// substituted form without the rope: unknowns (x, v, u), rows `ẋ − v`, `m v̇ − u`,
    /// `x − z(t)`. The position row is differentiated twice (c = 2), the kinematics once,
    /// the motion row not at all: x has index 1, v index 2, u index 3.
    #[test]
    fn hessenberg_index_three() {
        let dw = [(0, 1), (1, 2), (2, 0)];
        let dwdot = [(0, 0), (1, 1)];
        assert_eq!(unknown_indices(3, &dw, &dwdot), Some(vec![1, 2, 3]));
    }

    /// An ODE and a semi-explicit index-1 system: every unknown has index 1.
    #[test]
    fn index_one() {
        // x' = −x.
        assert_eq!(unknown_indices(1, &[(0, 0)], &[(0, 0)]), Some(vec![1]));
        // x' = z, 0 = z + x.
        let dw = [(0, 1), (1, 0), (1, 1)];
        assert_eq!(unknown_indices(2, &dw, &[(0, 0)]), Some(vec![1, 1]));
    }

    /// The pendulum in index-3 form (x, y, u, v, λ): rows x' − u, y' − v, u' + λx,
    /// v' + λy + g, x² + y² − 1. Positions index 1, velocities 2, λ 3.
    #[test]
    fn pendulum() {
        let (x, y, u, v, l) = (0u16, 1, 2, 3, 4);
        let dw = [
            (0, u),
            (1, v),
            (2, l),
            (2, x),
            (3, l),
            (3, y),
            (4, x),
            (4, y),
        ];
        let dwdot = [(0, x), (1, y), (2, u), (3, v)];
        assert_eq!(unknown_indices(5, &dw, &dwdot), Some(vec![1, 1, 2, 2, 3]));
    }

    /// A maximal transversal must prefer the derivative entries: in rows `ẋ + y`, `x + ẏ`
    /// the diagonal (two derivatives) beats the anti-diagonal (none), so both are index 1.
    #[test]
    fn prefers_derivatives() {
        let dw = [(0, 1), (1, 0)];
        let dwdot = [(0, 0), (1, 1)];
        assert_eq!(unknown_indices(2, &dw, &dwdot), Some(vec![1, 1]));
    }

    #[test]
    fn structurally_singular() {
        // Two rows that both read only x.
        assert_eq!(unknown_indices(2, &[(0, 0), (1, 0)], &[]), None);
        // An unknown no row reads (a dummy slot of the extended form), in a larger system.
        let dw = [(0, 0), (1, 1), (2, 0), (2, 1), (3, 2)];
        assert_eq!(unknown_indices(4, &dw, &[(0, 0)]), None);
    }
}
