//! The encoder trace: sampled crank angle, speed, acceleration, current and slider motion, and
//! its CSV format (docs/formats.md#trace-csv).
//!
//! Columns, SI units, header row first: `t` (s), `theta` (rad, unwrapped), `omega` (rad/s),
//! `alpha` (rad/s^2), `iq` (A, right-continuous), `x_b` (m), `v_b` (m/s). `t`, `theta` and `iq`
//! are required; the others are optional (absent columns are omitted when writing).
//!
//! Writing: [`Trace::write_csv`]. Reading: [`Trace::read_csv_file`] and [`Trace::read_csv_str`],
//! which accept the usual mess of real files where that needs no guessing (comment and blank
//! lines, an index or other extra column, trailing commas, raw encoder counts, angles wrapped to
//! one turn), say what they did in notes, and reject the rest with a [`TraceError`] naming the
//! file, the 1-based physical line and the column (see [`read`] for the exact rules). A trace
//! built in memory is checked with [`Trace::validate`].
//!
//! The measured record of a direct-drive axis (position q, drive force or torque u) is an
//! [`AxisTrace`] ([`axis`]); both readers, and the `csv:` input profile's, share one
//! column-schema CSV core (`table`), so they accept the same files and word their errors alike.

pub mod axis;
pub mod limits;
pub mod read;
mod records;
pub(crate) mod table;

pub use axis::AxisTrace;
pub use read::ReadOptions;

use crate::input::ValueProblem;
use std::io::Write;

/// A sampled trace. Optional channels are `None` when not measured.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    /// Sample times, s (strictly increasing).
    pub t: Vec<f64>,
    /// Crank angle, rad, unwrapped.
    pub theta: Vec<f64>,
    /// Crank speed, rad/s.
    pub omega: Option<Vec<f64>>,
    /// Crank acceleration, rad/s^2.
    pub alpha: Option<Vec<f64>>,
    /// q-axis current command, A (the value that applies from `t` on).
    pub iq: Vec<f64>,
    /// Slider position, m.
    pub x_b: Option<Vec<f64>>,
    /// Slider velocity, m/s.
    pub v_b: Option<Vec<f64>>,
}

