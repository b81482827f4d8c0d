//! Input profiles iq(t): the motor q-axis current command in amperes, given on the command line
//! as `--input SPEC` strings (docs/formats.md#input-specs), and their discontinuities.
//!
//! | spec | iq(t), A |
//! |---|---|
//! | `const:0.4` | 0.4 |
//! | `step:t0=0.5,a0=0,a1=0.4` | a0 before t0, a1 from t0 on |
//! | `steps:t=0;1.3;2.6,v=0.2;0.4;0.6` | v\[i\] on \[t\[i\], t\[i+1\]), 0 before t\[0\] |
//! | `sine:offset=0.3,amp=0.2,freq=1,phase=0` | offset + amp sin(2 pi f t + phase) |
//! | `square:amp=0.4,period=1,offset=0,duty=0.5` | offset + amp while (t mod P) < duty P, else offset - amp |
//! | `chirp:amp=0.4,f0=0.2,f1=8,offset=0,T=2` | offset + amp sin(2 pi (f0 t + (f1 - f0) t^2 / (2 T))) |
//! | `multisine:amp=0.5,freqs=0.5;1;2;4;8,offset=0` | offset + (amp/n) sum_k sin(2 pi f_k t + phi_k), Schroeder phases |
//! | `sines:offset=0,freqs=0.5;2,amps=0.1;0.2,phases=0;1.5` | offset + sum_k amps_k sin(2 pi freqs_k t + phases_k) |
//! | `csv:FILE` | piecewise constant from the columns `t` and `iq` of FILE |
//!
//! Times are in seconds, frequencies in hertz, phases in radians, currents in amperes.
//!
//! Every discontinuity of iq(t) must be a step boundary of the ODE integrator, so an [`Input`]
//! reports its breakpoints ([`Input::next_breakpoint`], [`Input::breakpoints`]). The value at a
//! breakpoint is the one that applies from it on (iq is right-continuous).

use std::f64::consts::PI;
use std::fmt;

use crate::trace::table::{self, Schema, Spec, TableError};

/// Names of all profiles, in the order of docs/formats.md#input-specs.
const PROFILE_NAMES: &[&str] = &[
    "const",
    "step",
    "steps",
    "sine",
    "square",
    "chirp",
    "multisine",
    "sines",
    "csv",
];

/// What is wrong with one numeric value (a spec key's value or a CSV cell).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ValueProblem {
    /// The CSV row has no cell for the column.
    #[error("missing value (the row is too short)")]
    Missing,
    /// The value is empty.
    #[error("empty value (expected a number)")]
    Empty,
    /// The text does not parse as a number.
    #[error("`{0}` is not a number")]
    NotANumber(String),
    /// The text parses, but as nan or an infinity.
    #[error("`{0}` is not finite (nan and inf are not allowed)")]
    NotFinite(String),
    /// The CSV cell is not valid UTF-8.
    #[error("not valid UTF-8")]
    NotUtf8,
    /// The number is subnormal (below 2.2e-308 in magnitude, not zero): a corrupt or misread
    /// cell, since no measurement resolves such a value.
    #[error("`{0}` is a subnormal number (a corrupt or misread cell; write 0 for zero)")]
    Subnormal(String),
    /// The magnitude is beyond what the column can plausibly hold (a glitch, a corrupt cell
    /// or a wrong unit).
    #[error("{0}")]
    Implausible(Box<Implausible>),
}

/// A value beyond its column's plausible magnitude ([`ValueProblem::Implausible`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "`{text}` is implausibly large for `{column}` (|{column}| must be at most {limit:e} \
     {unit}): a logger glitch, a corrupt cell or a wrong unit"
)]
pub struct Implausible {
    /// The cell's text.
    pub text: String,
    /// The column's header name.
    pub column: String,
    /// The largest plausible magnitude.
    pub limit: f64,
    /// The column's unit.
    pub unit: &'static str,
}

