//! `servo paper`: the report's tables hold the seed's values (Tables 1 and 4, Sect. 4.4, as
//! servo-seed records them; the f = 4 chain near 0.06 N), every figure is written as SVG,
//! and the progress count is right.

mod support;

use servo_seed::experiments::{ACTUATORS, StructureCase, TABLE_1, TABLE_4};
use support::{scratch_path, servo};

/// The report's line for a row of Table 1 or 4.
fn table_row(c: &StructureCase) -> String {
    let internal = c
        .internal
        .map_or("diff. flat".to_owned(), |n| n.to_string());
    format!(
        "| {} | {} | {} | {} | {} | {} | {} | {internal} |",
        c.case,
        c.angle,
        c.damping,
        c.p,
        c.realization.as_str(),
        c.relative_degree,
        c.index
    )
}

#[test]
fn paper_writes_the_report_and_the_figures() {
    // Not created beforehand: `servo paper` creates its output directory itself.
    let dir = scratch_path("paper");
    let (ok, _, stderr) = servo(&["paper", "--out", dir.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    // Progress: [1/N] … [N/N], one line per section, in order.
    let progress: Vec<&str> = stderr.lines().filter(|l| l.starts_with('[')).collect();
    let n = progress.len();
    assert!(n > 1, "progress is shown: {stderr}");
    for (i, line) in progress.iter().enumerate() {
        assert!(
            line.starts_with(&format!("[{}/{n}] ", i + 1)),
            "progress line {} of {n}: {line}",
            i + 1
        );
    }
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    // Tables 1 and 4 (seed): P, realization, r, index, internal dynamics per case.
    for c in TABLE_1.iter().chain(&TABLE_4) {
        let row = table_row(c);
        assert!(report.contains(&row), "missing row {row}");
    }
    // Sect. 4.4: r and the index r + 1.
    for a in ACTUATORS {
        let r = a.relative_degree;
        let row = format!("| {} | {r} | {} |", a.name, r + 1);
        assert!(report.contains(&row), "missing row {row}");
    }
    assert!(
        !report.contains("disagrees"),
        "the redundant model agrees with the minimal one"
    );
    // The chain with f = 4 at Δt = 0.1 (original form): the seed's e_max ≈ 0.06 N.
    let line = report
        .lines()
        .find(|l| l.starts_with("| 4 | orig |"))
        .expect("f = 4 row");
    let e: f64 = line.split('|').nth(4).unwrap().trim().parse().unwrap();
    assert!((0.02..0.18).contains(&e), "{line}");
    for fig in [
        "fig04_mass_on_car.svg",
        "fig05_mass_on_car_emax.svg",
        "fig06_mass_on_car_noise.svg",
        "fig08_root_locus.svg",
        "fig09_extended.svg",
        "fig10_internal_dt001.svg",
        "fig11_internal_dt01.svg",
        "fig13_chain.svg",
        "fig14_chain_emax.svg",
        "fig15_chain_condition.svg",
        "stable_inversion.svg",
    ] {
        let svg = std::fs::read_to_string(dir.join(fig)).unwrap_or_else(|e| panic!("{fig}: {e}"));
        assert!(
            svg.starts_with("<svg") && (svg.contains("Fig.") || svg.contains("Stable")),
            "{fig}"
        );
        assert!(report.contains(fig), "{fig} is referenced in the report");
    }
    std::fs::remove_dir_all(&dir).ok();
}
