//! Reading trace CSV files ([`Trace::read_csv_file`], [`Trace::read_csv_str`]).
//!
//! The rules (docs/formats.md#trace-csv: accept what can be accepted without guessing, say what was done,
//! reject the rest with a clear message):
//!
//! - **Header.** The first line that is not blank and does not start with `#` is the header. It
//!   must name the columns `t`, `theta` and `iq`; `omega`, `alpha`, `x_b` and `v_b` are optional.
//!   Any order; names are case-sensitive, surrounding whitespace is trimmed. A trace column may
//!   appear only once. Other columns (an unnamed or `index` column, anything else) are ignored,
//!   and a note names them. A preamble (non-comment lines before the header) is not guessed: the
//!   error lists the missing columns and what the "header" had, and points at a `#` comment line
//!   that names the required columns (a header written as a comment, as `numpy.savetxt` does).
//! - **Comments and blank lines** (lines starting with `#`, empty or all-blank lines, lines of
//!   empty fields) are skipped anywhere; a note counts them. Line numbers in messages are
//!   physical lines of the file, 1-based, these lines included.
//! - **Trailing commas.** An empty last header name (a trailing comma) is an ignored column.
//!   Rows may have more fields than the header only if the extra fields are empty.
//! - **Values.** Cells are trimmed. `t`, `theta` and `iq` need a finite number in every row.
//!   In `omega`, `alpha`, `x_b`, `v_b` an empty cell or `nan` (any case) means "not measured";
//!   a column missing in every row is `None`, a column missing in some rows only is dropped
//!   (`None`) with a note saying how many rows lacked it (the identification then estimates the
//!   derivatives itself, see [`crate::derivative`]). Other text, and infinities, are errors.
//!   A row too short to reach a trace column is an error.
//! - **Time** strictly increasing; at least [`ReadOptions::min_samples`] rows.
//! - **Encoder counts.** With [`ReadOptions::counts_per_rev`] = N, `theta` holds raw counts and
//!   becomes `theta = counts * 2 pi / N` rad. Only `theta` is converted: `omega` and `alpha`, if
//!   present, must already be in rad/s and rad/s^2 (the note says so).
//! - **Wrapped angles.** If `theta` (after any counts conversion) stays within [0, 2 pi] or
//!   within [-pi, pi] (to 1e-9 rad) and jumps by more than pi between consecutive samples at
//!   least once, it is unwrapped: multiples of 2 pi are added so that consecutive differences lie
//!   in (-pi, pi]. A note says so and how many jumps there were (raw counts wrapped at N are
//!   thus unwrapped too). A theta without such jumps is left as is; one with jumps that does not
//!   stay within one turn is left as is with a warning note (degrees? too slow a sample rate?).
//!
//! The CSV machinery (header, comments, blank lines, cells, line numbers, trailing commas) is
//! the column-schema core `trace::table`, shared with the axis reader ([`crate::trace::axis`])
//! and the `csv:` input profile ([`crate::input`]); this module adds the trace's columns, its
//! notes, the counts conversion and the unwrapping.

use std::f64::consts::{PI, TAU};
use std::path::Path;

use super::limits;
use super::table::{self, plural, Other, Schema, Spec, TableError};
use super::{Trace, TraceError};

/// Options of [`Trace::read_csv_file`] and [`Trace::read_csv_str`] (and of the axis reader,
/// [`super::AxisTrace::read_csv_file`], where `counts_per_rev` converts `q`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReadOptions {
    /// Encoder counts per revolution N, if `theta` holds raw counts: then
    /// `theta = counts * 2 pi / N` rad. Only `theta` is converted; `omega` and `alpha` must be in
    /// rad/s and rad/s^2. `None` (the default): `theta` is in rad.
    pub counts_per_rev: Option<f64>,
    /// Fewest data rows accepted (default 10).
    pub min_samples: usize,
    /// Seconds per unit of the file's `t` column (default 1: t in s; 1e-3 for milliseconds,
    /// 1e-6 for microseconds). The times are multiplied by it as they are read.
    pub time_scale: f64,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            counts_per_rev: None,
            min_samples: 10,
            time_scale: 1.0,
        }
    }
}

