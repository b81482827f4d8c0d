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
mod tests {
    use super::*;
    use crate::{simulate, Input, Params, SimOptions};
    use std::io::Write;

    fn opts(min_samples: usize) -> ReadOptions {
        ReadOptions {
            min_samples,
            ..ReadOptions::default()
        }
    }

    fn read(text: &str) -> (Trace, Vec<String>) {
        Trace::read_csv_str(text, "run.csv", &opts(1)).unwrap()
    }

    fn err(text: &str) -> String {
        err_with(text, &opts(1))
    }

    fn err_with(text: &str, o: &ReadOptions) -> String {
        match Trace::read_csv_str(text, "run.csv", o) {
            Ok(tr) => panic!("read {tr:?}"),
            Err(e) => e.to_string(),
        }
    }

    fn paper_run() -> Trace {
        let input = Input::parse("const:0.4", 2.0).unwrap();
        simulate(&Params::paper(), &input, &SimOptions::default())
            .unwrap()
            .trace
    }

    fn csv_text(tr: &Trace) -> String {
        let mut out = Vec::new();
        tr.write_csv(&mut out).unwrap();
        String::from_utf8(out).unwrap()
    }

    fn same_bits(a: &Trace, b: &Trace) {
        let (ca, cb) = (a.columns(), b.columns());
        assert_eq!(
            ca.iter().map(|c| c.0).collect::<Vec<_>>(),
            cb.iter().map(|c| c.0).collect::<Vec<_>>()
        );
        for ((name, x), (_, y)) in ca.iter().zip(&cb) {
            assert_eq!(x.len(), y.len(), "{name}");
            for (i, (u, v)) in x.iter().zip(y.iter()).enumerate() {
                assert_eq!(u.to_bits(), v.to_bits(), "{name}[{i}]: {u} vs {v}");
            }
        }
    }

    // ---- round trip -------------------------------------------------------------------------

    #[test]
    fn round_trip_through_a_file_is_bit_for_bit() {
        let tr = paper_run();
        let mut file = tempfile::NamedTempFile::new().unwrap();
        tr.write_csv(&mut file).unwrap();
        file.flush().unwrap();
        let (back, notes) = Trace::read_csv_file(file.path(), &ReadOptions::default()).unwrap();
        same_bits(&tr, &back);
        assert!(notes.is_empty(), "{notes:?}");
        // and from text, with only the required columns
        let slim = Trace {
            omega: None,
            alpha: None,
            x_b: None,
            v_b: None,
            ..tr.clone()
        };
        let (back, notes) = Trace::read_csv_str(&csv_text(&slim), "slim", &opts(10)).unwrap();
        same_bits(&slim, &back);
        assert!(notes.is_empty(), "{notes:?}");
    }

    #[test]
    fn columns_in_any_order_with_whitespace() {
        let (tr, notes) = read(" iq , omega ,t,  theta\n0.4, 1, 0, 0.5\n0.5, 2, 0.1, 0.6\n");
        assert_eq!(tr.t, vec![0.0, 0.1]);
        assert_eq!(tr.theta, vec![0.5, 0.6]);
        assert_eq!(tr.iq, vec![0.4, 0.5]);
        assert_eq!(tr.omega, Some(vec![1.0, 2.0]));
        assert_eq!(tr.alpha, None);
        assert!(notes.is_empty(), "{notes:?}");
    }

    // ---- comments, blank lines, line numbers ------------------------------------------------

