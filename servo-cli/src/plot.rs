//! SVG plots of a solution: one panel per group of signals over time (plotters, SVG backend
//! only, no system libraries). Written through a temporary file and a rename.

use plotters::prelude::*;

/// A panel: title, y-axis label (with unit), and named series of (t, value).
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// The y-axis label.
    pub y_label: String,
    /// (legend name, points).
    pub series: Vec<(String, Vec<(f64, f64)>)>,
}

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(127, 127, 127),
];

/// A linear-axis tick: no "-0.0", at most 4 significant digits.
fn tick(v: &f64) -> String {
    if v.abs() < 1e-12 {
        "0".to_owned()
    } else {
        let s = format!("{:.4}", v);
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_owned()
    }
}

/// Draw the panels stacked vertically into an SVG file at `path`.
pub fn write_svg(path: &std::path::Path, title: &str, panels: &[Panel]) -> Result<(), String> {
    let mut svg = String::new();
    {
        let height = 60 + 300 * panels.len() as u32;
        let root = SVGBackend::with_string(&mut svg, (900, height)).into_drawing_area();
        let fail =
            |e: &dyn std::fmt::Display| format!("error: cannot draw {}: {e}", path.display());
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let root = root
            .titled(title, ("sans-serif", 22))
            .map_err(|e| fail(&e))?;
        let areas = root.split_evenly((panels.len().max(1), 1));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            let (mut t0, mut t1, mut y0, mut y1) = (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            );
            for (_, pts) in &panel.series {
                for (t, y) in pts.iter().filter(|(t, y)| t.is_finite() && y.is_finite()) {
                    t0 = t0.min(*t);
                    t1 = t1.max(*t);
                    y0 = y0.min(*y);
                    y1 = y1.max(*y);
                }
            }
            if !t0.is_finite() {
                continue;
            }
            if t1 <= t0 {
                t1 = t0 + 1.0;
            }
            let pad = if y1 > y0 {
                0.05 * (y1 - y0)
            } else {
                0.5 + 0.05 * y0.abs()
            };
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, ("sans-serif", 16))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(70)
                .build_cartesian_2d(t0..t1, (y0 - pad)..(y1 + pad))
                .map_err(|e| fail(&e))?;
            chart
                .configure_mesh()
                .x_desc("t [s]")
                .y_desc(panel.y_label.as_str())
                .y_label_formatter(&tick)
                .draw()
                .map_err(|e| fail(&e))?;
            for (i, (name, pts)) in panel.series.iter().enumerate() {
                let color = COLORS[i % COLORS.len()];
                chart
                    .draw_series(LineSeries::new(
                        pts.iter()
                            .copied()
                            .filter(|(t, y)| t.is_finite() && y.is_finite()),
                        color.stroke_width(2),
                    ))
                    .map_err(|e| fail(&e))?
                    .label(name.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .border_style(BLACK)
                .background_style(WHITE.mix(0.8))
                .position(SeriesLabelPosition::UpperLeft)
                .draw()
                .map_err(|e| fail(&e))?;
        }
        root.present().map_err(|e| fail(&e))?;
    }
    crate::output::write(path, &svg)
}

/// How a series of a log–log plot is drawn: its colour, whether its line is dashed, and its
/// marker (0 circle, 1 triangle, 2 square), so that coinciding curves stay distinguishable.
#[derive(Debug, Clone, Copy, Default)]
pub struct Style {
    /// Index into the palette.
    pub color: usize,
    /// Dashed line.
    pub dashed: bool,
    /// Marker shape.
    pub marker: u8,
}