impl Trace {
    /// Read a trace CSV file (see [`crate::trace::read`] for the rules). Returns the trace and
    /// notes for the user saying what was done (skipped lines, ignored columns, dropped
    /// columns, counts converted, angles unwrapped); the notes are empty for a clean file.
    ///
    /// Errors name the file (as `path.display()`), the 1-based physical line and the 1-based
    /// column index with its header name.
    pub fn read_csv_file(
        path: &Path,
        opts: &ReadOptions,
    ) -> Result<(Trace, Vec<String>), TraceError> {
        let (name, data) = read_file(path)?;
        parse(&name, &data, opts)
    }

    /// [`Trace::read_csv_file`] for text in memory; `name` stands for the file in messages.
    ///
    /// ```
    /// use sc_core::{trace::ReadOptions, Trace};
    /// let text = "# rig 2\n,t,theta,iq,\n0,0,6.2,0.4,\n1,0.001,0.1,0.4,\n2,0.002,0.3,0.4,\n";
    /// let opts = ReadOptions { min_samples: 3, ..ReadOptions::default() };
    /// let (tr, notes) = Trace::read_csv_str(text, "rig2.csv", &opts)?;
    /// assert_eq!(tr.t, vec![0.0, 0.001, 0.002]);
    /// assert!((tr.theta[1] - (0.1 + std::f64::consts::TAU)).abs() < 1e-15); // unwrapped
    /// assert_eq!(tr.omega, None);
    /// for note in &notes {
    ///     println!("{note}");
    /// }
    /// assert_eq!(notes.len(), 4); // comment, index column, trailing commas, unwrapped
    ///
    /// let err = Trace::read_csv_str("t,theta,iq\n0,0,x\n", "bad.csv", &opts).unwrap_err();
    /// assert_eq!(err.to_string(), "bad.csv line 2, column 3 (`iq`): `x` is not a number");
    /// # Ok::<(), sc_core::trace::TraceError>(())
    /// ```
    pub fn read_csv_str(
        text: &str,
        name: &str,
        opts: &ReadOptions,
    ) -> Result<(Trace, Vec<String>), TraceError> {
        parse(name, text.as_bytes(), opts)
    }

    /// [`Trace::read_csv_file`] for the raw bytes of a file (not necessarily UTF-8: a cell
    /// that is not is an error naming its line and column); `name` stands for the file.
    pub fn read_csv_bytes(
        data: &[u8],
        name: &str,
        opts: &ReadOptions,
    ) -> Result<(Trace, Vec<String>), TraceError> {
        parse(name, data, opts)
    }
}

/// The trace columns, in file order of [`Trace::columns`].
const SCHEMA: Schema = Schema {
    columns: &[
        Spec::required(&["t"]).at_most(limits::T, "s"),
        Spec::required(&["theta"]).at_most(limits::ANGLE, "rad or counts"),
        Spec::optional(&["omega"]).at_most(limits::OMEGA, "rad/s"),
        Spec::optional(&["alpha"]).at_most(limits::ALPHA, "rad/s^2"),
        Spec::required(&["iq"]).at_most(limits::IQ, "A"),
        Spec::optional(&["x_b"]).at_most(limits::LENGTH, "m"),
        Spec::optional(&["v_b"]).at_most(limits::SPEED, "m/s"),
    ],
    reject_extra_fields: true,
    parse_others: false,
};

/// How the messages of a reader name its columns.
pub(super) struct Wording {
    /// The required columns, e.g. "t, theta, iq".
    pub required: &'static str,
    /// All columns, e.g. "t, theta, iq (and optionally omega, alpha, x_b, v_b)".
    pub columns: &'static str,
}

const WORDING: Wording = Wording {
    required: "t, theta, iq",
    columns: "t, theta, iq (and optionally omega, alpha, x_b, v_b)",
};

