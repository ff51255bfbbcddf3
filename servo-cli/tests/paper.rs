//! `servo paper`: the report's tables hold the seed's values (Tables 1 and 4, Sect. 4.4, the
//! f = 4 chain near 0.06 N) and every figure is written as SVG.

mod support;

use support::{scratch_path, servo};

#[test]
fn paper_writes_the_report_and_the_figures() {
    // Not created beforehand: `servo paper` creates its output directory itself.
    let dir = scratch_path("paper");
    let (ok, _, stderr) = servo(&["paper", "--out", dir.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    assert!(stderr.contains("[9/9]"), "progress is shown: {stderr}");
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    // Table 1 (seed): r, index, internal dynamics per case.
    for row in [
        "| 1 | alpha = 90° | d = 1 > 0 | 1/2 | orthogonal | 2 | 3 | 2 |",
        "| 2 | 0° < alpha < 90° (45°) | d = 0 | 1/3 | orthogonal | 2 | 3 | 2 |",
        "| 3 | alpha = 0° | d = 1 > 0 | 0 | tangential | 3 | 4 | 1 |",
        "| 3 | alpha = 0° | d = 0 | 0 | tangential | 4 | 5 | diff. flat |",
        // Table 4.
        "| 1 | alpha = 90° | d_i = 1 > 0 | 0 | tangential | 3 | 4 | 3 |",
        "| 3 | alpha = 0° | d_i = 0 | 0 | tangential | 6 | 7 | diff. flat |",
        // Sect. 4.4.
        "| velocity, zero order (Eq. 4.81) | 1 | 2 |",
        "| velocity, second order (Eq. 4.87, lag on the velocity) | 3 | 4 |",
    ] {
        assert!(report.contains(row), "missing row {row}");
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
    ] {
        let svg = std::fs::read_to_string(dir.join(fig)).unwrap_or_else(|e| panic!("{fig}: {e}"));
        assert!(svg.starts_with("<svg") && svg.contains("Fig."), "{fig}");
        assert!(report.contains(fig), "{fig} is referenced in the report");
    }
    std::fs::remove_dir_all(&dir).ok();
}
