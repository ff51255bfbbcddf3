//! `servo._servo`, the native part of the Python package: the CLI's commands in-process
//! (`servo_cli::api`, the same code, so the results equal the CLI's to the last printed
//! digit), with the GIL released while they run, and the CSV they write as numpy arrays.
//! The Python layer (`python/servo/__init__.py`) gives them their API.

use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A solve's checks as numbers: (largest constraint residual, largest Newton residual,
/// largest tracking error of the forward simulation), `None` where there is none.
type Checks = (Option<f64>, Option<f64>, Option<f64>);

/// Run `servo COMMAND MODEL OPTIONS…` in-process, the GIL released: `(status, message,
/// output, checks)` with DESIGN.md's exit status (0, 1, 2 or 3), the failure's message, what
/// the command wrote (CSV, JSON, code) and a solve's checks. With `source`, `model` is the
/// name messages show for it.
#[pyfunction]
#[pyo3(signature = (command, model, source, options))]
fn run(
    py: Python<'_>,
    command: String,
    model: String,
    source: Option<String>,
    options: Vec<String>,
) -> (u8, String, String, Checks) {
    let outcome = py.detach(|| servo_cli::api::run(&command, &model, source.as_deref(), &options));
    let c = outcome.checks;
    (
        outcome.status,
        outcome.message,
        outcome.output,
        (c.constraint_residual, c.newton_residual, c.tracking_error),
    )
}

/// The columns of a CSV the commands write, as `{name: float64 array}` in column order.
#[pyfunction]
fn columns<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyDict>> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| pyo3::exceptions::PyValueError::new_err("an empty table"))?
        .split(',')
        .collect();
    let mut data: Vec<Vec<f64>> = vec![Vec::new(); header.len()];
    for (i, line) in lines.filter(|l| !l.trim().is_empty()).enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != header.len() {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "row {}: {} fields for {} columns",
                i + 1,
                fields.len(),
                header.len()
            )));
        }
        for (column, field) in data.iter_mut().zip(fields) {
            column.push(field.trim().parse::<f64>().map_err(|_| {
                pyo3::exceptions::PyValueError::new_err(format!(
                    "row {}: `{field}` is not a number",
                    i + 1
                ))
            })?);
        }
    }
    let out = PyDict::new(py);
    for (name, column) in header.iter().zip(data) {
        let array: Bound<'py, PyArray1<f64>> = column.into_pyarray(py);
        out.set_item(*name, array)?;
    }
    Ok(out)
}

#[pymodule]
fn _servo(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(columns, m)?)?;
    Ok(())
}
