//! Measurement effects for generated traces (docs/formats.md#measurement-effects): encoder
//! quantisation, additive Gaussian noise on theta and omega (seeded), and channels that are
//! not measured. Applied to a simulated trace, they make test traces look like real ones.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::trace::Trace;

/// What the sensors do to the true signals.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurement {
    /// Encoder counts per revolution: theta is rounded down to a whole count (a real
    /// incremental encoder reports the count it has reached). None = ideal angle.
    pub counts_per_rev: Option<u32>,
    /// Standard deviation of additive Gaussian noise on theta, rad (after quantisation).
    pub theta_noise: f64,
    /// Standard deviation of additive Gaussian noise on omega, rad/s.
    pub omega_noise: f64,
    /// Drop omega (not measured).
    pub drop_omega: bool,
    /// Drop alpha (not measured; a real encoder never gives it).
    pub drop_alpha: bool,
    /// Drop the slider channels x_b, v_b (no linear scale).
    pub drop_slider: bool,
    /// Seed of the noise.
    pub seed: u64,
}

/// A standard normal draw (Box-Muller, from two uniform draws).
pub(crate) fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let (u1, u2): (f64, f64) = (rng.random(), rng.random());
    (-2.0 * (1.0 - u1).ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

impl Measurement {
    /// Check the settings: noise levels finite and >= 0, at least 2 counts per revolution.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("theta_noise", self.theta_noise),
            ("omega_noise", self.omega_noise),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "`{name}` must be a finite standard deviation >= 0, got {v}"
                ));
            }
        }
        if self.counts_per_rev.is_some_and(|n| n < 2) {
            return Err("`counts_per_rev` must be at least 2".into());
        }
        Ok(())
    }

    /// True when the trace comes out unchanged.
    pub fn is_ideal(&self) -> bool {
        *self
            == Measurement {
                seed: self.seed,
                ..Measurement::default()
            }
    }

    /// The measured trace. Noise on theta and on omega come from separate streams of the seed,
    /// so adding omega noise does not change the theta noise.
    pub fn apply(&self, truth: &Trace) -> Trace {
        let mut tr = truth.clone();
        if let Some(n) = self.counts_per_rev {
            let q = 2.0 * std::f64::consts::PI / n as f64;
            for th in &mut tr.theta {
                *th = (*th / q).floor() * q;
            }
        }
        if self.theta_noise > 0.0 {
            let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
            rng.set_stream(1);
            for th in &mut tr.theta {
                *th += self.theta_noise * gauss(&mut rng);
            }
        }
        if self.omega_noise > 0.0 {
            let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
            rng.set_stream(2);
            if let Some(w) = &mut tr.omega {
                for v in w.iter_mut() {
                    *v += self.omega_noise * gauss(&mut rng);
                }
            }
        }
        if self.drop_omega {
            tr.omega = None;
        }
        if self.drop_alpha {
            tr.alpha = None;
        }
        if self.drop_slider {
            tr.x_b = None;
            tr.v_b = None;
        }
        tr
    }
}

/// The encoder resolution of a measured angle, if it lies on a lattice: the smallest whole
/// number of counts per revolution N such that every step between samples is a whole number
/// of counts 2 pi / N (to 1e-6 of a count), with at least 10 non-zero steps. None for an
/// angle with noise on it, or one that hardly moves.
pub fn encoder_counts(theta: &[f64]) -> Option<u32> {
    let steps: Vec<f64> = theta
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|d| *d > 1e-12)
        .collect();
    if steps.len() < 10 || !steps.iter().all(|d| d.is_finite()) {
        return None;
    }
    let whole = |q: f64| {
        steps.iter().all(|d| {
            let c = d / q;
            (c - c.round()).abs() < 1e-6 * c.max(1.0)
        })
    };
    // The count is the greatest common divisor of the steps (Euclid's algorithm, to 1e-9
    // rad): the coarsest lattice every step fits.
    let gcd = |mut a: f64, mut b: f64| {
        if a < b {
            std::mem::swap(&mut a, &mut b);
        }
        while b > 1e-9 {
            let r = a % b;
            a = b;
            b = r;
        }
        a
    };
    let q = steps.iter().copied().fold(steps[0], gcd);
    let n = (2.0 * std::f64::consts::PI / q).round();
    if !(2.0..=f64::from(u32::MAX)).contains(&n) {
        return None;
    }
    let q_n = 2.0 * std::f64::consts::PI / n;
    ((q_n / q - 1.0).abs() < 1e-6 && whole(q_n)).then_some(n as u32)
}

