//! How long `servo_model!` takes to expand: the macro's whole work (parse, lower, analyse,
//! formulate, differentiate, compile programs, emit tokens) on the chain of `models/chain.servo`
//! for several f, median of repeated runs. Prints one line per size:
//! `chain f=16 expand_ms=<median> tokens=<emitted tokens>`. With `collocated` among the
//! arguments it expands `models/chain_collocated.servo` instead (lines `chain_collocated f=…`).
//!
//! `cargo run --release -p servo-model --example expansion_time [-- [collocated] 2 4 16 32]`
use std::str::FromStr;
use std::time::Instant;

fn main() {
    let collocated = std::env::args().skip(1).any(|a| a == "collocated");
    let sizes: Vec<usize> = {
        let args: Vec<usize> = std::env::args()
            .skip(1)
            .filter_map(|a| a.parse().ok())
            .collect();
        if args.is_empty() {
            vec![2, 4, 8, 16]
        } else {
            args
        }
    };
    let (label, template) = if collocated {
        (
            "chain_collocated",
            include_str!("../../models/chain_collocated.servo"),
        )
    } else {
        ("chain", include_str!("../../models/chain.servo"))
    };
    assert!(
        template.contains("const f = 2;"),
        "the template declares `const f = 2;`"
    );
    for f in sizes {
        let src = template.replace("const f = 2;", &format!("const f = {f};"));
        let tokens = match proc_macro2::TokenStream::from_str(&src) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("cannot tokenize: {e}");
                std::process::exit(1);
            }
        };
        let runs = if f <= 16 { 7 } else { 3 };
        let mut times = Vec::new();
        let mut count = 0;
        for _ in 0..runs {
            let start = Instant::now();
            let out = servo_model::expand::expand(tokens.clone());
            times.push(start.elapsed().as_secs_f64() * 1e3);
            count = token_count(out);
        }
        times.sort_by(f64::total_cmp);
        println!(
            "{label} f={f} expand_ms={:.1} tokens={count} runs={runs}",
            times[times.len() / 2]
        );
    }
}

/// Every token of the expansion, groups opened.
fn token_count(ts: proc_macro2::TokenStream) -> usize {
    ts.into_iter()
        .map(|t| match t {
            proc_macro2::TokenTree::Group(g) => 2 + token_count(g.stream()),
            _ => 1,
        })
        .sum()
}
