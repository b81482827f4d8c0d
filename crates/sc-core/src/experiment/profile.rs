//! The designed input's shape, and the fixed menu it is compared with.
//!
//! A design is a sum of sines on fixed octave frequencies with an offset: genes `[offset,
//! amps.., phases..]`, the amplitudes scaled down together with the offset when `|offset| +
//! sum amps` would exceed the current limit, so the current never does. A smooth current
//! keeps the derivative estimation the diagnosis applies to the measured angle clean (a
//! step's acceleration straddles the differentiator's window). The frequencies are the
//! octaves from 0.25 Hz to 8 Hz that the duration holds at least half a period of and the
//! sample period resolves with at least ten samples a period; they include the menu
//! multisine's, which is therefore a point of the family. The drive holds each sample's
//! command until the next ([`Input::held`]): that is the input judged and written out.

use std::f64::consts::PI;

use crate::input::Input;

/// Amplitudes, offsets and phases are rounded to 1 / this (0.1 mA, 0.1 mrad), so the spec
/// and the table give the same input.
pub const STEPS_PER_UNIT: f64 = 1e4;

/// The candidate frequencies, Hz.
const OCTAVES: [f64; 6] = [0.25, 0.5, 1.0, 2.0, 4.0, 8.0];

/// The menu multisine's frequencies, Hz.
const MENU_FREQS: [f64; 4] = [0.5, 1.0, 2.0, 4.0];

/// The family of designed inputs for one experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct Family {
    /// The components' frequencies, Hz.
    pub freqs: Vec<f64>,
    /// The current limit, A.
    pub limit: f64,
}

fn round_to(x: f64) -> f64 {
    (x * STEPS_PER_UNIT).round() / STEPS_PER_UNIT + 0.0
}

/// Towards zero (so rounding never raises a sum past the limit).
fn trunc_to(x: f64) -> f64 {
    (x * STEPS_PER_UNIT).trunc() / STEPS_PER_UNIT + 0.0
}

impl Family {
    /// The family for `duration` s sampled every `dt` s within `limit` A.
    pub fn new(duration: f64, dt: f64, limit: f64) -> Family {
        let mut freqs: Vec<f64> = OCTAVES
            .iter()
            .copied()
            .filter(|f| f * duration >= 0.5 && f * dt * 10.0 <= 1.0)
            .collect();
        if freqs.is_empty() {
            freqs.push((0.5 / duration).max(1e-3));
        }
        Family { freqs, limit }
    }

    /// Number of genes.
    pub fn len(&self) -> usize {
        1 + 2 * self.freqs.len()
    }

    /// Always false (the offset is a gene).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The genes' bounds: offset in [-limit, limit], amplitudes in [0, limit], phases in
    /// [-pi, pi].
    pub fn bounds(&self) -> Vec<(f64, f64)> {
        let k = self.freqs.len();
        let mut b = vec![(-self.limit, self.limit)];
        b.extend(std::iter::repeat_n((0.0, self.limit), k));
        b.extend(std::iter::repeat_n((-PI, PI), k));
        b
    }

    /// The input of `genes` (offset and amplitudes scaled into the limit, then rounded).
    pub fn input(&self, genes: &[f64]) -> Input {
        let k = self.freqs.len();
        let offset = genes[0];
        let amps = &genes[1..1 + k];
        let phases = &genes[1 + k..1 + 2 * k];
        let total = offset.abs() + amps.iter().map(|a| a.abs()).sum::<f64>();
        let scale = if total > self.limit {
            self.limit / total
        } else {
            1.0
        };
        Input::Sines {
            offset: trunc_to(offset * scale),
            freqs: self.freqs.clone(),
            amps: amps.iter().map(|a| trunc_to(a.abs() * scale)).collect(),
            phases: phases.iter().map(|p| round_to(*p)).collect(),
        }
    }

    /// The genes of the menu multisine at the full limit (`multisine:amp=limit,
    /// freqs=0.5;1;2;4,offset=0`: Schroeder phases), when its frequencies are in the family.
    pub fn menu_multisine(&self) -> Option<Vec<f64>> {
        let k = self.freqs.len();
        let n = MENU_FREQS.len();
        let mut g = vec![0.0; 1 + 2 * k];
        for (i, f) in MENU_FREQS.iter().enumerate() {
            let j = self.freqs.iter().position(|x| x == f)?;
            g[1 + j] = self.limit / n as f64;
            let m = (i + 1) as f64;
            // The Schroeder phase, wrapped into [-pi, pi].
            let p = (-PI * m * (m - 1.0) / n as f64).rem_euclid(2.0 * PI);
            g[1 + k + j] = if p > PI { p - 2.0 * PI } else { p };
        }
        Some(g)
    }
}

