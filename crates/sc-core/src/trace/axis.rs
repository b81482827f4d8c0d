//! The measured record of a direct-drive axis ([`AxisTrace`]): one prismatic or rotary axis,
//! M q_dd + effects = u, with its position q, its drive u (force or torque) and, if it runs
//! in closed loop, its reference q_ref. This is the format of the EMPS benchmark
//! (`data/emps/`): columns `t,q,q_ref,force`, and `t,q,q_ref,force,pulses`.
//!
//! Reading ([`AxisTrace::read_csv_file`], [`AxisTrace::read_csv_str`]) follows the rules of
//! the slider-crank trace reader ([`crate::trace::read`]) and shares its CSV core: the header
//! is the first line that is not blank or a `#` comment; comment and blank lines are skipped
//! anywhere (a note counts them) and counted in line numbers; trailing commas are accepted;
//! errors name the file, the 1-based physical line, the 1-based column and its header name;
//! `t` must be strictly increasing, with at least [`ReadOptions::min_samples`] rows. Columns:
//!
//! - `t` (s), `q` (m for a prismatic axis, rad for a rotary one): required, a finite number in
//!   every row.
//! - the drive u (N, or N m): required, as `u` or under one of its other names `force` or
//!   `torque` (a note says which name was read); two of them in one header is an error.
//! - `q_ref` (the unit of q): optional; an empty or `nan` cell means "not measured", and a
//!   column not measured in some rows is dropped with a note, as in the slider-crank reader.
//! - every other column with a name is kept in [`AxisTrace::others`] if every cell is a
//!   finite number (e.g. EMPS `pulses`, a known disturbance force), and ignored with a note
//!   otherwise (text, empty cells, nan). Unnamed columns and index columns (named `index` or
//!   pandas' `Unnamed: N`) are ignored with a note, and so is a later column repeating the
//!   name of a kept one.
//!
//! With [`ReadOptions::counts_per_rev`] = N, `q` holds raw encoder counts of a rotary axis
//! and becomes `q = counts * 2 pi / N` rad (only `q`; a note says so). Angles are not
//! unwrapped: an axis position is continuous.

use std::f64::consts::TAU;
use std::io::Write;
use std::ops::Range;
use std::path::Path;

use super::limits;
use super::read::{check_options, check_rows, read_file, trace_error, Wording};
use super::table::{self, Other, Schema, Spec};
use super::{check_columns, write_columns, ReadOptions, TraceError};

/// A measured record of a direct-drive axis: M q_dd + effects = u.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AxisTrace {
    /// Sample times, s (strictly increasing).
    pub t: Vec<f64>,
    /// Position: m (prismatic axis) or rad (rotary axis).
    pub q: Vec<f64>,
    /// Drive: force, N (prismatic), or torque, N m (rotary).
    pub u: Vec<f64>,
    /// Reference position of a closed loop, the unit of `q`; `None` when not recorded.
    pub q_ref: Option<Vec<f64>>,
    /// Every other fully numeric column, in file order, by header name (e.g. EMPS `pulses`,
    /// a disturbance force in N), so that a caller can pick one as a known input.
    pub others: Vec<(String, Vec<f64>)>,
}

/// The drive's accepted names: its own first.
const DRIVE: &[&str] = &["u", "force", "torque"];

const SCHEMA: Schema = Schema {
    columns: &[
        Spec::required(&["t"]).at_most(limits::T, "s"),
        Spec::required(&["q"]).at_most(limits::ANGLE, "m, rad or counts"),
        Spec::required(DRIVE).at_most(limits::DRIVE, "N or N m"),
        Spec::optional(&["q_ref"]).at_most(limits::ANGLE, "m, rad or counts"),
    ],
    reject_extra_fields: true,
    parse_others: true,
};

const WORDING: Wording = Wording {
    required: "t, q, u",
    columns: "t, q, u (or force or torque) (and optionally q_ref)",
};

/// Whether a column name is that of an index column (or no name): such a column is never
/// kept in [`AxisTrace::others`].
fn is_index_name(name: &str) -> bool {
    name.is_empty() || name.eq_ignore_ascii_case("index") || name.starts_with("Unnamed:")
}

impl AxisTrace {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The samples in `range`, every column cut alike. A range reaching past the end is cut at
    /// the end (of each column), so this never panics.
    pub fn slice(&self, range: Range<usize>) -> AxisTrace {
        let cut = |v: &[f64]| {
            let end = range.end.min(v.len());
            v[range.start.min(end)..end].to_vec()
        };
        AxisTrace {
            t: cut(&self.t),
            q: cut(&self.q),
            u: cut(&self.u),
            q_ref: self.q_ref.as_deref().map(cut),
            others: self
                .others
                .iter()
                .map(|(name, v)| (name.clone(), cut(v)))
                .collect(),
        }
    }

