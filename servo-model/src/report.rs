//! The readable analysis report (`servo analyze` without `--json`, and the rustdoc of
//! generated types).

use std::fmt::Write;

use crate::analysis::Analysis;

/// The report: what was analysed, each result on its own line, the verdict, the warnings.
pub fn text_report(a: &Analysis) -> String {
    let mut out = String::new();
    let list = |v: &[String]| {
        if v.is_empty() {
            "none".to_owned()
        } else {
            v.join(", ")
        }
    };
    let _ = writeln!(out, "model {}", a.model);
    let _ = writeln!(out, "  coordinates        {}", list(&a.coordinates));
    if !a.states.is_empty() {
        let _ = writeln!(out, "  states             {}", list(&a.states));
    }
    let _ = writeln!(out, "  inputs             {}", list(&a.inputs));
    let outputs: Vec<String> = a
        .outputs
        .iter()
        .zip(&a.output_functions)
        .map(|(n, f)| format!("{n} = {f}"))
        .collect();
    let _ = writeln!(out, "  outputs            {}", list(&outputs));
    if a.multipliers > 0 {
        let _ = writeln!(
            out,
            "  multipliers        {} (one per geometric constraint)",
            a.multipliers
        );
    }
    let params: Vec<String> = a
        .parameters
        .iter()
        .map(|(n, v, _)| format!("{n} = {v}"))
        .collect();
    let _ = writeln!(out, "  parameters         {}", list(&params));
    let _ = writeln!(out);
    let rows: Vec<String> = a.p.iter().map(|r| format!("[{}]", r.join(", "))).collect();
    let _ = writeln!(out, "  P = H M⁻¹ B        [{}]", rows.join(", "));
    let numeric: Vec<String> = a
        .p_numeric
        .iter()
        .map(|r| {
            let v: Vec<String> = r.iter().map(|x| format!("{x:.6}")).collect();
            format!("[{}]", v.join(", "))
        })
        .collect();
    let _ = writeln!(out, "  P at equilibrium   [{}]", numeric.join(", "));
    let _ = writeln!(
        out,
        "  rank P             {} of {} → {} realization",
        a.p_rank,
        a.outputs.len(),
        a.realization.as_str()
    );
    let rd = match &a.relative_degree {
        Some(r) => format!(
            "{{{}}}",
            r.iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
        None => "none (the decoupling matrix is singular)".to_owned(),
    };
    let _ = writeln!(out, "  relative degree    {rd}");
    let _ = writeln!(out, "  DAE index          {}", a.dae_index);
    let _ = writeln!(
        out,
        "  internal dynamics  {}{}",
        a.internal_dynamics_dim,
        if a.flat {
            " (flat with respect to these outputs)"
        } else {
            ""
        }
    );
    if !a.zero_dynamics_eigenvalues.is_empty() {
        let zs: Vec<String> = a
            .zero_dynamics_eigenvalues
            .iter()
            .map(|z| {
                if z[1] == 0.0 {
                    format!("{:.6}", z[0])
                } else {
                    format!(
                        "{:.6} {} {:.6}i",
                        z[0],
                        if z[1] < 0.0 { '-' } else { '+' },
                        z[1].abs()
                    )
                }
            })
            .collect();
        let _ = writeln!(out, "  zero dynamics      {}", zs.join(", "));
        let mp = match a.minimum_phase {
            Some(true) => "yes",
            Some(false) => "no",
            None => "n/a",
        };
        let _ = writeln!(out, "  minimum phase      {mp}");
    }
    let nmp = NonMinimumPhase::of(a);
    if let Some(g) = &a.transfer_function {
        let _ = writeln!(out, "  G(s)               {g}");
    }
    if let Some(g) = &a.transfer_function_symbolic {
        let _ = writeln!(out, "  G(s), symbolic     {g}");
    }
    if !a.equilibrium.is_empty() {
        let eq: Vec<String> = a
            .equilibrium
            .iter()
            .map(|(n, v)| format!("{n} = {}", trim(*v)))
            .collect();
        let _ = writeln!(
            out,
            "  equilibrium        {} (outputs at {})",
            eq.join(", "),
            trim(a.equilibrium_outputs)
        );
    }
    let _ = writeln!(out);
    let _ = writeln!(out, "{}", a.verdict());
    if let Some(line) = nmp.unstable_sentence() {
        let _ = writeln!(out, "{line}");
    }
    if let Some(line) = nmp.marginal_sentence() {
        let _ = writeln!(out, "{line}");
    }
    for w in &a.warnings {
        let _ = writeln!(out, "warning: {w}");
    }
    out
}

/// `0` rather than `-0.000000`, and short decimals.
fn trim(v: f64) -> String {
    if v == 0.0 {
        return "0".to_owned();
    }
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_owned()
    } else {
        s.to_owned()
    }
}

/// A zero is taken to be off the imaginary axis when |Re z| > MARGIN (1 + |z|): the tolerance
/// of `Analysis::minimum_phase` (`analysis.rs`, which calls a model minimum phase when every
/// zero has Re z < −MARGIN (1 + |z|)).
const MARGIN: f64 = 1e-9;

