//! The work budget (`Cas::set_work_limit`, `CasError::TooLarge`): derivations stop close to
//! it, and what the arena memoised before it stopped stays exact.

use servo_cas::{Cas, CasError};

/// `exp(x·sin(x))` differentiated `n` times: each derivative multiplies the size.
fn nth_derivative(cas: &mut Cas, n: usize) -> servo_cas::ExprId {
    let mut e = cas.parse("exp(x*sin(x))").unwrap();
    let x = cas.symbol("x");
    for _ in 0..n {
        e = cas.diff(e, x);
    }
    e
}

#[test]
fn a_derivative_past_the_budget_stops_within_it_and_is_undefined() {
    // The work of ten derivatives without a limit.
    let mut free = Cas::new();
    nth_derivative(&mut free, 10);
    let full = free.work();
    assert!(full > 10_000, "{full}");

    let limit = full / 10;
    let mut cas = Cas::new();
    cas.set_work_limit(limit);
    let e = nth_derivative(&mut cas, 10);
    assert!(cas.is_undefined(e));
    match cas.check_budget() {
        Err(CasError::TooLarge { work, limit: l, .. }) => {
            assert_eq!(l, limit);
            // One operation past the check at most: far less than the unlimited work.
            assert!(work < limit + limit / 10, "{work} at a limit of {limit}");
        }
        other => panic!("expected TooLarge, got {other:?}"),
    }
}

#[test]
fn what_was_memoised_before_the_budget_stopped_is_exact() {
    let mut reference = Cas::new();
    let expected = nth_derivative(&mut reference, 6);
    let expected = reference.print(expected);

    let mut free = Cas::new();
    nth_derivative(&mut free, 6);
    let mut cas = Cas::new();
    cas.set_work_limit(free.work() / 3);
    let stopped = nth_derivative(&mut cas, 6);
    assert!(cas.is_undefined(stopped));
    // A new budget: the same derivation, reusing the memo, gives the exact derivative.
    cas.set_work_limit(u64::MAX);
    cas.reset_work();
    let again = nth_derivative(&mut cas, 6);
    assert_eq!(cas.print(again), expected);
    assert!(cas.check_budget().is_ok());
}
