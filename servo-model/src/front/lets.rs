//! `let` names: lowered once, on first use (or at the end, so an unused one is checked too),
//! with cycles reported along the path that closes them. The lowering asks [`Lets`] where
//! each `let` stands and lowers its expression itself.

use servo_cas::ExprId;

use super::ast::Binding;
use super::context::Context;

/// How far the lowering of one `let` got.
#[derive(Clone, Copy)]
pub(super) enum LetState {
    Pending,
    Lowering,
    Done(ExprId),
    Failed,
}

/// One `let` declaration and its state.
struct LetSlot<'a> {
    binding: &'a Binding,
    state: LetState,
}

/// Every `let` of a model, and those being lowered (innermost last), for naming cycles.
#[derive(Default)]
pub(super) struct Lets<'a> {
    slots: Vec<LetSlot<'a>>,
    stack: Vec<usize>,
}

impl<'a> Lets<'a> {
    /// Register a `let` whose name was declared.
    pub(super) fn add(&mut self, binding: &'a Binding) {
        self.slots.push(LetSlot {
            binding,
            state: LetState::Pending,
        });
    }

    pub(super) fn len(&self) -> usize {
        self.slots.len()
    }

    pub(super) fn state(&self, i: usize) -> LetState {
        self.slots[i].state
    }

    /// `let` number `i` is being lowered now: its binding.
    pub(super) fn begin(&mut self, i: usize) -> &'a Binding {
        self.slots[i].state = LetState::Lowering;
        self.stack.push(i);
        self.slots[i].binding
    }

    /// The lowering of `let` number `i` ended with `value`: its value, unless a cycle
    /// through it failed it meanwhile.
    pub(super) fn end(&mut self, i: usize, value: Option<ExprId>) -> Option<ExprId> {
        self.stack.pop();
        if matches!(self.slots[i].state, LetState::Failed) {
            return None;
        }
        self.slots[i].state = match value {
            Some(v) => LetState::Done(v),
            None => LetState::Failed,
        };
        value
    }

    /// `let` number `i` was reached while it was being lowered: a cycle through the `let`s
    /// on the stack since it, each marked failed.
    pub(super) fn report_cycle(&mut self, cx: &mut Context<'_>, i: usize) {
        let b = self.slots[i].binding;
        let start = self.stack.iter().position(|k| *k == i).unwrap_or(0);
        let mut names: Vec<String> = self.stack[start..]
            .iter()
            .map(|k| self.slots[*k].binding.name.to_string())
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
            cx.error(b.name.span(), msg);
            for k in self.stack[start..].iter().copied() {
                self.slots[k].state = LetState::Failed;
            }
            return;
        }
        cx.error(
            b.name.span(),
            format!("`let {}` refers to itself (a cycle of `let`s)", b.name),
        );
        self.slots[i].state = LetState::Failed;
    }
}
