//! Where results go, written so that nothing is lost or destroyed:
//!
//! - **stdout**: a write error is an error (a full disk: `error: cannot write to stdout`),
//!   and a closed pipe (`servo analyze --json | head`) ends the command quietly (the error
//!   [`QUIET`], which `main` does not print), never a panic;
//! - **a regular file**: written to a temporary file beside it and renamed into place, so a
//!   failure (or a signal, see [`TempGuard`]) leaves the old file whole; the new file keeps
//!   the old one's permissions and, where allowed, its owner; a file with other hard links is
//!   rewritten in place instead, so the links keep seeing it;
//! - **a symbolic link**: the file it points to is written, the link stays;
//! - **a special file** (`/dev/null`, `/dev/stdout`, a FIFO): written directly, never
//!   replaced by a regular file;
//! - `-`: stdout.
//!
//! [`check_paths`] refuses, before any work, an output that is the same file as an input or
//! as another output, and one that cannot be written (a directory, a path in a directory that
//! does not exist or may not be written): a command then writes nothing rather than one
//! output in full and an error for the next.

use std::ffi::CString;
use std::fs;
use std::io::{ErrorKind, Write};
use std::os::unix::ffi::OsStrExt;
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicPtr, Ordering};

/// The error of a command whose reader went away (a closed pipe): exit status 1, no message.
pub const QUIET: &str = "";

/// Write `text` to stdout.
pub fn to_stdout(text: &str) -> Result<(), String> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|e| match e.kind() {
            ErrorKind::BrokenPipe => QUIET.to_owned(),
            _ => format!("error: cannot write to stdout: {e}"),
        })
}

/// Whether `path` means stdout.
pub fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// The identity of an existing file (device and inode), following symbolic links.
fn identity(path: &Path) -> Option<(u64, u64)> {
    fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

/// Where a path that may not exist yet would be: its parent canonicalized, then its name.
fn location(path: &Path) -> Option<PathBuf> {
    if let Ok(p) = fs::canonicalize(path) {
        return Some(p);
    }
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    Some(fs::canonicalize(parent).ok()?.join(path.file_name()?))
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (identity(a), identity(b)) {
        (Some(x), Some(y)) => x == y,
        _ => location(a).is_some_and(|l| Some(l) == location(b)),
    }
}

/// Refuse outputs that would overwrite an input or each other (`--out m.servo`,
/// `--out x --plot x`), more than one output on stdout, and outputs that cannot be written
/// ([`writable`]). `inputs` and `outputs` pair each path with the option that named it.
/// Special files (`/dev/null`) may be named twice.
pub fn check_paths(inputs: &[(&str, &Path)], outputs: &[(&str, &Path)]) -> Result<(), String> {
    for (i, (option, out)) in outputs.iter().enumerate() {
        if is_stdout(out) {
            if let Some((other, _)) = outputs[..i].iter().find(|(_, o)| is_stdout(o)) {
                return Err(format!(
                    "error: `{other} -` and `{option} -` both write to stdout"
                ));
            }
            continue;
        }
        for (what, input) in inputs {
            if same_file(out, input) {
                return Err(format!(
                    "error: `{option} {}` is the {what} {} itself: it would be overwritten, so nothing was done",
                    out.display(),
                    input.display()
                ));
            }
        }
        let special = fs::metadata(out).is_ok_and(|m| !m.is_file());
        if let Some((other, _)) = outputs[..i]
            .iter()
            .find(|(_, o)| !is_stdout(o) && !special && same_file(o, out))
        {
            return Err(format!(
                "error: `{other}` and `{option}` name the same file {}: one would overwrite the other, so nothing was done",
                out.display()
            ));
        }
    }
    // Every output is checked before the first is written: `--out good.csv --plot
    // nodir/x.svg` wrote good.csv in full, then failed.
    for (option, out) in outputs.iter().filter(|(_, o)| !is_stdout(o)) {
        writable(out).map_err(|why| {
            format!(
                "error: `{option} {}`: cannot write it: {why}, so nothing was done",
                out.display()
            )
        })?;
    }
    Ok(())
}

/// Whether `path` can be written as [`Stream::open`] writes it, checked before any work: not
/// a directory; an existing file (a device, a FIFO, a file with other hard links) that may be
/// written, or, for a file replaced by a temporary beside it and for a new file (through a
/// dangling symbolic link: the file it names), a directory that exists and may be written.
/// The reason when not.
fn writable(path: &Path) -> Result<(), String> {
    let shown = path.display();
    match fs::metadata(path) {
        Ok(m) if m.is_dir() => return Err(format!("{shown} is a directory")),
        // Written in place.
        Ok(m) if !m.is_file() || m.nlink() > 1 => {
            return if access(path, libc::W_OK) {
                Ok(())
            } else {
                Err(format!("{shown} may not be written"))
            };
        }
        _ => {}
    }
    if path.as_os_str().as_bytes().ends_with(b"/") {
        return Err(format!("{shown} names a directory (it ends in `/`)"));
    }
    if path.file_name().is_none() {
        return Err(format!("`{shown}` names no file"));
    }
    // The file that is created or replaced: what the symbolic links lead to.
    let target = match fs::canonicalize(path) {
        Ok(p) => p,
        Err(_) => {
            let mut target = path.to_path_buf();
            for _ in 0..40 {
                match fs::symlink_metadata(&target) {
                    Ok(m) if m.file_type().is_symlink() => {
                        let Ok(link) = fs::read_link(&target) else {
                            break;
                        };
                        target = match target.parent() {
                            Some(parent) if link.is_relative() => parent.join(link),
                            _ => link,
                        };
                    }
                    _ => break,
                }
            }
            target
        }
    };
    let dir = target
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    match fs::metadata(dir) {
        Ok(m) if m.is_dir() => {
            if access(dir, libc::W_OK | libc::X_OK) {
                Ok(())
            } else {
                Err(format!(
                    "the directory {} may not be written",
                    dir.display()
                ))
            }
        }
        Ok(_) => Err(format!("{} is not a directory", dir.display())),
        Err(e) if e.kind() == ErrorKind::NotFound => {
            Err(format!("the directory {} does not exist", dir.display()))
        }
        Err(e) => Err(format!("cannot reach the directory {}: {e}", dir.display())),
    }
}

/// `access(2)`: whether the process may use `path` as `mode` says (`W_OK`, …).
fn access(path: &Path, mode: libc::c_int) -> bool {
    let Ok(c) = CString::new(path.as_os_str().as_bytes()) else {
        return false;
    };
    // SAFETY: `c` is a NUL-terminated path that outlives the call.
    unsafe { libc::access(c.as_ptr(), mode) == 0 }
}

/// The temporary file being written, for the signal handler (null when there is none).
static TEMPORARY: AtomicPtr<libc::c_char> = AtomicPtr::new(std::ptr::null_mut());

/// Remove the registered temporary file, then die of the signal as if unhandled.
extern "C" fn on_signal(signal: libc::c_int) {
    let p = TEMPORARY.swap(std::ptr::null_mut(), Ordering::SeqCst);
    // SAFETY: unlink, signal and raise are async-signal-safe; `p` is a CString leaked by
    // `TempGuard::new` and reclaimed only after it is swapped out of TEMPORARY.
    unsafe {
        if !p.is_null() {
            libc::unlink(p);
        }
        libc::signal(signal, libc::SIG_DFL);
        libc::raise(signal);
    }
}

/// Install [`on_signal`] for SIGINT, SIGTERM and SIGHUP (once, at start).
pub fn install_signal_cleanup() {
    for signal in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: the handler only calls async-signal-safe functions.
        unsafe {
            libc::signal(signal, on_signal as *const () as libc::sighandler_t);
        }
    }
}

