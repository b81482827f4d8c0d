//! The column-schema CSV core shared by the readers of measured records: the slider-crank
//! trace ([`crate::trace::read`]), the direct-drive axis record ([`crate::trace::axis`]) and
//! the `csv:` input profile ([`crate::input`]).
//!
//! Given a file's bytes and a [`Schema`] (the columns the reader knows, each required or
//! optional, each with its accepted names), [`read`] finds the header (the first line that is
//! not blank and not a `#` comment), maps the header names to the schema, and reads every data
//! row: a schema column's cell must be a finite number (an optional column's empty or `nan`
//! cell is NaN, "not measured"), the first schema column is the time and must be strictly
//! increasing. Columns the schema does not know are *other* columns; with
//! [`Schema::parse_others`] their cells are read as numbers too, and a column keeps its values
//! while every cell is a finite number. Errors are [`TableError`]s naming the 1-based physical
//! line (every line of the file counts) and the 1-based column with its header name; each
//! reader turns them into its own error type, so the messages stay the readers' own.
//!
//! The core decides nothing about notes or units: [`Table`] reports what it saw (skipped
//! comment and blank lines, other columns, rows padded with trailing commas, missing cells)
//! and [`Table::notes`] words the notes on the file's shape.

use super::records::{Cells, CsvRecords, Lines, Source};
use crate::input::ValueProblem;

/// One column of a [`Schema`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Spec {
    /// Accepted header names: the first is the column's own name, the others are aliases. At
    /// most one of them may appear in a header.
    pub names: &'static [&'static str],
    /// Whether the header must have the column and every row a finite number in it.
    pub required: bool,
    /// The largest plausible magnitude of a cell, in the column's unit: a cell beyond it is a
    /// glitch, a corrupt cell or a wrong unit, and an error ([`ValueProblem::Implausible`]).
    pub max_abs: f64,
    /// The column's unit, for messages (e.g. `A`).
    pub unit: &'static str,
}

impl Spec {
    /// A required column known by one name.
    pub const fn required(name: &'static [&'static str]) -> Spec {
        Spec {
            names: name,
            required: true,
            max_abs: f64::MAX,
            unit: "",
        }
    }

    /// An optional column known by one name.
    pub const fn optional(name: &'static [&'static str]) -> Spec {
        Spec {
            names: name,
            required: false,
            max_abs: f64::MAX,
            unit: "",
        }
    }

    /// The column with its largest plausible magnitude `max_abs`, in `unit`.
    pub const fn at_most(self, max_abs: f64, unit: &'static str) -> Spec {
        Spec {
            max_abs,
            unit,
            ..self
        }
    }

    /// The column's own name.
    pub fn name(&self) -> &'static str {
        self.names.first().copied().unwrap_or("")
    }
}

/// The columns a reader knows, and how it treats the rest.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Schema {
    /// The known columns; the first is the time (required, strictly increasing). Cells are
    /// read in this order, so the first bad cell of a row in this order is the one reported.
    pub columns: &'static [Spec],
    /// Whether a non-empty field beyond the last header column is an error
    /// ([`TableError::ExtraField`]); if not, such fields are ignored silently.
    pub reject_extra_fields: bool,
    /// Whether the cells of other columns are read as numbers ([`Other::values`]).
    pub parse_others: bool,
}

/// A schema column as found in the file.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Column {
    /// 0-based index in the file.
    pub index: usize,
    /// The header name found (the column's own name or one of its aliases).
    pub name: &'static str,
    /// One value per data row; NaN where an optional column was empty or `nan`.
    pub values: Vec<f64>,
    /// Rows where an optional column was empty or `nan`.
    pub missing: usize,
    /// 1-based physical line of the first such row (0 if none).
    pub first_missing: u64,
}

impl Column {
    /// The values of an optional column if every row has one. If some or all rows lack it, the
    /// column is dropped (`None`) with a note saying how many rows lacked it and that it is
    /// treated as `not_measured` (e.g. "not measured (it is estimated from theta instead)").
    pub fn measured(
        self,
        rows: usize,
        not_measured: &str,
        notes: &mut Vec<String>,
    ) -> Option<Vec<f64>> {
        if self.missing == 0 {
            return Some(self.values);
        }
        if self.missing == rows {
            notes.push(format!(
                "{}: empty or nan in every row: not measured",
                self.name
            ));
        } else {
            notes.push(format!(
                "{}: empty or nan in {} of {rows} rows (first at line {}): \
                 column dropped, treated as {not_measured}",
                self.name, self.missing, self.first_missing
            ));
        }
        None
    }
}

