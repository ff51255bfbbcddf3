//! The checks of a solve (DESIGN.md, exit status 3): the model's own constraints evaluated on
//! the solution, and the forward simulation's tracking of z_d, each against `--verify-tol`
//! times a scale the run itself gives (docs/cli.md, "The summary and the checks").
//!
//! - A servo-constraint z_i(y) − z_d,i(t), and the tracking error of output i, are measured
//!   against the **reference's range** over the run, max z_d,i − min z_d,i; where the reference
//!   does not move, its magnitude max |z_d,i|; where it is zero throughout, the largest such
//!   scale of the other outputs; 1 when every reference is zero throughout.
//! - A geometric constraint c_g(y) is measured against its **natural scale**: how much it
//!   changes when every coordinate moves by the size of its own motion over the run,
//!   ‖(∂c_g/∂y_i · L_i)_i‖₂ at the same row, with L_i the range of coordinate i over the run
//!   (its magnitude where it does not move, the largest other L where it is zero throughout,
//!   1 when all are). The residual over that scale is, to first order, the distance of the
//!   configuration from the constraint manifold relative to the size of the motion (a rope
//!   constraint (x − x_c)² + y² − l² = 0 off by c puts the load c / 2l off the rope's length),
//!   and it has the units of c_g whatever the units of the coordinates.
//!
//! The constraints are evaluated from the model's variables as the CSV reports them
//! ([`servo_model::Compiled::constraints`]), not from the formulation's residual F: the
//! substituted form's replaced coordinates are the recovered values, and a form that
//! differentiated the constraints (projected, extended) is held to the constraints
//! themselves.

use servo_model::Compiled;

/// Which rule sized a quantity's own motion.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Sized {
    /// Its range over the rows.
    Range,
    /// Its magnitude (it does not move).
    Magnitude,
}

/// A quantity's own scale from its samples (non-finite ones left out): the range over the
/// rows; where it does not move, the magnitude; `None` where it is zero throughout.
fn own_scale(column: &[f64]) -> Option<(f64, Sized)> {
    let finite = column.iter().copied().filter(|v| v.is_finite());
    let (lo, hi, mag) = finite.fold(
        (f64::INFINITY, f64::NEG_INFINITY, 0.0f64),
        |(lo, hi, mag), v| (lo.min(v), hi.max(v), mag.max(v.abs())),
    );
    let range = hi - lo;
    if range > 0.0 && range.is_finite() {
        Some((range, Sized::Range))
    } else if mag > 0.0 && mag.is_finite() {
        Some((mag, Sized::Magnitude))
    } else {
        None
    }
}

/// How the motion of each quantity sampled in `columns` (one `Vec` per quantity, its value
/// per row) is sized: its [`own_scale`]; where it is zero throughout, the largest scale of
/// the others; 1 when all are zero.
pub fn motion_scales(columns: &[Vec<f64>]) -> Vec<f64> {
    let own: Vec<Option<f64>> = columns
        .iter()
        .map(|c| own_scale(c).map(|(scale, _)| scale))
        .collect();
    let largest = own.iter().flatten().copied().fold(0.0f64, f64::max);
    let fallback = if largest > 0.0 { largest } else { 1.0 };
    own.iter().map(|s| s.unwrap_or(fallback)).collect()
}