/// One log–log panel (e_max or κ against Δt), each series with its [`Style`].
pub fn write_loglog_styled(
    path: &std::path::Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
    styles: &[Style],
) -> Result<(), String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1000, 620)).into_drawing_area();
        let fail =
            |e: &dyn std::fmt::Display| format!("error: cannot draw {}: {e}", path.display());
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let ok = |p: &(f64, f64)| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite();
        let pts = series.iter().flat_map(|(_, p)| p.iter().filter(|p| ok(p)));
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64);
        for (x, y) in pts {
            x0 = x0.min(*x);
            x1 = x1.max(*x);
            y0 = y0.min(*y);
            y1 = y1.max(*y);
        }
        if !x0.is_finite() || !y0.is_finite() {
            return Err(format!("error: nothing to plot in {}", path.display()));
        }
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(16)
            .margin_right(170)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d(
                (x0 / 1.3..x1 * 1.3).log_scale(),
                (y0 / 2.0..y1 * 2.0).log_scale(),
            )
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_labels(6)
            .x_label_formatter(&|v| format!("{v}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(|e| fail(&e))?;
        for (i, (name, pts)) in series.iter().enumerate() {
            let st = styles.get(i).copied().unwrap_or_default();
            let color = COLORS[st.color % COLORS.len()];
            let good: Vec<(f64, f64)> = pts.iter().copied().filter(|p| ok(p)).collect();
            let line = color.stroke_width(2);
            let anno = if st.dashed {
                chart.draw_series(DashedLineSeries::new(good.iter().copied(), 8, 5, line))
            } else {
                chart.draw_series(LineSeries::new(good.iter().copied(), line))
            }
            .map_err(|e| fail(&e))?;
            let (dashed, marker) = (st.dashed, st.marker);
            anno.label(name.as_str()).legend(move |(x, y)| {
                // A line segment (short when dashed) with the series' marker on it.
                let seg: Vec<(i32, i32)> = if dashed {
                    vec![(0, 0), (7, 0)]
                } else {
                    vec![(0, 0), (18, 0)]
                };
                let base = EmptyElement::at((x, y)) + PathElement::new(seg, color.stroke_width(2));
                let show = |m: u8| {
                    if marker == m {
                        color.filled()
                    } else {
                        color.mix(0.0).filled()
                    }
                };
                base + TriangleMarker::new((9, 0), 5, show(1))
                    + Cross::new(
                        (9, 0),
                        4,
                        if marker == 2 {
                            color.stroke_width(2)
                        } else {
                            color.mix(0.0).stroke_width(0)
                        },
                    )
                    + Circle::new((9, 0), 3, show(0))
            });
            match st.marker {
                1 => chart.draw_series(
                    good.iter()
                        .map(|p| TriangleMarker::new(*p, 6, color.filled())),
                ),
                2 => chart.draw_series(
                    good.iter()
                        .map(|p| Cross::new(*p, 5, color.stroke_width(2))),
                ),
                _ => chart.draw_series(good.iter().map(|p| Circle::new(*p, 4, color.filled()))),
            }
            .map_err(|e| fail(&e))?;
        }
        // The legend is drawn by hand in the reserved right margin, outside the plotting area,
        // so it never hides data however the curves run.
        let x = 1000 - 165;
        for (i, (name, _)) in series.iter().enumerate() {
            let st = styles.get(i).copied().unwrap_or_default();
            let color = COLORS[st.color % COLORS.len()];
            let y = 70 + 22 * i as i32;
            let end = if st.dashed { x + 8 } else { x + 22 };
            root.draw(&PathElement::new(
                vec![(x, y), (end, y)],
                color.stroke_width(2),
            ))
            .map_err(|e| fail(&e))?;
            if st.dashed {
                root.draw(&PathElement::new(
                    vec![(x + 14, y), (x + 22, y)],
                    color.stroke_width(2),
                ))
                .map_err(|e| fail(&e))?;
            }
            match st.marker {
                1 => root.draw(&TriangleMarker::new((x + 11, y), 5, color.filled())),
                2 => root.draw(&Cross::new((x + 11, y), 4, color.stroke_width(2))),
                _ => root.draw(&Circle::new((x + 11, y), 4, color.filled())),
            }
            .map_err(|e| fail(&e))?;
            root.draw(&Text::new(
                name.clone(),
                (x + 30, y - 7),
                ("sans-serif", 13),
            ))
            .map_err(|e| fail(&e))?;
        }
        root.present().map_err(|e| fail(&e))?;
    }
    crate::output::write(path, &svg)
}

/// Points in a plane (a root locus): each series as markers joined in order.
pub fn write_xy_svg(
    path: &std::path::Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<(), String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 620)).into_drawing_area();
        let fail =
            |e: &dyn std::fmt::Display| format!("error: cannot draw {}: {e}", path.display());
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for (x, y) in series
            .iter()
            .flat_map(|(_, p)| p.iter())
            .filter(|p| p.0.is_finite() && p.1.is_finite())
        {
            x0 = x0.min(*x);
            x1 = x1.max(*x);
            y0 = y0.min(*y);
            y1 = y1.max(*y);
        }
        if !x0.is_finite() {
            return Err(format!("error: nothing to plot in {}", path.display()));
        }
        let (px, py) = (0.05 * (x1 - x0).max(1e-3), 0.05 * (y1 - y0).max(1e-3));
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d((x0 - px)..(x1 + px), (y0 - py)..(y1 + py))
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .draw()
            .map_err(|e| fail(&e))?;
        for (i, (name, pts)) in series.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 3, color.filled())))
                .map_err(|e| fail(&e))?
                .label(name.as_str())
                .legend(move |(x, y)| Circle::new((x + 9, y), 4, color.filled()));
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.85))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(|e| fail(&e))?;
        root.present().map_err(|e| fail(&e))?;
    }
    crate::output::write(path, &svg)
}
