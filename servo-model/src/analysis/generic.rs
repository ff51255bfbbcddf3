//! Generic-point decisions: the rank of a symbolic matrix read at a pseudo-random point
//! (a lower bound of the generic rank, equal to it unless the point is special), and the
//! numeric rank by singular values.

use std::collections::HashMap;

use nalgebra::DMatrix;
use servo_cas::{Cas, ExprId, Matrix, Symbol};

/// Every free symbol of `exprs` at a pseudo-random value in [0.3, 1.7], the same for the
/// same `seed`: a generic point (away from 0, where divisions and square roots of
/// coordinates are singular) for rank decisions that hold almost everywhere.
pub(crate) fn sample_point<'a>(
    cas: &Cas,
    exprs: impl IntoIterator<Item = &'a ExprId>,
    seed: u64,
) -> HashMap<Symbol, f64> {
    let mut symbols: Vec<Symbol> = exprs
        .into_iter()
        .flat_map(|e| cas.free_symbols(*e))
        .collect();
    symbols.sort();
    symbols.dedup();
    let mut state = seed;
    let mut env = HashMap::new();
    for s in symbols {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        env.insert(s, 0.3 + 1.4 * ((state >> 11) as f64 / (1u64 << 53) as f64));
    }
    env
}

/// The rank of `j` at a pseudo-random point (all free symbols in [0.3, 1.7], fixed seed), or
/// `None` if it cannot be evaluated there. A rank found this way is a lower bound of the
/// generic rank, and equals it unless the point is special (probability zero).
pub(super) fn sampled_rank(cas: &Cas, j: &Matrix) -> Option<usize> {
    let env = sample_point(cas, j.entries(), 0x9e37_79b9_7f4a_7c15);
    let rows: Vec<Vec<f64>> = (0..j.rows())
        .map(|r| {
            (0..j.cols())
                .map(|c| cas.eval(j.get(r, c), &env).unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    match numeric_rank(&rows) {
        usize::MAX => None,
        r => Some(r),
    }
}

/// Rank by singular values; `usize::MAX` (no comparison) when an entry is not finite.
pub(super) fn numeric_rank(rows: &[Vec<f64>]) -> usize {
    if rows.is_empty() || rows[0].is_empty() {
        return 0;
    }
    if rows.iter().flatten().any(|v| !v.is_finite()) {
        return usize::MAX;
    }
    let m = DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j]);
    let sv = m.singular_values();
    let max = sv.iter().fold(0.0f64, |a, v| a.max(*v));
    sv.iter()
        .filter(|v| **v > 1e-10 * max.max(1e-300) && **v > 1e-14)
        .count()
}