/// `t` for a message: up to 10 decimals, trailing zeros dropped (`0.30000000000000004` is
/// `0.3`); from 1e15 on in exponent form (`1e300`, not 301 digits).
pub fn time(t: f64) -> String {
    if !t.is_finite() {
        return format!("{t}");
    }
    if t.abs() >= 1e15 {
        return format!("{t:e}");
    }
    let s = format!("{t:.10}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// Where a checked quantity is farthest off, relative to its tolerance.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Worst {
    /// The quantity (an index the caller names).
    which: usize,
    /// The row's time.
    t: f64,
    /// |value| there.
    value: f64,
    /// The absolute tolerance there.
    tolerance: f64,
    /// `value / tolerance` (infinite for a non-finite value or a zero tolerance).
    ratio: f64,
}

/// The largest ratio seen, and per quantity the first time its ratio exceeded 1 (the rows
/// are seen in time order).
#[derive(Debug, Default)]
struct Tracker {
    worst: Option<Worst>,
    first_exceeded: Vec<Option<f64>>,
}

impl Tracker {
    fn see(&mut self, which: usize, t: f64, value: f64, tolerance: f64) {
        let value = value.abs();
        let ratio = if value.is_nan() {
            f64::INFINITY
        } else if value == 0.0 {
            0.0
        } else if tolerance > 0.0 {
            value / tolerance
        } else {
            f64::INFINITY
        };
        if ratio > 1.0 {
            if self.first_exceeded.len() <= which {
                self.first_exceeded.resize(which + 1, None);
            }
            self.first_exceeded[which].get_or_insert(t);
        }
        if self.worst.is_none_or(|w| ratio > w.ratio) {
            self.worst = Some(Worst {
                which,
                t,
                value,
                tolerance,
                ratio,
            });
        }
    }

    /// The worst, if it is above its tolerance.
    fn failed(&self) -> Option<Worst> {
        self.worst.filter(|w| w.ratio > 1.0)
    }

    /// The first time quantity `which` was above its tolerance.
    fn first_time_above(&self, which: usize) -> Option<f64> {
        self.first_exceeded.get(which).copied().flatten()
    }

    /// "; first above its tolerance at t = …" for the worst quantity, when that is not the
    /// worst row's time.
    fn first_above(&self, worst: &Worst) -> String {
        match self.first_time_above(worst.which) {
            Some(t) if t != worst.t => format!("; first above its tolerance at t = {}", time(t)),
            _ => String::new(),
        }
    }
}

/// The model's constraints along a solve, row by row: the servo-constraints z(y) − z_d(t)
/// and the geometric constraints c_g(y), from the model's variables.
pub struct ConstraintMonitor<'a> {
    compiled: &'a Compiled,
    /// The row times.
    times: Vec<f64>,
    /// Per output, z_d per row.
    reference: Vec<Vec<f64>>,
    /// Per output, z(y) − z_d per row.
    servo: Vec<Vec<f64>>,
    /// Per coordinate, its value per row.
    coordinates: Vec<Vec<f64>>,
    /// Per geometric constraint, c_g(y) per row.
    geometric: Vec<Vec<f64>>,
    /// Per row, ∂c_g/∂y (row-major).
    gradients: Vec<Vec<f64>>,
}

/// What the constraint check found.
pub struct ConstraintReport {
    /// The largest |residual| over every constraint and row: (value, which constraint, t);
    /// `None` when every residual is 0.
    pub largest: Option<(f64, String, f64)>,
    /// The message when a constraint is off by more than its tolerance.
    pub failure: Option<String>,
    /// The scale of each output's reference over the run (the tracking check's too).
    pub reference_scales: Vec<f64>,
}

