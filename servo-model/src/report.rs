//! Presentation: the analysis as text. The readable report (`servo analyze` without
//! `--json`, and the rustdoc of generated types), the verdict, the printed forms of P, G(s),
//! the outputs and parameters (the JSON of `servo analyze --json` and the analysis constant
//! of generated code use these too), the warnings, and the zeros.

use std::fmt::Write;

use servo_cas::Cas;

use crate::analysis::zeros::{MARGIN, is_unstable};
use crate::analysis::{Analysis, NonMinimumPhase, TransferFunction, Warning};

/// The analysed model's coordinates, states, inputs and outputs by name, and the number of
/// multipliers: what the report and the JSON list first.
pub struct Names {
    pub coordinates: Vec<String>,
    pub states: Vec<String>,
    pub inputs: Vec<String>,
    pub outputs: Vec<String>,
    pub multipliers: usize,
}

/// The names of what was analysed.
pub fn names(a: &Analysis) -> Names {
    let m = &a.model;
    Names {
        coordinates: m.names(m.coordinates()),
        states: m.names(m.states()),
        inputs: m.names(m.inputs()),
        outputs: m.output_names(),
        multipliers: m.multipliers().len(),
    }
}

/// Each output's function at the parameter values, printed.
pub fn output_functions(a: &Analysis) -> Vec<String> {
    let cas = a.model.cas();
    a.model
        .outputs()
        .iter()
        .map(|o| cas.print(o.expr))
        .collect()
}

/// Each parameter: its name, its exact value printed, and that value as a number.
pub fn parameters(a: &Analysis) -> Vec<(String, String, f64)> {
    let cas = a.model.cas();
    a.model
        .parameters()
        .iter()
        .map(|p| {
            let f = cas.eval_constant(p.value).unwrap_or(f64::NAN);
            (p.name.clone(), cas.print(p.value), f)
        })
        .collect()
}

/// P printed entry by entry, row by row.
pub fn p_entries(a: &Analysis) -> Vec<Vec<String>> {
    let cas = a.model.cas();
    (0..a.p.rows())
        .map(|i| (0..a.p.cols()).map(|j| cas.print(a.p.get(i, j))).collect())
        .collect()
}

/// The equilibrium linearized about, by name.
pub fn equilibrium(a: &Analysis) -> Vec<(String, f64)> {
    a.equilibrium
        .iter()
        .map(|(s, v)| (a.model.name_of(*s).to_owned(), *v))
        .collect()
}

/// `(k2 + d2*s) / (m1*m2*s^4 + ...)`: each polynomial in descending powers of s, the
/// coefficients printed by servo-cas.
pub fn transfer_function(tf: &TransferFunction) -> String {
    format!(
        "({}) / ({})",
        polynomial_text(&tf.cas, &tf.numerator),
        polynomial_text(&tf.cas, &tf.denominator)
    )
}

/// `c_n s^n + … + c_0`, highest power first, zero terms left out.
fn polynomial_text(cas: &Cas, coeffs: &[servo_cas::ExprId]) -> String {
    let mut out = String::new();
    for (k, c) in coeffs.iter().enumerate().rev() {
        if cas.is_zero_literal(*c) {
            continue;
        }
        let (sign, text, is_sum) = match cas.as_number(*c) {
            Some(r) if r < &servo_cas::Rational::from_integer(0.into()) => {
                // A number prints the same in any arena.
                let mut scratch = Cas::new();
                let m = scratch.number(-r.clone());
                ("-", scratch.print(m), false)
            }
            _ => (
                "+",
                cas.print(*c),
                matches!(cas.node(*c), servo_cas::Node::Add(_)),
            ),
        };
        let coefficient = if is_sum { format!("({text})") } else { text };
        let power = match k {
            0 => String::new(),
            1 => "s".to_owned(),
            _ => format!("s^{k}"),
        };
        let term = match (coefficient.as_str(), power.is_empty()) {
            (c, true) => c.to_owned(),
            ("1", false) => power,
            (c, false) => format!("{c}*{power}"),
        };
        if out.is_empty() {
            if sign == "-" {
                out.push('-');
            }
        } else {
            out.push_str(&format!(" {sign} "));
        }
        out.push_str(&term);
    }
    if out.is_empty() {
        out.push('0');
    }
    out
}

/// A plain-words verdict, e.g. "tangential realization, flat: the inverse is algebraic;
/// DAE index 5; the reference must be C⁴".
pub fn verdict(a: &Analysis) -> String {
    let inner = if a.flat {
        "flat: the inverse is algebraic".to_owned()
    } else {
        let stability = match a.minimum_phase {
            Some(true) => "minimum phase: the zero dynamics are asymptotically stable",
            Some(false) if a.zero_dynamics_eigenvalues.iter().any(|z| is_unstable(*z)) => {
                "not minimum phase: the zero dynamics are unstable"
            }
            Some(false) => {
                "not minimum phase: zeros on the imaginary axis (the zero dynamics are only marginally stable)"
            }
            None => "stability of the zero dynamics unknown",
        };
        format!(
            "internal dynamics of dimension {} ({stability})",
            a.internal_dynamics_dim
        )
    };
    format!(
        "{} realization, {inner}; DAE index {}; the reference must be C{}",
        a.realization.as_str(),
        a.dae_index,
        superscript(a.reference_smoothness())
    )
}