    #[test]
    fn comment_and_blank_lines_are_skipped_and_counted_in_line_numbers() {
        // physical lines: 1 comment, 2 blank, 3 header, 4 row, 5 comment, 6 blanks only,
        // 7 row, 8 empty, 9 bad row
        let text = "# rig 3, 2024-05-01\n\nt,theta,iq\n0,0,0.4\n# pause\n   \n0.1,0.1,0.4\n\n\
                    0.2,x,0.4\n";
        assert_eq!(
            err(text),
            "run.csv line 9, column 2 (`theta`): `x` is not a number"
        );
        let good = text.replace("0.2,x,0.4", "0.2,0.2,0.4");
        let (tr, notes) = read(&good);
        assert_eq!(tr.len(), 3);
        assert_eq!(notes, vec!["skipped 2 comment lines and 3 blank lines"]);
        // CRLF and a byte-order mark do not shift the lines
        let crlf = format!("\u{feff}{}", text.replace('\n', "\r\n"));
        assert_eq!(
            err(&crlf),
            "run.csv line 9, column 2 (`theta`): `x` is not a number"
        );
        let (_, notes) = read("# one\nt,theta,iq\n0,0,0\n");
        assert_eq!(notes, vec!["skipped 1 comment line"]);
    }

    #[test]
    fn a_preamble_is_not_guessed() {
        let msg = err("Recorded by rig 3\nt,theta,iq\n0,0,0.4\n");
        assert_eq!(
            msg,
            "run.csv line 1: the header lacks the required columns `t`, `theta`, `iq` \
             (header has: `Recorded by rig 3`); the first line that is not blank or a `#` \
             comment must be the header with columns t, theta, iq (and optionally omega, alpha, \
             x_b, v_b); comment out any preamble with `#`"
        );
        let msg = err("# c\n\ntime,theta,iq\n0,0,0.4\n");
        assert!(
            msg.starts_with(
                "run.csv line 3: the header lacks the required column `t` \
                 (header has: `time`, `theta`, `iq`);"
            ),
            "{msg}"
        );
        let msg = err("# t,theta,iq\n0,0,0.4\n0.1,0.1,0.4\n");
        assert!(
            msg.starts_with(
                "run.csv line 2: the header lacks the required columns `t`, `theta`, `iq` \
                 (header has: `0`, `0`, `0.4`); the comment on line 1 looks like the header: \
                 remove its `#` (numpy.savetxt writes its header as a comment unless given \
                 comments='');"
            ),
            "{msg}"
        );
        let msg = err("t,Theta,IQ\n0,0,0.4\n");
        assert!(
            msg.contains(
                "columns `theta`, `iq` (header has: `t`, `Theta`, `IQ`); names are \
                 case-sensitive (`Theta` is not `theta`, `IQ` is not `iq`);"
            ),
            "{msg}"
        );
    }

    // ---- extra columns, trailing commas -------------------------------------------------------

    #[test]
    fn an_index_column_and_other_columns_are_ignored_with_a_note() {
        // pandas' to_csv writes an unnamed index column first
        let (tr, notes) = read(",t,theta,iq,temp\n0,0,0.1,0.4,21.5\n1,0.001,0.2,0.4,x\n");
        assert_eq!(tr.t, vec![0.0, 0.001]);
        assert_eq!(tr.theta, vec![0.1, 0.2]);
        assert_eq!(
            notes,
            vec![
                "ignored column 1 (no name), column 5 `temp` (not trace columns; the trace \
                 columns are t, theta, omega, alpha, iq, x_b, v_b)"
            ]
        );
        let (_, notes) = read("index,t,theta,iq\n0,0,0,0\n1,1,1,1\n");
        assert!(
            notes[0].starts_with("ignored column 1 `index`"),
            "{notes:?}"
        );
    }

    #[test]
    fn trailing_commas_are_accepted() {
        let (tr, notes) = read("t,theta,iq,\n0,0,0.4,\n0.1,0.1,0.4,\n");
        assert_eq!(tr.t, vec![0.0, 0.1]);
        assert_eq!(
            notes,
            vec!["trailing commas: the empty last column is ignored"]
        );
        // rows with trailing commas under a header without
        let (tr, notes) = read("t,theta,iq\n0,0,0.4,\n0.1,0.1,0.4,,\n");
        assert_eq!(tr.iq, vec![0.4, 0.4]);
        assert_eq!(
            notes,
            vec!["2 rows have empty fields beyond the header (trailing commas): ignored"]
        );
        // but not data beyond the header
        assert_eq!(
            err("t,theta,iq\n0,0,0.4\n0.1,0.1,0.4,7\n"),
            "run.csv line 3, column 4: `7` is beyond the last header column (the header has \
             3 columns; only empty extra fields, i.e. trailing commas, are accepted)"
        );
    }

