//! Dynamic dummy pivoting on the classic example of Mattsson & Söderlind: the pendulum in
//! Cartesian coordinates, x² + y² = 1, released from 80°. Its minimal extension holds the
//! rope and its derivative as hidden constraints; which coordinate (and velocity) they fix
//! must change as the rope swings through 45°: x near the horizontal, y near the vertical.
//! The reference is the exact period, T = 4 √(L/g) K(sin(θ₀/2)) (K by the arithmetic-geometric
//! mean), independent of any integrator: after one period the pendulum is back at rest at
//! its start.

use servo_runtime::{
    Buffers, Dae, DummyDerivatives, FormulationKind, Integrator, Method, NewtonOptions, Sparsity,
};

const G: f64 = 9.81;

/// Unknowns (x, y, u, v, λ, s₁, s₂); rows ẋ − u, ẏ − v, u̇ + 2xλ, v̇ + g + 2yλ (unit mass,
/// rope length 1, the multiplier's term 2(x, y)λ), the hidden constraints x² + y² − 1 and
/// xu + yv, and the last equation u² + v² − 2(x² + y²)λ − g y (the rope's second derivative
/// with the accelerations of the motion rows). The slots s₁, s₂ appear in no row.
/// `candidates` are the differential unknowns whose derivatives the integrator may pick as
/// dummies ([`Pendulum::FREE`]: all four).
struct Pendulum {
    candidates: &'static [u16],
}

impl Pendulum {
    /// Every coordinate and velocity may be picked.
    const FREE: Pendulum = Pendulum {
        candidates: &[0, 1, 2, 3],
    };
    /// Only x and u: the pick made at 80° (where x and u are the best) cannot change, and
    /// the step where the rope nears the vertical fails, since there ∂(x² + y²)/∂x = 2x and
    /// ∂(xu + yv)/∂u = x vanish.
    const START_PICK_ONLY: Pendulum = Pendulum {
        candidates: &[0, 2],
    };
}

const DW: [(u16, u16); 17] = [
    (0, 2),
    (1, 3),
    (2, 0),
    (2, 4),
    (3, 1),
    (3, 4),
    (4, 0),
    (4, 1),
    (5, 0),
    (5, 1),
    (5, 2),
    (5, 3),
    (6, 0),
    (6, 1),
    (6, 2),
    (6, 3),
    (6, 4),
];
const DWDOT: [(u16, u16); 4] = [(0, 0), (1, 1), (2, 2), (3, 3)];

impl Dae for Pendulum {
    fn dimension(&self) -> usize {
        7
    }
    fn known_len(&self) -> usize {
        0
    }
    fn kind(&self) -> FormulationKind {
        FormulationKind::Extended
    }
    fn differential(&self) -> &[bool] {
        &[true, true, true, true, false, false, false]
    }
    fn unknown_name(&self, i: usize) -> &str {
        ["x", "y", "u", "v", "lambda", "s1", "s2"][i]
    }
    fn reference_orders(&self) -> &[usize] {
        &[]
    }
    fn jacobian_is_constant(&self) -> bool {
        false
    }
    fn sparsity(&self) -> Sparsity<'_> {
        Sparsity {
            dw: &DW,
            dwdot: &DWDOT,
        }
    }
    fn residual(&mut self, _t: f64, w: &[f64], wdot: &[f64], _k: &[f64], f: &mut [f64]) {
        let [x, y, u, v, l] = [w[0], w[1], w[2], w[3], w[4]];
        f[0] = wdot[0] - u;
        f[1] = wdot[1] - v;
        f[2] = wdot[2] + 2.0 * x * l;
        f[3] = wdot[3] + G + 2.0 * y * l;
        f[4] = x * x + y * y - 1.0;
        f[5] = x * u + y * v;
        f[6] = u * u + v * v - 2.0 * (x * x + y * y) * l - G * y;
    }
    fn jacobians(
        &mut self,
        _t: f64,
        w: &[f64],
        _wdot: &[f64],
        _k: &[f64],
        dw: &mut [f64],
        dwdot: &mut [f64],
    ) {
        let [x, y, u, v, l] = [w[0], w[1], w[2], w[3], w[4]];
        dw.fill(0.0);
        dwdot.fill(0.0);
        let n = 7;
        let mut set = |r: usize, c: usize, value: f64| dw[r * n + c] = value;
        set(0, 2, -1.0);
        set(1, 3, -1.0);
        set(2, 0, 2.0 * l);
        set(2, 4, 2.0 * x);
        set(3, 1, 2.0 * l);
        set(3, 4, 2.0 * y);
        set(4, 0, 2.0 * x);
        set(4, 1, 2.0 * y);
        set(5, 0, u);
        set(5, 1, v);
        set(5, 2, x);
        set(5, 3, y);
        set(6, 0, -4.0 * x * l);
        set(6, 1, -4.0 * y * l - G);
        set(6, 2, 2.0 * u);
        set(6, 3, 2.0 * v);
        set(6, 4, -2.0 * (x * x + y * y));
        for i in 0..4 {
            dwdot[i * n + i] = 1.0;
        }
    }
    fn dummy_derivatives(&self) -> Option<DummyDerivatives<'_>> {
        Some(DummyDerivatives {
            candidates: self.candidates,
            hidden: &[4, 5],
            slots: &[5, 6],
            initial: &[],
        })
    }
}