    /// The present columns in file order, with their names: `t`, `q`, `q_ref` (if present),
    /// `u`, then the others.
    pub fn columns(&self) -> Vec<(&str, &[f64])> {
        let mut cols: Vec<(&str, &[f64])> = vec![("t", &self.t), ("q", &self.q)];
        if let Some(v) = &self.q_ref {
            cols.push(("q_ref", v));
        }
        cols.push(("u", &self.u));
        cols.extend(self.others.iter().map(|(n, v)| (n.as_str(), v.as_slice())));
        cols
    }

    /// Write the CSV (header, then one row per sample; the drive as `u`). Numbers use the
    /// shortest representation that reads back bit-identically. Rows stop at the shortest
    /// column (a trace that passes [`AxisTrace::validate`] has all columns of one length).
    ///
    /// ```
    /// use sc_core::trace::AxisTrace;
    /// let tr = AxisTrace { t: vec![0.0, 0.001], q: vec![0.0, 1e-5], u: vec![90.0, 92.5],
    ///                      others: vec![("pulses".into(), vec![0.0, 5.0])],
    ///                      ..AxisTrace::default() };
    /// let mut out = Vec::new();
    /// tr.write_csv(&mut out).unwrap();
    /// assert_eq!(String::from_utf8(out).unwrap(),
    ///            "t,q,u,pulses\n0,0,90,0\n0.001,0.00001,92.5,5\n");
    /// ```
    pub fn write_csv<W: Write>(&self, w: W) -> Result<(), csv::Error> {
        write_columns(w, &self.columns())
    }

    /// Check a record built in memory: every column has as many samples as `t`, every value
    /// is finite, `t` is strictly increasing, there are at least `min_samples` samples, and
    /// every name in [`AxisTrace::others`] is one the reader would keep (not empty, not an
    /// index name, not an axis column's name, not repeated). `name` starts every message;
    /// errors name the column and the 0-based sample index.
    ///
    /// ```
    /// use sc_core::trace::AxisTrace;
    /// let tr = AxisTrace { t: vec![0.0, 0.1], q: vec![0.0; 2], u: vec![1.0],
    ///                      ..AxisTrace::default() };
    /// let err = tr.validate("emps", 2).unwrap_err().to_string();
    /// assert_eq!(err, "emps: column `u` has 1 samples but `t` has 2");
    /// ```
    pub fn validate(&self, name: &str, min_samples: usize) -> Result<(), TraceError> {
        for (i, (column, _)) in self.others.iter().enumerate() {
            let reason = if is_index_name(column) {
                Some("an empty or index name (the reader ignores such columns)")
            } else if SCHEMA
                .columns
                .iter()
                .any(|s| s.names.contains(&column.as_str()))
            {
                Some("the name of an axis column (t, q, u, force, torque, q_ref)")
            } else if self.others[..i].iter().any(|(n, _)| n == column) {
                Some("the name of an earlier column of `others`")
            } else {
                None
            };
            if let Some(reason) = reason {
                return Err(TraceError::OtherName {
                    name: name.into(),
                    column: column.clone(),
                    reason,
                });
            }
        }
        check_columns(name, &self.t, &self.columns(), min_samples)
    }

    /// Read an axis record CSV file such as `data/emps/emps_estimation.csv` (the rules: see
    /// [`crate::trace::axis`]). Besides the record it returns notes on what was done: skipped
    /// lines, ignored columns, which name the drive had, a dropped `q_ref`, counts converted
    /// (none for a clean file whose drive column is `u`). Errors are those of
    /// [`crate::Trace::read_csv_file`]: file (`path.display()`), line, column and name.
    pub fn read_csv_file(
        path: &Path,
        opts: &ReadOptions,
    ) -> Result<(AxisTrace, Vec<String>), TraceError> {
        let (name, data) = read_file(path)?;
        parse(&name, &data, opts)
    }

    /// [`AxisTrace::read_csv_file`] for text in memory; `name` stands for the file in messages.
    ///
    /// ```
    /// use sc_core::trace::{AxisTrace, ReadOptions};
    /// let text = "t,q,q_ref,force,pulses\n0,0,0,89.7,0\n0.001,1.4e-5,1.2e-4,93.1,0\n";
    /// let opts = ReadOptions { min_samples: 2, ..ReadOptions::default() };
    /// let (tr, notes) = AxisTrace::read_csv_str(text, "emps.csv", &opts)?;
    /// assert_eq!(tr.u, vec![89.7, 93.1]);
    /// assert_eq!(tr.others, vec![("pulses".to_string(), vec![0.0, 0.0])]);
    /// assert_eq!(notes, vec!["column `force` read as the drive u (N)"]);
    ///
    /// let err = AxisTrace::read_csv_str("t,q,u\n0,0,1\n1,x,1\n", "bad.csv", &opts).unwrap_err();
    /// assert_eq!(err.to_string(), "bad.csv line 3, column 2 (`q`): `x` is not a number");
    /// # Ok::<(), sc_core::trace::TraceError>(())
    /// ```
    pub fn read_csv_str(
        text: &str,
        name: &str,
        opts: &ReadOptions,
    ) -> Result<(AxisTrace, Vec<String>), TraceError> {
        parse(name, text.as_bytes(), opts)
    }