/// A column of the file that the schema does not know.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Other {
    /// 0-based index in the file.
    pub index: usize,
    /// Its header name (may be empty).
    pub name: String,
    /// Whether any data row has a non-empty cell in it.
    pub nonempty: bool,
    /// With [`Schema::parse_others`]: the values if every cell so far is a finite number, else
    /// the 1-based physical line of the first cell that is not and what is wrong with it.
    /// Without: an empty vector.
    pub values: Result<Vec<f64>, (u64, ValueProblem)>,
}

impl Other {
    /// "column 5 `temp`", or "column 1 (no name)".
    pub fn label(&self) -> String {
        if self.name.is_empty() {
            format!("column {} (no name)", self.index + 1)
        } else {
            format!("column {} `{}`", self.index + 1, self.name)
        }
    }
}

/// What [`read`] found in a file.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Table {
    /// The header's names, trimmed, in file order.
    pub header: Vec<String>,
    /// 1-based physical line of the header.
    pub header_line: u64,
    /// One entry per schema column: `None` for an optional column absent from the header.
    pub columns: Vec<Option<Column>>,
    /// The other columns, in file order.
    pub others: Vec<Other>,
    /// Data rows read.
    pub rows: usize,
    /// `#` comment lines skipped.
    pub comments: usize,
    /// Blank lines (empty, all-blank, or of empty fields only) skipped.
    pub blanks: usize,
    /// Rows with (empty) fields beyond the last header column.
    pub padded_rows: usize,
}

/// A problem found by [`read`]; each reader turns it into its own error type.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum TableError {
    /// No line with a non-empty field: no header.
    Empty,
    /// Malformed CSV, or a header that is not valid UTF-8; the problem in words.
    File(String),
    /// A cell of a schema column is missing, empty (where required) or not a finite number,
    /// or not valid UTF-8.
    Cell {
        /// 1-based physical line.
        line: u64,
        /// 1-based column index.
        column: usize,
        /// The column's header name.
        name: String,
        /// What is wrong with the cell.
        problem: ValueProblem,
    },
    /// A non-empty field beyond the last header column.
    ExtraField {
        /// 1-based physical line.
        line: u64,
        /// 1-based column index of the field.
        column: usize,
        /// Number of header columns.
        columns: usize,
        /// The field's text.
        text: String,
    },
    /// The time of a row is not greater than the time of the row before.
    NotIncreasing {
        /// 1-based physical line.
        line: u64,
        /// The row's time, s.
        t: f64,
        /// The time of the row before, s.
        previous: f64,
    },
    /// One header name appears twice (the first repeated name in file order).
    Duplicate {
        /// 1-based physical line of the header.
        line: u64,
        /// The name.
        column: &'static str,
        /// 1-based index of its first occurrence.
        first: usize,
        /// 1-based index of its second occurrence.
        second: usize,
    },
    /// Two different names of one schema column (its name and an alias, or two aliases).
    Aliases {
        /// 1-based physical line of the header.
        line: u64,
        /// The schema column's accepted names.
        names: &'static [&'static str],
        /// 1-based index and name of the first.
        first: (usize, &'static str),
        /// 1-based index and name of the second.
        second: (usize, &'static str),
    },
    /// Required columns missing from the header.
    Missing {
        /// 1-based physical line of the header.
        line: u64,
        /// The missing columns' own names, in schema order.
        missing: Vec<&'static str>,
        /// The header's names.
        header: Vec<String>,
        /// Advice, starting with `; `, or empty: names that differ only in case, a `#`
        /// comment line that looks like the header.
        hint: String,
    },
}

