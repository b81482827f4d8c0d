//! Where a subcommand writes its main output: standard output, or a file replaced atomically
//! (written to a temporary file in the target's directory, then renamed onto the target), so
//! a failed run never creates, truncates or half-writes the target.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use tempfile::NamedTempFile;

/// The temporary files of the open sinks, removed by [`remove_temporaries`] when the process
/// is interrupted (SIGINT, SIGTERM, SIGHUP), where no destructor runs.
static TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn track(path: &Path) {
    if let Ok(mut list) = TEMPORARIES.lock() {
        list.push(path.to_path_buf());
    }
}

fn untrack(path: &Path) {
    if let Ok(mut list) = TEMPORARIES.lock() {
        list.retain(|p| p != path);
    }
}

/// Remove every temporary file of an open sink (the signal handler's work).
pub fn remove_temporaries() {
    if let Ok(list) = TEMPORARIES.lock() {
        for p in list.iter() {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// On SIGINT, SIGTERM or SIGHUP: remove the temporary files, then exit with 130 (the
/// shell's code for an interrupted command). Installed once, by the first file sink, before
/// its temporary file exists: a run that writes only to standard output has nothing to
/// clean up, and does not start the handler's thread.
fn clean_up_on_signals() {
    static INSTALLED: std::sync::Once = std::sync::Once::new();
    INSTALLED.call_once(|| {
        let _ = ctrlc::set_handler(|| {
            remove_temporaries();
            eprintln!("sc: interrupted; no output written");
            std::process::exit(130);
        });
    });
}

use crate::error::{context, BoxError, Result};

/// An opened output: standard output, or a temporary file that becomes `path` on
/// [`Sink::write`]. Dropping a file sink unwritten removes the temporary file.
pub enum Sink {
    /// Standard output.
    Stdout,
    /// A temporary file next to the target.
    File {
        /// The target.
        path: PathBuf,
        /// The temporary file, in the target's directory.
        temp: NamedTempFile,
    },
}

impl Sink {
    /// Standard output for `None`; otherwise create the temporary file for `path` now, so an
    /// unwritable target fails before any work is done.
    pub fn open(path: Option<&Path>) -> Result<Sink> {
        match path {
            Some(path) => Sink::open_file(path, "--out"),
            None => Ok(Sink::Stdout),
        }
    }

    /// A file sink for `path`, given as the option `flag` (named when `path` is an input).
    pub fn open_file(path: &Path, flag: &str) -> Result<Sink> {
        crate::inputs::check_output(path, flag)?;
        let what = format!("cannot write {}", path.display());
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let name = match path.file_name() {
            Some(name) if !path.is_dir() => name.to_string_lossy(),
            _ => return Err(format!("{what}: it is a directory").into()),
        };
        if !dir.is_dir() {
            let msg = format!("{what}: the directory {} does not exist", dir.display());
            return Err(msg.into());
        }
        // The rename would replace a read-only file: refuse, as a plain write would.
        if std::fs::metadata(path).is_ok_and(|m| m.permissions().readonly()) {
            return Err(format!("{what}: it is read-only (sc does not replace it)").into());
        }
        clean_up_on_signals();
        let prefix = format!(".{name}.");
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".tmp");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // Like a plain `File::create`: 0o666 less the umask (tempfile's default is 0o600).
            builder.permissions(std::fs::Permissions::from_mode(0o666));
        }
        let temp = builder.tempfile_in(dir).map_err(|e| {
            let msg = format!(
                "{what}: cannot create a temporary file in {}",
                dir.display()
            );
            context(msg, e)
        })?;
        track(temp.path());
        Ok(Sink::File {
            path: path.to_path_buf(),
            temp,
        })
    }

    /// How the output is named in messages: the path, or `stdout`.
    pub fn name(&self) -> String {
        match self {
            Sink::Stdout => "stdout".to_string(),
            Sink::File { path, .. } => path.display().to_string(),
        }
    }

    /// Write everything with `write`, flush, and for a file move it onto the target. On any
    /// error the target is untouched and the temporary file is removed.
    pub fn write<E>(self, write: impl FnOnce(&mut dyn Write) -> Result<(), E>) -> Result<()>
    where
        E: Into<BoxError>,
    {
        let what = format!("cannot write {}", self.name());
        match self {
            Sink::Stdout => {
                let mut w = BufWriter::new(io::stdout().lock());
                write(&mut w).map_err(|e| context(&what, e))?;
                w.flush().map_err(|e| context(&what, e))
            }
            Sink::File { path, mut temp } => {
                let temp_path = temp.path().to_path_buf();
                let result = write_file(temp.as_file_mut(), write)
                    .map_err(|e| context(&what, e))
                    .and_then(|()| {
                        temp.persist(&path).map(drop).map_err(|e| {
                            let msg = format!("{what}: cannot rename the temporary file onto it");
                            context(msg, e.error)
                        })
                    });
                untrack(&temp_path);
                result
            }
        }
    }
}

fn write_file<E>(file: &mut File, write: impl FnOnce(&mut dyn Write) -> Result<(), E>) -> Result<()>
where
    E: Into<BoxError>,
{
    let mut w = BufWriter::new(&mut *file);
    write(&mut w).map_err(Into::into)?;
    w.flush()?;
    drop(w);
    file.sync_all()?;
    Ok(())
}

/// The sink of `--html FILE` (opened before any work, like `--out`), refusing the `--out`
/// target: one file cannot hold both.
pub fn html_sink(html: Option<&Path>, out: Option<&Path>) -> Result<Option<Sink>> {
    let Some(html) = html else {
        return Ok(None);
    };
    if let Some(out) = out {
        let same = match (std::path::absolute(html), std::path::absolute(out)) {
            (Ok(a), Ok(b)) => a == b,
            _ => html == out,
        } || crate::inputs::same_file(html, out);
        if same {
            return Err(format!(
                "--html {} and --out name the same file: give the page its own file",
                html.display()
            )
            .into());
        }
    }
    Sink::open_file(html, "--html").map(Some)
}

/// Write `page` to the `--html` sink, if any, and say where on standard error.
pub fn write_html(sink: Option<Sink>, page: Option<String>) -> Result<()> {
    if let (Some(sink), Some(page)) = (sink, page) {
        let name = sink.name();
        sink.write(|w| w.write_all(page.as_bytes()))?;
        eprintln!(
            "html report written to {name} ({} kB)",
            page.len().div_ceil(1000)
        );
    }
    Ok(())
}

/// Write `path` atomically with `write` (see [`Sink::write`]).
#[allow(dead_code)] // for the subcommands that write JSON results
pub fn write_atomically<E>(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> Result<(), E>,
) -> Result<()>
where
    E: Into<BoxError>,
{
    Sink::open(Some(path))?.write(write)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_write_leaves_the_target_and_no_temp_file() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.json");
        std::fs::write(&target, "keep me").unwrap();
        let err = write_atomically(&target, |w| {
            w.write_all(b"partial")?;
            Err::<(), _>(io::Error::other("boom"))
        })
        .unwrap_err();
        assert!(crate::error::report(&*err).contains("boom"));
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep me");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);

        write_atomically(&target, |w| w.write_all(b"new")).unwrap();
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "new");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_read_only_target_is_refused_and_kept() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("locked.csv");
        std::fs::write(&target, "keep me").unwrap();
        let mut perm = std::fs::metadata(&target).unwrap().permissions();
        perm.set_readonly(true);
        std::fs::set_permissions(&target, perm).unwrap();
        let err = Sink::open(Some(&target)).err().unwrap().to_string();
        assert!(err.contains("read-only"), "{err}");
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep me");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn missing_directory_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("no/such/out.csv");
        let err = Sink::open(Some(&target)).err().unwrap().to_string();
        assert!(
            err.contains("does not exist") && err.contains("no/such"),
            "{err}"
        );
    }
}
