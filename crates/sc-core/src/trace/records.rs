//! The records of a CSV file, for [`super::table`]: from the csv crate's reader, or, for a
//! file whose records are simply its lines split at commas, from those lines directly.
//!
//! With the table's settings (no header row, `#` comments, rows of any length) the csv crate
//! reads a file that is valid UTF-8 and has no `"` and no `\r` outside a `\r\n` pair as one
//! record a line: its fields split at every comma, with empty lines and lines that start with
//! `#` skipped. Such a file (nearly every logged record) is split here in one pass over its
//! lines, without the crate's general state machine and its copy of every record: the paper
//! trace's 2,001 rows take 1.4 M instructions instead of 3.7 M. Any other file goes to the
//! crate. The tests below read files both ways (fixed cases and a proptest) and require the
//! same table or error.

/// A record's cells, untrimmed.
pub(super) trait Cells {
    /// How many cells the record has.
    fn len(&self) -> usize;
    /// Cell `i`, if the record has it.
    fn get(&self, i: usize) -> Option<&str>;
    /// The cells in order.
    fn iter(&self) -> impl Iterator<Item = &str>;
}

impl Cells for csv::StringRecord {
    fn len(&self) -> usize {
        csv::StringRecord::len(self)
    }
    fn get(&self, i: usize) -> Option<&str> {
        csv::StringRecord::get(self, i)
    }
    fn iter(&self) -> impl Iterator<Item = &str> {
        csv::StringRecord::iter(self)
    }
}

/// A line's cells, borrowed from the file's text.
pub(super) struct Line<'a> {
    cells: Vec<&'a str>,
}

impl Cells for Line<'_> {
    fn len(&self) -> usize {
        self.cells.len()
    }
    fn get(&self, i: usize) -> Option<&str> {
        self.cells.get(i).copied()
    }
    fn iter(&self) -> impl Iterator<Item = &str> {
        self.cells.iter().copied()
    }
}

/// Where the table's records come from.
pub(super) trait Source {
    /// One record.
    type Row: Cells;
    /// The next record, with the byte at which the scan for it started (for the table's line
    /// counter: after the previous record, before any blank or comment lines), or None at the
    /// end of the file.
    fn next(&mut self) -> Result<Option<(u64, &Self::Row)>, csv::Error>;
}

/// The csv crate's reader.
pub(super) struct CsvRecords<'a> {
    reader: csv::Reader<&'a [u8]>,
    record: csv::StringRecord,
}

impl<'a> CsvRecords<'a> {
    pub(super) fn new(data: &'a [u8]) -> Self {
        CsvRecords {
            reader: csv::ReaderBuilder::new()
                .has_headers(false)
                .flexible(true)
                .comment(Some(b'#'))
                .from_reader(data),
            record: csv::StringRecord::new(),
        }
    }
}

impl Source for CsvRecords<'_> {
    type Row = csv::StringRecord;
    fn next(&mut self) -> Result<Option<(u64, &csv::StringRecord)>, csv::Error> {
        let start = self.reader.position().byte();
        if !self.reader.read_record(&mut self.record)? {
            return Ok(None);
        }
        let start = self.record.position().map_or(start, |p| p.byte());
        Ok(Some((start, &self.record)))
    }
}

/// A plain file's lines split at commas.
pub(super) struct Lines<'a> {
    text: &'a str,
    /// Byte offset of the next line.
    at: usize,
    /// Every comma and newline of `text` from `at` on, in order (one vectorised scan).
    breaks: memchr::Memchr2<'a>,
    line: Line<'a>,
}

impl<'a> Lines<'a> {
    /// The lines of `data` when the csv crate would read them as plain lines (module
    /// documentation), else None.
    pub(super) fn new(data: &'a [u8]) -> Option<Self> {
        let plain = memchr::memchr(b'"', data).is_none()
            && memchr::memchr_iter(b'\r', data).all(|i| data.get(i + 1) == Some(&b'\n'));
        let text = std::str::from_utf8(data).ok().filter(|_| plain)?;
        Some(Lines {
            text,
            at: 0,
            breaks: memchr::memchr2_iter(b',', b'\n', data),
            line: Line { cells: Vec::new() },
        })
    }
}

