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
    s.to_owned()
}