/// Read an angle that lies on an encoder's lattice ([`encoder_counts`]) as the middle of
/// each count: an incremental encoder reports the count it has reached (the angle rounded
/// down, as [`Measurement`] does), so the angle is on average half a count above it. Left as
/// it is, that half count is an offset of the crank angle, which gravity and the geometry
/// turn into a torque a model would have to invent. Returns the counts per revolution.
pub fn centre_counts(theta: &mut [f64]) -> Option<u32> {
    let n = encoder_counts(theta)?;
    let half = std::f64::consts::PI / n as f64;
    theta.iter_mut().for_each(|t| *t += half);
    Some(n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{simulate, Input, Params, SimOptions};

    /// The resolution of a quantised angle is found (a power of two, and one that is not);
    /// an angle with noise, or at rest, has none.
    #[test]
    fn encoder_counts_are_found_on_a_lattice_only() {
        let tr = truth();
        for n in [1024, 4096, 1250] {
            let m = Measurement {
                counts_per_rev: Some(n),
                ..Measurement::default()
            };
            assert_eq!(encoder_counts(&m.apply(&tr).theta), Some(n), "{n}");
        }
        let noisy = Measurement {
            theta_noise: 1e-4,
            ..Measurement::default()
        };
        assert_eq!(encoder_counts(&noisy.apply(&tr).theta), None);
        assert_eq!(encoder_counts(&tr.theta), None);
        assert_eq!(encoder_counts(&[0.0; 100]), None);
        // Only large steps (every one many counts: a fast crank sampled coarsely).
        let m = Measurement {
            counts_per_rev: Some(4096),
            ..Measurement::default()
        };
        let coarse: Vec<f64> = m.apply(&tr).theta[1000..]
            .iter()
            .step_by(20)
            .copied()
            .collect();
        assert!(coarse
            .windows(2)
            .all(|w| w[1] - w[0] > 64.0 * 2.0 * std::f64::consts::PI / 4096.0));
        assert_eq!(encoder_counts(&coarse), Some(4096));
        // Centred: half a count up, the lattice kept, and the mean error gone.
        let m = Measurement {
            counts_per_rev: Some(4096),
            ..Measurement::default()
        };
        let mut th = m.apply(&tr).theta;
        assert_eq!(centre_counts(&mut th), Some(4096));
        let bias = th.iter().zip(&tr.theta).map(|(a, b)| a - b).sum::<f64>() / th.len() as f64;
        assert!(
            bias.abs() < 0.1 * 2.0 * std::f64::consts::PI / 4096.0,
            "{bias}"
        );
    }

    fn truth() -> Trace {
        simulate(
            &Params::paper(),
            &Input::constant(0.4),
            &SimOptions::default(),
        )
        .unwrap()
        .trace
    }

    #[test]
    fn quantisation_gives_whole_counts() {
        let t = truth();
        let m = Measurement {
            counts_per_rev: Some(4096),
            ..Measurement::default()
        };
        let q = 2.0 * std::f64::consts::PI / 4096.0;
        let tr = m.apply(&t);
        for (a, b) in tr.theta.iter().zip(&t.theta) {
            let counts = a / q;
            assert!((counts - counts.round()).abs() < 1e-6);
            assert!(a <= b && b - a < q * (1.0 + 1e-12));
        }
    }

    #[test]
    fn noise_has_the_requested_level_and_is_seeded() {
        let t = truth();
        let m = Measurement {
            theta_noise: 1e-3,
            omega_noise: 0.05,
            seed: 9,
            ..Measurement::default()
        };
        let (a, b) = (m.apply(&t), m.apply(&t));
        assert_eq!(a, b);
        let rms = |x: &[f64], y: &[f64]| {
            (x.iter().zip(y).map(|(p, q)| (p - q).powi(2)).sum::<f64>() / x.len() as f64).sqrt()
        };
        let s_th = rms(&a.theta, &t.theta);
        let s_w = rms(a.omega.as_ref().unwrap(), t.omega.as_ref().unwrap());
        // 2001 samples: the sample RMS is within a few percent of sigma.
        assert!((s_th / 1e-3 - 1.0).abs() < 0.08, "{s_th}");
        assert!((s_w / 0.05 - 1.0).abs() < 0.08, "{s_w}");
        let other = Measurement { seed: 10, ..m }.apply(&t);
        assert_ne!(other.theta, a.theta);
        // The theta noise does not depend on whether omega is noisy.
        let only_theta = Measurement {
            omega_noise: 0.0,
            ..m
        }
        .apply(&t);
        assert_eq!(only_theta.theta, a.theta);
    }

    #[test]
    fn dropped_channels_are_absent() {
        let m = Measurement {
            drop_omega: true,
            drop_alpha: true,
            drop_slider: true,
            ..Measurement::default()
        };
        let tr = m.apply(&truth());
        let names: Vec<&str> = tr.columns().iter().map(|(n, _)| *n).collect();
        assert_eq!(names, ["t", "theta", "iq"]);
        assert!(Measurement {
            theta_noise: -1.0,
            ..Measurement::default()
        }
        .validate()
        .is_err());
    }
}
