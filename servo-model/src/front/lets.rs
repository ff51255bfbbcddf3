//! `let` names: lowered once, on first use (or at the end, so an unused one is checked too),
//! with cycles reported along the path that closes them.

use std::collections::HashMap;

use servo_cas::ExprId;

use super::ast::Binding;
use super::lower::Lowerer;

/// One `let` declaration and how far its lowering got.
pub(super) struct LetSlot<'a> {
    pub(super) binding: &'a Binding,
    pub(super) state: LetState,
}

#[derive(Clone, Copy)]
pub(super) enum LetState {
    Pending,
    Lowering,
    Done(ExprId),
    Failed,
}

impl<'a> Lowerer<'a> {
    /// Register a `let` whose name was declared.
    pub(super) fn add_let(&mut self, binding: &'a Binding) {
        self.lets.push(LetSlot {
            binding,
            state: LetState::Pending,
        });
    }

    /// The value of `let` number `i`, lowering it on first use.
    pub(super) fn let_value(&mut self, i: usize) -> Option<ExprId> {
        match self.lets[i].state {
            LetState::Done(v) => Some(v),
            LetState::Failed => None,
            LetState::Lowering => {
                self.report_cycle(i);
                None
            }
            LetState::Pending => {
                self.lets[i].state = LetState::Lowering;
                self.let_stack.push(i);
                let b = self.lets[i].binding;
                let saved = std::mem::take(&mut self.uses);
                let v = self.expr(&b.value, &HashMap::new());
                self.uses = saved;
                self.let_stack.pop();
                // A cycle may have marked it failed meanwhile.
                if matches!(self.lets[i].state, LetState::Failed) {
                    return None;
                }
                self.lets[i].state = match v {
                    Some(v) => LetState::Done(v),
                    None => LetState::Failed,
                };
                v
            }
        }
    }

    /// `let` number `i` was reached while it was being lowered: a cycle through the `let`s
    /// on the stack since it, each marked failed.
    fn report_cycle(&mut self, i: usize) {
        let b = self.lets[i].binding;
        let start = self.let_stack.iter().position(|k| *k == i).unwrap_or(0);
        let mut names: Vec<String> = self.let_stack[start..]
            .iter()
            .map(|k| self.lets[*k].binding.name.to_string())
            .collect();
        names.push(b.name.to_string());
        if names.len() > 2 {
            let via: Vec<String> = names[1..names.len() - 1]
                .iter()
                .map(|n| format!("`{n}`"))
                .collect();
            let msg = format!(
                "`let {}` refers to itself through {} (a cycle of `let`s: {})",
                b.name,
                via.join(", "),
                names.join(" → ")
            );
            self.error(b.name.span(), msg);
            for k in self.let_stack[start..].iter().copied() {
                self.lets[k].state = LetState::Failed;
            }
            return;
        }
        self.error(
            b.name.span(),
            format!("`let {}` refers to itself (a cycle of `let`s)", b.name),
        );
        self.lets[i].state = LetState::Failed;
    }
}
