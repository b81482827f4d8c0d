//! Measurement effects for generated traces (docs/formats.md#measurement-effects): encoder
//! quantisation, additive Gaussian noise on theta and omega (seeded), and channels that are
//! not measured. Applied to a simulated trace, they make test traces look like real ones.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::trace::Trace;

pub use crate::encoder::{centre_counts, encoder_counts};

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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::{simulate, Input, Params, SimOptions};

    /// The paper's run under 0.4 A, as simulated (the traces the tests measure).
    pub(crate) fn truth() -> Trace {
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