    // ---- values -----------------------------------------------------------------------------

    #[test]
    fn bad_required_values_name_file_line_and_column() {
        let cases = [
            (
                "t,theta,iq\n0,0,0.4\n0.1,,0.4\n",
                "line 3, column 2 (`theta`): empty value (expected a number)",
            ),
            (
                "t,theta,iq\n0,0,0.4\n0.1,nan,0.4\n",
                "line 3, column 2 (`theta`): `nan` is not finite (nan and inf are not allowed)",
            ),
            (
                "t,theta,iq\n0,0,0.4\n0.1,0.1,inf\n",
                "line 3, column 3 (`iq`): `inf` is not finite (nan and inf are not allowed)",
            ),
            (
                "t,theta,iq\n0,0,0.4\n0.1,0.1,1e999\n",
                "line 3, column 3 (`iq`): `1e999` is not finite (nan and inf are not allowed)",
            ),
            (
                "t,theta,iq\n0,0,0.4\nzero,0.1,0.4\n",
                "line 3, column 1 (`t`): `zero` is not a number",
            ),
            (
                "t,theta,iq\n0,0,0.4\n0.1,0.1\n",
                "line 3, column 3 (`iq`): missing value (the row is too short)",
            ),
            (
                "theta,iq,t\n0,0.4,0\n0.1,0.4,0.1 s\n",
                "line 3, column 3 (`t`): `0.1 s` is not a number",
            ),
        ];
        for (text, expected) in cases {
            assert_eq!(err(text), format!("run.csv {expected}"), "{text:?}");
        }
    }

    #[test]
    fn bad_optional_values_are_errors_too() {
        assert_eq!(
            err("t,theta,iq,omega\n0,0,0.4,1\n0.1,0.1,0.4,fast\n"),
            "run.csv line 3, column 4 (`omega`): `fast` is not a number"
        );
        assert_eq!(
            err("t,theta,iq,x_b\n0,0,0.4,-inf\n"),
            "run.csv line 2, column 4 (`x_b`): `-inf` is not finite (nan and inf are not allowed)"
        );
        assert_eq!(
            err("t,theta,iq,v_b\n0,0,0.4\n"),
            "run.csv line 2, column 4 (`v_b`): missing value (the row is too short)"
        );
    }

    #[test]
    fn partially_missing_optional_columns_are_dropped_with_a_note() {
        let text = "t,theta,omega,alpha,iq,v_b\n\
                    0,0,1,,0.4,nan\n\
                    0.1,0.1,NaN,,0.4,NAN\n\
                    0.2,0.2,1.2,,0.4,\n\
                    0.3,0.3,,,0.4,nan\n\
                    0.4,0.4,1.4,,0.4,\n";
        let (tr, notes) = read(text);
        assert_eq!(tr.omega, None);
        assert_eq!(tr.alpha, None);
        assert_eq!(tr.v_b, None);
        assert_eq!(
            notes,
            vec![
                "omega: empty or nan in 2 of 5 rows (first at line 3): column dropped, treated \
                 as not measured (it is estimated from theta or omega instead)",
                "alpha: empty or nan in every row: not measured",
                "v_b: empty or nan in every row: not measured",
            ]
        );
        let (tr, notes) = read("t,theta,iq,x_b\n0,0,0.4,0.2\n0.1,0.1,0.4,\n");
        assert_eq!(tr.x_b, None);
        assert_eq!(
            notes,
            vec![
                "x_b: empty or nan in 1 of 2 rows (first at line 3): column dropped, treated as \
                 not measured"
            ]
        );
    }

