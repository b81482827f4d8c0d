//! The mutator: seeded, structure-aware edits of a text input (a CSV record, a JSON params
//! file, an input spec). Each mutant is a seed with one to four edits: byte flips, insertions
//! and deletions, numbers replaced by the values that break numeric code (NaN, inf, 1e308,
//! subnormals, -0), numbers scaled by powers of ten, lines duplicated, dropped or swapped,
//! a column dropped, and splices with another seed.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Tokens that break parsers and numeric code, spliced in place of numbers or anywhere.
pub const DICTIONARY: &[&str] = &[
    "nan",
    "NaN",
    "inf",
    "-inf",
    "+inf",
    "infinity",
    "1e308",
    "-1e308",
    "1.8e308",
    "1e-320",
    "4.9e-324",
    "-0",
    "0",
    "0.0",
    "1e200",
    "-1e200",
    "1e-18",
    "1e-9",
    "1e9",
    "1e18",
    "9007199254740993",
    "-1",
    "2",
    "0.5",
    "1e",
    "e5",
    "--1",
    "0x10",
    "1,5",
    "",
    " ",
    "\"",
    "\"\"",
    ",",
    ",,",
    "\n",
    "\r\n",
    "\t",
    ";",
    ":",
    "=",
    "#",
    "\u{feff}",
    "\u{00e9}",
    "\\",
    "null",
    "true",
    "[]",
    "{}",
    "[1,2]",
    "{\"a\":1}",
    "\"x\"",
    "1e1000",
    "-1e-1000",
];

/// How freely a mutant may differ from its seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Any edit, bytes included: for the parsers.
    Text,
    /// Edits of values and rows that keep most records readable: for the numeric targets,
    /// whose inputs must get past the reader to reach the arithmetic.
    Values,
}

/// A seeded mutator.
pub struct Mutator {
    rng: ChaCha8Rng,
    mode: Mode,
}

/// The byte ranges of the number-like tokens of `d` (digits, sign, point, exponent).
fn numbers(d: &[u8]) -> Vec<(usize, usize)> {
    let numeric = |b: u8| b.is_ascii_digit() || matches!(b, b'.' | b'e' | b'E' | b'-' | b'+');
    let mut out = Vec::new();
    let mut i = 0;
    while i < d.len() {
        if numeric(d[i]) {
            let start = i;
            while i < d.len() && numeric(d[i]) {
                i += 1;
            }
            if d[start..i].iter().any(u8::is_ascii_digit) {
                out.push((start, i));
            }
        } else {
            i += 1;
        }
    }
    out
}

/// The byte ranges of the lines of `d`, each with its line end.
fn lines(d: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, &b) in d.iter().enumerate() {
        if b == b'\n' {
            out.push((start, i + 1));
            start = i + 1;
        }
    }
    if start < d.len() {
        out.push((start, d.len()));
    }
    out
}

impl Mutator {
    /// A mutator with `seed`, editing in `mode`.
    pub fn new(seed: u64, mode: Mode) -> Self {
        Mutator {
            rng: ChaCha8Rng::seed_from_u64(seed),
            mode,
        }
    }

