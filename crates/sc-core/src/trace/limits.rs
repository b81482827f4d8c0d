//! Plausibility limits of measured records: the largest magnitude a cell of each column may
//! have, and the range of time steps and spans a mechanical record can have. A value beyond
//! them is a logger glitch, a corrupt cell or a wrong unit; accepting it would overflow the
//! normal equations (1e200 squared is inf) or make a re-simulation run for ever. The limits
//! are generous: a factor of 1e3 or more beyond any servo mechanism sc models.

/// Time, s (a logger's epoch time in seconds, 1.7e9, is accepted).
pub const T: f64 = 1e12;
/// Angle or position: rad, m, or raw encoder counts (before `counts_per_rev`).
pub const ANGLE: f64 = 1e12;
/// Crank speed, rad/s (1e7 rad/s is 1.6e6 rev/s).
pub const OMEGA: f64 = 1e7;
/// Crank acceleration, rad/s^2.
pub const ALPHA: f64 = 1e10;
/// Motor q-axis current, A.
pub const IQ: f64 = 1e6;
/// Slider position, m.
pub const LENGTH: f64 = 1e6;
/// Slider speed, m/s.
pub const SPEED: f64 = 1e6;
/// Axis drive force or torque, N or N m.
pub const DRIVE: f64 = 1e9;
/// An input profile's value (`csv:` tables): a current in A, or an axis force in N.
pub const PROFILE: f64 = 1e9;
/// Any other numeric column kept by the axis reader (a known force, pulses).
pub const OTHER: f64 = 1e15;

/// Shortest plausible sample period of a mechanical record, s (a 10 MHz logger).
pub const MIN_STEP: f64 = 1e-7;
/// Longest plausible median sample period, s.
pub const MAX_STEP: f64 = 10.0;
/// Longest plausible time span of a record, s (about 11.6 days).
pub const MAX_SPAN: f64 = 1e6;
/// Median sample periods above this, s, get a note (1 kHz loggers give 1e-3 s).
pub const WARN_STEP: f64 = 0.1;

/// Records shorter than this many samples get no note on a long step.
pub const WARN_ROWS: usize = 100;

/// The median step of `t` (strictly increasing, at least two samples), s.
pub fn median_step(t: &[f64]) -> Option<f64> {
    if t.len() < 2 {
        return None;
    }
    let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let mid = steps.len() / 2;
    Some(order_statistic(&mut steps, mid))
}

/// The `k`-th smallest of `v` (0-based) in the total order of f64, as `v` sorted would have
/// it at `k`, found in linear time (`v` is reordered).
pub(crate) fn order_statistic(v: &mut [f64], k: usize) -> f64 {
    *v.select_nth_unstable_by(k, f64::total_cmp).1
}

/// A suggestion for a time column in another unit: the factor that brings a median step
/// `step` (s) into a logger's usual 1e-5..0.1 s, worded, or an empty string.
pub fn unit_hint(step: f64) -> String {
    let units = [
        (1e-3, "milliseconds"),
        (1e-6, "microseconds"),
        (1e-9, "nanoseconds"),
    ];
    let scale = |f: f64| (1e-5..=0.1).contains(&(step * f));
    if step > WARN_STEP {
        if let Some((f, unit)) = units.iter().find(|(f, _)| scale(*f)) {
            return format!(
                "; if t is in {unit}, read it with a time scale of {f:e} s per unit \
                 (`--time-scale {f:e}` in sc, `time_scale={f:e}` in Python, \
                 ReadOptions::time_scale in Rust)"
            );
        }
    } else if step < MIN_STEP {
        return "; t must be in seconds (a step this short is a glitch or a wrong unit)".into();
    }
    String::new()
}

/// Longest median sample period, s, that the simulation-based stages (output-error
/// refinement, the diagnosis's held-out output error) accept: they integrate in steps of at
/// most 1 ms ([`crate::identify::report::resim_method`]), so a record sampled every few
/// seconds (times in milliseconds read as seconds) would cost hours.
pub const MAX_SIMULATED_STEP: f64 = WARN_STEP;

/// Check that a record sampled at `t` (s) can be re-simulated at a sensible cost: its median
/// step at most [`MAX_SIMULATED_STEP`]. `what` names the stage, for the message.
pub fn check_simulable(t: &[f64], what: &str) -> Result<(), String> {
    match median_step(t) {
        Some(step) if step > MAX_SIMULATED_STEP => Err(format!(
            "{what} simulates the record in steps of at most 1 ms, and its samples are              {step:.3e} s apart (a span of {:.3e} s): not a servo record in seconds{}",
            t[t.len() - 1] - t[0],
            unit_hint(step)
        )),
        _ => Ok(()),
    }
}

