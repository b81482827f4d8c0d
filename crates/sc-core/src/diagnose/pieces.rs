//! The data of a diagnosis: each trace split in time into an estimation head and a held-out
//! tail (or whole validation traces), each part with its derivatives completed, and the
//! current-lag filter that the equation error needs for `current_lag`.

use crate::encoder::Lattice;
use crate::identify::job::{prepare, Intersample};
use crate::trace::Trace;

use super::DiagnoseError;

/// One stretch of measured data, derivatives completed (edges trimmed).
#[derive(Debug, Clone)]
pub struct Piece {
    /// Name for messages and plots.
    pub name: String,
    /// The samples, with omega and alpha (measured or estimated).
    pub trace: Trace,
    /// True when omega was measured (not estimated).
    pub omega_measured: bool,
    /// How its current behaves between samples: held (a drive that logs its own set-point,
    /// `sc simulate --hold`) or linear (a sampled continuous current). Every simulation of the
    /// piece reads it so.
    pub reading: Intersample,
    /// The raw samples (t s, iq A) of the experiment before this piece's first sample, from
    /// the start of the recording: the current-lag filter runs over them from tau(0) = 0.
    pub lead_t: Vec<f64>,
    /// ... and their iq, A.
    pub lead_iq: Vec<f64>,
    /// How the derivatives were estimated.
    pub notes: Vec<String>,
    /// The stretch as measured (before derivative estimation and trimming).
    pub raw: Trace,
}

impl Piece {
    /// A simulated trace with every channel exact, from the start of its record.
    pub fn exact(name: &str, trace: Trace) -> Piece {
        Piece {
            name: name.into(),
            raw: trace.clone(),
            trace,
            omega_measured: true,
            reading: Intersample::Zoh,
            lead_t: Vec::new(),
            lead_iq: Vec::new(),
            notes: Vec::new(),
        }
    }
}

/// Complete the derivatives of `part` (a stretch of `whole` starting at raw index `start`,
/// its counts centred with the whole recording's `counts`, [`centred`]).
fn piece(
    name: String,
    whole: &Trace,
    start: usize,
    part: Trace,
    counts: Option<Lattice>,
) -> Result<Piece, DiagnoseError> {
    let omega_measured = part.omega.is_some();
    let raw = part.clone();
    let (trace, mut notes) =
        prepare(part).map_err(|e| DiagnoseError::Data(format!("{name}: {e}")))?;
    if let Some(lat) = counts {
        notes.push(lat.note());
    }
    let first = trace.t.first().copied().unwrap_or(f64::INFINITY);
    let lead = whole.t[..]
        .iter()
        .take_while(|t| **t < first)
        .count()
        .max(start);
    Ok(Piece {
        name,
        omega_measured,
        reading: Intersample::Zoh,
        lead_t: whole.t[..lead].to_vec(),
        lead_iq: whole.iq[..lead].to_vec(),
        trace,
        notes,
        raw,
    })
}

/// What [`split`] appends to a trace's name for its held-out tail.
pub const HELD_SUFFIX: &str = " (held out)";

/// True when `a` and `b` are parts of one recording: the same piece, or the estimation head
/// and the held-out tail [`split`] made of one trace.
pub fn same_record(a: &Piece, b: &Piece) -> bool {
    let base = |p: &Piece| {
        p.name
            .strip_suffix(HELD_SUFFIX)
            .unwrap_or(&p.name)
            .to_string()
    };
    base(a) == base(b)
}

/// `tr` with its angle read as the middle of each encoder count where it lies on a lattice
/// ([`crate::encoder::centre_counts`]), and the lattice. The lattice is found on the whole
/// recording, so that its estimation head and held-out tail are centred alike: a tail too
/// short to show its lattice would otherwise keep the half-count offset, and the two parts
/// joined would lie on a lattice twice as fine.
fn centred(tr: &Trace) -> (Trace, Option<Lattice>) {
    let mut tr = tr.clone();
    let lat = crate::encoder::centre_counts(&mut tr.theta);
    (tr, lat)
}

/// Minimum samples of a piece after the derivative edges are trimmed.
pub const MIN_PIECE_SAMPLES: usize = 20;

/// Split every trace at `1 - holdout` of its duration: the head for estimation, the tail
/// held out. Returns (estimation, held out), each piece's current read as held (set
/// [`Piece::reading`] for another reading).
pub fn split(
    traces: &[(String, Trace)],
    holdout: f64,
) -> Result<(Vec<Piece>, Vec<Piece>), DiagnoseError> {
    if !(holdout > 0.0 && holdout < 1.0) {
        return Err(DiagnoseError::Option(format!(
            "--holdout must be a fraction strictly between 0 and 1 (got {holdout})"
        )));
    }
    let mut est = Vec::new();
    let mut held = Vec::new();
    for (name, tr) in traces {
        let n = tr.len();
        let t_split = tr.t[0] + (1.0 - holdout) * (tr.t[n - 1] - tr.t[0]);
        let k = tr.t.iter().take_while(|t| **t < t_split).count();
        if k < MIN_PIECE_SAMPLES || n - k < MIN_PIECE_SAMPLES {
            return Err(DiagnoseError::Data(format!(
                "{name}: {n} samples are too few to hold out {:.0} % (each part needs at least \
                 {MIN_PIECE_SAMPLES} samples)",
                holdout * 100.0
            )));
        }
        let (c, lat) = centred(tr);
        est.push(piece(name.clone(), tr, 0, c.slice(0..k), lat)?);
        held.push(piece(
            format!("{name}{HELD_SUFFIX}"),
            tr,
            k,
            c.slice(k..n),
            lat,
        )?);
    }
    check(&est)?;
    check(&held)?;
    Ok((est, held))
}

