//! The files a command reads, so that no output ever replaces one of them, and the mechanism
//! kind chosen by `--mechanism` and `--params` together.
//!
//! [`register`] scans the command line once, before the subcommand runs: every argument that
//! names an existing file (also after `--flag=` and after a `csv:` profile prefix) is an
//! input, except the values of the output options [`OUTPUT_FLAGS`]. [`check_output`] then
//! refuses an output path that is an input, by path or by inode (a hard link, `./a` vs `a`).

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use sc_core::params::Kind;

use crate::error::{context, Result};

/// Options whose value is a path sc writes.
pub const OUTPUT_FLAGS: &[&str] = &["--out", "--plots", "--html", "--summary"];

static INPUTS: OnceLock<Vec<PathBuf>> = OnceLock::new();

/// The path an argument may name: the value after `--flag=`, a `csv:` profile's file.
fn candidate(arg: &str) -> &str {
    let arg = match arg.strip_prefix("--") {
        Some(rest) => rest.split_once('=').map_or(arg, |(_, v)| v),
        None => arg,
    };
    arg.strip_prefix("csv:").unwrap_or(arg)
}

/// The existing files among the arguments `args` (the program name excluded), the values of
/// [`OUTPUT_FLAGS`] excepted.
pub fn inputs_of(args: &[OsString]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut skip = false;
    for arg in args {
        let text = arg.to_string_lossy();
        if std::mem::take(&mut skip) {
            continue;
        }
        if OUTPUT_FLAGS.contains(&text.as_ref()) {
            skip = true;
            continue;
        }
        if OUTPUT_FLAGS
            .iter()
            .any(|f| text.starts_with(&format!("{f}=")))
        {
            continue;
        }
        let path = PathBuf::from(candidate(&text));
        if path.is_file() {
            out.push(path);
        }
    }
    out
}

/// Record the inputs of this run's command line (once; later calls do nothing) and check the
/// `--plots` directory against them.
pub fn register(args: &[OsString]) -> Result<()> {
    let inputs = INPUTS.get_or_init(|| inputs_of(args));
    let mut it = args.iter().map(|a| a.to_string_lossy().into_owned());
    while let Some(arg) = it.next() {
        let dir = match arg.strip_prefix("--plots") {
            Some("") => it.next(),
            Some(rest) => rest.strip_prefix('=').map(str::to_string),
            None => None,
        };
        let Some(dir) = dir else { continue };
        let dir = PathBuf::from(dir);
        check_output(&dir, "--plots")?;
        // The figures are PNG and SVG files in the directory.
        for input in inputs {
            let figure = input
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("png") || e.eq_ignore_ascii_case("svg"));
            let inside = input
                .parent()
                .zip(dir.canonicalize().ok())
                .is_some_and(|(p, d)| {
                    let p = if p.as_os_str().is_empty() {
                        Path::new(".")
                    } else {
                        p
                    };
                    p.canonicalize().is_ok_and(|p| p == d)
                });
            if figure && inside {
                return Err(format!(
                    "--plots {}: the directory holds the input {}, which a figure could \
                     replace; choose another directory",
                    dir.display(),
                    input.display()
                )
                .into());
            }
        }
    }
    Ok(())
}

/// Whether `a` and `b` are one file: the same path once resolved, or the same inode.
pub fn same_file(a: &Path, b: &Path) -> bool {
    if let (Ok(x), Ok(y)) = (a.canonicalize(), b.canonicalize()) {
        if x == y {
            return true;
        }
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
    }
    false
}

/// Refuse writing `target` (given as `flag`) when it is one of the registered inputs.
pub fn check_output(target: &Path, flag: &str) -> Result<()> {
    for input in INPUTS.get().into_iter().flatten() {
        if same_file(target, input) {
            return Err(format!(
                "{flag} {}: that is an input of this command ({}); sc never overwrites its \
                 input: choose another output file",
                target.display(),
                input.display()
            )
            .into());
        }
    }
    Ok(())
}

/// The mechanism kind: `--mechanism` if given, else the kind `--params` declares, else
/// slider_crank. Both given and disagreeing is an error naming both kinds.
pub fn mechanism_kind(mechanism: Option<&str>, params: Option<&Path>) -> Result<Kind> {
    let declared = params.map(kind_of_params).transpose()?;
    let Some(m) = mechanism else {
        return Ok(declared.unwrap_or(Kind::SliderCrank));
    };
    let kind =
        Kind::parse(m).ok_or_else(|| format!("--mechanism {m}: expected slider_crank or axis"))?;
    match (declared, params) {
        (Some(d), Some(path)) if d != kind => Err(format!(
            "--mechanism {} but the parameter file {} declares \"kind\": \"{}\": give \
             parameters of the --mechanism kind, or drop --mechanism",
            kind.name(),
            path.display(),
            d.name(),
        )
        .into()),
        _ => Ok(kind),
    }
}

/// The kind a parameter file declares (`"kind"`, slider_crank when absent); a UTF-8
/// byte-order mark is skipped.
pub fn kind_of_params(path: &Path) -> Result<Kind> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| context(format!("cannot read parameter file {}", path.display()), e))?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let value: serde_json::Value = serde_json::from_str(text)
        .map_err(|e| context(format!("{}: parameters JSON", path.display()), e))?;
    Kind::of_json(&value).map_err(|e| context(path.display().to_string(), e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inputs_are_the_existing_files_but_not_the_outputs() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.csv");
        let b = dir.path().join("b.json");
        std::fs::write(&a, "x").unwrap();
        std::fs::write(&b, "x").unwrap();
        let s = |p: &Path| p.display().to_string();
        let args: Vec<OsString> = [
            "identify".to_string(),
            s(&a),
            format!("--params={}", s(&b)),
            "--out".into(),
            s(&a),
            format!("csv:{}", s(&b)),
            "missing.csv".into(),
        ]
        .into_iter()
        .map(OsString::from)
        .collect();
        assert_eq!(inputs_of(&args), vec![a.clone(), b.clone(), b.clone()]);
        assert!(same_file(&a, &dir.path().join(".").join("a.csv")));
        assert!(!same_file(&a, &b));
    }

    #[test]
    fn a_kind_mismatch_names_both_kinds() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("p.json");
        std::fs::write(&p, "\u{feff}{\"kind\": \"slider_crank\"}").unwrap();
        let e = mechanism_kind(Some("axis"), Some(&p))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--mechanism axis") && e.contains("\"slider_crank\""),
            "{e}"
        );
        assert_eq!(mechanism_kind(None, Some(&p)).unwrap(), Kind::SliderCrank);
        assert_eq!(mechanism_kind(Some("axis"), None).unwrap(), Kind::Axis);
    }
}