/// Why a model is not minimum phase: its zeros in the closed right half-plane, split into
/// those with Re z > MARGIN (1 + |z|) (the zero dynamics grows exponentially: the inverse
/// model cannot be integrated forward in time) and those on the imaginary axis within that
/// tolerance (only marginally stable). Both are empty unless `minimum_phase == Some(false)`:
/// nothing is claimed where the analysis left minimum phase undecided.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NonMinimumPhase {
    /// Zeros with positive real part, `[re, im]`, in the analysis' order.
    pub unstable: Vec<[f64; 2]>,
    /// Zeros on the imaginary axis (within the tolerance).
    pub marginal: Vec<[f64; 2]>,
}

impl NonMinimumPhase {
    /// The zeros of `a` outside the open left half-plane.
    pub fn of(a: &Analysis) -> NonMinimumPhase {
        let mut out = NonMinimumPhase::default();
        if a.minimum_phase != Some(false) {
            return out;
        }
        for z in &a.zero_dynamics_eigenvalues {
            let tau = MARGIN * (1.0 + z[0].hypot(z[1]));
            if z[0] > tau {
                out.unstable.push(*z);
            } else if z[0] >= -tau {
                out.marginal.push(*z);
            }
        }
        // Slowest first (and −ω before +ω, so conjugates stay adjacent): the real part of
        // these is rounding noise, which orders the analysis' list at random.
        out.marginal.sort_by(|a, b| {
            a[1].abs()
                .total_cmp(&b[1].abs())
                .then(a[1].total_cmp(&b[1]))
        });
        out
    }

    /// "non-minimum phase: unstable zeros 5 — …", where there are such zeros.
    pub fn unstable_sentence(&self) -> Option<String> {
        (!self.unstable.is_empty()).then(|| {
            format!(
                "non-minimum phase: unstable zero{} {} — the inverse model cannot be integrated forward in time (its internal dynamics grows without bound); stable inversion needs a boundary value problem",
                if self.unstable.len() == 1 { "" } else { "s" },
                format_zeros(&self.unstable)
            )
        })
    }

    /// "not minimum phase: zeros on the imaginary axis ±2.236068i — …", where there are such
    /// zeros.
    pub fn marginal_sentence(&self) -> Option<String> {
        (!self.marginal.is_empty()).then(|| {
            format!(
                "not minimum phase: zero{} on the imaginary axis {} — the internal dynamics of the inverse model does not decay (it oscillates, or drifts where a zero is at 0 or repeated); forward integration keeps every initial error",
                if self.marginal.len() == 1 { "" } else { "s" },
                format_zeros(&self.marginal)
            )
        })
    }
}

/// Zeros for people: `5`, `1.2±0.3i` for a conjugate pair, `±2.236068i` on the imaginary
/// axis, at most six decimals.
pub fn format_zeros(zeros: &[[f64; 2]]) -> String {
    let re = |z: &[f64; 2]| {
        let tau = MARGIN * (1.0 + z[0].hypot(z[1]));
        if z[0].abs() <= tau { 0.0 } else { z[0] }
    };
    let mut parts = Vec::new();
    let mut i = 0;
    while i < zeros.len() {
        let z = zeros[i];
        let tau = MARGIN * (1.0 + z[0].hypot(z[1]));
        let real = trim(re(&z));
        if z[1].abs() <= tau {
            parts.push(real);
            i += 1;
            continue;
        }
        let conjugate = zeros
            .get(i + 1)
            .is_some_and(|w| (w[0] - z[0]).abs() <= tau && (w[1] + z[1]).abs() <= tau);
        let im = trim(z[1].abs());
        // `±2.236068i` rather than `0±2.236068i` on the imaginary axis.
        let head = if real == "0" { String::new() } else { real };
        let sign = match (conjugate, z[1] < 0.0, head.is_empty()) {
            (true, _, _) => "±",
            (false, true, _) => "-",
            (false, false, true) => "",
            (false, false, false) => "+",
        };
        parts.push(format!("{head}{sign}{im}i"));
        i += if conjugate { 2 } else { 1 };
    }
    if parts.len() > LISTED {
        let more = parts.len() - LISTED;
        parts.truncate(LISTED);
        parts.push(format!(
            "… and {more} more (`servo analyze --json` lists them all)"
        ));
    }
    parts.join(", ")
}

/// How many zeros (a conjugate pair counts once) a message names before it says "and N more".
const LISTED: usize = 12;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zeros_are_printed_compactly() {
        assert_eq!(format_zeros(&[[5.000000000000003, 0.0]]), "5");
        assert_eq!(
            format_zeros(&[[0.5, 0.0], [1.2, -0.3], [1.2, 0.3]]),
            "0.5, 1.2±0.3i"
        );
        assert_eq!(
            format_zeros(&[[1e-16, -5f64.sqrt()], [-1e-16, 5f64.sqrt()]]),
            "±2.236068i"
        );
        assert_eq!(format_zeros(&[[0.25, 1.0]]), "0.25+1i");
        assert_eq!(format_zeros(&[[0.0, -1.0]]), "-1i");
        assert_eq!(format_zeros(&[]), "");
        let many: Vec<[f64; 2]> = (1..=14).map(|k| [-(k as f64), 0.0]).collect();
        assert_eq!(
            format_zeros(&many),
            "-1, -2, -3, -4, -5, -6, -7, -8, -9, -10, -11, -12, … and 2 more (`servo analyze --json` lists them all)"
        );
    }
}
