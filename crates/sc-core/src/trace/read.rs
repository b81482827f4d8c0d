//! Reading trace CSV files ([`Trace::read_csv_file`], [`Trace::read_csv_str`]).
//!
//! The rules (EFFECTS.md: accept what can be accepted without guessing, say what was done,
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

use std::f64::consts::{PI, TAU};
use std::path::Path;

use super::{Trace, TraceError};
use crate::input::{LineCounter, ValueProblem};

/// Options of [`Trace::read_csv_file`] and [`Trace::read_csv_str`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReadOptions {
    /// Encoder counts per revolution N, if `theta` holds raw counts: then
    /// `theta = counts * 2 pi / N` rad. Only `theta` is converted; `omega` and `alpha` must be in
    /// rad/s and rad/s^2. `None` (the default): `theta` is in rad.
    pub counts_per_rev: Option<f64>,
    /// Fewest data rows accepted (default 10).
    pub min_samples: usize,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            counts_per_rev: None,
            min_samples: 10,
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
        let name = path.display().to_string();
        let data = std::fs::read(path).map_err(|source| TraceError::Read {
            file: name.clone(),
            source,
        })?;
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
}

/// The trace columns, in file order of [`Trace::columns`].
const NAMES: [&str; 7] = ["t", "theta", "omega", "alpha", "iq", "x_b", "v_b"];
/// Indices into [`NAMES`] of the required columns.
const REQUIRED: [usize; 3] = [0, 1, 4];

fn is_required(k: usize) -> bool {
    REQUIRED.contains(&k)
}

/// One trace column being read.
struct Column {
    /// 0-based index in the file.
    index: usize,
    /// Values; NaN marks "not measured" in optional columns.
    values: Vec<f64>,
    /// Rows where an optional column was empty or nan.
    missing: usize,
    /// Line of the first such row.
    first_missing: u64,
}

/// A column of the file that is not a trace column.
struct Ignored {
    index: usize,
    name: String,
    nonempty: bool,
}

/// Cell value: a finite number, or not measured (optional columns only).
fn cell_value(text: &str, required: bool) -> Result<Option<f64>, ValueProblem> {
    if text.is_empty() {
        return if required {
            Err(ValueProblem::Empty)
        } else {
            Ok(None)
        };
    }
    match text.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(Some(x)),
        Ok(x) if x.is_nan() && !required => Ok(None),
        Ok(_) => Err(ValueProblem::NotFinite(text.into())),
        Err(_) => Err(ValueProblem::NotANumber(text.into())),
    }
}

fn file_error(file: &str, problem: String) -> TraceError {
    TraceError::File {
        file: file.into(),
        problem,
    }
}

/// Count bare empty lines and `#` comment lines (the lines the csv reader skips by itself).
fn count_skipped_lines(data: &[u8]) -> (usize, usize) {
    let (mut comments, mut blanks) = (0, 0);
    let mut lines = data.split(|&b| b == b'\n').peekable();
    while let Some(line) = lines.next() {
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        if line.first() == Some(&b'#') {
            comments += 1;
        } else if line.is_empty() && lines.peek().is_some() {
            blanks += 1; // (the empty piece after a final newline is not a line)
        }
    }
    (comments, blanks)
}

/// The last `#` comment line before line `before` that, without its `#`, names the required
/// columns (a header written as a comment).
fn commented_header(data: &[u8], before: u64) -> Option<u64> {
    let text = String::from_utf8_lossy(data);
    let mut found = None;
    for (i, line) in text.lines().enumerate() {
        let number = i as u64 + 1;
        if number >= before {
            break;
        }
        if let Some(rest) = line.strip_prefix('#') {
            let names: Vec<&str> = rest.split(',').map(str::trim).collect();
            if REQUIRED.iter().all(|&k| names.contains(&NAMES[k])) {
                found = Some(number);
            }
        }
    }
    found
}

/// Turn a csv crate error into a [`TraceError`] naming the file, and the line and column if
/// known. `header` is `None` while the header itself is being read.
fn csv_error(
    file: &str,
    err: &csv::Error,
    lines: &mut LineCounter<'_>,
    header: Option<&[String]>,
) -> TraceError {
    let csv::ErrorKind::Utf8 { pos, err: utf8 } = err.kind() else {
        return file_error(file, format!("malformed CSV: {err}"));
    };
    let line = pos.as_ref().map_or(lines.line, |p| lines.line_at(p.byte()));
    let field = utf8.field();
    match header {
        Some(header) => TraceError::Cell {
            file: file.into(),
            line,
            column: field + 1,
            name: header.get(field).cloned().unwrap_or_default(),
            problem: ValueProblem::NotUtf8,
        },
        None => file_error(
            file,
            format!(
                "header (line {line}), column {}: not valid UTF-8",
                field + 1
            ),
        ),
    }
}