/// A temporary file registered for removal on a signal while it exists; dropping the guard
/// unregisters it (and removes the file unless it was renamed into place).
struct TempGuard {
    path: PathBuf,
    raw: *mut libc::c_char,
    kept: bool,
}

impl TempGuard {
    fn new(path: PathBuf) -> TempGuard {
        let raw = CString::new(path.as_os_str().as_bytes())
            .map(CString::into_raw)
            .unwrap_or(std::ptr::null_mut());
        TEMPORARY.store(raw, Ordering::SeqCst);
        TempGuard {
            path,
            raw,
            kept: false,
        }
    }
}

impl Drop for TempGuard {
    fn drop(&mut self) {
        let registered = TEMPORARY.swap(std::ptr::null_mut(), Ordering::SeqCst);
        if !self.kept {
            let _ = fs::remove_file(&self.path);
        }
        if !self.raw.is_null() && registered == self.raw {
            // SAFETY: `raw` came from CString::into_raw and is no longer registered.
            drop(unsafe { CString::from_raw(self.raw) });
        }
    }
}

/// Write `text` to `path` as the module documentation says.
pub fn write(path: &Path, text: &str) -> Result<(), String> {
    let mut stream = Stream::open(Some(path))?;
    stream.write(text)?;
    stream.commit()
}

/// Where a stream's text goes.
enum Sink {
    Stdout(std::io::BufWriter<std::io::Stdout>),
    /// A device, a FIFO, or a file with other hard links: written in place.
    Direct(std::io::BufWriter<fs::File>),
    /// A temporary file, renamed over `target` at commit, with `old`'s mode and owner.
    Temporary {
        file: std::io::BufWriter<fs::File>,
        guard: TempGuard,
        target: PathBuf,
        old: Option<Box<fs::Metadata>>,
    },
}

