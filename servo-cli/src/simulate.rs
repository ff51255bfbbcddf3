//! `servo simulate FILE --inputs run.csv [--out sim.csv]`: the forward model under the input
//! columns of a solve's CSV (linear interpolation), from its first row's state. Prints how
//! closely the outputs follow the solve's outputs (the forward check).

use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `servo simulate`.
#[derive(clap::Args)]
pub struct Args {
    /// The `.servo` file.
    file: PathBuf,
    /// Which model of the file.
    #[arg(long)]
    model: Option<String>,
    /// A CSV with a `t` column and one column per input (e.g. `servo solve --out`).
    #[arg(long)]
    inputs: PathBuf,
    /// Radau IIA steps per sample interval (1 to 1000).
    #[arg(long, default_value_t = 4)]
    substeps: usize,
    /// Override a parameter.
    #[arg(long = "param", value_name = "NAME=VALUE")]
    params: Vec<String>,
    /// Override a structural size.
    #[arg(long = "const", value_name = "NAME=INTEGER")]
    consts: Vec<String>,
    /// Write the simulated CSV here (default: stdout).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write an SVG plot of the simulated outputs and coordinates here.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// The model's text given in-process (`servo_cli::api`) instead of read from `file`.
    #[arg(skip)]
    pub(crate) source: Option<crate::input::Source>,
}

/// A CSV table: header and numeric rows.
pub struct Csv {
    /// Column names.
    pub header: Vec<String>,
    /// Rows.
    pub rows: Vec<Vec<f64>>,
}

impl Csv {
    /// Parse; every field must be a number. Fields may be quoted (`"F"`, as spreadsheets
    /// write them); a column name that appears twice is an error (which one would be read?).
    pub fn parse(text: &str, shown: &str) -> Result<Csv, String> {
        let unquote = |s: &str| {
            let s = s.trim();
            s.strip_prefix('"')
                .and_then(|r| r.strip_suffix('"'))
                .unwrap_or(s)
                .to_owned()
        };
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .ok_or_else(|| format!("error: {shown} is empty"))?
            .split(',')
            .map(unquote)
            .collect();
        for (i, h) in header.iter().enumerate() {
            if let Some(j) = header[..i].iter().position(|g| g == h) {
                return Err(format!(
                    "error: {shown}:1: the column `{h}` appears twice (columns {} and {})",
                    j + 1,
                    i + 1
                ));
            }
        }
        let mut rows = Vec::new();
        for (i, line) in lines.enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let mut row = Vec::new();
            for (c, x) in line.split(',').enumerate() {
                let x = unquote(x);
                let v = x.parse::<f64>().map_err(|_| {
                    let column = header.get(c).map_or("beyond the header", String::as_str);
                    format!(
                        "error: {shown}:{}: `{}` (column {column}) is not a number",
                        i + 2,
                        x.trim()
                    )
                })?;
                row.push(v);
            }
            if row.len() != header.len() {
                return Err(format!(
                    "error: {shown}:{}: {} fields for {} columns",
                    i + 2,
                    row.len(),
                    header.len()
                ));
            }
            rows.push(row);
        }
        Ok(Csv { header, rows })
    }

    /// The column named `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }
}

/// The most Radau IIA steps per sample interval.
const MAX_SUBSTEPS: usize = 1000;

/// The most integration steps of one simulation (samples × substeps).
const MAX_SIMULATION_STEPS: usize = 20_000_000;

/// Run the command.
pub fn run(args: &Args) -> Result<(), String> {
    if !(1..=MAX_SUBSTEPS).contains(&args.substeps) {
        return Err(format!(
            "error: `--substeps {}`: the steps per sample interval must be 1 to {MAX_SUBSTEPS}",
            args.substeps
        ));
    }
    let mut outputs = Vec::new();
    if let Some(p) = &args.out {
        outputs.push(("--out", p.as_path()));
    }
    if let Some(p) = &args.plot {
        outputs.push(("--plot", p.as_path()));
    }
    crate::output::check_paths(
        &[
            ("model file", args.file.as_path()),
            ("inputs file", args.inputs.as_path()),
        ],
        &outputs,
    )?;
    let model = crate::analyze::load(
        &args.file,
        args.source.as_ref(),
        args.model.as_deref(),
        &args.params,
        &args.consts,
    )?;
    let shown = args.inputs.display().to_string();
    let text = crate::input::read(&args.inputs, crate::input::MAX_CSV_BYTES, "CSV file")?;
    let csv = Csv::parse(&text, &shown)?;
    let total = csv.rows.len().saturating_mul(args.substeps);
    if total > MAX_SIMULATION_STEPS {
        return Err(format!(
            "error: {} samples × `--substeps {}` are {total} steps, above the limit of {MAX_SIMULATION_STEPS}: take fewer substeps",
            csv.rows.len(),
            args.substeps
        ));
    }
    let (sim, error) = crate::forward::simulate_table(
        &model,
        &csv,
        &shown,
        args.substeps,
        crate::forward::Interpolation::Linear,
    )?;
    let mut out = String::new();
    let mut header = vec!["t".to_owned()];
    header.extend(sim.unknown_names.iter().cloned());
    header.extend(sim.output_names.iter().cloned());
    let _ = writeln!(out, "{}", header.join(","));
    let mut worst: f64 = 0.0;
    for (i, (t, w, z)) in sim.rows.iter().enumerate() {
        // The numbers of the solve CSV (docs/cli.md): `simulate` reads a solve's CSV and a
        // solve reads samples from either, so both write them alike.
        let mut fields = vec![crate::solve::number(*t)];
        fields.extend(w.iter().map(|v| crate::solve::number(*v)));
        fields.extend(z.iter().map(|v| crate::solve::number(*v)));
        let _ = writeln!(out, "{}", fields.join(","));
        // Compare with the input file's outputs when it has them (a solve's CSV has the
        // coordinates; the outputs are recomputed there too).
        for (name, zv) in sim.output_names.iter().zip(z) {
            if let Some(c) = csv.column(name) {
                worst = worst.max((zv - csv.rows[i][c]).abs());
            }
        }
    }
    match &args.out {
        Some(p) => crate::output::write(p, &out)?,
        None => crate::output::to_stdout(&out)?,
    }
    if let Some(path) = &args.plot {
        let pick = |names: &[String], offset: usize| -> Vec<(String, Vec<(f64, f64)>)> {
            names
                .iter()
                .enumerate()
                .map(|(j, n)| {
                    let pts = sim
                        .rows
                        .iter()
                        .map(|(t, w, z)| (*t, if offset == 0 { w[j] } else { z[j] }))
                        .collect();
                    (n.clone(), pts)
                })
                .collect()
        };
        let coords: Vec<String> = model.names(model.coordinates());
        let coord_series: Vec<(String, Vec<(f64, f64)>)> = pick(&sim.unknown_names, 0)
            .into_iter()
            .filter(|(n, _)| coords.contains(n))
            .collect();
        let panels = [
            crate::plot::Panel {
                title: "Simulated outputs".into(),
                y_label: "z".into(),
                series: pick(&sim.output_names, 1),
            },
            crate::plot::Panel {
                title: "Coordinates".into(),
                y_label: "y".into(),
                series: coord_series,
            },
        ];
        crate::plot::write_svg(
            path,
            &format!("{}: forward simulation", model.name()),
            &panels,
        )?;
    }
    if let Some(e) = error {
        return Err(format!("error: {e}; the rows before it were written"));
    }
    if sim.output_names.iter().any(|n| csv.column(n).is_some()) {
        eprintln!("largest difference between the simulated outputs and the file's: {worst:.3e}");
    }
    Ok(())
}