/// What is wrong with an input spec string (the part after `input spec `...`: `).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpecProblem {
    /// There is no `profile:` prefix.
    #[error(
        "expected `PROFILE:PARAMETERS`, e.g. `const:0.4` or `sine:amp=0.2,freq=1` (profiles: {})",
        PROFILE_NAMES.join(", ")
    )]
    NoProfile,
    /// The profile name is not one of const, step, steps, sine, square, chirp, multisine, sines,
    /// csv.
    #[error("unknown profile `{name}` (known: {})", PROFILE_NAMES.join(", "))]
    UnknownProfile {
        /// The name as given.
        name: String,
    },
    /// An entry between commas is empty.
    #[error("empty entry (stray comma?) (expected: {expected})")]
    EmptyEntry {
        /// The expected form, e.g. `sine:offset=..,amp=..,freq=..,phase=..`.
        expected: String,
    },
    /// An entry is not of the form `key=value`.
    #[error("`{token}` is not `key=value` (expected: {expected})")]
    NotKeyValue {
        /// The offending entry.
        token: String,
        /// The expected form, e.g. `sine:offset=..,amp=..,freq=..,phase=..`.
        expected: String,
    },
    /// A key the profile does not have.
    #[error("unknown key `{key}` for {profile} (known: {})", .known.join(", "))]
    UnknownKey {
        /// The key as given.
        key: String,
        /// The profile name.
        profile: &'static str,
        /// The keys the profile accepts.
        known: &'static [&'static str],
    },
    /// A key appears twice.
    #[error("key `{key}` is given more than once")]
    DuplicateKey {
        /// The repeated key.
        key: String,
    },
    /// A required key is absent.
    #[error("missing required key `{key}` (expected: {expected})")]
    MissingKey {
        /// The missing key.
        key: &'static str,
        /// The expected form, e.g. `sine:offset=..,amp=..,freq=..,phase=..`.
        expected: String,
    },
    /// A value is not a finite number. `key` is `None` for the bare number of `const:`.
    #[error("{}{problem}", key_prefix(.key))]
    BadValue {
        /// The key whose value is bad (`None` for `const:VALUE`).
        key: Option<String>,
        /// What is wrong with it.
        problem: ValueProblem,
    },
    /// A number is out of its range.
    #[error("key `{key}` = {value}: {reason}")]
    OutOfRange {
        /// The key.
        key: &'static str,
        /// The offending value.
        value: f64,
        /// The allowed range, in words.
        reason: &'static str,
    },
    /// The lists of `sines` differ in length.
    #[error(
        "keys `freqs`, `amps` and `phases` must have the same number of entries (freqs has \
         {freqs}, amps has {amps}, phases has {phases})"
    )]
    SinesLengths {
        /// Number of frequencies.
        freqs: usize,
        /// Number of amplitudes.
        amps: usize,
        /// Number of phases.
        phases: usize,
    },
    /// The time and value lists of `steps` differ in length.
    #[error("keys `t` and `v` must have the same number of entries (t has {t}, v has {v})")]
    LengthMismatch {
        /// Number of times.
        t: usize,
        /// Number of values.
        v: usize,
    },
    /// A time list is not strictly increasing.
    #[error(
        "key `{key}`: time {value} is not greater than the previous {previous} \
         (times must be strictly increasing)"
    )]
    NotIncreasing {
        /// The key of the list.
        key: &'static str,
        /// The offending time, s.
        value: f64,
        /// The time before it, s.
        previous: f64,
    },
    /// `csv:` without a file name.
    #[error("missing file name (expected: csv:FILE)")]
    MissingFile,
}

fn key_prefix(key: &Option<String>) -> String {
    key.as_ref()
        .map(|k| format!("key `{k}`: "))
        .unwrap_or_default()
}

/// Errors of input parsing. They name the offending spec key, or the file, line and column
/// (lines are 1-based and count every physical line of the file, header and comments included).
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The spec string is malformed.
    #[error("input spec `{spec}`: {problem}")]
    Spec {
        /// The spec as given (trimmed).
        spec: String,
        /// What is wrong.
        problem: SpecProblem,
    },
    /// The CSV file could not be read.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The file, as given in the spec.
        file: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The CSV header lacks a required column.
    #[error("{file}: missing column `{column}` (header has: {header})")]
    MissingColumn {
        /// The file.
        file: String,
        /// The missing column, `t` or `iq`.
        column: &'static str,
        /// The header's column names, comma-separated.
        header: String,
    },
    /// A CSV cell is not a finite number.
    #[error("{file} line {line}, column {column} (`{name}`): {problem}")]
    Cell {
        /// The file.
        file: String,
        /// 1-based physical line.
        line: u64,
        /// 1-based column.
        column: usize,
        /// The column's header name.
        name: String,
        /// What is wrong with the cell.
        problem: ValueProblem,
    },
    /// The CSV times are not strictly increasing.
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
    /// Any other problem with the CSV file as a whole (empty, no data rows, duplicate column,
    /// malformed CSV).
    #[error("{file}: {problem}")]
    File {
        /// The file.
        file: String,
        /// What is wrong.
        problem: String,
    },
}