fn plural(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// Parse CSV bytes (the contents of `file`) into a trace and notes.
fn parse(file: &str, data: &[u8], opts: &ReadOptions) -> Result<(Trace, Vec<String>), TraceError> {
    if let Some(n) = opts.counts_per_rev {
        if !(n.is_finite() && n > 0.0) {
            return Err(TraceError::Option {
                file: file.into(),
                option: "counts_per_rev",
                value: n,
                reason: "must be a positive, finite number of encoder counts per revolution",
            });
        }
    }
    let data = data.strip_prefix(b"\xef\xbb\xbf").unwrap_or(data);
    let mut notes = Vec::new();
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(data);
    let mut lines = LineCounter::new(data);
    let mut record = csv::StringRecord::new();
    let mut blank_records = 0usize;

    // ---- header: the first record with a non-empty field
    let (header, header_line) = loop {
        let start = reader.position().byte();
        match reader.read_record(&mut record) {
            Ok(true) => {}
            Ok(false) => {
                return Err(file_error(
                    file,
                    "empty file (expected a header line with columns t, theta, iq)".into(),
                ))
            }
            Err(e) => return Err(csv_error(file, &e, &mut lines, None)),
        }
        if record.iter().all(str::is_empty) {
            blank_records += 1;
            continue;
        }
        let line = lines.line_at(record.position().map_or(start, |p| p.byte()));
        break (record.iter().map(str::to_string).collect::<Vec<_>>(), line);
    };

    let mut found: [Option<usize>; 7] = [None; 7];
    let mut ignored = Vec::new();
    for (index, name) in header.iter().enumerate() {
        match NAMES.iter().position(|n| n == name) {
            Some(k) => {
                if let Some(first) = found[k] {
                    return Err(TraceError::DuplicateColumn {
                        file: file.into(),
                        line: header_line,
                        column: NAMES[k],
                        first: first + 1,
                        second: index + 1,
                    });
                }
                found[k] = Some(index);
            }
            None => ignored.push(Ignored {
                index,
                name: name.clone(),
                nonempty: false,
            }),
        }
    }
    let missing: Vec<&'static str> = REQUIRED
        .iter()
        .filter(|&&k| found[k].is_none())
        .map(|&k| NAMES[k])
        .collect();
    if !missing.is_empty() {
        let case_hits: Vec<String> = missing
            .iter()
            .filter_map(|m| {
                header
                    .iter()
                    .find(|h| h.eq_ignore_ascii_case(m))
                    .map(|h| format!("`{h}` is not `{m}`"))
            })
            .collect();
        let mut hint = if case_hits.is_empty() {
            String::new()
        } else {
            format!("; names are case-sensitive ({})", case_hits.join(", "))
        };
        if let Some(line) = commented_header(data, header_line) {
            hint.push_str(&format!(
                "; the comment on line {line} looks like the header: remove its `#` \
                 (numpy.savetxt writes its header as a comment unless given comments='')"
            ));
        }
        return Err(TraceError::MissingColumns {
            file: file.into(),
            line: header_line,
            missing,
            header: header
                .iter()
                .map(|h| format!("`{h}`"))
                .collect::<Vec<_>>()
                .join(", "),
            hint,
        });
    }
    let mut columns: Vec<(usize, Column)> = found
        .iter()
        .enumerate()
        .filter_map(|(k, f)| {
            f.map(|index| {
                (
                    k,
                    Column {
                        index,
                        values: Vec::new(),
                        missing: 0,
                        first_missing: 0,
                    },
                )
            })
        })
        .collect();
    let t_slot = columns.iter().position(|(k, _)| *k == 0).unwrap_or(0);

    // ---- rows
    let mut rows = 0usize;
    let mut padded_rows = 0usize;
    let mut previous_t: Option<f64> = None;
    loop {
        let start = reader.position().byte();
        match reader.read_record(&mut record) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => return Err(csv_error(file, &e, &mut lines, Some(&header))),
        }
        if record.iter().all(str::is_empty) {
            blank_records += 1;
            continue;
        }
        let line = lines.line_at(record.position().map_or(start, |p| p.byte()));
        if record.len() > header.len() {
            if let Some((i, text)) = record
                .iter()
                .enumerate()
                .skip(header.len())
                .find(|(_, f)| !f.is_empty())
            {
                return Err(TraceError::ExtraField {
                    file: file.into(),
                    line,
                    column: i + 1,
                    columns: header.len(),
                    text: text.into(),
                });
            }
            padded_rows += 1;
        }
        for (k, col) in columns.iter_mut() {
            let cell = record.get(col.index).ok_or(ValueProblem::Missing);
            let value = cell
                .and_then(|text| cell_value(text, is_required(*k)))
                .map_err(|problem| TraceError::Cell {
                    file: file.into(),
                    line,
                    column: col.index + 1,
                    name: header[col.index].clone(),
                    problem,
                })?;
            match value {
                Some(v) => col.values.push(v),
                None => {
                    if col.missing == 0 {
                        col.first_missing = line;
                    }
                    col.missing += 1;
                    col.values.push(f64::NAN);
                }
            }
        }
        let t = columns[t_slot].1.values[rows];
        if let Some(previous) = previous_t {
            if t <= previous {
                return Err(TraceError::NotIncreasing {
                    file: file.into(),
                    line,
                    t,
                    previous,
                });
            }
        }
        previous_t = Some(t);
        for ig in ignored.iter_mut() {
            ig.nonempty |= record.get(ig.index).is_some_and(|f| !f.is_empty());
        }
        rows += 1;
    }

    if rows < opts.min_samples {
        return Err(TraceError::TooFewSamples {
            name: file.into(),
            found: rows,
            min: opts.min_samples,
        });
    }

    // ---- notes on the file's shape
    let (comments, bare_blanks) = count_skipped_lines(data);
    let blanks = bare_blanks + blank_records;
    match (comments, blanks) {
        (0, 0) => {}
        (c, 0) => notes.push(format!(
            "skipped {}",
            plural(c, "comment line", "comment lines")
        )),
        (0, b) => notes.push(format!(
            "skipped {}",
            plural(b, "blank line", "blank lines")
        )),
        (c, b) => notes.push(format!(
            "skipped {} and {}",
            plural(c, "comment line", "comment lines"),
            plural(b, "blank line", "blank lines")
        )),
    }
    let trailing = ignored
        .last()
        .filter(|ig| ig.index + 1 == header.len() && ig.name.is_empty() && !ig.nonempty)
        .is_some();
    let named: Vec<String> = ignored
        .iter()
        .take(ignored.len() - usize::from(trailing))
        .map(|ig| {
            if ig.name.is_empty() {
                format!("column {} (no name)", ig.index + 1)
            } else {
                format!("column {} `{}`", ig.index + 1, ig.name)
            }
        })
        .collect();
    if !named.is_empty() {
        notes.push(format!(
            "ignored {} (not trace columns; the trace columns are t, theta, omega, alpha, iq, \
             x_b, v_b)",
            named.join(", ")
        ));
    }
    if trailing {
        notes.push("trailing commas: the empty last column is ignored".into());
    }
    if padded_rows > 0 {
        notes.push(format!(
            "{} empty fields beyond the header (trailing commas): ignored",
            plural(padded_rows, "row has", "rows have")
        ));
    }

    // ---- assemble
    let mut take = |k: usize| -> Option<Vec<f64>> {
        let slot = columns.iter().position(|(kk, _)| *kk == k)?;
        let col = std::mem::replace(
            &mut columns[slot].1,
            Column {
                index: 0,
                values: Vec::new(),
                missing: 0,
                first_missing: 0,
            },
        );
        if col.missing == 0 {
            Some(col.values)
        } else {
            if col.missing == rows {
                notes.push(format!(
                    "{}: empty or nan in every row: not measured",
                    NAMES[k]
                ));
            } else {
                let estimated = if k == 2 || k == 3 {
                    "not measured (it is estimated from theta or omega instead)"
                } else {
                    "not measured"
                };
                notes.push(format!(
                    "{}: empty or nan in {} of {rows} rows (first at line {}): \
                     column dropped, treated as {estimated}",
                    NAMES[k], col.missing, col.first_missing
                ));
            }
            None
        }
    };
    let t = take(0).unwrap_or_default();
    let mut theta = take(1).unwrap_or_default();
    let omega = take(2);
    let alpha = take(3);
    let iq = take(4).unwrap_or_default();
    let x_b = take(5);
    let v_b = take(6);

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