impl<'a> ConstraintMonitor<'a> {
    /// A monitor for the model `compiled` was compiled from.
    pub fn new(compiled: &'a Compiled) -> ConstraintMonitor<'a> {
        let m = compiled.output_names.len();
        let p = compiled.geometric_constraint_count();
        ConstraintMonitor {
            compiled,
            times: Vec::new(),
            reference: vec![Vec::new(); m],
            servo: vec![Vec::new(); m],
            coordinates: Vec::new(),
            geometric: vec![Vec::new(); p],
            gradients: Vec::new(),
        }
    }

    /// The constraints at one row: the model's `variables` at `t`, and the references' values
    /// `z_d` there (one per output).
    pub fn record(&mut self, t: f64, variables: &[f64], z_d: &[f64]) {
        let m = self.servo.len();
        let values = self.compiled.eval_constraints(t, variables);
        self.times.push(t);
        for (i, zd) in z_d.iter().enumerate().take(m) {
            self.reference[i].push(*zd);
            self.servo[i].push(values[i] - zd);
        }
        for (j, c) in values[m..].iter().enumerate() {
            self.geometric[j].push(*c);
        }
        if !self.geometric.is_empty() {
            let jacobian = self.compiled.eval_constraint_jacobian(t, variables);
            let n = jacobian.len() / self.geometric.len();
            if self.coordinates.is_empty() {
                self.coordinates = vec![Vec::new(); n];
            }
            for (i, column) in self.coordinates.iter_mut().enumerate() {
                column.push(variables.get(i).copied().unwrap_or(f64::NAN));
            }
            self.gradients.push(jacobian);
        }
    }

    /// Check every constraint at every row against `tolerance` (relative, `--verify-tol`).
    pub fn report(&self, tolerance: f64) -> ConstraintReport {
        let names = &self.compiled.output_names;
        let reference_scales = motion_scales(&self.reference);
        let coordinate_scales = motion_scales(&self.coordinates);
        let m = names.len();
        let mut tracker = Tracker::default();
        let mut largest: Option<(f64, usize, f64)> = None;
        let mut largest_at = |which: usize, t: f64, v: f64| {
            let v = if v.is_nan() { f64::INFINITY } else { v.abs() };
            if v > 0.0 && largest.is_none_or(|(l, _, _)| v > l) {
                largest = Some((v, which, t));
            }
        };
        for (i, residuals) in self.servo.iter().enumerate() {
            for (r, t) in residuals.iter().zip(&self.times) {
                tracker.see(i, *t, *r, tolerance * reference_scales[i]);
                largest_at(i, *t, *r);
            }
        }
        let n = coordinate_scales.len();
        for (j, residuals) in self.geometric.iter().enumerate() {
            for (row, (c, t)) in residuals.iter().zip(&self.times).enumerate() {
                let gradient = &self.gradients[row][j * n..(j + 1) * n];
                let scale = gradient
                    .iter()
                    .zip(&coordinate_scales)
                    .map(|(g, l)| (g * l) * (g * l))
                    .sum::<f64>()
                    .sqrt();
                tracker.see(m + j, *t, *c, tolerance * scale);
                largest_at(m + j, *t, *c);
            }
        }
        let short = |which: usize| {
            if which < m {
                format!("servo-constraint {}", names[which])
            } else {
                format!("geometric constraint {}", which - m + 1)
            }
        };
        let failure = tracker.failed().map(|w| {
            let scale = w.tolerance / tolerance;
            let (what, scale) = if w.which < m {
                let z = &names[w.which];
                (
                    format!("the servo-constraint {z} − {z}_d = 0"),
                    format!(
                        "{scale:.3e}, {}",
                        scale_phrase(&self.reference[w.which], z)
                    ),
                )
            } else {
                let j = w.which - m;
                (
                    format!(
                        "geometric constraint {}, {} = 0,",
                        j + 1,
                        self.compiled.geometric_constraint_text[j]
                    ),
                    format!(
                        "{scale:.3e}, its change there when each coordinate moves by the size of its motion over the run"
                    ),
                )
            };
            format!(
                "{what} is off by {:.3e} at t = {}, above its tolerance {:.3e} (--verify-tol {tolerance:e} × {scale}){}",
                w.value,
                time(w.t),
                w.tolerance,
                tracker.first_above(&w),
            )
        });
        ConstraintReport {
            largest: largest.map(|(v, which, t)| (v, short(which), t)),
            failure,
            reference_scales,
        }
    }
}

/// Which rule of [`motion_scales`] sized the reference samples `column` of output `z`, in
/// words: its range, its magnitude, or the others' scale.
fn scale_phrase(column: &[f64], z: &str) -> String {
    match own_scale(column) {
        Some((_, Sized::Range)) => format!("the range of {z}_d over the run"),
        Some((_, Sized::Magnitude)) => format!("the magnitude of {z}_d, which does not move"),
        None => {
            format!("the largest scale of the other references, or 1 ({z}_d is zero throughout)")
        }
    }
}

/// The tracking check of the forward simulation: per output, |z − z_d| at each sample
/// against `tolerance × scales[i]`.
pub struct TrackingCheck {
    tracker: Tracker,
    /// The largest |z − z_d| over outputs and samples: (value, output, t).
    largest: Option<(f64, usize, f64)>,
    scales: Vec<f64>,
    tolerance: f64,
    samples: usize,
}

impl TrackingCheck {
    /// A check with `scales` from [`ConstraintReport::reference_scales`].
    pub fn new(scales: Vec<f64>, tolerance: f64) -> TrackingCheck {
        TrackingCheck {
            tracker: Tracker::default(),
            largest: None,
            scales,
            tolerance,
            samples: 0,
        }
    }