/// Check the time column of a record: its median step within [`MIN_STEP`, `MAX_STEP`] and
/// its span at most [`MAX_SPAN`]. Returns what is wrong, in words, with a unit suggestion.
pub fn check_time(t: &[f64]) -> Result<(), String> {
    let Some(step) = median_step(t) else {
        return Ok(());
    };
    let span = t[t.len() - 1] - t[0];
    if !(MIN_STEP..=MAX_STEP).contains(&step) {
        return Err(format!(
            "the median time step is {step:.3e} s, outside a mechanical record's plausible \
             {MIN_STEP:e}..{MAX_STEP} s{}",
            unit_hint(step)
        ));
    }
    if span > MAX_SPAN {
        return Err(format!(
            "the record spans {span:e} s (from t = {} to {}), beyond a mechanical record's \
             plausible {MAX_SPAN:e} s{}",
            t[0],
            t[t.len() - 1],
            unit_hint(step)
        ));
    }
    // A single step far below the median: a duplicated or glitched timestamp.
    if let Some(i) = t.windows(2).position(|w| w[1] - w[0] < 1e-6 * step) {
        return Err(format!(
            "sample {}: the time step {:e} s (t = {} after {}) is below 1e-6 of the median \
             step {step:e} s: a duplicated or glitched timestamp",
            i + 1,
            t[i + 1] - t[i],
            t[i + 1],
            t[i]
        ));
    }
    Ok(())
}

/// A note on a long median sample period (above [`WARN_STEP`] but plausible) of a logger
/// record (at least [`WARN_ROWS`] samples; a short hand-written table gets none), or `None`.
pub fn time_note(t: &[f64]) -> Option<String> {
    let step = median_step(t)?;
    (step > WARN_STEP && t.len() >= WARN_ROWS).then(|| {
        format!(
            "caution: the median time step is {step} s, long for a servo record (loggers \
             usually sample every 1e-4..1e-2 s){}",
            unit_hint(step)
        )
    })
}

/// How far beyond the robust range of the other samples a sample must lie to be named a
/// glitch, in robust ranges.
pub const GLITCH_RANGES: f64 = 10.0;

/// A note on samples of column `name` far outside the rest (a logger glitch), naming the
/// first one's data row (1-based) and value, or `None`. The robust range is that of the
/// samples without the most extreme 0.1 % (at least one) at each end; a sample more than
/// [`GLITCH_RANGES`] ranges beyond it is a glitch. The samples are kept as they are.
pub fn glitch_note(name: &str, values: &[f64]) -> Option<String> {
    let n = values.len();
    if n < 20 {
        return None;
    }
    let mut scratch = values.to_vec();
    let k = (n / 1000).max(1);
    let lo = order_statistic(&mut scratch, k);
    let hi = order_statistic(&mut scratch, n - 1 - k);
    let range = hi - lo;
    if range <= 0.0 {
        return None;
    }
    let (min, max) = (lo - GLITCH_RANGES * range, hi + GLITCH_RANGES * range);
    let far: Vec<usize> = (0..n)
        .filter(|&i| values[i] < min || values[i] > max)
        .collect();
    let first = *far.first()?;
    Some(format!(
        "{name}: {} far outside the rest (first at data row {}: {}, while the others lie \
         within {lo}..{hi}): a logger glitch? kept as is; check the record",
        if far.len() == 1 {
            "1 sample lies".to_string()
        } else {
            format!("{} samples lie", far.len())
        },
        first + 1,
        values[first]
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(n: usize, dt: f64) -> Vec<f64> {
        (0..n).map(|i| i as f64 * dt).collect()
    }

    #[test]
    fn microseconds_read_as_seconds_are_refused_with_the_unit() {
        let err = check_time(&ramp(500, 2000.0)).unwrap_err();
        assert!(
            err.contains("2.000e3 s") && err.contains("microseconds"),
            "{err}"
        );
        let err = check_time(&ramp(500, 2e-18)).unwrap_err();
        assert!(
            err.contains("2.000e-18") && err.contains("seconds"),
            "{err}"
        );
        let err = check_time(&ramp(2_000_000, 1.0)).unwrap_err();
        assert!(err.contains("spans"), "{err}");
    }

    #[test]
    fn a_glitch_is_named_and_a_square_wave_is_not() {
        let mut theta: Vec<f64> = (0..500).map(|i| i as f64 * 0.06).collect();
        assert_eq!(glitch_note("theta", &theta), None);
        theta[123] = 1e5;
        let note = glitch_note("theta", &theta).unwrap();
        assert!(note.contains("data row 124: 100000"), "{note}");
        let square: Vec<f64> = (0..500)
            .map(|i| if i % 50 < 25 { 0.4 } else { -0.4 })
            .collect();
        assert_eq!(glitch_note("iq", &square), None);
        let mut rest = vec![0.0; 500];
        rest[7] = 1e-3; // an encoder count at rest: no range, no note
        assert_eq!(glitch_note("theta", &rest), None);
    }

    #[test]
    fn milliseconds_get_a_note_and_seconds_none() {
        assert!(check_time(&ramp(500, 2.0)).is_ok());
        let note = time_note(&ramp(500, 2.0)).unwrap();
        assert!(
            note.contains("milliseconds") && note.contains("1e-3"),
            "{note}"
        );
        assert_eq!(time_note(&ramp(500, 1e-3)), None);
        assert!(check_time(&ramp(500, 1e-3)).is_ok());
        assert!(check_time(&[1.7e9, 1.7e9 + 1e-3, 1.7e9 + 2e-3]).is_ok());
    }
}