/// An input profile iq(t), A (docs/formats.md#input-specs).
///
/// Build it with [`Input::parse`] (which validates) or [`Input::constant`]. The fields are public
/// for inspection; an `Input` built by hand with out-of-range fields (e.g. a non-positive square
/// period, unsorted tables) never panics but its values are unspecified.
#[derive(Debug, Clone, PartialEq)]
pub enum Input {
    /// `const:IQ`: a constant current.
    Const {
        /// Current, A.
        iq: f64,
    },
    /// `step:t0=..,a0=..,a1=..`: `a0` before `t0`, `a1` from `t0` on.
    Step {
        /// Step time, s.
        t0: f64,
        /// Current before the step, A.
        a0: f64,
        /// Current from the step on, A.
        a1: f64,
    },
    /// `steps:t=..;..,v=..;..`: `v[i]` on `[t[i], t[i+1])`, 0 before `t[0]`, the last value holds.
    Steps {
        /// Switching times, s, strictly increasing.
        t: Vec<f64>,
        /// Currents, A, one per time.
        v: Vec<f64>,
    },
    /// `sine:offset=..,amp=..,freq=..,phase=..`: offset + amp sin(2 pi freq t + phase).
    Sine {
        /// Offset, A.
        offset: f64,
        /// Amplitude, A.
        amp: f64,
        /// Frequency, Hz.
        freq: f64,
        /// Phase, rad.
        phase: f64,
    },
    /// `square:amp=..,period=..,offset=..,duty=..`: offset + amp while (t mod period) <
    /// duty period, else offset - amp.
    Square {
        /// Amplitude, A.
        amp: f64,
        /// Period, s (> 0).
        period: f64,
        /// Offset, A.
        offset: f64,
        /// Fraction of the period at +amp, in (0, 1).
        duty: f64,
    },
    /// `chirp:amp=..,f0=..,f1=..,offset=..,T=..`: a linear sweep,
    /// offset + amp sin(2 pi (f0 t + (f1 - f0) t^2 / (2 T))).
    Chirp {
        /// Amplitude, A.
        amp: f64,
        /// Start frequency, Hz.
        f0: f64,
        /// Frequency reached at t = T, Hz.
        f1: f64,
        /// Offset, A.
        offset: f64,
        /// Sweep duration T, s (> 0); the spec key is `T`.
        duration: f64,
    },
    /// `multisine:amp=..,freqs=..;..,offset=..`: offset + (amp/n) sum_k sin(2 pi f_k t + phi_k),
    /// with Schroeder phases phi_k = -pi k (k - 1) / n, k = 1..n.
    Multisine {
        /// Total amplitude, A (each of the n sines has amp/n).
        amp: f64,
        /// Frequencies, Hz (at least one).
        freqs: Vec<f64>,
        /// Offset, A.
        offset: f64,
    },
    /// `sines:offset=..,freqs=..;..,amps=..;..,phases=..;..`: offset + sum_k amps_k
    /// sin(2 pi freqs_k t + phases_k), each component with its own amplitude and phase (what
    /// `sc design-input` designs).
    Sines {
        /// Offset, A.
        offset: f64,
        /// Frequencies, Hz (> 0).
        freqs: Vec<f64>,
        /// Amplitudes, A, one per frequency.
        amps: Vec<f64>,
        /// Phases, rad, one per frequency.
        phases: Vec<f64>,
    },
    /// `csv:FILE`: `iq[i]` on `[t[i], t[i+1])`, 0 before `t[0]`, the last value holds.
    Csv {
        /// The file, as given in the spec.
        file: String,
        /// Times, s, strictly increasing.
        t: Vec<f64>,
        /// Currents, A, one per time.
        iq: Vec<f64>,
    },
    /// A sampled continuous current (identification's `--intersample foh`): linear between
    /// the samples `(t[i], iq[i])`, `iq[0]` before `t[0]`, the last value holds. Continuous,
    /// so no breakpoints (its kinks fall on sample times, where RK4 steps begin).
    Linear {
        /// Where the samples came from, for messages.
        file: String,
        /// Times, s, strictly increasing.
        t: Vec<f64>,
        /// Currents, A, one per time.
        iq: Vec<f64>,
    },
}

impl Input {
    /// Constant current `iq`, A.
    pub fn constant(iq: f64) -> Input {
        Input::Const { iq }
    }

    /// Parse an `--input` spec (docs/formats.md#input-specs); `t_end` (s) is the default chirp
    /// duration `T`. A `csv:FILE` spec reads the file.
    ///
    /// ```
    /// use sc_core::Input;
    /// let input = Input::parse("step:t0=0.5,a1=0.4", 2.0)?;
    /// assert_eq!(input.iq(0.4), 0.0); // a0 defaults to 0 A
    /// assert_eq!(input.iq(0.5), 0.4); // right-continuous: the new value from t0 on
    /// assert_eq!(input.next_breakpoint(0.0), Some(0.5));
    /// assert_eq!(input.next_breakpoint(0.5), None);
    /// assert_eq!(input.to_string(), "step:t0=0.5,a0=0,a1=0.4");
    ///
    /// let err = Input::parse("sine:amp=0.2", 2.0).unwrap_err();
    /// assert!(err.to_string().contains("missing required key `freq`"));
    /// # Ok::<(), sc_core::InputError>(())
    /// ```
    pub fn parse(spec: &str, t_end: f64) -> Result<Input, InputError> {
        let spec = spec.trim();
        let (name, body) = spec
            .split_once(':')
            .ok_or_else(|| spec_error(spec, SpecProblem::NoProfile))?;
        let (name, body) = (name.trim(), body.trim());
        match name {
            "const" => parse_number(body)
                .and_then(|x| {
                    crate::trace::table::plausible(
                        Some(x),
                        body,
                        "const",
                        crate::trace::limits::PROFILE,
                        "(A or N)",
                    )
                    .map(|_| x)
                })
                .map(Input::constant)
                .map_err(|problem| spec_error(spec, SpecProblem::BadValue { key: None, problem })),
            "csv" if body.is_empty() => Err(spec_error(spec, SpecProblem::MissingFile)),
            "csv" => Input::read_csv(body),
            _ => {
                let profile = KV_PROFILES.iter().find(|p| p.name == name).ok_or_else(|| {
                    spec_error(
                        spec,
                        SpecProblem::UnknownProfile {
                            name: crate::trace::table::clip(name),
                        },
                    )
                })?;
                let kv = KeyValues::parse(spec, profile, body)?;
                (profile.build)(&kv, t_end)
            }
        }
    }

    /// Read a `csv:FILE` table: header columns `t` (s) and `iq` (A), other columns ignored, in any
    /// order; lines starting with `#` and blank lines skipped; whitespace around cells trimmed;
    /// `t` strictly increasing; at least one data row.
    pub fn read_csv(file: &str) -> Result<Input, InputError> {
        let data = std::fs::read(file).map_err(|source| InputError::Read {
            file: file.into(),
            source,
        })?;
        parse_csv(file, &data)
    }

    /// [`Input::read_csv`] for the raw bytes of a `csv:` table; `name` stands for the file in
    /// messages.
    pub fn read_csv_bytes(data: &[u8], name: &str) -> Result<Input, InputError> {
        parse_csv(name, data)
    }