/// `n` and the singular or plural noun: "1 comment line", "3 blank lines".
pub(crate) fn plural(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// Read CSV bytes against `schema` (see the module documentation). A leading UTF-8
/// byte-order mark is skipped; fields are trimmed; rows may have fewer fields than the header
/// (a schema cell beyond a row's end is [`ValueProblem::Missing`]).
pub(crate) fn read(data: &[u8], schema: &Schema) -> Result<Table, TableError> {
    read_with(data, schema, true)
}

/// [`read`], splitting the lines itself where it can ([`Lines::new`]) or always with the
/// csv crate (`plain: false`, for the tests that compare the two).
pub(super) fn read_with(data: &[u8], schema: &Schema, plain: bool) -> Result<Table, TableError> {
    let data = data.strip_prefix(b"\xef\xbb\xbf").unwrap_or(data);
    match Lines::new(data).filter(|_| plain) {
        Some(lines) => read_records(data, schema, lines),
        None => read_records(data, schema, CsvRecords::new(data)),
    }
}

/// [`read`] over the records of `source`.
fn read_records(
    data: &[u8],
    schema: &Schema,
    mut source: impl Source,
) -> Result<Table, TableError> {
    let mut lines = LineCounter::new(data);
    let mut blank_records = 0usize;

    // ---- header: the first record with a non-empty field
    let (header, header_line) = loop {
        let (start, record) = match source.next() {
            Ok(Some(next)) => next,
            Ok(None) => return Err(TableError::Empty),
            Err(e) => return Err(csv_error(&e, &mut lines, None)),
        };
        if fields(record).all(str::is_empty) {
            blank_records += 1;
            continue;
        }
        let line = lines.line_at(start);
        break (fields(record).map(str::to_string).collect::<Vec<_>>(), line);
    };
    let (mut columns, mut others) = match_header(data, schema, &header, header_line)?;
    // At most a row a line, and a row holds at least a character and a comma a column: the
    // columns never grow by copying, and a file of blank lines reserves no more than its own
    // size's worth.
    let present = columns.iter().flatten().count().max(1);
    let most_rows = (lines.newlines.len() + 1).min(data.len() / (2 * present) + 1);
    for col in columns.iter_mut().flatten() {
        col.values.reserve_exact(most_rows);
    }

    // ---- rows
    let mut rows = 0usize;
    let mut padded_rows = 0usize;
    loop {
        let (start, record) = match source.next() {
            Ok(Some(next)) => next,
            Ok(None) => break,
            Err(e) => return Err(csv_error(&e, &mut lines, Some(&header))),
        };
        // Every field empty once trimmed.
        if record.iter().all(|f| f.trim().is_empty()) {
            blank_records += 1;
            continue;
        }
        let line = lines.line_at(start);
        if record.len() > header.len() {
            let extra = fields(record)
                .enumerate()
                .skip(header.len())
                .find(|(_, f)| !f.is_empty());
            match extra {
                Some((i, text)) if schema.reject_extra_fields => {
                    return Err(TableError::ExtraField {
                        line,
                        column: i + 1,
                        columns: header.len(),
                        text: clip(text),
                    })
                }
                _ => padded_rows += 1,
            }
        }
        read_row(schema, record, line, &header, &mut columns)?;
        check_time(&columns, rows, line)?;
        for other in others.iter_mut() {
            let cell = field(record, other.index);
            other.nonempty |= cell.is_some_and(|f| !f.is_empty());
            if let (true, Ok(values)) = (schema.parse_others, &mut other.values) {
                match cell.ok_or(ValueProblem::Missing).and_then(|c| {
                    let v = cell_value(c, true)?;
                    plausible(v, c, &other.name, super::limits::OTHER, "")
                }) {
                    Ok(v) => values.push(v.unwrap_or(f64::NAN)),
                    Err(problem) => other.values = Err((line, problem)),
                }
            }
        }
        rows += 1;
    }
    let (comments, bare_blanks) = count_skipped_lines(data, &lines.newlines);
    Ok(Table {
        header,
        header_line,
        columns,
        others,
        rows,
        comments,
        blanks: bare_blanks + blank_records,
        padded_rows,
    })
}

impl Table {
    /// Take the values of schema column `k` out of the table (`None` if absent or taken).
    pub fn take(&mut self, k: usize) -> Option<Column> {
        self.columns.get_mut(k).and_then(Option::take)
    }

    /// Whether the last of `ignored` is an empty column under a trailing comma of the header.
    fn trailing_comma(&self, ignored: &[&Other]) -> bool {
        ignored
            .last()
            .is_some_and(|o| o.index + 1 == self.header.len() && o.name.is_empty() && !o.nonempty)
    }

    /// The notes on the file's shape, in this order: skipped comment and blank lines, then
    /// the reader's notes on the `ignored` other columns (`describe` gets them without an empty
    /// trailing-comma column, and is not called if none is left), then trailing commas on the
    /// header line, then rows padded with empty fields.
    pub fn notes(
        &self,
        ignored: &[&Other],
        describe: impl FnOnce(&[&Other]) -> Vec<String>,
    ) -> Vec<String> {
        let mut notes = Vec::new();
        let lines = |n| plural(n, "comment line", "comment lines");
        let blanks = |n| plural(n, "blank line", "blank lines");
        match (self.comments, self.blanks) {
            (0, 0) => {}
            (c, 0) => notes.push(format!("skipped {}", lines(c))),
            (0, b) => notes.push(format!("skipped {}", blanks(b))),
            (c, b) => notes.push(format!("skipped {} and {}", lines(c), blanks(b))),
        }
        let trailing = self.trailing_comma(ignored);
        let named = &ignored[..ignored.len() - usize::from(trailing)];
        if !named.is_empty() {
            notes.extend(describe(named));
        }
        if trailing {
            notes.push("trailing commas: the empty last column is ignored".into());
        }
        if self.padded_rows > 0 {
            notes.push(format!(
                "{} empty fields beyond the header (trailing commas): ignored",
                plural(self.padded_rows, "row has", "rows have")
            ));
        }
        notes
    }
}

/// Map the header's names to the schema: the schema columns found, and the other columns.
fn match_header(
    data: &[u8],
    schema: &Schema,
    header: &[String],
    line: u64,
) -> Result<(Vec<Option<Column>>, Vec<Other>), TableError> {
    let mut columns: Vec<Option<Column>> = vec![None; schema.columns.len()];
    let mut others = Vec::new();
    for (index, name) in header.iter().enumerate() {
        let hit = schema
            .columns
            .iter()
            .enumerate()
            .find_map(|(k, spec)| spec.names.iter().find(|n| *n == name).map(|&n| (k, n)));
        let Some((k, found)) = hit else {
            others.push(Other {
                index,
                name: name.clone(),
                nonempty: false,
                values: Ok(Vec::new()),
            });
            continue;
        };
        if let Some(first) = &columns[k] {
            return Err(if first.name == found {
                TableError::Duplicate {
                    line,
                    column: found,
                    first: first.index + 1,
                    second: index + 1,
                }
            } else {
                TableError::Aliases {
                    line,
                    names: schema.columns[k].names,
                    first: (first.index + 1, first.name),
                    second: (index + 1, found),
                }
            });
        }
        columns[k] = Some(Column {
            index,
            name: found,
            values: Vec::new(),
            missing: 0,
            first_missing: 0,
        });
    }
    let missing: Vec<&Spec> = schema
        .columns
        .iter()
        .zip(&columns)
        .filter(|(spec, found)| spec.required && found.is_none())
        .map(|(spec, _)| spec)
        .collect();
    if missing.is_empty() {
        return Ok((columns, others));
    }
    Err(TableError::Missing {
        line,
        missing: missing.iter().map(|spec| spec.name()).collect(),
        header: header.iter().take(20).map(|h| clip(h)).collect(),
        hint: missing_hint(data, schema, &missing, header, line),
    })
}

/// Advice on missing columns: header names that differ from a missing column's names only in
/// case, and a `#` comment line before the header that names the required columns.
fn missing_hint(
    data: &[u8],
    schema: &Schema,
    missing: &[&Spec],
    header: &[String],
    line: u64,
) -> String {
    let case_hits: Vec<String> = missing
        .iter()
        .filter_map(|spec| {
            spec.names.iter().find_map(|m| {
                header
                    .iter()
                    .find(|h| h.eq_ignore_ascii_case(m))
                    .map(|h| format!("`{h}` is not `{m}`"))
            })
        })
        .collect();
    let mut hint = if case_hits.is_empty() {
        String::new()
    } else {
        format!("; names are case-sensitive ({})", case_hits.join(", "))
    };
    if let Some(comment) = commented_header(data, schema, line) {
        hint.push_str(&format!(
            "; the comment on line {comment} looks like the header: remove its `#` \
             (numpy.savetxt writes its header as a comment unless given comments='')"
        ));
    }
    hint
}

/// Field `i` of `record`, trimmed of white space (trimming here, not in the csv reader, saves
/// the reader's copy of every record).
fn field(record: &impl Cells, i: usize) -> Option<&str> {
    record.get(i).map(trim)
}

/// `text` without leading and trailing whitespace ([`str::trim`]), checked first at its two
/// end bytes: a cell that starts and ends with a printable ASCII character (nearly every
/// cell) is returned as it is.
fn trim(text: &str) -> &str {
    let printable = |b: Option<&u8>| b.is_some_and(|&b| b.is_ascii_graphic());
    let bytes = text.as_bytes();
    if printable(bytes.first()) && printable(bytes.last()) {
        text
    } else {
        text.trim()
    }
}

/// The fields of `record`, each trimmed as [`field`] does.
fn fields(record: &impl Cells) -> impl Iterator<Item = &str> {
    record.iter().map(trim)
}

/// Read one data row's schema cells into `columns`, in schema order.
fn read_row(
    schema: &Schema,
    record: &impl Cells,
    line: u64,
    header: &[String],
    columns: &mut [Option<Column>],
) -> Result<(), TableError> {
    for (spec, col) in schema.columns.iter().zip(columns.iter_mut()) {
        let Some(col) = col else { continue };
        let cell = field(record, col.index).ok_or(ValueProblem::Missing);
        let value = cell
            .and_then(|text| {
                let v = cell_value(text, spec.required)?;
                let name = header.get(col.index).map_or(spec.name(), String::as_str);
                plausible(v, text, name, spec.max_abs, spec.unit)
            })
            .map_err(|problem| TableError::Cell {
                line,
                column: col.index + 1,
                name: header.get(col.index).cloned().unwrap_or_default(),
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
    Ok(())
}

/// The time (schema column 0) of row `row` must be greater than that of the row before.
fn check_time(columns: &[Option<Column>], row: usize, line: u64) -> Result<(), TableError> {
    let Some(Some(time)) = columns.first() else {
        return Ok(());
    };
    match (
        row.checked_sub(1).and_then(|r| time.values.get(r)),
        time.values.get(row),
    ) {
        (Some(&previous), Some(&t)) if t <= previous => {
            Err(TableError::NotIncreasing { line, t, previous })
        }
        _ => Ok(()),
    }
}

/// Cell value: a finite number, or not measured (`None`: empty or nan, where not `required`).
pub(crate) fn cell_value(text: &str, required: bool) -> Result<Option<f64>, ValueProblem> {
    if text.is_empty() {
        return if required {
            Err(ValueProblem::Empty)
        } else {
            Ok(None)
        };
    }
    match parse_f64(text) {
        Ok(x) if x.is_finite() => Ok(Some(x)),
        Ok(x) if x.is_nan() && !required => Ok(None),
        Ok(_) => Err(ValueProblem::NotFinite(clip(text))),
        Err(_) => Err(ValueProblem::NotANumber(clip(text))),
    }
}

/// `text` as a float, with the syntax and the correctly rounded value of
/// [`str::parse::<f64>`]: by `fast_float2` (about 1.6 times as fast on logged cells), and by
/// the standard library where that refuses the text, so every text the standard library reads
/// is read. The tests check that both give the same bits and refuse the same texts.
fn parse_f64(text: &str) -> Result<f64, std::num::ParseFloatError> {
    fast_float2::parse::<f64, _>(text).or_else(|_| text.parse::<f64>())
}

/// Longest cell text quoted in full in a message, characters.
const CLIP_CHARS: usize = 80;

/// A cell's text for a message: in full if short, else its start and its length (a stray
/// `"` makes the rest of a file one field, which must not become a megabyte message).
pub(crate) fn clip(text: &str) -> String {
    let n = text.chars().count();
    if n <= CLIP_CHARS {
        return text.to_string();
    }
    let head: String = text.chars().take(40).collect();
    let head = head.replace(['\n', '\r'], " ");
    let hint = if text.contains('\n') {
        "; it spans several lines: an unbalanced `\"` quote?"
    } else {
        ""
    };
    format!("{head}... ({n} characters{hint})")
}

/// A finite cell value of `spec`'s column checked for plausibility: a subnormal number (a
/// corrupt or misread cell: no sensor resolves 1e-308) or a magnitude beyond
/// [`Spec::max_abs`] is an error.
/// `name` is the column's header name; `max_abs` and `unit` its limit (see [`Spec`]).
pub(crate) fn plausible(
    value: Option<f64>,
    text: &str,
    name: &str,
    max_abs: f64,
    unit: &'static str,
) -> Result<Option<f64>, ValueProblem> {
    match value {
        Some(v) if v.is_subnormal() => Err(ValueProblem::Subnormal(clip(text))),
        Some(v) if v.abs() > max_abs => Err(ValueProblem::Implausible(Box::new(
            crate::input::Implausible {
                text: clip(text),
                column: name.into(),
                limit: max_abs,
                unit,
            },
        ))),
        _ => Ok(value),
    }
}

/// Count bare empty lines and `#` comment lines (the lines the csv reader skips by itself).
/// `newlines` are the offsets of every newline in `data`, ascending.
fn count_skipped_lines(data: &[u8], newlines: &[usize]) -> (usize, usize) {
    let (mut comments, mut blanks) = (0, 0);
    let mut start = 0;
    // Each line's start and end (exclusive of its newline); the piece after a final newline
    // is not a line.
    for end in newlines.iter().copied().chain(std::iter::once(data.len())) {
        let line = &data[start.min(end)..end];
        let last = end == data.len();
        start = end + 1;
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        if line.first() == Some(&b'#') {
            comments += 1;
        } else if line.is_empty() && !last {
            blanks += 1;
        }
    }
    (comments, blanks)
}

/// The last `#` comment line before line `before` that, without its `#`, names every
/// required column of `schema` (by one of its names): a header written as a comment.
fn commented_header(data: &[u8], schema: &Schema, before: u64) -> Option<u64> {
    let text = String::from_utf8_lossy(data);
    let mut found = None;
    for (i, line) in text.lines().enumerate() {
        let number = i as u64 + 1;
        if number >= before {
            break;
        }
        if let Some(rest) = line.strip_prefix('#') {
            let names: Vec<&str> = rest.split(',').map(str::trim).collect();
            let names_all = schema
                .columns
                .iter()
                .filter(|spec| spec.required)
                .all(|spec| spec.names.iter().any(|n| names.contains(n)));
            if names_all {
                found = Some(number);
            }
        }
    }
    found
}

/// Turn a csv crate error into a [`TableError`], with the line and column if known. `header`
/// is `None` while the header itself is being read.
fn csv_error(
    err: &csv::Error,
    lines: &mut LineCounter<'_>,
    header: Option<&[String]>,
) -> TableError {
    let csv::ErrorKind::Utf8 { pos, err: utf8 } = err.kind() else {
        return TableError::File(clip(&format!("malformed CSV: {err}")));
    };
    let line = pos.as_ref().map_or(lines.line, |p| lines.line_at(p.byte()));
    let field = utf8.field();
    match header {
        Some(header) => TableError::Cell {
            line,
            column: field + 1,
            name: header.get(field).cloned().unwrap_or_default(),
            problem: ValueProblem::NotUtf8,
        },
        None => TableError::File(format!(
            "header (line {line}), column {}: not valid UTF-8",
            field + 1
        )),
    }
}

/// Maps csv record positions to 1-based physical lines. The csv crate's own line and byte
/// positions point to the end of the previous record, before any comment or blank lines, so
/// the lines are recounted from the bytes: the file's newlines are found once (one vectorised
/// pass), and each record's line is the count of those before its first byte.
struct LineCounter<'a> {
    data: &'a [u8],
    /// Byte offsets of every newline in `data`, ascending.
    newlines: Vec<usize>,
    /// How many of `newlines` lie before `pos`.
    passed: usize,
    pos: usize,
    line: u64,
}

impl<'a> LineCounter<'a> {
    fn new(data: &'a [u8]) -> Self {
        LineCounter {
            data,
            newlines: memchr::memchr_iter(b'\n', data).collect(),
            passed: 0,
            pos: 0,
            line: 1,
        }
    }

    /// Line of the record whose scan started at byte `start` (after the previous record):
    /// skip line terminators and `#` comment lines, then count newlines. `start` must not
    /// decrease between calls.
    fn line_at(&mut self, start: u64) -> u64 {
        let len = self.data.len();
        let mut i = usize::try_from(start)
            .map_or(len, |s| s.min(len))
            .max(self.pos);
        loop {
            match self.data.get(i) {
                Some(b'\n' | b'\r') => i += 1,
                Some(b'#') => {
                    i = self.data[i..]
                        .iter()
                        .position(|&b| b == b'\n')
                        .map_or(len, |p| i + p + 1);
                }
                _ => break,
            }
        }
        let before = self.passed;
        while self.newlines.get(self.passed).is_some_and(|&n| n < i) {
            self.passed += 1;
        }
        let newlines = self.passed - before;
        self.line += newlines as u64;
        self.pos = i;
        self.line
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The cell parser against the standard library's: the same bits, or both refusing.
    fn same_as_std(text: &str) -> Result<(), TestCaseError> {
        match (parse_f64(text), text.parse::<f64>()) {
            (Ok(a), Ok(b)) => prop_assert_eq!(a.to_bits(), b.to_bits(), "{:?}", text),
            (Err(_), Err(_)) => {}
            (a, b) => prop_assert!(false, "{text:?}: {a:?} against {b:?}"),
        }
        Ok(())
    }

    #[test]
    fn cells_parse_as_the_standard_library_parses_them() {
        for text in [
            "0",
            "-0",
            "+1",
            "1.",
            ".5",
            "-.5e-3",
            "1e",
            "1e+",
            "e5",
            ".",
            "+",
            "-",
            "",
            " 1",
            "1 ",
            "inf",
            "-INF",
            "Infinity",
            "infinit",
            "nan",
            "NaN",
            "-nan",
            "+nan",
            "nan1",
            "0x10",
            "1_000",
            "1,5",
            "1e400",
            "-1e400",
            "1e-400",
            "4.9e-324",
            "2.2250738585072011e-308",
            "0.0003213097109392972",
            "9007199254740993",
            "179769313486231580793728971405301e276",
            "1.00000000000000011102230246251565404236316680908203125",
            "00000000000000000000000000001.5",
            "1e0000000000000000000000001",
            "١",
        ] {
            same_as_std(text).unwrap();
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        /// Texts made of a number's characters, and any printed float.
        #[test]
        fn any_text_parses_as_the_standard_library_parses_it(
            text in "[-+0-9.eEinfatyINFATY_ ]{0,30}",
            x in any::<f64>(),
            digits in 0usize..25,
        ) {
            same_as_std(&text)?;
            same_as_std(&x.to_string())?;
            same_as_std(&format!("{x:e}"))?;
            same_as_std(&format!("{x:.digits$e}"))?;
        }
    }

    const LOOSE: Schema = Schema {
        columns: &[Spec::required(&["t"]), Spec::optional(&["y", "why"])],
        reject_extra_fields: false,
        parse_others: false,
    };

    #[test]
    fn a_loose_schema_ignores_extra_fields_and_keeps_no_other_values() {
        let table = read(b" , \nt,w\n0,1,extra\n1\n", &LOOSE).unwrap();
        assert_eq!(table.header_line, 2);
        assert_eq!(table.rows, 2);
        assert_eq!(table.padded_rows, 1);
        assert_eq!(table.blanks, 1);
        assert_eq!(
            table.columns[0].as_ref().map(|c| c.values.clone()),
            Some(vec![0.0, 1.0])
        );
        assert_eq!(table.columns[1], None);
        assert_eq!(table.others[0].values, Ok(Vec::new()));
        assert!(table.others[0].nonempty);
    }

    #[test]
    fn aliases_of_one_column_and_their_missing_values() {
        let table = read(b"why,t\n,0\n2,1\n", &LOOSE).unwrap();
        let y = table.columns[1].clone().unwrap();
        assert_eq!((y.name, y.missing, y.first_missing), ("why", 1, 2));
        assert!(y.values[0].is_nan());
        assert_eq!(
            read(b"y,t,why\n", &LOOSE),
            Err(TableError::Aliases {
                line: 1,
                names: &["y", "why"],
                first: (1, "y"),
                second: (3, "why"),
            })
        );
    }
}