/// An output written piece by piece (a solve's rows as they are computed) and committed at
/// the end: a regular file appears whole at [`Stream::commit`] and not at all without it.
pub struct Stream {
    sink: Sink,
    shown: String,
}

impl Stream {
    /// Open `path` (stdout for `None` or `-`) as the module documentation says.
    pub fn open(path: Option<&Path>) -> Result<Stream, String> {
        let Some(path) = path.filter(|p| !is_stdout(p)) else {
            return Ok(Stream {
                sink: Sink::Stdout(std::io::BufWriter::new(std::io::stdout())),
                shown: "stdout".to_owned(),
            });
        };
        let shown = path.display().to_string();
        let fail = |e: std::io::Error| format!("error: cannot write {shown}: {e}");
        // The file the path ends at, symbolic links followed (`/dev/stdout` → a pipe).
        let sink = match fs::metadata(path) {
            Ok(m) if m.is_dir() => {
                return Err(format!("error: cannot write {shown}: it is a directory"));
            }
            // A device or a FIFO: written to, never replaced.
            Ok(m) if !m.is_file() => Sink::Direct(std::io::BufWriter::new(
                fs::OpenOptions::new()
                    .write(true)
                    .open(path)
                    .map_err(fail)?,
            )),
            // Other hard links must keep seeing the file: rewritten in place.
            Ok(m) if m.nlink() > 1 => Sink::Direct(std::io::BufWriter::new(
                fs::OpenOptions::new()
                    .write(true)
                    .truncate(true)
                    .open(path)
                    .map_err(fail)?,
            )),
            // Through a symbolic link the file it points to is replaced; the link stays.
            Ok(m) => temporary(&fs::canonicalize(path).map_err(fail)?, Some(m)).map_err(fail)?,
            Err(_) => {
                // A new file, or a dangling link: create what the link names.
                let mut target = path.to_path_buf();
                for _ in 0..40 {
                    match fs::symlink_metadata(&target) {
                        Ok(m) if m.file_type().is_symlink() => {
                            let link = fs::read_link(&target).map_err(fail)?;
                            target = match target.parent() {
                                Some(parent) if link.is_relative() => parent.join(link),
                                _ => link,
                            };
                        }
                        _ => break,
                    }
                }
                temporary(&target, None).map_err(fail)?
            }
        };
        Ok(Stream { sink, shown })
    }

    /// Append `text`.
    pub fn write(&mut self, text: &str) -> Result<(), String> {
        let r = match &mut self.sink {
            Sink::Stdout(w) => w.write_all(text.as_bytes()),
            Sink::Direct(w) => w.write_all(text.as_bytes()),
            Sink::Temporary { file, .. } => file.write_all(text.as_bytes()),
        };
        r.map_err(|e| self.error(e))
    }

    fn error(&self, e: std::io::Error) -> String {
        match (&self.sink, e.kind()) {
            (Sink::Stdout(_), ErrorKind::BrokenPipe) => QUIET.to_owned(),
            (Sink::Stdout(_), _) => format!("error: cannot write to stdout: {e}"),
            _ => format!("error: cannot write {}: {e}", self.shown),
        }
    }

    /// Finish: flush, and put a temporary file in place with the old file's mode and owner.
    pub fn commit(self) -> Result<(), String> {
        let shown = self.shown;
        let fail = |e: std::io::Error| format!("error: cannot write {shown}: {e}");
        match self.sink {
            Sink::Stdout(mut w) => w.flush().map_err(|e| match e.kind() {
                ErrorKind::BrokenPipe => QUIET.to_owned(),
                _ => format!("error: cannot write to stdout: {e}"),
            }),
            Sink::Direct(mut w) => w.flush().map_err(fail),
            Sink::Temporary {
                file,
                mut guard,
                target,
                old,
            } => {
                let f = file.into_inner().map_err(|e| fail(e.into_error()))?;
                if let Some(m) = &old {
                    f.set_permissions(fs::Permissions::from_mode(m.mode()))
                        .map_err(fail)?;
                    // Only root may give a file away; others keep their own ownership, as
                    // the old file (theirs) had.
                    let _ = std::os::unix::fs::fchown(&f, Some(m.uid()), Some(m.gid()));
                }
                drop(f);
                fs::rename(&guard.path, &target).map_err(fail)?;
                guard.kept = true;
                Ok(())
            }
        }
    }
}

/// A temporary file beside `target`, registered for removal on a signal.
fn temporary(target: &Path, old: Option<fs::Metadata>) -> std::io::Result<Sink> {
    let old = old.map(Box::new);
    let dir = target
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    // A temporary left by a killed run of the same process id is stale.
    let _ = fs::remove_file(&tmp);
    let guard = TempGuard::new(tmp.clone());
    let file = fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)?;
    Ok(Sink::Temporary {
        file: std::io::BufWriter::new(file),
        guard,
        target: target.to_path_buf(),
        old,
    })
}