    /// A `csv:` table given as arrays instead of a file (a trace's `t` and `iq`, from Python):
    /// `iq[i]` on `[t[i], t[i+1])`, 0 before `t[0]`, the last value holds, exactly as
    /// [`Input::read_csv`] reads the same numbers from a file. The same checks: as many values
    /// of `iq` as of `t`, at least one sample, every value finite and plausible (the limits of
    /// a `csv:` table) and `t` strictly increasing. `name` stands for the table in messages
    /// and in the spec ([`fmt::Display`]: `csv:NAME`).
    ///
    /// ```
    /// use sc_core::Input;
    /// let input = Input::from_samples("trace", vec![0.0, 0.5, 1.0], vec![0.1, 0.4, 0.2])?;
    /// assert_eq!(input.iq(0.7), 0.4);
    /// assert_eq!(input.next_breakpoint(0.0), Some(0.5));
    /// let err = Input::from_samples("trace", vec![0.0, 0.0], vec![0.1, 0.2]).unwrap_err();
    /// assert!(err.to_string().contains("sample 1: time 0 is not greater than the previous 0"));
    /// # Ok::<(), sc_core::InputError>(())
    /// ```
    pub fn from_samples(name: &str, t: Vec<f64>, iq: Vec<f64>) -> Result<Input, InputError> {
        if t.len() != iq.len() {
            return Err(file_error(
                name,
                &format!(
                    "`t` has {} samples and `iq` {}: they must have one value each per sample",
                    t.len(),
                    iq.len()
                ),
            ));
        }
        if t.is_empty() {
            return Err(file_error(
                name,
                "no samples (expected at least one value of `t` and `iq`)",
            ));
        }
        for (column, values) in [("t", &t), ("iq", &iq)] {
            let spec = &SCHEMA.columns[usize::from(column == "iq")];
            for (i, &v) in values.iter().enumerate() {
                let problem = if v.is_finite() {
                    table::plausible(Some(v), &format!("{v:e}"), column, spec.max_abs, spec.unit)
                        .err()
                } else {
                    Some(ValueProblem::NotFinite(v.to_string()))
                };
                if let Some(problem) = problem {
                    return Err(file_error(
                        name,
                        &format!("sample {i} (`{column}`): {problem}"),
                    ));
                }
            }
        }
        if let Some(i) = t.windows(2).position(|w| w[1] <= w[0]) {
            return Err(file_error(
                name,
                &format!(
                    "sample {}: time {} is not greater than the previous {} (t must be \
                     strictly increasing)",
                    i + 1,
                    t[i + 1],
                    t[i]
                ),
            ));
        }
        Ok(Input::Csv {
            file: name.into(),
            t,
            iq,
        })
    }

    /// The profile as a digital drive applies it: sampled at `times` (s) and held until the
    /// next sample (zero-order hold), which is how a trace's iq column is read (docs/formats.md#trace-csv:
    /// right-continuous). A trace generated from a continuous profile and diagnosed against
    /// its sampled iq would otherwise carry a half-sample input delay that no model has.
    ///
    /// ```
    /// use sc_core::Input;
    /// let sine = Input::parse("sine:offset=0,amp=1,freq=1", 1.0).unwrap();
    /// let held = sine.held(&[0.0, 0.25, 0.5]);
    /// assert_eq!(held.iq(0.3), 1.0); // sin(pi/2), held from t = 0.25
    /// ```
    pub fn held(&self, times: &[f64]) -> Input {
        Input::Csv {
            file: "(sampled and held)".into(),
            t: times.to_vec(),
            iq: times.iter().map(|t| self.iq(*t)).collect(),
        }
    }

    /// iq(t), A, right-continuous at discontinuities (the value that applies from `t` on).
    pub fn iq(&self, t: f64) -> f64 {
        match self {
            Input::Const { iq } => *iq,
            Input::Step { t0, a0, a1 } => {
                if t < *t0 {
                    *a0
                } else {
                    *a1
                }
            }
            Input::Steps { t: times, v } => table_value(times, v, t),
            Input::Csv { t: times, iq, .. } => table_value(times, iq, t),
            Input::Linear { t: times, iq, .. } => linear_value(times, iq, t),
            Input::Sine {
                offset,
                amp,
                freq,
                phase,
            } => offset + amp * (2.0 * PI * freq * t + phase).sin(),
            Input::Square {
                amp,
                period,
                offset,
                duty,
            } => {
                if square_is_high(*period, *duty, t) {
                    offset + amp
                } else {
                    offset - amp
                }
            }
            Input::Chirp {
                amp,
                f0,
                f1,
                offset,
                duration,
            } => offset + amp * chirp_phase(*f0, *f1, *duration, t).sin(),
            Input::Multisine { amp, freqs, offset } => offset + multisine_sum(*amp, freqs, t),
            Input::Sines {
                offset,
                freqs,
                amps,
                phases,
            } => {
                offset
                    + freqs
                        .iter()
                        .zip(amps)
                        .zip(phases)
                        .map(|((f, a), p)| a * (2.0 * PI * f * t + p).sin())
                        .sum::<f64>()
            }
        }
    }

    /// The first discontinuity time (s) strictly greater than `t`, if any; `None` for the smooth
    /// profiles (const, sine, chirp, multisine, sines). O(1) for step and square, O(log n) for
    /// tables.
    /// Feeding a returned breakpoint back in yields a strictly greater one.
    pub fn next_breakpoint(&self, t: f64) -> Option<f64> {
        match self {
            Input::Const { .. }
            | Input::Sine { .. }
            | Input::Chirp { .. }
            | Input::Multisine { .. }
            | Input::Sines { .. }
            | Input::Linear { .. } => None,
            Input::Step { t0, .. } => (*t0 > t).then_some(*t0),
            Input::Steps { t: times, .. } | Input::Csv { t: times, .. } => {
                times.get(count_le(times, t)).copied()
            }
            Input::Square { period, duty, .. } => square_next(*period, *duty, t),
        }
    }