impl<'a> Source for Lines<'a> {
    type Row = Line<'a>;
    fn next(&mut self) -> Result<Option<(u64, &Line<'a>)>, csv::Error> {
        let text: &'a str = self.text;
        let bytes = text.as_bytes();
        while self.at < text.len() {
            let start = self.at;
            let cells = &mut self.line.cells;
            cells.clear();
            let mut from = start;
            let end = loop {
                match self.breaks.next() {
                    Some(i) if bytes[i] == b',' => {
                        cells.push(&text[from..i]);
                        from = i + 1;
                    }
                    Some(i) => break i,
                    None => break text.len(),
                }
            };
            self.at = end + 1;
            let last = &text[from..end];
            let last = last.strip_suffix('\r').unwrap_or(last);
            let line = &bytes[start..end];
            if matches!(line, [] | [b'\r'] | [b'#', ..]) {
                // The csv crate reads a comment on the last line, when no newline ends it, as
                // one empty record; so does this reader (the table counts it as blank).
                if line.first() == Some(&b'#') && end == text.len() {
                    cells.clear();
                    cells.push("");
                    return Ok(Some((start as u64, &self.line)));
                }
                continue;
            }
            cells.push(last);
            return Ok(Some((start as u64, &self.line)));
        }
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::super::table::{read_with, Schema, Spec};
    use super::*;
    use proptest::prelude::*;

    const STRICT: Schema = Schema {
        columns: &[
            Spec::required(&["t"]),
            Spec::optional(&["y", "why"]).at_most(10.0, "V"),
        ],
        reject_extra_fields: true,
        parse_others: true,
    };
    const LOOSE: Schema = Schema {
        columns: &[Spec::required(&["t"]), Spec::optional(&["y"])],
        reject_extra_fields: false,
        parse_others: false,
    };

    /// The table (or error) of `data` read by lines where it can be and by the csv crate
    /// always, for both schemas; `{:?}` because NaN cells are not equal to themselves.
    fn both(data: &[u8]) -> [(String, String); 2] {
        [STRICT, LOOSE].map(|schema| {
            (
                format!("{:?}", read_with(data, &schema, true)),
                format!("{:?}", read_with(data, &schema, false)),
            )
        })
    }

    #[test]
    fn plain_files_read_by_lines_as_the_csv_crate_reads_them() {
        let files: [&[u8]; 19] = [
            b"t,y\n0,1\n1,2\n",
            b"t,y\r\n0,1\r\n1,2\r\n",
            b"t,y\n0,1\n1,2",
            b"# rig 2\n\n t , y ,\n0, 1 ,\n\n# mid\n1,2,\n   \n,,\n2\n",
            b"\xef\xbb\xbft,y\n0,1\n",
            b"t,y,z\n0,1,a\n1,2,3\n",
            b"t,y\n0,1,5\n",
            b"t,y\n1,2\n0,3\n",
            b"t,y\n0,11\n",
            b"t,y\n0,x\n",
            b"t\n",
            b"",
            b"# only\n\n",
            b"y\n0\n",
            b"t,y\n0,1\n#x\n\r\n1,nan\n",
            b"t,why\n0,\n1,1\n",
            b"t\n#",
            b"t\n0\n# last, no newline",
            b"#",
        ];
        for f in files {
            assert!(Lines::new(f.strip_prefix(b"\xef\xbb\xbf").unwrap_or(f)).is_some());
            for (lines, csv) in both(f) {
                assert_eq!(lines, csv, "{:?}", String::from_utf8_lossy(f));
            }
        }
    }

    #[test]
    fn files_with_quotes_lone_returns_or_bad_utf8_go_to_the_csv_crate() {
        for f in [&b"t,y\n\"0\",1\n"[..], b"t,y\r0,1\r", b"t,y\n0,\xff\n"] {
            assert!(Lines::new(f).is_none());
        }
        // And are read as before: the quoted cell is a number, the lone returns end records.
        assert_eq!(
            both(b"t,y\n\"0\",1\n1,2\n")[0].0,
            both(b"t,y\n0,1\n1,2\n")[0].0
        );
        let (table, _) = &both(b"t,y\r0,1\r1,2\r")[1];
        assert!(table.contains("rows: 2"), "{table}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(600))]

        /// Any plain file made of these cells and separators: the same table or error both
        /// ways.
        #[test]
        fn any_file_reads_the_same_both_ways(
            pieces in prop::collection::vec(
                prop::sample::select(vec![
                    "t", "y", "why", "z", "0", "1", "2.5", "-3", "1e3", "nan", "11", "x", " ",
                    "", " 7 ", "#", "# c", "é", ",", ",", ",", "\n", "\n", "\n", "\r\n", "\t",
                ]),
                0..40,
            )
        ) {
            let data = pieces.concat();
            prop_assert!(Lines::new(data.as_bytes()).is_some());
            for (lines, csv) in both(data.as_bytes()) {
                prop_assert_eq!(lines, csv, "{:?}", data);
            }
        }
    }
}
