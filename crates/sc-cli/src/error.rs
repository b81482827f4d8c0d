//! The CLI's error type (a boxed error with optional context) and the `error: ...` report.

use std::error::Error;
use std::fmt;

/// Any error of a subcommand.
pub type BoxError = Box<dyn Error + Send + Sync + 'static>;

/// Result of a subcommand.
pub type Result<T, E = BoxError> = std::result::Result<T, E>;

/// A message that explains what was being done, with the error that caused it.
#[derive(Debug)]
pub struct Context {
    message: String,
    source: BoxError,
}

/// Wrap `source` with `message`, which says what was being done.
pub fn context(message: impl Into<String>, source: impl Into<BoxError>) -> BoxError {
    Box::new(Context {
        message: message.into(),
        source: source.into(),
    })
}

impl fmt::Display for Context {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl Error for Context {
    fn source(&self) -> Option<&(dyn Error + 'static)> {
        Some(&*self.source)
    }
}

/// The error and its causes on one line, `a: b: c`. A cause whose text the message already
/// contains (sc-core's errors print their causes themselves) is not repeated.
pub fn report(err: &(dyn Error + 'static)) -> String {
    let mut message = err.to_string();
    let mut cause = err.source();
    while let Some(c) = cause {
        let text = c.to_string();
        if !message.contains(&text) {
            message.push_str(": ");
            message.push_str(&text);
        }
        cause = c.source();
    }
    message
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn report_appends_new_causes_only() {
        let io = std::io::Error::other("disk full");
        let e = context("cannot write a.csv", io);
        assert_eq!(report(&*e), "cannot write a.csv: disk full");
        let io = std::io::Error::other("disk full");
        let e = context("cannot write a.csv: disk full", io);
        assert_eq!(report(&*e), "cannot write a.csv: disk full");
    }
}