    /// All discontinuity times (s) in the open-closed interval `(t0, t1]`, ascending. For a
    /// square wave the interval must be bounded: a non-finite `t0` or `t1` gives an empty list.
    pub fn breakpoints(&self, t0: f64, t1: f64) -> Vec<f64> {
        match self {
            Input::Steps { t: times, .. } | Input::Csv { t: times, .. } => {
                let lo = times.partition_point(|&x| x <= t0);
                let hi = times.partition_point(|&x| x <= t1);
                times.get(lo..hi).map(<[f64]>::to_vec).unwrap_or_default()
            }
            Input::Square { .. } if !(t0.is_finite() && t1.is_finite()) => Vec::new(),
            _ => {
                let mut out = Vec::new();
                let mut t = t0;
                while let Some(b) = self.next_breakpoint(t).filter(|&b| b <= t1) {
                    out.push(b);
                    t = b;
                }
                out
            }
        }
    }
}

/// Writes the canonical spec, e.g. `sine:offset=0.3,amp=0.2,freq=1,phase=0` (all keys, in the
/// order of docs/formats.md#input-specs); `csv:FILE` for a table read from a file. For every profile but csv,
/// [`Input::parse`] of the output gives back an equal `Input`.
impl fmt::Display for Input {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Input::Const { iq } => write!(f, "const:{iq}"),
            Input::Step { t0, a0, a1 } => write!(f, "step:t0={t0},a0={a0},a1={a1}"),
            Input::Steps { t, v } => write!(f, "steps:t={},v={}", List(t), List(v)),
            Input::Sine {
                offset,
                amp,
                freq,
                phase,
            } => write!(
                f,
                "sine:offset={offset},amp={amp},freq={freq},phase={phase}"
            ),
            Input::Square {
                amp,
                period,
                offset,
                duty,
            } => write!(
                f,
                "square:amp={amp},period={period},offset={offset},duty={duty}"
            ),
            Input::Chirp {
                amp,
                f0,
                f1,
                offset,
                duration,
            } => write!(
                f,
                "chirp:amp={amp},f0={f0},f1={f1},offset={offset},T={duration}"
            ),
            Input::Multisine { amp, freqs, offset } => {
                write!(
                    f,
                    "multisine:amp={amp},freqs={},offset={offset}",
                    List(freqs)
                )
            }
            Input::Sines {
                offset,
                freqs,
                amps,
                phases,
            } => write!(
                f,
                "sines:offset={offset},freqs={},amps={},phases={}",
                List(freqs),
                List(amps),
                List(phases)
            ),
            Input::Csv { file, .. } => write!(f, "csv:{file}"),
            Input::Linear { file, .. } => write!(f, "linear:{file}"),
        }
    }
}

/// A `;`-separated number list, as in spec values.
struct List<'a>(&'a [f64]);

impl fmt::Display for List<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, x) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str(";")?;
            }
            write!(f, "{x}")?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Profile evaluation

/// Piecewise-constant table: `v[i]` on `[t[i], t[i+1])`, 0 before `t[0]`, the last value holds.
/// How many of the ascending `times` are <= `t`: `times.partition_point(|&x| x <= t)`, found
/// in O(1) for (nearly) uniform grids, the usual case, by starting from the index that linear
/// interpolation between the ends predicts and stepping from there; a binary search when that
/// takes more than a few steps. Simulating on a trace's own iq asks this at every RK4 stage.
pub(crate) fn count_le(times: &[f64], t: f64) -> usize {
    let n = times.len();
    if n == 0 || t.is_nan() || t < times[0] {
        return 0;
    }
    if t >= times[n - 1] {
        return n;
    }
    // times[0] <= t < times[n - 1], so n >= 2 and the answer is in 1..n.
    let span = times[n - 1] - times[0];
    let guess = ((t - times[0]) / span * (n - 1) as f64) as usize;
    let mut j = (guess + 1).clamp(1, n - 1);
    for _ in 0..8 {
        if times[j - 1] > t {
            j -= 1;
        } else if times[j] <= t {
            j += 1;
        } else {
            return j;
        }
        if j == 0 || j == n {
            break;
        }
    }
    times.partition_point(|&x| x <= t)
}

/// Linear interpolation of `values` at `t` between `times` (the end values beyond them).
fn linear_value(times: &[f64], values: &[f64], t: f64) -> f64 {
    let i = count_le(times, t);
    match (i, values.len()) {
        (_, 0) => 0.0,
        (0, _) => values[0],
        (i, n) if i >= n || i >= times.len() => values[n - 1],
        (i, _) => {
            let (t0, t1) = (times[i - 1], times[i]);
            let w = (t - t0) / (t1 - t0);
            values[i - 1] + w * (values[i] - values[i - 1])
        }
    }
}

fn table_value(times: &[f64], values: &[f64], t: f64) -> f64 {
    let i = count_le(times, t);
    i.checked_sub(1)
        .and_then(|i| values.get(i))
        .copied()
        .unwrap_or(0.0)
}

/// Start and switch time (s) of square period number `j` (a whole number as f64). Both iq and
/// the breakpoints use this one formula, so they agree bit for bit.
fn square_edges(period: f64, duty: f64, j: f64) -> (f64, f64) {
    let start = j * period;
    (start, start + duty * period)
}

