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

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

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
    crate::write_atomically(path, &svg)
}