    // ---- time, counts, sizes ----------------------------------------------------------------

    #[test]
    fn time_must_increase() {
        assert_eq!(
            err("t,theta,iq\n0,0,0\n0.1,0,0\n# resync\n0.1,0,0\n"),
            "run.csv line 5: time 0.1 is not greater than the previous 0.1 \
             (t must be strictly increasing)"
        );
        assert!(err("t,theta,iq\n0.2,0,0\n0.1,0,0\n")
            .contains("line 3: time 0.1 is not greater than the previous 0.2"));
    }

    #[test]
    fn too_few_samples_and_empty_files() {
        let text = "t,theta,iq\n0,0,0\n0.1,0,0\n0.2,0,0\n";
        assert_eq!(
            err_with(text, &ReadOptions::default()),
            "run.csv: 3 samples found, at least 10 are needed"
        );
        assert_eq!(
            err("t,theta,iq\n# nothing yet\n"),
            "run.csv: 0 samples found, at least 1 are needed"
        );
        assert_eq!(
            err(""),
            "run.csv: empty file (expected a header line with columns t, theta, iq)"
        );
        assert!(err("# only\n\n  \n").contains("empty file"));
        assert_eq!(
            err("t,theta,iq,theta\n0,0,0,0\n"),
            "run.csv line 1: column `theta` appears more than once in the header \
             (columns 2 and 4)"
        );
    }

    #[test]
    fn unreadable_and_malformed_files() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("absent.csv");
        let msg = Trace::read_csv_file(&path, &ReadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            msg.starts_with(&format!("{}: cannot read: ", path.display())),
            "{msg}"
        );
        let msg = Trace::read_csv_file(dir.path(), &ReadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(msg.contains("cannot read"), "{msg}");

        let mut file = tempfile::NamedTempFile::new().unwrap();
        file.write_all(b"t,theta,iq\n0,0,0\n0.1,\xff,0\n").unwrap();
        file.flush().unwrap();
        let msg = Trace::read_csv_file(file.path(), &opts(1))
            .unwrap_err()
            .to_string();
        assert_eq!(
            msg,
            format!(
                "{} line 3, column 2 (`theta`): not valid UTF-8",
                file.path().display()
            )
        );
        let msg = match parse("h.csv", b"# c\nt,\xfftheta,iq\n0,0,0\n", &opts(1)) {
            Ok(_) => panic!(),
            Err(e) => e.to_string(),
        };
        assert_eq!(msg, "h.csv: header (line 2), column 2: not valid UTF-8");
    }

    #[test]
    fn counts_are_converted() {
        let text = "t,theta,iq\n0,0,0\n0.001,1,0\n0.002,3,0\n0.003,1024,0\n";
        let o = ReadOptions {
            counts_per_rev: Some(4096.0),
            min_samples: 1,
        };
        let (tr, notes) = Trace::read_csv_str(text, "enc.csv", &o).unwrap();
        for (th, c) in tr.theta.iter().zip([0.0, 1.0, 3.0, 1024.0]) {
            assert_eq!(th.to_bits(), (c * TAU / 4096.0).to_bits());
        }
        assert_eq!(tr.theta[3], std::f64::consts::FRAC_PI_2);
        assert_eq!(
            notes,
            vec![
                "theta converted from encoder counts: theta = counts * 2 pi / 4096 rad (only \
                 theta; omega and alpha, if present, must already be in rad/s and rad/s^2)"
            ]
        );
        for bad in [0.0, -4096.0, f64::NAN, f64::INFINITY] {
            let o = ReadOptions {
                counts_per_rev: Some(bad),
                min_samples: 1,
            };
            let msg = err_with(text, &o);
            assert!(
                msg.starts_with(&format!(
                    "run.csv: option `counts_per_rev` = {bad}: must be"
                )),
                "{msg}"
            );
        }
    }

