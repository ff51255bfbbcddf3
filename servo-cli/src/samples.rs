//! `--traj z=@file.csv[:column]` (DESIGN.md, "Trajectories"): a reference given as samples,
//! passed through the runtime's state-variable filter (τs + 1)^−(r+1) with a first-order
//! hold, which gives z_d and its first r derivatives causally, as an online reference would
//! arrive. The filter runs once over the samples; its state at each sample is kept, so the
//! reference is read at any time (a Radau stage inside an interval, the forward check)
//! without running the filter again.

use servo_runtime::{StateVariableFilter, Trajectory};

use crate::simulate::Csv;
use crate::solve::number;

/// How far a sample interval may differ from the mean interval (relative): the exact
/// discretization is for one fixed interval, so the samples must be equally spaced up to
/// the rounding of their printed times.
const SPACING_TOLERANCE: f64 = 1e-6;

/// A sampled reference through the filter.
#[derive(Debug, Clone)]
pub struct SampledReference {
    /// The filter (its state is replaced at every read).
    filter: StateVariableFilter,
    /// The first sample's time and the interval.
    start: f64,
    interval: f64,
    /// The samples.
    values: Vec<f64>,
    /// The filter's r + 1 states at each sample, row by row.
    states: Vec<f64>,
}

impl SampledReference {
    /// The samples of `column` (or of `default_column`) in the CSV at `path` against its
    /// column `t`, through the filter of order `order` + 1 with time constant `tau` (default
    /// 5 sample intervals). Every problem is a message naming the file and, where there is
    /// one, its line.
    pub fn read(
        path: &str,
        column: Option<&str>,
        default_column: &str,
        order: usize,
        tau: Option<f64>,
    ) -> Result<SampledReference, String> {
        let text = crate::input::read(
            std::path::Path::new(path),
            crate::input::MAX_CSV_BYTES,
            "CSV file",
        )
        .map_err(|e| e.strip_prefix("error: ").map_or(e.clone(), str::to_owned))?;
        let csv = Csv::parse(&text, path)
            .map_err(|e| e.strip_prefix("error: ").map_or(e.clone(), str::to_owned))?;
        let name = column.unwrap_or(default_column);
        // Csv::parse refuses a column name that appears twice.
        let find = |wanted: &str| -> Result<usize, String> {
            csv.column(wanted).ok_or_else(|| {
                format!(
                    "{path} has no column `{wanted}` (its columns: {})",
                    csv.header.join(", ")
                )
            })
        };
        let (tc, vc) = (find("t")?, find(name)?);
        if csv.rows.len() < 2 {
            return Err(format!(
                "{path} has {} sample{}: the filter needs at least two",
                csv.rows.len(),
                if csv.rows.len() == 1 { "" } else { "s" }
            ));
        }
        // Csv::parse numbers the data rows from line 2 and skips blank lines; the messages
        // name the sample (1-based) instead.
        let times: Vec<f64> = csv.rows.iter().map(|r| r[tc]).collect();
        let values: Vec<f64> = csv.rows.iter().map(|r| r[vc]).collect();
        for (i, (t, v)) in times.iter().zip(&values).enumerate() {
            if !t.is_finite() || !v.is_finite() {
                return Err(format!(
                    "{path}: sample {} (t = {}, {name} = {}) is not finite",
                    i + 1,
                    number(*t),
                    number(*v)
                ));
            }
        }
        let n = times.len();
        for i in 1..n {
            if times[i] <= times[i - 1] {
                return Err(format!(
                    "{path}: the times must increase, but sample {} is at t = {} after t = {}",
                    i + 1,
                    number(times[i]),
                    number(times[i - 1])
                ));
            }
        }
        let interval = (times[n - 1] - times[0]) / (n - 1) as f64;
        for i in 1..n {
            let gap = times[i] - times[i - 1];
            if (gap - interval).abs() > SPACING_TOLERANCE * interval {
                return Err(format!(
                    "{path}: the samples must be equally spaced (the filter is discretized for one interval), but samples {} and {} are {} apart, the mean interval {}",
                    i,
                    i + 1,
                    number(gap),
                    number(interval)
                ));
            }
        }
        let tau = tau.unwrap_or(5.0 * interval);
        let mut filter = StateVariableFilter::new(order, tau, interval, times[0], values[0])
            .map_err(|e| format!("{path}: {e}"))?;
        let m = order + 1;
        let mut states = Vec::with_capacity(n * m);
        states.extend_from_slice(filter.state());
        for &v in &values[1..] {
            filter.push(v).map_err(|e| format!("{path}: {e}"))?;
            states.extend_from_slice(filter.state());
        }
        Ok(SampledReference {
            filter,
            start: times[0],
            interval,
            values,
            states,
        })
    }

    /// The first and the last sample's times.
    pub fn span(&self) -> (f64, f64) {
        (
            self.start,
            self.start + (self.values.len() - 1) as f64 * self.interval,
        )
    }

    /// The highest derivative it gives (the filter's order minus one).
    pub fn order(&self) -> usize {
        self.filter.order()
    }
}

impl Trajectory for SampledReference {
    /// Before the first sample the filter is at rest at it; after the last, the input rests
    /// at the last sample and the filter settles toward it. Derivatives past the filter's
    /// order are NaN.
    fn derivatives(&self, t: f64, out: &mut [f64]) {
        let order = self.filter.order();
        for o in out.iter_mut().skip(order + 1) {
            *o = f64::NAN;
        }
        if t.is_nan() {
            out.fill(f64::NAN);
            return;
        }
        if t <= self.start {
            out[0] = self.values[0];
            for o in out.iter_mut().take(order + 1).skip(1) {
                *o = 0.0;
            }
            return;
        }
        let last = self.values.len() - 1;
        let at = |i: usize| self.start + i as f64 * self.interval;
        let m = order + 1;
        let n = out.len().min(m);
        let mut read = [0.0; StateVariableFilter::MAX_ORDER + 1];
        if t > at(last) {
            // After the last sample the input rests at it (a stable inversion's
            // post-actuation reads there): the filter settles toward it.
            let mut filter = self.filter.clone();
            let ok = filter
                .resume(at(last), self.values[last], &self.states[last * m..])
                .and_then(|()| filter.derivatives_held(t, &mut read[..m]));
            match ok {
                Ok(()) => out[..n].copy_from_slice(&read[..n]),
                Err(_) => out[..n].fill(f64::NAN),
            }
            return;
        }
        let mut i = (((t - self.start) / self.interval).floor() as usize).min(last - 1);
        if t < at(i) && i > 0 {
            i -= 1;
        }
        let mut filter = self.filter.clone();
        let ok = filter
            .resume(at(i), self.values[i], &self.states[i * m..(i + 1) * m])
            .and_then(|()| {
                filter.derivatives_at(
                    t.min(at(last)).max(at(i)),
                    self.values[i + 1],
                    &mut read[..m],
                )
            });
        match ok {
            Ok(()) => out[..n].copy_from_slice(&read[..n]),
            Err(_) => out[..n].fill(f64::NAN),
        }
    }
}
