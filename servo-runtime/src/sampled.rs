//! Signals given as samples, interpolated linearly (the computed input of an inverse model,
//! fed to the forward model for verification).

/// `m` signals sampled at increasing times; row `i` of `values` holds the m values at
/// `times[i]`. Outside the samples the first or last value is held.
#[derive(Debug, Clone, Copy)]
pub struct Sampled<'a> {
    times: &'a [f64],
    values: &'a [f64],
    m: usize,
}

impl<'a> Sampled<'a> {
    /// `None` unless `values.len() == times.len() · m`, there is a sample, and the times
    /// increase strictly.
    pub fn new(times: &'a [f64], values: &'a [f64], m: usize) -> Option<Sampled<'a>> {
        let ok = !times.is_empty()
            && values.len() == times.len() * m
            && times.windows(2).all(|w| w[0] < w[1]);
        ok.then_some(Sampled { times, values, m })
    }

    /// The interpolated values at `t` into `out` (length m).
    pub fn at(&self, t: f64, out: &mut [f64]) {
        let n = self.times.len();
        let row = |i: usize| &self.values[i * self.m..(i + 1) * self.m];
        if t <= self.times[0] {
            out.copy_from_slice(row(0));
            return;
        }
        if t >= self.times[n - 1] {
            out.copy_from_slice(row(n - 1));
            return;
        }
        // The interval [t_i, t_{i+1}] holding t, by bisection.
        let (mut lo, mut hi) = (0, n - 1);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if self.times[mid] <= t {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let s = (t - self.times[lo]) / (self.times[hi] - self.times[lo]);
        for (j, o) in out.iter_mut().enumerate() {
            let (a, b) = (row(lo)[j], row(hi)[j]);
            *o = a + s * (b - a);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_holds() {
        let t = [0.0, 1.0, 3.0];
        let v = [0.0, 10.0, 2.0, 20.0, 6.0, 60.0];
        let s = Sampled::new(&t, &v, 2).unwrap();
        let mut o = [0.0; 2];
        s.at(0.5, &mut o);
        assert_eq!(o, [1.0, 15.0]);
        s.at(2.0, &mut o);
        assert_eq!(o, [4.0, 40.0]);
        s.at(-1.0, &mut o);
        assert_eq!(o, [0.0, 10.0]);
        s.at(9.0, &mut o);
        assert_eq!(o, [6.0, 60.0]);
        assert!(Sampled::new(&[1.0, 1.0], &[0.0, 0.0], 1).is_none());
    }
}