/// Period numbers around `t` that contain the period holding `t` and the next one, whatever the
/// rounding of `t / period`.
fn square_candidates(period: f64, t: f64) -> [f64; 4] {
    let k = (t / period).floor();
    [k - 1.0, k, k + 1.0, k + 2.0]
}

fn square_valid(period: f64) -> bool {
    period.is_finite() && period > 0.0
}

/// Whether the square wave is at +amp at `t`: `t` lies before the switch of the last period
/// that starts at or before `t`.
fn square_is_high(period: f64, duty: f64, t: f64) -> bool {
    if !square_valid(period) {
        return true;
    }
    square_candidates(period, t)
        .iter()
        .rev()
        .map(|&j| square_edges(period, duty, j))
        .find(|&(start, _)| start <= t)
        .is_none_or(|(_, switch)| t < switch)
}

/// The smallest square-wave edge strictly greater than `t`.
fn square_next(period: f64, duty: f64, t: f64) -> Option<f64> {
    if !square_valid(period) {
        return None;
    }
    square_candidates(period, t)
        .iter()
        .flat_map(|&j| {
            let (start, switch) = square_edges(period, duty, j);
            [start, switch]
        })
        .filter(|&c| c > t)
        .min_by(f64::total_cmp)
}

/// Chirp phase, rad: 2 pi (f0 t + (f1 - f0) t^2 / (2 T)); its derivative / (2 pi) is the
/// instantaneous frequency f0 + (f1 - f0) t / T.
fn chirp_phase(f0: f64, f1: f64, duration: f64, t: f64) -> f64 {
    2.0 * PI * (f0 * t + (f1 - f0) * t * t / (2.0 * duration))
}

/// Schroeder phase of component `k` (1-based) of `n`: -pi k (k - 1) / n, rad.
fn schroeder_phase(k: usize, n: usize) -> f64 {
    -PI * (k * (k - 1)) as f64 / n as f64
}

/// (amp / n) sum_k sin(2 pi f_k t + phi_k), A.
fn multisine_sum(amp: f64, freqs: &[f64], t: f64) -> f64 {
    let n = freqs.len();
    if n == 0 {
        return 0.0;
    }
    let sum: f64 = freqs
        .iter()
        .enumerate()
        .map(|(i, f)| (2.0 * PI * f * t + schroeder_phase(i + 1, n)).sin())
        .sum();
    amp / n as f64 * sum
}

// ---------------------------------------------------------------------------------------------
// Spec parsing

/// Longest spec quoted whole in an error, characters (a longer one is cut, with its length).
const SPEC_QUOTE_CHARS: usize = 120;

fn spec_error(spec: &str, problem: SpecProblem) -> InputError {
    let n = spec.chars().count();
    let spec = if n <= SPEC_QUOTE_CHARS {
        spec.to_string()
    } else {
        let head: String = spec.chars().take(SPEC_QUOTE_CHARS - 20).collect();
        format!("{head}... ({n} characters)")
    };
    InputError::Spec { spec, problem }
}

/// A finite number; the text is trimmed first.
fn parse_number(text: &str) -> Result<f64, ValueProblem> {
    let text = text.trim();
    if text.is_empty() {
        return Err(ValueProblem::Empty);
    }
    match text.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err(ValueProblem::NotFinite(crate::trace::table::clip(text))),
        Err(_) => Err(ValueProblem::NotANumber(crate::trace::table::clip(text))),
    }
}

/// The highest frequency a profile accepts, Hz.
pub const MAX_FREQUENCY_HZ: f64 = 1e6;

/// A `key=value,...` profile: its name, its keys in canonical order, and its builder.
struct Profile {
    name: &'static str,
    keys: &'static [&'static str],
    build: fn(&KeyValues<'_>, f64) -> Result<Input, InputError>,
}

impl Profile {
    /// E.g. `sine:offset=..,amp=..,freq=..,phase=..`.
    fn expected(&self) -> String {
        let keys: Vec<String> = self.keys.iter().map(|k| format!("{k}=..")).collect();
        format!("{}:{}", self.name, keys.join(","))
    }
}

const KV_PROFILES: &[Profile] = &[
    Profile {
        name: "step",
        keys: &["t0", "a0", "a1"],
        build: build_step,
    },
    Profile {
        name: "steps",
        keys: &["t", "v"],
        build: build_steps,
    },
    Profile {
        name: "sine",
        keys: &["offset", "amp", "freq", "phase"],
        build: build_sine,
    },
    Profile {
        name: "square",
        keys: &["amp", "period", "offset", "duty"],
        build: build_square,
    },
    Profile {
        name: "chirp",
        keys: &["amp", "f0", "f1", "offset", "T"],
        build: build_chirp,
    },
    Profile {
        name: "multisine",
        keys: &["amp", "freqs", "offset"],
        build: build_multisine,
    },
    Profile {
        name: "sines",
        keys: &["offset", "freqs", "amps", "phases"],
        build: build_sines,
    },
];

/// The checked `key=value` entries of one spec.
struct KeyValues<'a> {
    spec: &'a str,
    profile: &'static Profile,
    entries: Vec<(&'a str, &'a str)>,
}

impl<'a> KeyValues<'a> {
    /// Split `body` at commas into `key=value` entries; reject unknown and repeated keys.
    fn parse(spec: &'a str, profile: &'static Profile, body: &'a str) -> Result<Self, InputError> {
        let mut kv = KeyValues {
            spec,
            profile,
            entries: Vec::new(),
        };
        if body.is_empty() {
            return Ok(kv);
        }
        for token in body.split(',').map(str::trim) {
            let entry = kv.entry(token)?;
            kv.entries.push(entry);
        }
        Ok(kv)
    }