/// K(k), the complete elliptic integral of the first kind, by the arithmetic-geometric mean.
fn elliptic_k(k: f64) -> f64 {
    let (mut a, mut b) = (1.0f64, (1.0 - k * k).sqrt());
    while (a - b).abs() > 1e-16 * a {
        (a, b) = ((a + b) / 2.0, (a * b).sqrt());
    }
    std::f64::consts::PI / (2.0 * a)
}

struct Run {
    /// |x(T) − x₀| + |y(T) − y₀| after one period.
    error: f64,
    /// max |x² + y² − 1| along the run.
    rope: f64,
    switches: usize,
}

fn one_period(method: Method, steps: usize) -> Run {
    one_period_of(Pendulum::FREE, method, steps).unwrap()
}

/// One period of `dae`, or the first failed step's error.
fn one_period_of<D: Dae>(
    dae: D,
    method: Method,
    steps: usize,
) -> Result<Run, servo_runtime::SolveError> {
    let theta0 = 80f64.to_radians();
    let period = 4.0 / G.sqrt() * elliptic_k((theta0 / 2.0).sin());
    let (x0, y0) = (theta0.sin(), -theta0.cos());
    // At rest: λ from the last equation, −2λ − g y = 0.
    let w0 = [x0, y0, 0.0, 0.0, -G * y0 / 2.0, 0.0, 0.0];
    let n = 7;
    let mut real = vec![0.0; Buffers::real_len(n, 0)];
    let mut pivots = vec![0; Buffers::pivots_len(n)];
    let mut it = Integrator::new(
        dae,
        method,
        NewtonOptions::default(),
        0.0,
        &w0,
        Buffers {
            real: &mut real,
            pivots: &mut pivots,
        },
    )
    .unwrap();
    let dt = period / steps as f64;
    let mut rope: f64 = 0.0;
    for _ in 0..steps {
        it.step_with(dt, |_, _| {})?;
        let w = it.state();
        rope = rope.max((w[0] * w[0] + w[1] * w[1] - 1.0).abs());
    }
    let w = it.state();
    Ok(Run {
        error: (w[0] - x0).abs() + (w[1] - y0).abs(),
        rope,
        switches: it.dummy_switches(),
    })
}

/// Over one period the rope passes 45° four times: the pick changes at least four times
/// (the hysteresis of `SWITCH_RATIO` delays each switch, it does not skip one), the rope
/// stays exact, and the period is reached with the method's order (Radau IIA 3 stages: 5,
/// BDF3: 3, on an index-1 form).
#[test]
fn the_pendulum_swings_through_every_pick_with_full_order() {
    for (method, order) in [(Method::RadauIIA(3), 5.0), (Method::Bdf(3), 3.0)] {
        let (coarse, fine) = (one_period(method, 400), one_period(method, 800));
        for run in [&coarse, &fine] {
            assert!(run.switches >= 4, "{method:?}: {} switches", run.switches);
            assert!(run.rope < 1e-12, "{method:?}: rope residual {:e}", run.rope);
        }
        let fitted = (coarse.error / fine.error).log2();
        println!(
            "{method:?}: {} switches per period, rope residual {:.0e}, error after one period {:.2e} (400 steps) → {:.2e} (800): order {fitted:.2}",
            fine.switches,
            coarse.rope.max(fine.rope),
            coarse.error,
            fine.error
        );
        assert!(
            (fitted - order).abs() < 0.35,
            "{method:?}: order {fitted:.2} ({:e} → {:e})",
            coarse.error,
            fine.error
        );
    }
}

#[test]
fn a_pick_that_cannot_change_fails_at_the_vertical() {
    let outcome = one_period_of(Pendulum::START_PICK_ONLY, Method::RadauIIA(3), 400);
    assert!(
        outcome.is_err(),
        "one period with the start pick only succeeded"
    );
}