/// Turn a [`TableError`] of the CSV core into a [`TraceError`] naming `file`.
pub(super) fn trace_error(file: &str, wording: &Wording, e: TableError) -> TraceError {
    let file = file.to_string();
    match e {
        TableError::Empty => TraceError::File {
            file,
            problem: format!(
                "empty file (expected a header line with columns {})",
                wording.required
            ),
        },
        TableError::File(problem) => TraceError::File { file, problem },
        TableError::Cell {
            line,
            column,
            name,
            problem,
        } => TraceError::Cell {
            file,
            line,
            column,
            name,
            problem,
        },
        TableError::ExtraField {
            line,
            column,
            columns,
            text,
        } => TraceError::ExtraField {
            file,
            line,
            column,
            columns,
            text,
        },
        TableError::NotIncreasing { line, t, previous } => TraceError::NotIncreasing {
            file,
            line,
            t,
            previous,
        },
        TableError::Duplicate {
            line,
            column,
            first,
            second,
        } => TraceError::DuplicateColumn {
            file,
            line,
            column,
            first,
            second,
        },
        TableError::Aliases {
            line,
            names,
            first,
            second,
        } => TraceError::AliasedColumns {
            file,
            line,
            names,
            first,
            second,
        },
        TableError::Missing {
            line,
            missing,
            header,
            hint,
        } => TraceError::MissingColumns {
            file,
            line,
            missing,
            header: header
                .iter()
                .map(|h| format!("`{h}`"))
                .collect::<Vec<_>>()
                .join(", "),
            hint,
            columns: wording.columns,
        },
    }
}

/// The bytes of the file at `path`, and its name for messages (`path.display()`).
pub(super) fn read_file(path: &Path) -> Result<(String, Vec<u8>), TraceError> {
    let name = path.display().to_string();
    match std::fs::read(path) {
        Ok(data) => Ok((name, data)),
        Err(source) => Err(TraceError::Read { file: name, source }),
    }
}

/// Check [`ReadOptions::counts_per_rev`] and [`ReadOptions::time_scale`].
pub(super) fn check_options(file: &str, opts: &ReadOptions) -> Result<(), TraceError> {
    let s = opts.time_scale;
    if !(s.is_finite() && s > 0.0) {
        return Err(TraceError::Option {
            file: file.into(),
            option: "time_scale",
            value: s,
            reason: "must be a positive, finite number of seconds per unit of t",
        });
    }
    match opts.counts_per_rev {
        Some(n) if !(n.is_finite() && n > 0.0) => Err(TraceError::Option {
            file: file.into(),
            option: "counts_per_rev",
            value: n,
            reason: "must be a positive, finite number of encoder counts per revolution",
        }),
        _ => Ok(()),
    }
}

/// Apply [`ReadOptions::time_scale`] to the times (a note says so), and add a note on a
/// long sample period ([`super::limits::time_note`]).
pub(super) fn scale_time(t: &mut [f64], opts: &ReadOptions, notes: &mut Vec<String>) {
    if opts.time_scale != 1.0 {
        for x in t.iter_mut() {
            *x *= opts.time_scale;
        }
        notes.push(format!(
            "t converted to seconds: t = t_file * {:e} s",
            opts.time_scale
        ));
    }
    notes.extend(limits::time_note(t));
}

/// At least [`ReadOptions::min_samples`] data rows.
pub(super) fn check_rows(file: &str, rows: usize, opts: &ReadOptions) -> Result<(), TraceError> {
    if rows < opts.min_samples {
        return Err(TraceError::TooFewSamples {
            name: file.into(),
            found: rows,
            min: opts.min_samples,
        });
    }
    Ok(())
}