    // ---- wrapped angles -------------------------------------------------------------------------

    #[test]
    fn wrapped_theta_is_unwrapped_to_the_original() {
        let tr = paper_run();
        let turns = (tr.theta.last().unwrap() / TAU).floor() as usize;
        for (range, wrap) in [
            ("[0, 2 pi)", (|x: f64| x.rem_euclid(TAU)) as fn(f64) -> f64),
            ("[-pi, pi]", |x: f64| x - TAU * (x / TAU).round()),
        ] {
            let wrapped = Trace {
                theta: tr.theta.iter().map(|&x| wrap(x)).collect(),
                ..tr.clone()
            };
            let (back, notes) =
                Trace::read_csv_str(&csv_text(&wrapped), "w.csv", &opts(10)).unwrap();
            for (i, (a, b)) in back.theta.iter().zip(&tr.theta).enumerate() {
                assert!((a - b).abs() < 1e-12, "{range} sample {i}: {a} vs {b}");
            }
            let jumps = if range == "[0, 2 pi)" {
                turns
            } else {
                turns + 1
            };
            assert_eq!(
                notes,
                vec![format!(
                    "theta looked wrapped to {range}: unwrapped ({jumps} jumps)"
                )]
            );
            assert_eq!(back.omega, tr.omega); // the other columns untouched
        }
    }

    #[test]
    fn wrapped_counts_are_unwrapped() {
        // 4096-count encoder wrapping at 4096, turning at 40 counts per sample
        let n = 300;
        let counts: Vec<i64> = (0..n).map(|i| 40 * i as i64).collect();
        let mut text = String::from("t,theta,iq\n");
        for (i, c) in counts.iter().enumerate() {
            text.push_str(&format!("{},{},0.4\n", i as f64 * 0.001, c % 4096));
        }
        let o = ReadOptions {
            counts_per_rev: Some(4096.0),
            min_samples: 10,
        };
        let (tr, notes) = Trace::read_csv_str(&text, "enc.csv", &o).unwrap();
        for (th, c) in tr.theta.iter().zip(&counts) {
            assert!((th - *c as f64 * TAU / 4096.0).abs() < 1e-12, "{th} vs {c}");
        }
        assert_eq!(notes.len(), 2);
        assert!(notes[0].starts_with("theta converted from encoder counts"));
        assert_eq!(
            notes[1],
            "theta looked wrapped to [0, 2 pi): unwrapped (2 jumps)"
        );
    }

    #[test]
    fn continuous_or_foreign_angles_are_left_as_is() {
        // within [0, 2 pi) but continuous: nothing to do
        let (tr, notes) = read("t,theta,iq\n0,0.5,0\n1,3,0\n2,6,0\n3,3.5,0\n");
        assert_eq!(tr.theta, vec![0.5, 3.0, 6.0, 3.5]);
        assert!(notes.is_empty(), "{notes:?}");
        // degrees wrapped to [0, 360): not guessed, but warned about
        let (tr, notes) = read("t,theta,iq\n0,350,0\n1,10,0\n2,30,0\n");
        assert_eq!(tr.theta, vec![350.0, 10.0, 30.0]);
        assert_eq!(
            notes,
            vec![
                "theta has 2 steps larger than pi between consecutive samples but does not stay \
                 within one turn: left as is (theta must be in rad, sampled fast enough that it \
                 moves less than half a turn per sample)"
            ]
        );
        // an ambiguous unwrapping is flagged
        let (tr, notes) = read("t,theta,iq\n0,0,0\n1,2,0\n2,4,0\n3,6,0\n4,1.7,0\n");
        assert!((tr.theta[4] - (1.7 + TAU)).abs() < 1e-15);
        assert!(notes[0].contains("caution: after unwrapping theta still moves up to 2.000 rad"));
    }
}