    /// A random index below `n` (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        self.rng.random_range(0..n.max(1))
    }

    /// A uniform draw in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.rng.random_range(0.0..1.0)
    }

    /// A mutant of `seed`; `others` are the seeds a splice may take from.
    pub fn mutate(&mut self, seed: &[u8], others: &[Vec<u8>]) -> Vec<u8> {
        let mut d = seed.to_vec();
        let edits = 1 + self.below(4);
        for _ in 0..edits {
            self.edit(&mut d, others);
        }
        d
    }

    fn edit(&mut self, d: &mut Vec<u8>, others: &[Vec<u8>]) {
        let kind = match self.mode {
            Mode::Text => self.below(14),
            // Mostly cell edits, rarely a row edit (which breaks t more often than not).
            Mode::Values => [0, 0, 0, 1, 1, 1, 6, 6, 6, 5, 2, 3, 4][self.below(13)],
        };
        match kind {
            0 => self.replace_number(d),
            1 => self.scale_number(d),
            2 => self.duplicate_line(d),
            3 => self.drop_line(d),
            4 => self.swap_lines(d),
            5 => self.drop_column(d),
            6 => self.perturb_column(d),
            7 => self.flip_bit(d),
            8 => self.set_byte(d),
            9 => self.delete_range(d),
            10 => self.insert_token(d),
            11 => self.splice(d, others),
            12 => {
                let keep = self.below(d.len() + 1);
                d.truncate(keep);
            }
            _ => self.insert_token_at_line_start(d),
        }
    }

    fn token(&mut self) -> &'static str {
        DICTIONARY[self.below(DICTIONARY.len())]
    }

    /// The number tokens an edit may touch: all of them, or in [`Mode::Values`] those not
    /// in a line's first cell (the time column, whose edits the reader refuses).
    fn editable(&self, d: &[u8]) -> Vec<(usize, usize)> {
        let mut spans = numbers(d);
        if self.mode == Mode::Values {
            spans.retain(|&(a, _)| a > 0 && d[a - 1] == b',');
        }
        spans
    }

    fn replace_number(&mut self, d: &mut Vec<u8>) {
        let spans = self.editable(d);
        if spans.is_empty() {
            return self.insert_token(d);
        }
        let (a, b) = spans[self.below(spans.len())];
        // Values mode keeps most replacements numeric and plausible.
        let with = if self.mode == Mode::Values && self.unit() < 0.6 {
            format!("{:e}", self.plausible())
        } else {
            self.token().to_string()
        };
        d.splice(a..b, with.bytes());
    }

    /// A value of ordinary size and sign, for the numeric targets.
    fn plausible(&mut self) -> f64 {
        let sign = if self.unit() < 0.5 { -1.0 } else { 1.0 };
        sign * 10f64.powf(self.rng.random_range(-6.0..4.0))
    }

    fn scale_number(&mut self, d: &mut Vec<u8>) {
        let spans = self.editable(d);
        if spans.is_empty() {
            return;
        }
        let (a, b) = spans[self.below(spans.len())];
        let Ok(x) = std::str::from_utf8(&d[a..b]).unwrap_or("").parse::<f64>() else {
            return;
        };
        let k = self.rng.random_range(-24i32..25);
        let y = match self.below(3) {
            0 => -x,
            1 => x * 10f64.powi(k),
            _ => x + 10f64.powi(k),
        };
        d.splice(a..b, format!("{y:e}").bytes());
    }

    fn duplicate_line(&mut self, d: &mut Vec<u8>) {
        let ls = lines(d);
        if ls.is_empty() {
            return;
        }
        let (a, b) = ls[self.below(ls.len())];
        let line = d[a..b].to_vec();
        let times = 1 + self.below(3);
        for _ in 0..times {
            d.splice(b..b, line.iter().copied());
        }
    }

    fn drop_line(&mut self, d: &mut Vec<u8>) {
        let ls = lines(d);
        if ls.is_empty() {
            return;
        }
        let (a, b) = ls[self.below(ls.len())];
        d.drain(a..b);
    }

    fn swap_lines(&mut self, d: &mut Vec<u8>) {
        let ls = lines(d);
        if ls.len() < 2 {
            return;
        }
        let i = self.below(ls.len() - 1);
        let j = i + 1 + self.below(ls.len() - 1 - i);
        let (a0, a1) = ls[i];
        let (b0, b1) = ls[j];
        let mut out = d[..a0].to_vec();
        out.extend_from_slice(&d[b0..b1]);
        out.extend_from_slice(&d[a1..b0]);
        out.extend_from_slice(&d[a0..a1]);
        out.extend_from_slice(&d[b1..]);
        *d = out;
    }

    /// Drop the `k`-th comma-separated cell of every line.
    fn drop_column(&mut self, d: &mut Vec<u8>) {
        let text = String::from_utf8_lossy(d).into_owned();
        let k = self.below(8).max(usize::from(self.mode == Mode::Values));
        let out: Vec<String> = text
            .split('\n')
            .map(|line| {
                let cells: Vec<&str> = line.split(',').collect();
                if cells.len() > k && cells.len() > 1 {
                    let mut c = cells.clone();
                    c.remove(k);
                    c.join(",")
                } else {
                    line.to_string()
                }
            })
            .collect();
        *d = out.join("\n").into_bytes();
    }

    /// Multiply or offset the `k`-th cell of every data line (a wrong unit, an offset), or
    /// add a glitch to a run of rows.
    fn perturb_column(&mut self, d: &mut Vec<u8>) {
        let text = String::from_utf8_lossy(d).into_owned();
        let k = self.below(6).max(usize::from(self.mode == Mode::Values));
        let factor = 10f64.powi(self.rng.random_range(-9i32..10));
        let offset = if self.unit() < 0.3 {
            self.plausible()
        } else {
            0.0
        };
        let every = 1 + self.below(50);
        let out: Vec<String> = text
            .split('\n')
            .enumerate()
            .map(|(i, line)| {
                let mut cells: Vec<String> = line.split(',').map(str::to_string).collect();
                if i % every == 0 {
                    if let Some(x) = cells.get(k).and_then(|c| c.trim().parse::<f64>().ok()) {
                        cells[k] = format!("{:e}", x * factor + offset);
                    }
                }
                cells.join(",")
            })
            .collect();
        *d = out.join("\n").into_bytes();
    }

    fn flip_bit(&mut self, d: &mut [u8]) {
        if d.is_empty() {
            return;
        }
        let i = self.below(d.len());
        d[i] ^= 1 << self.below(8);
    }

    fn set_byte(&mut self, d: &mut [u8]) {
        if d.is_empty() {
            return;
        }
        let i = self.below(d.len());
        d[i] = self.rng.random_range(0..=255u8);
    }

    fn delete_range(&mut self, d: &mut Vec<u8>) {
        if d.is_empty() {
            return;
        }
        let a = self.below(d.len());
        let b = (a + 1 + self.below(16)).min(d.len());
        d.drain(a..b);
    }

    fn insert_token(&mut self, d: &mut Vec<u8>) {
        let at = self.below(d.len() + 1);
        let t = self.token();
        d.splice(at..at, t.bytes());
    }

    fn insert_token_at_line_start(&mut self, d: &mut Vec<u8>) {
        let ls = lines(d);
        let at = if ls.is_empty() {
            0
        } else {
            ls[self.below(ls.len())].0
        };
        let t = self.token();
        d.splice(at..at, t.bytes());
    }

    fn splice(&mut self, d: &mut Vec<u8>, others: &[Vec<u8>]) {
        if others.is_empty() {
            return;
        }
        let o = &others[self.below(others.len())];
        let a = self.below(d.len() + 1);
        let b = self.below(o.len() + 1);
        d.truncate(a);
        d.extend_from_slice(&o[b..]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_and_lines_are_found() {
        let d = b"t,theta\n0,1e-3\n0.5,-2\n";
        let spans: Vec<&[u8]> = numbers(d).iter().map(|&(a, b)| &d[a..b]).collect();
        assert_eq!(spans, vec![&b"0"[..], b"1e-3", b"0.5", b"-2"]);
        assert_eq!(lines(d), vec![(0, 8), (8, 15), (15, 22)]);
    }

    #[test]
    fn mutants_are_reproducible_and_differ_from_the_seed() {
        let seed = b"t,theta,iq\n0,0,0.4\n0.001,0.01,0.4\n".to_vec();
        let run = |s| {
            let mut m = Mutator::new(s, Mode::Text);
            (0..50).map(|_| m.mutate(&seed, &[])).collect::<Vec<_>>()
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
        assert!(run(7).iter().filter(|m| **m != seed).count() > 40);
    }
}
