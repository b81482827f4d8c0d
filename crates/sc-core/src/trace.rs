//! The encoder trace: sampled crank angle, speed, acceleration, current and slider motion, and
//! its CSV format (EFFECTS.md, "Encoder trace CSV").
//!
//! Columns, SI units, header row first: `t` (s), `theta` (rad, unwrapped), `omega` (rad/s),
//! `alpha` (rad/s^2), `iq` (A, right-continuous), `x_b` (m), `v_b` (m/s). `t`, `theta` and `iq`
//! are required; the others are optional (absent columns are omitted when writing).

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
        let cols = self.columns();
        let mut wr = csv::Writer::from_writer(w);
        wr.write_record(cols.iter().map(|(name, _)| *name))?;
        let mut row: Vec<String> = Vec::with_capacity(cols.len());
        for i in 0..self.len() {
            row.clear();
            row.extend(cols.iter().map(|(_, v)| format!("{}", v[i])));
            wr.write_record(&row)?;
        }
        wr.flush()?;
        Ok(())
    }
}
