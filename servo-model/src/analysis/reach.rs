//! Whether the inputs reach every output through the equations of motion, decided on the
//! structure alone, before any differentiation: an output no input reaches has no relative
//! degree and no index, and differentiating it in search of the input only swells (a
//! two-link arm with `generalized_forces { a = 0 }` spent the whole work budget on it).
//!
//! The structure over-approximates what can influence what, so an output reported here is
//! certainly unreached:
//! - the accelerations of a block of coordinates coupled by M (its connected components,
//!   merged with every coordinate of the geometric constraints, whose multipliers couple
//!   them) depend on everything its rows of M, of the forces and of B involve;
//! - a state's derivative depends on what its right side involves;
//! - an output depends on the coordinates and states it involves.

use std::collections::{HashMap, HashSet};

use servo_cas::{ExprId, Symbol};

use crate::model::Model;

/// The index of the first output that no input reaches, if there is one.
pub(crate) fn unreached_output(model: &Model) -> Option<usize> {
    let cas = model.cas();
    let q = model.coordinates();
    let v = model.velocities();
    let w = model.states();
    let n = q.len();
    // Nodes: coordinates 0..n (position and velocity together), then states.
    let mut node_of: HashMap<Symbol, usize> = HashMap::new();
    for (i, (qi, vi)) in q.iter().zip(v).enumerate() {
        node_of.insert(*qi, i);
        node_of.insert(*vi, i);
    }
    for (k, wk) in w.iter().enumerate() {
        node_of.insert(*wk, n + k);
    }
    let inputs: HashSet<Symbol> = model.inputs().iter().copied().collect();
    let nodes_in = |e: ExprId| -> (Vec<usize>, bool) {
        let symbols = cas.free_symbols(e);
        let nodes = symbols
            .iter()
            .filter_map(|s| node_of.get(s).copied())
            .collect();
        (nodes, symbols.iter().any(|s| inputs.contains(s)))
    };
    // The coordinate blocks: M's connected components, with the constrained coordinates
    // merged into one.
    let mut block: Vec<usize> = (0..n).collect();
    fn root(block: &mut [usize], i: usize) -> usize {
        let mut r = i;
        while block[r] != r {
            r = block[r];
        }
        block[i] = r;
        r
    }
    fn join(block: &mut [usize], a: usize, b: usize) {
        let (ra, rb) = (root(block, a), root(block, b));
        block[ra] = rb;
    }
    // A valid model's M is n×n and its B n×m.
    let m = model.mass_matrix();
    for i in 0..n {
        for j in 0..n {
            if i != j && !cas.is_zero_literal(m.get(i, j)) {
                join(&mut block, i, j);
            }
        }
    }
    let constrained: Vec<usize> = model
        .constraints()
        .iter()
        .flat_map(|c| nodes_in(*c).0)
        .filter(|&i| i < n)
        .collect();
    for pair in constrained.windows(2) {
        join(&mut block, pair[0], pair[1]);
    }
    let blocks: Vec<usize> = (0..n).map(|i| root(&mut block, i)).collect();
    // Influences: source node → the nodes it moves, and the nodes the inputs move directly.
    let total = n + w.len();
    let mut moves: Vec<HashSet<usize>> = vec![HashSet::new(); total];
    let mut driven: HashSet<usize> = HashSet::new();
    let b = model.input_matrix();
    for i in 0..n {
        let mut row: Vec<ExprId> = (0..n).map(|j| m.get(i, j)).collect();
        if let Some(f) = model.forces().get(i) {
            row.push(*f);
        }
        let mut input = (0..b.cols()).any(|k| !cas.is_zero_literal(b.get(i, k)));
        let targets: Vec<usize> = (0..n).filter(|&j| blocks[j] == blocks[i]).collect();
        for e in row {
            let (sources, has_input) = nodes_in(e);
            input |= has_input;
            for s in sources {
                moves[s].extend(targets.iter().copied());
            }
        }
        if input {
            driven.extend(targets.iter().copied());
        }
    }
    for (k, f) in model.dynamics().iter().enumerate() {
        let (sources, has_input) = nodes_in(*f);
        for s in sources {
            moves[s].insert(n + k);
        }
        if has_input {
            driven.insert(n + k);
        }
    }
    // Everything the inputs reach.
    let mut reached = driven.clone();
    let mut stack: Vec<usize> = driven.into_iter().collect();
    while let Some(x) = stack.pop() {
        for &y in &moves[x] {
            if reached.insert(y) {
                stack.push(y);
            }
        }
    }
    model
        .outputs()
        .iter()
        .position(|o| !nodes_in(o.expr).0.iter().any(|x| reached.contains(x)))
}