impl Trace {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// The samples in `range`, every channel cut alike.
    pub fn slice(&self, range: std::ops::Range<usize>) -> Trace {
        let part = |v: &Option<Vec<f64>>| v.as_ref().map(|v| v[range.clone()].to_vec());
        Trace {
            t: self.t[range.clone()].to_vec(),
            theta: self.theta[range.clone()].to_vec(),
            omega: part(&self.omega),
            alpha: part(&self.alpha),
            iq: self.iq[range.clone()].to_vec(),
            x_b: part(&self.x_b),
            v_b: part(&self.v_b),
        }
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The present columns in file order, with their names.
    pub fn columns(&self) -> Vec<(&'static str, &[f64])> {
        let mut cols: Vec<(&'static str, &[f64])> = vec![("t", &self.t), ("theta", &self.theta)];
        if let Some(v) = &self.omega {
            cols.push(("omega", v));
        }
        if let Some(v) = &self.alpha {
            cols.push(("alpha", v));
        }
        cols.push(("iq", &self.iq));
        if let Some(v) = &self.x_b {
            cols.push(("x_b", v));
        }
        if let Some(v) = &self.v_b {
            cols.push(("v_b", v));
        }
        cols
    }

    /// Write the CSV (header, then one row per sample). Numbers use the shortest
    /// representation that reads back bit-identically.
    ///
    /// ```
    /// use sc_core::Trace;
    /// let tr = Trace { t: vec![0.0, 0.001], theta: vec![0.0, 1e-4], iq: vec![0.4, 0.4],
    ///                  ..Trace::default() };
    /// let mut out = Vec::new();
    /// tr.write_csv(&mut out).unwrap();
    /// assert_eq!(String::from_utf8(out).unwrap(), "t,theta,iq\n0,0,0.4\n0.001,0.0001,0.4\n");
    /// ```
    pub fn write_csv<W: Write>(&self, w: W) -> Result<(), csv::Error> {
        write_columns(w, &self.columns())
    }

    /// Check a trace built in memory (e.g. from arrays passed by Python): every present column
    /// has as many samples as `t`, every value is finite, `t` is strictly increasing, and there
    /// are at least `min_samples` samples. `name` (e.g. the variable or file name) starts every
    /// message; errors name the column and the 0-based sample index.
    ///
    /// ```
    /// use sc_core::Trace;
    /// let tr = Trace { t: vec![0.0, 0.1, 0.1], theta: vec![0.0; 3], iq: vec![0.4; 3],
    ///                  ..Trace::default() };
    /// let err = tr.validate("run1", 2).unwrap_err().to_string();
    /// assert_eq!(err, "run1: sample 2: t = 0.1 is not greater than the previous t = 0.1 \
    ///                  (t must be strictly increasing)");
    /// ```
    pub fn validate(&self, name: &str, min_samples: usize) -> Result<(), TraceError> {
        check_columns(name, &self.t, &self.columns(), min_samples)
    }

    /// The sample period in s if the sampling is uniform, else `None`.
    ///
    /// Uniform means: at least two samples, and every step `t[i+1] - t[i]` within 1e-6
    /// (relative) of the median step. The value returned is the mean step
    /// `(t[n-1] - t[0]) / (n - 1)`, which averages out the rounding of printed times.
    ///
    /// ```
    /// use sc_core::Trace;
    /// let tr = Trace { t: vec![0.0, 0.02, 0.04, 0.06], ..Trace::default() };
    /// assert!((tr.uniform_dt().unwrap() - 0.02).abs() < 1e-15);
    /// let gap = Trace { t: vec![0.0, 0.02, 0.04, 0.07], ..Trace::default() };
    /// assert_eq!(gap.uniform_dt(), None);
    /// ```
    pub fn uniform_dt(&self) -> Option<f64> {
        let n = self.t.len();
        if n < 2 {
            return None;
        }
        let mut steps: Vec<f64> = self.t.windows(2).map(|w| w[1] - w[0]).collect();
        if steps.iter().any(|s| !s.is_finite()) {
            return None;
        }
        let mid = steps.len() / 2;
        let median = limits::order_statistic(&mut steps, mid);
        if median.is_nan() || median <= 0.0 {
            return None;
        }
        let tol = 1e-6 * median;
        if steps[0] < median - tol || steps[steps.len() - 1] > median + tol {
            return None;
        }
        Some((self.t[n - 1] - self.t[0]) / (n - 1) as f64)
    }
}

/// Write named columns as CSV: the header, then one row per sample (as many rows as the
/// shortest column has), each number in the shortest form that reads back bit-identically.
pub(crate) fn write_columns<W: Write>(w: W, cols: &[(&str, &[f64])]) -> Result<(), csv::Error> {
    let rows = cols.iter().map(|(_, v)| v.len()).min().unwrap_or(0);
    let mut wr = csv::Writer::from_writer(w);
    wr.write_record(cols.iter().map(|(name, _)| *name))?;
    let mut row: Vec<String> = Vec::with_capacity(cols.len());
    for i in 0..rows {
        row.clear();
        row.extend(cols.iter().map(|(_, v)| format!("{}", v[i])));
        wr.write_record(&row)?;
    }
    wr.flush()?;
    Ok(())
}

/// The checks of [`Trace::validate`] and [`AxisTrace::validate`]: every column of `columns`
/// (named) has as many samples as `t`, every value is finite, `t` is strictly increasing, and
/// there are at least `min_samples` samples.
pub(crate) fn check_columns(
    name: &str,
    t: &[f64],
    columns: &[(&str, &[f64])],
    min_samples: usize,
) -> Result<(), TraceError> {
    let n = t.len();
    for (column, values) in columns {
        if values.len() != n {
            return Err(TraceError::Length {
                name: name.into(),
                column: column.to_string(),
                len: values.len(),
                expected: n,
            });
        }
    }
    for (column, values) in columns {
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(TraceError::NotFiniteSample {
                name: name.into(),
                column: column.to_string(),
                index,
                value: values[index],
            });
        }
    }
    if let Some(i) = t.windows(2).position(|w| w[1] <= w[0]) {
        return Err(TraceError::NotIncreasingSample {
            name: name.into(),
            index: i + 1,
            t: t[i + 1],
            previous: t[i],
        });
    }
    if n < min_samples {
        return Err(TraceError::TooFewSamples {
            name: name.into(),
            found: n,
            min: min_samples,
        });
    }
    check_magnitudes(name, columns)?;
    limits::check_time(t).map_err(|problem| TraceError::Time {
        name: name.into(),
        problem,
    })
}

/// Every value of a named column within its plausible magnitude ([`limits`]) and not
/// subnormal; columns not named there (the axis reader's others) get [`limits::OTHER`].
fn check_magnitudes(name: &str, columns: &[(&str, &[f64])]) -> Result<(), TraceError> {
    for (column, values) in columns {
        let (max_abs, unit) = match *column {
            "t" => (limits::T, "s"),
            "theta" | "q" | "q_ref" => (limits::ANGLE, "rad, m or counts"),
            "omega" => (limits::OMEGA, "rad/s"),
            "alpha" => (limits::ALPHA, "rad/s^2"),
            "iq" => (limits::IQ, "A"),
            "x_b" => (limits::LENGTH, "m"),
            "v_b" => (limits::SPEED, "m/s"),
            "u" => (limits::DRIVE, "N or N m"),
            _ => (limits::OTHER, ""),
        };
        for (index, &v) in values.iter().enumerate() {
            // (The message's text is formatted only for a value that fails.)
            if !v.is_subnormal() && v.abs() <= max_abs {
                continue;
            }
            if let Err(problem) =
                table::plausible(Some(v), &format!("{v:e}"), column, max_abs, unit)
            {
                return Err(TraceError::ImplausibleSample {
                    name: name.into(),
                    column: column.to_string(),
                    index,
                    problem,
                });
            }
        }
    }
    Ok(())
}

/// Errors of reading or checking a trace.
///
/// File errors name the file (as given), the 1-based physical line (every line of the file
/// counts: comments, blank lines and the header included) and, for a cell, the 1-based column
/// index and its header name. Errors of [`Trace::validate`] name the trace, the column and the
/// 0-based sample index.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The file, as given.
        file: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A problem with the file as a whole (empty, no header, malformed CSV, not UTF-8 in the
    /// header).
    #[error("{file}: {problem}")]
    File {
        /// The file.
        file: String,
        /// What is wrong.
        problem: String,
    },
    /// The header (the first line that is not blank or a `#` comment) lacks required columns.
    #[error(
        "{file} line {line}: the header lacks the required column{} {} (header has: {header}){hint}; \
         the first line that is not blank or a `#` comment must be the header with columns \
         {columns}; comment out any preamble with `#`",
        if .missing.len() > 1 { "s" } else { "" },
        .missing.iter().map(|c| format!("`{c}`")).collect::<Vec<_>>().join(", ")
    )]
    MissingColumns {
        /// The file.
        file: String,
        /// 1-based physical line of the header.
        line: u64,
        /// The missing required columns, in the reader's order (t, theta, iq for a [`Trace`]).
        missing: Vec<&'static str>,
        /// The header's column names, each in backquotes, comma-separated.
        header: String,
        /// Extra advice (e.g. about case), starting with `; ` or empty.
        hint: String,
        /// The columns the header must have, in words: "t, theta, iq (and optionally omega,
        /// alpha, x_b, v_b)" for a [`Trace`].
        columns: &'static str,
    },
    /// A trace column appears twice in the header.
    #[error(
        "{file} line {line}: column `{column}` appears more than once in the header \
         (columns {first} and {second})"
    )]
    DuplicateColumn {
        /// The file.
        file: String,
        /// 1-based physical line of the header.
        line: u64,
        /// The repeated name.
        column: &'static str,
        /// 1-based index of its first occurrence.
        first: usize,
        /// 1-based index of its second occurrence.
        second: usize,
    },
    /// Two header columns are names of one column (e.g. `u` and `force`, the drive of an
    /// [`AxisTrace`]).
    #[error(
        "{file} line {line}: columns {} (`{}`) and {} (`{}`) are one column under two names \
         ({} are names of one column): keep one of them",
        .first.0, .first.1, .second.0, .second.1,
        .names.iter().map(|c| format!("`{c}`")).collect::<Vec<_>>().join(", ")
    )]
    AliasedColumns {
        /// The file.
        file: String,
        /// 1-based physical line of the header.
        line: u64,
        /// The accepted names of the column, its own name first.
        names: &'static [&'static str],
        /// 1-based index and name of the first of the two.
        first: (usize, &'static str),
        /// 1-based index and name of the second.
        second: (usize, &'static str),
    },
    /// A cell of a trace column is missing, empty (where a value is required) or not a finite
    /// number.
    #[error("{file} line {line}, column {column} (`{name}`): {problem}")]
    Cell {
        /// The file.
        file: String,
        /// 1-based physical line.
        line: u64,
        /// 1-based column index.
        column: usize,
        /// The column's header name.
        name: String,
        /// What is wrong with the cell.
        problem: ValueProblem,
    },
    /// A row has a non-empty field beyond the last header column.
    #[error(
        "{file} line {line}, column {column}: `{text}` is beyond the last header column \
         (the header has {columns} columns; only empty extra fields, i.e. trailing commas, \
         are accepted)"
    )]
    ExtraField {
        /// The file.
        file: String,
        /// 1-based physical line.
        line: u64,
        /// 1-based column index of the offending field.
        column: usize,
        /// The number of header columns.
        columns: usize,
        /// The field's text.
        text: String,
    },
    /// The times of two consecutive rows are not strictly increasing.
    #[error(
        "{file} line {line}: time {t} is not greater than the previous {previous} \
         (t must be strictly increasing)"
    )]
    NotIncreasing {
        /// The file.
        file: String,
        /// 1-based physical line of the offending row.
        line: u64,
        /// The offending time, s.
        t: f64,
        /// The time of the row before, s.
        previous: f64,
    },
    /// Fewer samples than needed.
    #[error("{name}: {found} samples found, at least {min} are needed")]
    TooFewSamples {
        /// The file or trace name.
        name: String,
        /// Samples found.
        found: usize,
        /// Samples needed.
        min: usize,
    },
    /// A read option is out of range.
    #[error("{file}: option `{option}` = {value}: {reason}")]
    Option {
        /// The file.
        file: String,
        /// The option's name.
        option: &'static str,
        /// The offending value.
        value: f64,
        /// The allowed range, in words.
        reason: &'static str,
    },
    /// [`Trace::validate`]: a column's length differs from that of `t`.
    #[error("{name}: column `{column}` has {len} samples but `t` has {expected}")]
    Length {
        /// The trace name.
        name: String,
        /// The column.
        column: String,
        /// Its length.
        len: usize,
        /// The length of `t`.
        expected: usize,
    },
    /// [`Trace::validate`]: a value is nan or infinite.
    #[error(
        "{name}: column `{column}`, sample {index}: {value} is not finite \
         (nan and inf are not allowed)"
    )]
    NotFiniteSample {
        /// The trace name.
        name: String,
        /// The column.
        column: String,
        /// 0-based sample index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// [`Trace::validate`]: a value is subnormal or beyond its column's plausible magnitude
    /// ([`limits`]).
    #[error("{name}: column `{column}`, sample {index}: {problem}")]
    ImplausibleSample {
        /// The trace name.
        name: String,
        /// The column.
        column: String,
        /// 0-based sample index.
        index: usize,
        /// What is wrong.
        problem: ValueProblem,
    },
    /// The time column is implausible for a mechanical record: its step or span is far
    /// outside the range of one ([`limits::check_time`]), e.g. microseconds read as seconds.
    #[error("{name}: column `t`: {problem}")]
    Time {
        /// The trace or file name.
        name: String,
        /// What is wrong, with a unit suggestion.
        problem: String,
    },
    /// [`AxisTrace::validate`]: a name in [`AxisTrace::others`] that the reader would not keep.
    #[error("{name}: other column `{column}`: {reason}")]
    OtherName {
        /// The trace name.
        name: String,
        /// The offending name.
        column: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// [`Trace::validate`]: `t` is not strictly increasing.
    #[error(
        "{name}: sample {index}: t = {t} is not greater than the previous t = {previous} \
         (t must be strictly increasing)"
    )]
    NotIncreasingSample {
        /// The trace name.
        name: String,
        /// 0-based index of the offending sample.
        index: usize,
        /// Its time, s.
        t: f64,
        /// The time of the sample before, s.
        previous: f64,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> Trace {
        Trace {
            t: vec![0.0, 0.1, 0.2],
            theta: vec![0.0, 0.1, 0.3],
            omega: Some(vec![1.0, 1.5, 2.0]),
            iq: vec![0.4; 3],
            ..Trace::default()
        }
    }

    fn err(tr: &Trace, min: usize) -> String {
        tr.validate("py", min).unwrap_err().to_string()
    }

    #[test]
    fn validate_accepts_a_good_trace() {
        small().validate("py", 3).unwrap();
        Trace::default().validate("empty", 0).unwrap();
    }

    #[test]
    fn validate_names_the_column_and_the_sample() {
        let mut tr = small();
        tr.omega = Some(vec![1.0, 2.0]);
        assert_eq!(
            err(&tr, 1),
            "py: column `omega` has 2 samples but `t` has 3"
        );
        let mut tr = small();
        tr.iq.push(0.0);
        assert_eq!(err(&tr, 1), "py: column `iq` has 4 samples but `t` has 3");
        let mut tr = small();
        tr.theta[1] = f64::NAN;
        assert_eq!(
            err(&tr, 1),
            "py: column `theta`, sample 1: NaN is not finite (nan and inf are not allowed)"
        );
        let mut tr = small();
        tr.omega.as_mut().unwrap()[2] = f64::NEG_INFINITY;
        assert!(err(&tr, 1).contains("column `omega`, sample 2: -inf is not finite"));
        let mut tr = small();
        tr.t[2] = 0.05;
        assert_eq!(
            err(&tr, 1),
            "py: sample 2: t = 0.05 is not greater than the previous t = 0.1 \
             (t must be strictly increasing)"
        );
        assert_eq!(
            err(&small(), 10),
            "py: 3 samples found, at least 10 are needed"
        );
    }

    #[test]
    fn uniform_dt_within_1e_minus_6_of_the_median() {
        let t: Vec<f64> = (0..2001).map(|i| i as f64 * 1e-3).collect();
        let mut tr = Trace {
            t,
            ..Trace::default()
        };
        let dt = tr.uniform_dt().unwrap();
        assert!((dt - 1e-3).abs() < 1e-17, "{dt}");
        // printed times (rounding at 1e-10 relative) are still uniform
        tr.t[1000] += 1e-12;
        assert!(tr.uniform_dt().is_some());
        // a 1e-5 relative jitter is not
        tr.t[1000] += 1e-8;
        assert_eq!(tr.uniform_dt(), None);
        // a dropped sample is not
        let gap = Trace {
            t: vec![0.0, 1.0, 2.0, 4.0, 5.0],
            ..Trace::default()
        };
        assert_eq!(gap.uniform_dt(), None);
        assert_eq!(Trace::default().uniform_dt(), None);
        let one = Trace {
            t: vec![1.0],
            ..Trace::default()
        };
        assert_eq!(one.uniform_dt(), None);
        let back = Trace {
            t: vec![0.0, -1.0, -2.0],
            ..Trace::default()
        };
        assert_eq!(back.uniform_dt(), None);
    }
}