    /// The simulated output `output` at `t`, `error` = z − z_d.
    pub fn see(&mut self, output: usize, t: f64, error: f64) {
        self.samples += 1;
        let tol = self.tolerance * self.scales.get(output).copied().unwrap_or(1.0);
        self.tracker.see(output, t, error, tol);
        let v = if error.is_nan() {
            f64::INFINITY
        } else {
            error.abs()
        };
        if self.largest.is_none_or(|(l, _, _)| v > l) {
            self.largest = Some((v, output, t));
        }
    }

    /// The largest |z − z_d| seen, and where: (value, output, t).
    pub fn largest(&self) -> (f64, usize, f64) {
        self.largest.unwrap_or((0.0, 0, 0.0))
    }

    /// Where the check failed first: the first time the worst output was above its
    /// tolerance (None if the check passed).
    pub fn first_failure(&self) -> Option<f64> {
        let w = self.tracker.failed()?;
        Some(self.tracker.first_time_above(w.which).unwrap_or(w.t))
    }

    /// The absolute tolerance of `output`.
    pub fn tolerance_of(&self, output: usize) -> f64 {
        self.tolerance * self.scales.get(output).copied().unwrap_or(1.0)
    }

    /// The message when an output is off by more than its tolerance; `names` are the outputs,
    /// `references` the z_d samples the scales came from (per output).
    pub fn failure(&self, names: &[String], references: &[Vec<f64>]) -> Option<String> {
        let w = self.tracker.failed()?;
        let z = &names[w.which];
        let kind = scale_phrase(references.get(w.which).map_or(&[][..], Vec::as_slice), z);
        Some(format!(
            "the forward simulation of the computed input misses {z}_d by {:.3e} at t = {}, above its tolerance {:.3e} (--verify-tol {:e} × {:.3e}, {kind}){}",
            w.value,
            time(w.t),
            w.tolerance,
            self.tolerance,
            self.scales[w.which],
            self.tracker.first_above(&w),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales_are_the_range_then_the_magnitude_then_the_others() {
        let s = motion_scales(&[
            vec![0.5, 1.0, 2.5],
            vec![-3.0, -3.0],
            vec![0.0, 0.0],
            vec![f64::NAN, 1.0, 2.0],
        ]);
        assert_eq!(s, [2.0, 3.0, 3.0, 1.0]);
        assert_eq!(motion_scales(&[vec![0.0], vec![]]), [1.0, 1.0]);
        assert_eq!(
            scale_phrase(&[1.0, 2.0], "z"),
            "the range of z_d over the run"
        );
        assert!(scale_phrase(&[-1.0, -1.0], "zy").starts_with("the magnitude of zy_d"));
        assert!(scale_phrase(&[0.0], "z").ends_with("(z_d is zero throughout)"));
    }

    #[test]
    fn times_are_short() {
        assert_eq!(time(0.30000000000000004), "0.3");
        assert_eq!(time(2.0), "2");
        assert_eq!(time(-0.0), "0");
        assert_eq!(time(1.25), "1.25");
        assert_eq!(time(1e300), "1e300");
        assert_eq!(time(-2.5e15), "-2.5e15");
        assert_eq!(time(123456789012345.0), "123456789012345");
    }

    #[test]
    fn the_worst_ratio_and_the_first_excess_are_kept() {
        let mut t = Tracker::default();
        t.see(0, 0.0, 0.0, 1.0);
        t.see(0, 1.0, 2.0, 1.0);
        t.see(1, 2.0, -30.0, 10.0);
        t.see(1, 3.0, f64::NAN, 10.0);
        let w = t.failed().unwrap();
        assert_eq!((w.which, w.t), (1, 3.0));
        assert_eq!(t.first_exceeded, [Some(1.0), Some(2.0)]);
        let mut ok = Tracker::default();
        ok.see(0, 0.0, 1e-3, 1e-2);
        ok.see(0, 0.0, 0.0, 0.0);
        assert!(ok.failed().is_none());
    }
}