    /// Check one `key=value` token against the profile and the entries so far.
    fn entry(&self, token: &'a str) -> Result<(&'a str, &'a str), InputError> {
        let expected = || self.profile.expected();
        if token.is_empty() {
            return Err(self.error(SpecProblem::EmptyEntry {
                expected: expected(),
            }));
        }
        let Some((key, value)) = token.split_once('=') else {
            return Err(self.error(SpecProblem::NotKeyValue {
                token: crate::trace::table::clip(token),
                expected: expected(),
            }));
        };
        let key = key.trim();
        if !self.profile.keys.contains(&key) {
            return Err(self.error(SpecProblem::UnknownKey {
                key: crate::trace::table::clip(key),
                profile: self.profile.name,
                known: self.profile.keys,
            }));
        }
        if self.raw(key).is_some() {
            return Err(self.error(SpecProblem::DuplicateKey { key: key.into() }));
        }
        Ok((key, value.trim()))
    }

    fn error(&self, problem: SpecProblem) -> InputError {
        spec_error(self.spec, problem)
    }

    fn raw(&self, key: &str) -> Option<&'a str> {
        self.entries
            .iter()
            .find(|(k, _)| *k == key)
            .map(|&(_, v)| v)
    }

    /// A finite number of plausible size: at most [`crate::trace::limits::PROFILE`] in
    /// magnitude (1e9 s, Hz, A, N or rad; larger overflows the profile's arithmetic), and
    /// not subnormal.
    fn number(&self, key: &str, text: &str) -> Result<f64, InputError> {
        parse_number(text)
            .and_then(|x| {
                crate::trace::table::plausible(
                    Some(x),
                    text.trim(),
                    key,
                    crate::trace::limits::PROFILE,
                    "(s, Hz, A, N or rad)",
                )
                .map(|_| x)
            })
            .map_err(|problem| {
                self.error(SpecProblem::BadValue {
                    key: Some(key.into()),
                    problem,
                })
            })
    }

    fn missing(&self, key: &'static str) -> InputError {
        self.error(SpecProblem::MissingKey {
            key,
            expected: self.profile.expected(),
        })
    }

    fn optional(&self, key: &'static str) -> Result<Option<f64>, InputError> {
        self.raw(key).map(|text| self.number(key, text)).transpose()
    }

    fn or(&self, key: &'static str, default: f64) -> Result<f64, InputError> {
        Ok(self.optional(key)?.unwrap_or(default))
    }

    fn required(&self, key: &'static str) -> Result<f64, InputError> {
        self.optional(key)?.ok_or_else(|| self.missing(key))
    }

    /// A required `;`-separated list of at least one number.
    fn list(&self, key: &'static str) -> Result<Vec<f64>, InputError> {
        let text = self.raw(key).ok_or_else(|| self.missing(key))?;
        text.split(';').map(|x| self.number(key, x)).collect()
    }

    fn out_of_range(&self, key: &'static str, value: f64, reason: &'static str) -> InputError {
        self.error(SpecProblem::OutOfRange { key, value, reason })
    }

    /// A frequency in Hz must not be negative (a negative frequency is a phase flip, and a
    /// sign error more often than not); with `positive`, not zero either (a 0 Hz component of
    /// a multisine is a constant: that is `offset`).
    fn frequency(&self, key: &'static str, f: f64, positive: bool) -> Result<(), InputError> {
        if f < 0.0 {
            return Err(self.out_of_range(
                key,
                f,
                "must not be negative (frequencies are in Hz, >= 0; for a phase flip use a \
                 negative amp)",
            ));
        }
        if f > MAX_FREQUENCY_HZ {
            return Err(self.out_of_range(
                key,
                f,
                "must be at most 1e6 Hz (far above any sampled mechanical record)",
            ));
        }
        if positive && f == 0.0 {
            return Err(self.out_of_range(
                key,
                f,
                "must be > 0 Hz (a 0 Hz component is a constant: use offset=)",
            ));
        }
        Ok(())
    }

    fn check_increasing(&self, key: &'static str, times: &[f64]) -> Result<(), InputError> {
        match times.windows(2).find(|w| w[1] <= w[0]) {
            Some(w) => Err(self.error(SpecProblem::NotIncreasing {
                key,
                value: w[1],
                previous: w[0],
            })),
            None => Ok(()),
        }
    }
}

fn build_step(kv: &KeyValues<'_>, _t_end: f64) -> Result<Input, InputError> {
    Ok(Input::Step {
        t0: kv.required("t0")?,
        a0: kv.or("a0", 0.0)?,
        a1: kv.required("a1")?,
    })
}

fn build_steps(kv: &KeyValues<'_>, _t_end: f64) -> Result<Input, InputError> {
    let t = kv.list("t")?;
    let v = kv.list("v")?;
    if t.len() != v.len() {
        return Err(kv.error(SpecProblem::LengthMismatch {
            t: t.len(),
            v: v.len(),
        }));
    }
    kv.check_increasing("t", &t)?;
    Ok(Input::Steps { t, v })
}

fn build_sine(kv: &KeyValues<'_>, _t_end: f64) -> Result<Input, InputError> {
    let freq = kv.required("freq")?;
    kv.frequency("freq", freq, false)?;
    Ok(Input::Sine {
        offset: kv.or("offset", 0.0)?,
        amp: kv.required("amp")?,
        freq,
        phase: kv.or("phase", 0.0)?,
    })
}