/// One menu profile at level `a` (A) over `duration` (s): the fixed profiles the diagnosis
/// proposed before the designer (steps of four levels, a square wave, a sine, a multisine, a
/// chirp, a constant).
pub fn menu_spec(kind: usize, a: f64, duration: f64) -> Option<String> {
    let f = |x: f64| format!("{x:.4}");
    let q = duration / 4.0;
    Some(match kind {
        0 => format!(
            "steps:t=0;{};{};{},v={};{};{};{}",
            f(q),
            f(2.0 * q),
            f(3.0 * q),
            f(0.25 * a),
            f(a),
            f(0.5 * a),
            f(0.75 * a)
        ),
        1 => format!("square:amp={},period=1", f(a)),
        2 => format!("sine:offset=0,amp={},freq=1", f(a)),
        3 => format!("multisine:amp={},freqs=0.5;1;2;4,offset=0", f(a)),
        4 => format!("chirp:amp={},f0=0.2,f1=5,offset=0", f(a)),
        5 => format!("const:{}", f(a)),
        _ => return None,
    })
}

/// Number of menu profiles.
pub const MENU: usize = 6;

/// The largest |iq| of `input` on the sample grid of `dt` over `duration`, A.
pub fn peak_current(input: &Input, duration: f64, dt: f64) -> f64 {
    let n = (duration / dt).round() as usize;
    (0..=n)
        .map(|k| input.iq(k as f64 * dt).abs())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_current_never_exceeds_the_limit() {
        let fam = Family::new(4.0, 1e-3, 0.4);
        assert_eq!(fam.freqs, vec![0.25, 0.5, 1.0, 2.0, 4.0, 8.0]);
        let mut genes = vec![0.3];
        genes.extend([0.4; 6]);
        genes.extend([0.7; 6]);
        let input = fam.input(&genes);
        assert!(peak_current(&input, 4.0, 1e-3) <= 0.4 + 1e-12);
        // Coarse sampling drops the fast components; a short run the slow ones.
        assert_eq!(
            Family::new(4.0, 0.02, 0.4).freqs,
            vec![0.25, 0.5, 1.0, 2.0, 4.0]
        );
        assert_eq!(
            Family::new(1.0, 1e-3, 0.4).freqs,
            vec![0.5, 1.0, 2.0, 4.0, 8.0]
        );
    }

    #[test]
    fn the_spec_gives_the_same_input() {
        let fam = Family::new(2.0, 1e-3, 0.4);
        let genes: Vec<f64> = (0..fam.len())
            .map(|i| 0.0123456 * i as f64 - 0.05)
            .collect();
        let direct = fam.input(&genes);
        let parsed = Input::parse(&direct.to_string(), 2.0).unwrap();
        assert_eq!(parsed, direct);
    }

    /// The menu multisine is a point of the family: the same current at every sample.
    #[test]
    fn the_menu_multisine_is_in_the_family() {
        let fam = Family::new(4.0, 1e-3, 0.4);
        let g = fam.menu_multisine().unwrap();
        let ours = fam.input(&g);
        let menu = Input::parse(&menu_spec(3, 0.4, 4.0).unwrap(), 4.0).unwrap();
        for k in 0..4000 {
            let t = k as f64 * 1e-3;
            assert!(
                (ours.iq(t) - menu.iq(t)).abs() < 1e-3,
                "{t}: {} {}",
                ours.iq(t),
                menu.iq(t)
            );
        }
        assert!(Family::new(4.0, 0.05, 0.4).menu_multisine().is_none());
    }

    #[test]
    fn menu_profiles_parse_and_respect_the_level() {
        for kind in 0..MENU {
            let spec = menu_spec(kind, 0.4, 4.0).unwrap();
            let input = Input::parse(&spec, 4.0).unwrap();
            let peak = peak_current(&input, 4.0, 1e-3);
            assert!(peak <= 0.4 + 1e-9 && peak > 0.2, "{spec}: {peak}");
        }
        assert!(menu_spec(MENU, 0.4, 4.0).is_none());
    }
}