fn superscript(n: usize) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    n.to_string()
        .chars()
        .map(|c| DIGITS[c.to_digit(10).unwrap_or(0) as usize])
        .collect()
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Warning::IndexNotPredicted { index, predicted } => write!(
                f,
                "the index by reduction ({index}) differs from the relative degree's prediction ({predicted})"
            ),
            Warning::EquilibriumOffZero { outputs } => write!(
                f,
                "there is no equilibrium with the outputs at zero; P_numeric and the zeros are taken at the equilibrium with every output at {outputs}"
            ),
            Warning::NoEquilibrium { why } => write!(
                f,
                "no equilibrium with the outputs at zero was found ({why}); P_numeric and the zeros are taken at the origin"
            ),
            Warning::CouplingLosesRank {
                at_equilibrium,
                generic,
            } => write!(
                f,
                "P loses rank at the initial equilibrium (rank {at_equilibrium} there, {generic} generically)"
            ),
            Warning::ZeroPolynomialVanishes => f.write_str(
                "the linearization's zero polynomial vanishes identically (the linearized outputs are not independent)",
            ),
            Warning::UncertainZeros { degree, zeros } => {
                let list: Vec<String> = zeros
                    .iter()
                    .map(|(z, e)| format!("{:.3e}{:+.3e}i (±{e:.1e})", z[0], z[1]))
                    .collect();
                write!(
                    f,
                    "the zeros are roots of a polynomial of degree {degree} and the sign of the real part of {} of them is within rounding error ({}); minimum phase is left undecided",
                    zeros.len(),
                    list.join(", ")
                )
            }
            Warning::ZeroCount { zeros, internal } => write!(
                f,
                "the linearization at the equilibrium has {zeros} finite zeros, but the internal dynamics has dimension {internal} (the relative degree changes at the equilibrium), so whether the zero dynamics is stable is left undecided"
            ),
        }
    }
}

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
    let n = names(a);
    let _ = writeln!(out, "model {}", a.model.name());
    let _ = writeln!(out, "  coordinates        {}", list(&n.coordinates));
    if !n.states.is_empty() {
        let _ = writeln!(out, "  states             {}", list(&n.states));
    }
    let _ = writeln!(out, "  inputs             {}", list(&n.inputs));
    let outputs: Vec<String> = n
        .outputs
        .iter()
        .zip(output_functions(a))
        .map(|(n, f)| format!("{n} = {f}"))
        .collect();
    let _ = writeln!(out, "  outputs            {}", list(&outputs));
    if n.multipliers > 0 {
        let _ = writeln!(
            out,
            "  multipliers        {} (one per geometric constraint)",
            n.multipliers
        );
    }
    let params: Vec<String> = parameters(a)
        .iter()
        .map(|(n, v, _)| format!("{n} = {v}"))
        .collect();
    let _ = writeln!(out, "  parameters         {}", list(&params));
    let _ = writeln!(out);
    let rows: Vec<String> = p_entries(a)
        .iter()
        .map(|r| format!("[{}]", r.join(", ")))
        .collect();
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
        n.outputs.len(),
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
    let nmp = a.non_minimum_phase();
    if let Some(g) = &a.transfer_function {
        let _ = writeln!(out, "  G(s)               {}", transfer_function(g));
    }
    if let Some(g) = &a.symbolic_transfer_function {
        let _ = writeln!(out, "  G(s), symbolic     {}", transfer_function(g));
    }
    if !a.equilibrium.is_empty() {
        let eq: Vec<String> = equilibrium(a)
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
    let _ = writeln!(out, "{}", verdict(a));
    if let Some(line) = unstable_sentence(&nmp) {
        let _ = writeln!(out, "{line}");
    }
    if let Some(line) = marginal_sentence(&nmp) {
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

/// "non-minimum phase: unstable zeros 5 — …", where there are such zeros.
pub fn unstable_sentence(nmp: &NonMinimumPhase) -> Option<String> {
    (!nmp.unstable.is_empty()).then(|| {
        format!(
            "non-minimum phase: unstable zero{} {} — the inverse model cannot be integrated forward in time (its internal dynamics grows without bound); {}",
            if nmp.unstable.len() == 1 { "" } else { "s" },
            format_zeros(&nmp.unstable),
            if nmp.marginal.is_empty() {
                "stable inversion gives the bounded, non-causal inverse (`servo solve --stable-inversion`: the input starts before the motion and settles after it)"
            } else {
                "and with zeros on the imaginary axis no bounded inverse exists either"
            }
        )
    })
}

/// "not minimum phase: zeros on the imaginary axis ±2.236068i — …", where there are such
/// zeros.
pub fn marginal_sentence(nmp: &NonMinimumPhase) -> Option<String> {
    (!nmp.marginal.is_empty()).then(|| {
        format!(
            "not minimum phase: zero{} on the imaginary axis {} — the internal dynamics of the inverse model does not decay (it oscillates, or drifts where a zero is at 0 or repeated); forward integration keeps every initial error",
            if nmp.marginal.len() == 1 { "" } else { "s" },
            format_zeros(&nmp.marginal)
        )
    })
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