fn build_square(kv: &KeyValues<'_>, _t_end: f64) -> Result<Input, InputError> {
    let amp = kv.required("amp")?;
    let period = kv.required("period")?;
    let offset = kv.or("offset", 0.0)?;
    let duty = kv.or("duty", 0.5)?;
    if period <= 0.0 {
        return Err(kv.out_of_range("period", period, "must be > 0 s"));
    }
    if !(duty > 0.0 && duty < 1.0) {
        return Err(kv.out_of_range("duty", duty, "must be strictly between 0 and 1"));
    }
    Ok(Input::Square {
        amp,
        period,
        offset,
        duty,
    })
}

fn build_chirp(kv: &KeyValues<'_>, t_end: f64) -> Result<Input, InputError> {
    let amp = kv.required("amp")?;
    let f0 = kv.required("f0")?;
    let f1 = kv.required("f1")?;
    kv.frequency("f0", f0, false)?;
    kv.frequency("f1", f1, false)?;
    let offset = kv.or("offset", 0.0)?;
    let duration =
        match kv.optional("T")? {
            Some(duration) if duration > 0.0 => duration,
            Some(duration) => return Err(kv.out_of_range("T", duration, "must be > 0 s")),
            None if t_end.is_finite() && t_end > 0.0 => t_end,
            None => return Err(kv.out_of_range(
                "T",
                t_end,
                "must be > 0 s (T defaults to the simulation end time t_end; give T=.. explicitly)",
            )),
        };
    Ok(Input::Chirp {
        amp,
        f0,
        f1,
        offset,
        duration,
    })
}

fn build_multisine(kv: &KeyValues<'_>, _t_end: f64) -> Result<Input, InputError> {
    let freqs = kv.list("freqs")?;
    for &f in &freqs {
        kv.frequency("freqs", f, true)?;
    }
    Ok(Input::Multisine {
        amp: kv.required("amp")?,
        freqs,
        offset: kv.or("offset", 0.0)?,
    })
}

fn build_sines(kv: &KeyValues<'_>, _t_end: f64) -> Result<Input, InputError> {
    let freqs = kv.list("freqs")?;
    for &f in &freqs {
        kv.frequency("freqs", f, true)?;
    }
    let amps = kv.list("amps")?;
    let phases = kv.list("phases")?;
    if amps.len() != freqs.len() || phases.len() != freqs.len() {
        return Err(kv.error(SpecProblem::SinesLengths {
            freqs: freqs.len(),
            amps: amps.len(),
            phases: phases.len(),
        }));
    }
    Ok(Input::Sines {
        offset: kv.or("offset", 0.0)?,
        freqs,
        amps,
        phases,
    })
}

// ---------------------------------------------------------------------------------------------
// CSV tables (read by the CSV core shared with the trace readers, [`crate::trace::table`])

/// The columns of a `csv:` table: `t` (s, strictly increasing) and `iq` (A); other columns
/// and fields beyond the header are ignored.
const SCHEMA: Schema = Schema {
    columns: &[
        Spec::required(&["t"]).at_most(crate::trace::limits::T, "s"),
        // (the drive force u of an axis, N, also comes in this column)
        Spec::required(&["iq"]).at_most(crate::trace::limits::PROFILE, "A (or N)"),
    ],
    reject_extra_fields: false,
    parse_others: false,
};

fn file_error(file: &str, problem: &str) -> InputError {
    InputError::File {
        file: file.into(),
        problem: problem.into(),
    }
}

/// Turn a [`TableError`] of the CSV core into an [`InputError`] naming `file`.
fn input_error(file: &str, e: TableError) -> InputError {
    match e {
        TableError::Empty => file_error(
            file,
            "empty file (expected a header line with columns `t` and `iq`)",
        ),
        TableError::File(problem) => file_error(file, &problem),
        TableError::Cell {
            line,
            column,
            name,
            problem,
        } => InputError::Cell {
            file: file.into(),
            line,
            column,
            name,
            problem,
        },
        TableError::NotIncreasing { line, t, previous } => InputError::NotIncreasing {
            file: file.into(),
            line,
            t,
            previous,
        },
        TableError::Duplicate { column, .. } => file_error(
            file,
            &format!("column `{column}` appears more than once in the header"),
        ),
        TableError::Missing {
            missing, header, ..
        } => InputError::MissingColumn {
            file: file.into(),
            column: missing.first().copied().unwrap_or("t"),
            header: header.join(", "),
        },
        // (not produced by this schema: extra fields are ignored, and no column has aliases)
        TableError::ExtraField { line, column, .. } => file_error(
            file,
            &format!("line {line}, column {column}: beyond the last header column"),
        ),
        TableError::Aliases { first, second, .. } => file_error(
            file,
            &format!("columns `{}` and `{}` are one column", first.1, second.1),
        ),
    }
}

/// Parse CSV bytes (the contents of `file`) into an [`Input::Csv`].
fn parse_csv(file: &str, data: &[u8]) -> Result<Input, InputError> {
    let mut table = table::read(data, &SCHEMA).map_err(|e| input_error(file, e))?;
    if table.rows == 0 {
        return Err(file_error(
            file,
            "no data rows (expected at least one line of `t` and `iq` values after the header)",
        ));
    }
    let t = table.take(0).map(|c| c.values).unwrap_or_default();
    let iq = table.take(1).map(|c| c.values).unwrap_or_default();
    Ok(Input::Csv {
        file: file.into(),
        t,
        iq,
    })
}

#[cfg(test)]
mod tests;