/// Parse CSV bytes (the contents of `file`) into a trace and notes.
fn parse(file: &str, data: &[u8], opts: &ReadOptions) -> Result<(Trace, Vec<String>), TraceError> {
    check_options(file, opts)?;
    let mut table = table::read(data, &SCHEMA).map_err(|e| trace_error(file, &WORDING, e))?;
    let rows = table.rows;
    check_rows(file, rows, opts)?;
    let ignored: Vec<&Other> = table.others.iter().collect();
    let mut notes = table.notes(&ignored, |named| {
        let named: Vec<String> = named.iter().map(|o| o.label()).collect();
        vec![format!(
            "ignored {} (not trace columns; the trace columns are t, theta, omega, alpha, iq, \
             x_b, v_b)",
            named.join(", ")
        )]
    });
    let derived = "not measured (it is estimated from theta or omega instead)";
    let mut take = |k: usize, not_measured: &str| {
        table
            .take(k)
            .and_then(|col| col.measured(rows, not_measured, &mut notes))
    };
    let mut t = take(0, "").unwrap_or_default();
    let mut theta = take(1, "").unwrap_or_default();
    let omega = take(2, derived);
    let alpha = take(3, derived);
    let iq = take(4, "").unwrap_or_default();
    let x_b = take(5, "not measured");
    let v_b = take(6, "not measured");
    scale_time(&mut t, opts, &mut notes);

    if let Some(n) = opts.counts_per_rev {
        for th in theta.iter_mut() {
            *th = *th * TAU / n;
        }
        notes.push(format!(
            "theta converted from encoder counts: theta = counts * 2 pi / {n} rad \
             (only theta; omega and alpha, if present, must already be in rad/s and rad/s^2)"
        ));
    }
    if let Some(note) = unwrap_theta(&mut theta) {
        notes.push(note);
    }

    let trace = Trace {
        t,
        theta,
        omega,
        alpha,
        iq,
        x_b,
        v_b,
    };
    trace.validate(file, opts.min_samples)?;
    // (not alpha: an acceleration jumps at every friction event and input step)
    for (name, values) in trace.columns() {
        if matches!(name, "theta" | "omega" | "iq" | "x_b" | "v_b") {
            notes.extend(limits::glitch_note(name, values));
        }
    }
    Ok((trace, notes))
}

/// Unwrap `theta` in place if it looks wrapped to one turn (see the module documentation);
/// returns the note to give, if any.
pub(crate) fn unwrap_theta(theta: &mut [f64]) -> Option<String> {
    let jumps = theta
        .windows(2)
        .filter(|w| (w[1] - w[0]).abs() > PI)
        .count();
    if jumps == 0 {
        return None;
    }
    let (lo, hi) = theta
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
    let tol = 1e-9;
    let range = if lo >= -tol && hi <= TAU + tol {
        "[0, 2 pi)"
    } else if lo >= -PI - tol && hi <= PI + tol {
        "[-pi, pi]"
    } else {
        return Some(format!(
            "theta has {} larger than pi between consecutive samples but does not stay \
             within one turn: left as is (theta must be in rad, sampled fast enough that it \
             moves less than half a turn per sample)",
            plural(jumps, "step", "steps")
        ));
    };
    let mut turns = 0.0;
    let mut previous = theta[0];
    let mut largest = 0.0f64;
    let mut unwrapped_prev = theta[0];
    for th in theta.iter_mut().skip(1) {
        let d = *th - previous;
        previous = *th;
        if d > PI {
            turns -= 1.0;
        } else if d < -PI {
            turns += 1.0;
        }
        *th += turns * TAU;
        largest = largest.max((*th - unwrapped_prev).abs());
        unwrapped_prev = *th;
    }
    let mut note = format!(
        "theta looked wrapped to {range}: unwrapped ({})",
        plural(jumps, "jump", "jumps")
    );
    if largest > 0.5 * PI {
        note.push_str(&format!(
            "; caution: after unwrapping theta still moves up to {largest:.3} rad between \
             samples (over a quarter turn), so the unwrapping may be ambiguous"
        ));
    }
    Some(note)
}

#[cfg(test)]
#[path = "read_tests.rs"]
mod tests;
