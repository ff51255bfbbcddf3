//! Reading input files with a bound: a model or CSV file is read up to a size limit, so
//! `servo analyze /dev/zero` or a 50 MB one-line model is refused at once instead of growing
//! without bound. A UTF-8 byte-order mark at the start is dropped.

use std::io::Read;
use std::path::Path;

/// The largest model file read (a large generated model is a few hundred kB).
pub const MAX_MODEL_BYTES: u64 = 4 << 20;

/// The largest CSV file read (inputs of `simulate`, samples of `--traj z=@file`).
pub const MAX_CSV_BYTES: u64 = 256 << 20;

/// The text of `path`, at most `limit` bytes; `what` names it in errors.
pub fn read(path: &Path, limit: u64, what: &str) -> Result<String, String> {
    let shown = path.display();
    let file = std::fs::File::open(path).map_err(|e| format!("error: cannot read {shown}: {e}"))?;
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("error: cannot read {shown}: {e}"))?;
    if bytes.len() as u64 > limit {
        return Err(format!(
            "error: {shown} is larger than {} MiB, the limit for a {what}",
            limit >> 20
        ));
    }
    let text = String::from_utf8(bytes).map_err(|e| {
        format!(
            "error: {shown} is not valid UTF-8 text (at byte {})",
            e.utf8_error().valid_up_to()
        )
    })?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_owned(),
        None => text,
    })
}

/// A model's text given in-process instead of read from its file (the Python package's
/// `Model.load(source)`), and the name messages show for it.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Source {
    /// The name in messages (`<source>`).
    pub name: String,
    /// The text.
    pub text: String,
}

/// The model text of `file`, or the one given; and its name for messages.
pub fn model_text(file: &Path, given: Option<&Source>) -> Result<(String, String), String> {
    match given {
        Some(s) => Ok((s.name.clone(), s.text.clone())),
        None => Ok((
            file.display().to_string(),
            read(file, MAX_MODEL_BYTES, "model file")?,
        )),
    }
}