/// Whole traces as pieces (estimation traces with `--validate`, or the validation traces).
pub fn whole(traces: &[(String, Trace)]) -> Result<Vec<Piece>, DiagnoseError> {
    let pieces = traces
        .iter()
        .map(|(name, tr)| {
            let (c, lat) = centred(tr);
            piece(name.clone(), tr, 0, c, lat)
        })
        .collect::<Result<Vec<_>, _>>()?;
    check(&pieces)?;
    Ok(pieces)
}

fn check(pieces: &[Piece]) -> Result<(), DiagnoseError> {
    for p in pieces {
        if p.trace.len() < MIN_PIECE_SAMPLES {
            return Err(DiagnoseError::Data(format!(
                "{}: only {} samples remain after the derivative edges are trimmed (need {MIN_PIECE_SAMPLES})",
                p.name,
                p.trace.len()
            )));
        }
    }
    Ok(())
}

/// The delivered torque per unit of commanded torque under `current_lag` with time constant
/// `t_c` s: the exact solution of `tau_dot = (u - tau) / t_c` for the piecewise-constant
/// (right-continuous) command `u = iq` from `tau = 0` at the start of the recording, sampled
/// at the piece's samples. Multiply by Kt (1 + eps) for N m.
pub fn lag_filter(piece: &Piece, t_c: f64) -> Vec<f64> {
    let mut tau = 0.0;
    let mut prev: Option<(f64, f64)> = None; // (t, iq) of the previous sample
    let mut step = |t: f64, iq: f64, tau: &mut f64| {
        if let Some((t0, u)) = prev {
            let decay = (-(t - t0) / t_c).exp();
            *tau = u + (*tau - u) * decay;
        }
        prev = Some((t, iq));
    };
    for (t, iq) in piece.lead_t.iter().zip(&piece.lead_iq) {
        step(*t, *iq, &mut tau);
    }
    let tr = &piece.trace;
    let mut out = Vec::with_capacity(tr.len());
    for (t, iq) in tr.t.iter().zip(&tr.iq) {
        step(*t, *iq, &mut tau);
        out.push(tau);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trace(n: usize, dt: f64, iq: impl Fn(f64) -> f64) -> Trace {
        let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        Trace {
            theta: t.iter().map(|t| 3.0 * t * t).collect(),
            omega: Some(t.iter().map(|t| 6.0 * t).collect()),
            alpha: Some(vec![6.0; n]),
            iq: t.iter().map(|t| iq(*t)).collect(),
            t,
            x_b: None,
            v_b: None,
        }
    }

    /// The lag filter of a step is 1 - exp(-t / t_c) at the sample times, also across the
    /// split between estimation and held-out data.
    #[test]
    fn lag_filter_of_a_step_is_the_exponential() {
        let tr = trace(1000, 1e-3, |_| 1.0);
        let (est, held) = split(&[("s".into(), tr)], 0.3).unwrap();
        for p in est.iter().chain(&held) {
            let f = lag_filter(p, 0.05);
            for (t, v) in p.trace.t.iter().zip(&f) {
                assert!((v - (1.0 - (-t / 0.05).exp())).abs() < 1e-12, "{t}: {v}");
            }
        }
        assert!(held[0].trace.t[0] >= 0.699 - 1e-12);
        assert_eq!(held[0].lead_t.len(), 700);
    }

    #[test]
    fn split_rejects_bad_fractions_and_short_traces() {
        let tr = trace(1000, 1e-3, |_| 1.0);
        assert!(split(&[("a".into(), tr.clone())], 1.0).is_err());
        assert!(split(&[("a".into(), tr.clone())], 0.0).is_err());
        let short = trace(30, 1e-3, |_| 1.0);
        let e = split(&[("short.csv".into(), short)], 0.3).unwrap_err();
        assert!(e.to_string().contains("short.csv"), "{e}");
    }

    /// A tail at rest shows no lattice of its own; it is centred with the lattice its whole
    /// recording lies on, by the same half count as the head.
    #[test]
    fn head_and_tail_are_centred_alike() {
        let q = std::f64::consts::TAU / 1024.0;
        let mut tr = trace(1000, 1e-3, |_| 1.0);
        tr.omega = None;
        tr.alpha = None;
        for (k, th) in tr.theta.iter_mut().enumerate() {
            let t = k as f64 * 1e-3;
            let exact = 3.0 * t.min(0.6) * t.min(0.6);
            *th = (exact / q).floor() * q;
        }
        let still = tr.theta[999];
        let (est, held) = split(&[("q".into(), tr)], 0.3).unwrap();
        assert!(held[0]
            .raw
            .theta
            .iter()
            .all(|t| (t - still - 0.5 * q).abs() < 1e-12));
        let head = &est[0].raw.theta;
        assert!(head.iter().all(|t| ((t / q).fract() - 0.5).abs() < 1e-6));
    }

    /// The backward sum the output-error windows start from is the forward filter's value at
    /// every sample of a held-out tail, from the record's commands before it.
    #[test]
    fn lagged_command_is_the_lag_filter() {
        let tr = trace(400, 0.02, |t| (2.0 * t).sin() + 0.3 * (7.0 * t).cos());
        let (_, held) = split(&[("s".into(), tr)], 0.4).unwrap();
        let p = &held[0];
        let f = lag_filter(p, 0.045);
        let all_t = [&p.lead_t[..], &p.trace.t[..]].concat();
        let all_iq = [&p.lead_iq[..], &p.trace.iq[..]].concat();
        for (k, t) in p.trace.t.iter().enumerate() {
            let b = crate::identify::refine::lagged_command(&all_t, &all_iq, *t, 0.045);
            assert!((b - f[k]).abs() < 1e-12, "{t}: {b} vs {}", f[k]);
        }
    }
}