    /// [`AxisTrace::read_csv_file`] for the raw bytes of a file; `name` stands for the file.
    pub fn read_csv_bytes(
        data: &[u8],
        name: &str,
        opts: &ReadOptions,
    ) -> Result<(AxisTrace, Vec<String>), TraceError> {
        parse(name, data, opts)
    }
}

/// Why an other column is not kept.
enum Ignored<'a> {
    /// No name, or an index column's.
    Index,
    /// Its name repeats that of the kept column with this 0-based index.
    Repeat(usize),
    /// A cell that is not a finite number: its line and what is wrong.
    NotNumeric(u64, &'a crate::input::ValueProblem),
}

/// The note on one ignored column.
fn ignored_note(other: &Other, why: &Ignored<'_>) -> String {
    let label = other.label();
    match why {
        Ignored::Index => format!("ignored {label}: an unnamed or index column"),
        Ignored::Repeat(first) => {
            format!("ignored {label}: repeats the name of column {}", first + 1)
        }
        Ignored::NotNumeric(line, problem) => format!(
            "ignored {label}: line {line}: {problem} (other columns are kept only if every \
             cell is a finite number)"
        ),
    }
}

/// Each other column with why it is ignored, or `None` if it is kept.
fn sort_others(others: &[Other]) -> Vec<(&Other, Option<Ignored<'_>>)> {
    let mut sorted: Vec<(&Other, Option<Ignored<'_>>)> = Vec::new();
    for other in others {
        let first_kept = sorted
            .iter()
            .find(|(o, why)| why.is_none() && o.name == other.name);
        let why = if is_index_name(&other.name) {
            Some(Ignored::Index)
        } else if let Some((first, _)) = first_kept {
            Some(Ignored::Repeat(first.index))
        } else {
            other
                .values
                .as_ref()
                .err()
                .map(|(line, problem)| Ignored::NotNumeric(*line, problem))
        };
        sorted.push((other, why));
    }
    sorted
}

/// Parse CSV bytes (the contents of `file`) into an axis record and notes.
fn parse(
    file: &str,
    data: &[u8],
    opts: &ReadOptions,
) -> Result<(AxisTrace, Vec<String>), TraceError> {
    check_options(file, opts)?;
    let mut table = table::read(data, &SCHEMA).map_err(|e| trace_error(file, &WORDING, e))?;
    let rows = table.rows;
    check_rows(file, rows, opts)?;
    let sorted = sort_others(&table.others);
    let others: Vec<(String, Vec<f64>)> = sorted
        .iter()
        .filter(|(_, why)| why.is_none())
        .map(|(o, _)| (o.name.clone(), o.values.clone().unwrap_or_default()))
        .collect();
    let ignored: Vec<(&Other, &Ignored<'_>)> = sorted
        .iter()
        .filter_map(|(o, why)| why.as_ref().map(|w| (*o, w)))
        .collect();
    let refs: Vec<&Other> = ignored.iter().map(|(o, _)| *o).collect();
    let mut notes = table.notes(&refs, |named| {
        ignored
            .iter()
            .filter(|(o, _)| named.iter().any(|n| n.index == o.index))
            .map(|(o, why)| ignored_note(o, why))
            .collect()
    });
    let drive = table.take(2);
    match drive.as_ref().map(|c| c.name) {
        Some("force") => notes.push("column `force` read as the drive u (N)".into()),
        Some("torque") => notes.push("column `torque` read as the drive u (N m)".into()),
        _ => {}
    }
    let mut t = table.take(0).map(|c| c.values).unwrap_or_default();
    super::read::scale_time(&mut t, opts, &mut notes);
    let mut q = table.take(1).map(|c| c.values).unwrap_or_default();
    let u = drive.map(|c| c.values).unwrap_or_default();
    let q_ref = table
        .take(3)
        .and_then(|c| c.measured(rows, "not measured", &mut notes));
    if let Some(n) = opts.counts_per_rev {
        for x in q.iter_mut() {
            *x = *x * TAU / n;
        }
        notes.push(format!(
            "q converted from encoder counts: q = counts * 2 pi / {n} rad (only q; q_ref, if \
             present, must already be in rad)"
        ));
    }
    let trace = AxisTrace {
        t,
        q,
        u,
        q_ref,
        others,
    };
    trace.validate(file, opts.min_samples)?;
    for (name, values) in [("q", &trace.q), ("u", &trace.u)] {
        notes.extend(limits::glitch_note(name, values));
    }
    Ok((trace, notes))
}

#[cfg(test)]
#[path = "axis_tests.rs"]
mod tests;
