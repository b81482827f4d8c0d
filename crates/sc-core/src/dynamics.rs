//! The reduced dynamics of the paper's Eq. 35 in the single coordinate theta:
//!
//! ```text
//! M(th) th_dd + (1/2) M'(th) th_d^2 + Bm th_d + (1/2) m2 g r cos th = Kt iq + (F_E + F_B) xB'(th)
//! ```
//!
//! with `M = Jm + m1 r^2/2 + m2 (x_2'^2 + y_2'^2 + (l^2/12) k^2) + m3 xB'^2` (the printed M-hat
//! of Eq. 35; docs/physics.md#equation-of-motion), plus the catalogue effects of [`crate::effects`].
//!
//! Coulomb terms (the slider friction `F_B = -f_b sgn(v_B)`, and the catalogue's
//! `slider_coulomb_friction` and `motor_coulomb_friction`) are kept apart from the smooth torque:
//! since `sgn(v_B) xB' = |xB'| sgn(th_d)`, they add up to a friction torque
//! `-capacity(th) sgn(th_d)` with `capacity = (f_b + f_c) |xB'| + tau_c >= 0`. At `th_d = 0`
//! the crank is held (static friction) while the rest of the torque stays within the capacity;
//! [`mod@crate::simulate`] treats this as a hybrid system with located events.

use crate::effects::Effects;
use crate::error::ParamError;
use crate::kinematics::{Geometry, Kinematics};
use crate::mechanism::{Mechanism, Terms};
use crate::params::Params;

/// How the paper's table value `F_B = 0.100 N` is read (docs/physics.md#misprints, item 10).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SliderFrictionReading {
    /// `F_B = -f_b sgn(v_B)`: Coulomb friction opposing the slider's motion (paper A.11a). Default.
    #[default]
    Coulomb,
    /// The literal reading: a constant push `+f_b` along +X inserted into F-hat (conservative,
    /// not friction; gives theta(2 s) = 29.5848 rad in the Sec. 5.2 run).
    ConstantPush,
}

/// Coefficients of (m1, m2, m3) in the mass-dependent terms of Eq. 35 at one angle.
///
/// `M = Jm + sum_k inertia[k] m_k`, `(1/2) M' = sum_k half_slope[k] m_k`,
/// gravity torque `= sum_k gravity[k] m_k` (N m per kg).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassTerms {
    /// d(M)/d(m_k), m^2.
    pub inertia: [f64; 3],
    /// d((1/2) M')/d(m_k), m^2.
    pub half_slope: [f64; 3],
    /// d(dV/dtheta)/d(m_k), N m/kg: only the rod's weight, (1/2) g r cos(theta).
    pub gravity: [f64; 3],
}

impl MassTerms {
    /// The per-mass terms from the kinematics at one angle of a crank with geometry `geo`;
    /// `g` in m/s^2. Disk: I1 = m1 r^2/2 (A.2); rod: translation of its centre plus
    /// I2 = m2 l^2/12 rotating at k th_d (A.3); slider: m3 xB'^2 (A.4).
    #[inline]
    pub fn new(kin: &Kinematics, geo: &Geometry, g: f64) -> Self {
        let rod_rot = geo.l * geo.l / 12.0;
        MassTerms {
            inertia: [
                0.5 * geo.r * geo.r,
                kin.dx_2 * kin.dx_2 + kin.dy_2 * kin.dy_2 + rod_rot * kin.k * kin.k,
                kin.dx_b * kin.dx_b,
            ],
            half_slope: [
                0.0,
                kin.dx_2 * kin.d2x_2 + kin.dy_2 * kin.d2y_2 + rod_rot * kin.k * kin.dk,
                kin.dx_b * kin.d2x_b,
            ],
            gravity: [0.0, g * kin.dy_2, 0.0],
        }
    }
}

/// A validated slider-crank model: parameters, geometry and the equation of motion.
///
/// ```
/// use sc_core::{Model, Params};
/// let model = Model::new(&Params::paper()).unwrap();
/// // At theta = 0 the rod is horizontal and the slider at rest: M = Jm + m1 r^2/2 + m2 r^2/3.
/// let (jm, m1, m2, r) = (6.7e-5, 0.232, 0.332, 0.03);
/// assert!((model.inertia(0.0) - (jm + m1 * r * r / 2.0 + m2 * r * r / 3.0)).abs() < 1e-18);
/// ```
#[derive(Debug, Clone)]
pub struct Model {
    params: Params,
    geometry: Geometry,
    reading: SliderFrictionReading,
}

/// Everything at one angle that the equation needs.
#[derive(Debug, Clone, Copy)]
pub struct AngleTerms {
    /// The kinematics.
    pub kin: Kinematics,
    /// M(theta) including Jm, kg m^2.
    pub inertia: f64,
    /// (1/2) M'(theta), kg m^2/rad.
    pub half_slope: f64,
    /// Gravity torque dV_g/dtheta, N m: (1/2) m2 g r cos(theta) plus the crank imbalance.
    pub gravity: f64,
    /// Coulomb capacity (f_b + f_c) |xB'| + tau_c, N m (>= 0).
    pub capacity: f64,
}

impl Model {
    /// Validate the parameters and build the model (Coulomb reading of F_B).
    pub fn new(params: &Params) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Model {
            params: params.clone(),
            geometry: Geometry {
                r: params.mechanism.r,
                l: params.mechanism.l,
            },
            reading: SliderFrictionReading::Coulomb,
        })
    }

    /// Choose how `load.f_b` is read.
    pub fn with_friction_reading(mut self, reading: SliderFrictionReading) -> Self {
        self.reading = reading;
        self
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The geometry (r, l).
    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    /// The effects.
    pub fn effects(&self) -> &Effects {
        &self.params.effects
    }

    /// The reading of F_B.
    pub fn friction_reading(&self) -> SliderFrictionReading {
        self.reading
    }

    /// The per-mass coefficients at one angle (the regressor's backbone).
    pub fn mass_terms(&self, kin: &Kinematics) -> MassTerms {
        MassTerms::new(kin, &self.geometry, self.params.g)
    }

    /// All angle-dependent terms of Eq. 35 at `theta` (rad).
    #[inline]
    pub fn angle_terms(&self, theta: f64) -> AngleTerms {
        self.angle_terms_from(theta, self.geometry.at(theta))
    }

    /// [`Model::angle_terms`] from kinematics already computed at `theta`.
    #[inline]
    pub fn angle_terms_from(&self, theta: f64, kin: Kinematics) -> AngleTerms {
        let t = self.mass_terms(&kin);
        let m = &self.params.mechanism;
        let masses = [m.m1, m.m2, m.m3];
        let dot = |a: [f64; 3]| a[0] * masses[0] + a[1] * masses[1] + a[2] * masses[2];
        let fx = &self.params.effects;
        let mut gravity = dot(t.gravity);
        if let Some(e) = fx.crank_imbalance {
            gravity += e.mu_e * self.params.g * (theta + e.psi).cos();
        }
        let mut slider_coulomb = match self.reading {
            SliderFrictionReading::Coulomb => self.params.load.f_b,
            SliderFrictionReading::ConstantPush => 0.0,
        };
        if let Some(e) = fx.slider_coulomb_friction {
            slider_coulomb += e.f_c;
        }
        let motor_coulomb = fx.motor_coulomb_friction.map_or(0.0, |e| e.tau_c);
        AngleTerms {
            kin,
            inertia: self.params.motor.jm + dot(t.inertia),
            half_slope: dot(t.half_slope),
            gravity,
            capacity: slider_coulomb * kin.dx_b.abs() + motor_coulomb,
        }
    }

    /// M(theta) = M-hat of Eq. 35, kg m^2 (includes Jm).
    pub fn inertia(&self, theta: f64) -> f64 {
        self.angle_terms(theta).inertia
    }

    /// (1/2) M'(theta), the coefficient of th_d^2 in N-hat of Eq. 35, kg m^2/rad.
    pub fn half_inertia_slope(&self, theta: f64) -> f64 {
        self.angle_terms(theta).half_slope
    }

    /// Gravity torque (1/2) m2 g r cos(theta) (+ crank imbalance), N m.
    pub fn gravity_torque(&self, theta: f64) -> f64 {
        self.angle_terms(theta).gravity
    }

    /// Torque the motor is commanded to deliver for current `iq` (A): `(1 + eps) Kt iq`, N m
    /// (Eq. 19 with the catalogue's torque_constant_error). With `current_lag` this is the target
    /// the delivered torque follows.
    #[inline]
    pub fn commanded_torque(&self, iq: f64) -> f64 {
        let eps = self
            .params
            .effects
            .torque_constant_error
            .map_or(0.0, |e| e.eps);
        (1.0 + eps) * self.params.motor.kt * iq
    }

    /// Time constant of the current loop, s, if `current_lag` is present.
    pub fn current_lag(&self) -> Option<f64> {
        self.params.effects.current_lag.map(|e| e.t_c)
    }

    /// Smooth slider force along +X, N: the load F_E, the catalogue's external force, slider
    /// viscous friction and spring, and the literal constant-push reading of F_B.
    #[inline]
    fn smooth_slider_force(&self, kin: &Kinematics, omega: f64) -> f64 {
        let fx = &self.params.effects;
        let mut f = self.params.load.f_e;
        if self.reading == SliderFrictionReading::ConstantPush {
            f += self.params.load.f_b;
        }
        if let Some(e) = fx.external_slider_force {
            f += e.f_e;
        }
        if let Some(e) = fx.slider_viscous_friction {
            f -= e.c_s * kin.dx_b * omega;
        }
        if let Some(e) = fx.slider_spring {
            f -= e.k_s * (kin.x_b - e.x0);
        }
        f
    }

    /// The smooth part of the torque balance, N m: everything of Eq. 35 (with effects) except
    /// `M th_dd` and the Coulomb friction torque,
    ///
    /// `D = tau_motor - (Bm + C_d) th_d - (1/2) M' th_d^2 - gravity + F_smooth xB' + ripple`,
    ///
    /// so that `M th_dd = D - capacity sgn(th_d)` while the crank moves.
    #[inline]
    pub fn smooth_torque(&self, a: &AngleTerms, theta: f64, omega: f64, tau_motor: f64) -> f64 {
        let fx = &self.params.effects;
        let damping = self.params.motor.bm + fx.crank_viscous_damping.map_or(0.0, |e| e.c_d);
        let mut d = tau_motor - damping * omega - a.half_slope * omega * omega - a.gravity
            + self.smooth_slider_force(&a.kin, omega) * a.kin.dx_b;
        if let Some(e) = fx.torque_ripple {
            d += e.a * (e.k as f64 * theta + e.psi).sin();
        }
        d
    }

    /// Crank acceleration th_dd (rad/s^2) from Eq. 35 while the crank slides in `direction`
    /// (+1 or -1: the sign used for the Coulomb torque; 0 for sgn(0) = 0).
    #[inline]
    pub fn acceleration(&self, theta: f64, omega: f64, tau_motor: f64, direction: f64) -> f64 {
        let a = self.angle_terms(theta);
        (self.smooth_torque(&a, theta, omega, tau_motor) - a.capacity * direction) / a.inertia
    }

    /// Residual of Eq. 35, N m: `M th_dd + N-hat - F-hat` with every effect, Coulomb signs from
    /// `sgn(th_d)` (0 at rest). Zero on an exact trajectory.
    pub fn residual(&self, theta: f64, omega: f64, alpha: f64, tau_motor: f64) -> f64 {
        self.residual_with(&self.angle_terms(theta), theta, omega, alpha, tau_motor)
    }

    /// [`Model::residual`] with the angle terms already computed at `theta`.
    #[inline]
    pub fn residual_with(
        &self,
        a: &AngleTerms,
        theta: f64,
        omega: f64,
        alpha: f64,
        tau_motor: f64,
    ) -> f64 {
        let sgn = if omega > 0.0 {
            1.0
        } else if omega < 0.0 {
            -1.0
        } else {
            0.0
        };
        a.inertia * alpha - self.smooth_torque(a, theta, omega, tau_motor) + a.capacity * sgn
    }

    /// Kinetic energy (1/2) M(theta) th_d^2, J.
    pub fn kinetic_energy(&self, theta: f64, omega: f64) -> f64 {
        0.5 * self.inertia(theta) * omega * omega
    }

    /// Potential energy of every conservative term, J: the rod's weight m2 g y_2 =
    /// (1/2) m2 g r sin(theta), the imbalance mu_e g sin(theta + psi), the constant slider
    /// forces -(F_E) x_B, the spring (k_s/2)(x_B - x0)^2, and the ripple (A/k) cos(k theta + psi).
    pub fn potential_energy(&self, theta: f64) -> f64 {
        let p = &self.params;
        let fx = &p.effects;
        let kin = self.geometry.at(theta);
        let mut v = 0.5 * p.mechanism.m2 * p.g * p.mechanism.r * kin.sin;
        if let Some(e) = fx.crank_imbalance {
            v += e.mu_e * p.g * (theta + e.psi).sin();
        }
        let mut push = p.load.f_e + fx.external_slider_force.map_or(0.0, |e| e.f_e);
        if self.reading == SliderFrictionReading::ConstantPush {
            push += p.load.f_b;
        }
        v -= push * kin.x_b;
        if let Some(e) = fx.slider_spring {
            v += 0.5 * e.k_s * (kin.x_b - e.x0).powi(2);
        }
        if let Some(e) = fx.torque_ripple {
            v += e.a / e.k as f64 * (e.k as f64 * theta + e.psi).cos();
        }
        v
    }

    /// Power of the non-conservative torques, W: motor `tau_motor th_d`, viscous
    /// `-(Bm + C_d) th_d^2 - c_s v_B^2`, Coulomb `-capacity |th_d|`. Along a trajectory
    /// `d(T + V)/dt` equals this (the work-energy balance).
    pub fn power(&self, theta: f64, omega: f64, tau_motor: f64) -> f64 {
        let a = self.angle_terms(theta);
        let fx = &self.params.effects;
        let damping = self.params.motor.bm + fx.crank_viscous_damping.map_or(0.0, |e| e.c_d);
        let vb = a.kin.dx_b * omega;
        let slider_viscous = fx.slider_viscous_friction.map_or(0.0, |e| e.c_s);
        tau_motor * omega
            - damping * omega * omega
            - slider_viscous * vb * vb
            - a.capacity * omega.abs()
    }
}

/// The slider-crank as a [`Mechanism`]: q = theta, lever xB'(theta), drive `(1 + eps) Kt iq`.
impl Mechanism for Model {
    type At = AngleTerms;

    /// 1 rad (about 57 degrees) of crank angle per step.
    fn max_step_travel(&self) -> Option<f64> {
        Some(1.0)
    }

    #[inline]
    fn at(&self, q: f64) -> AngleTerms {
        self.angle_terms(q)
    }

    #[inline]
    fn terms(&self, a: &AngleTerms) -> Terms {
        Terms {
            inertia: a.inertia,
            half_slope: a.half_slope,
            gravity: a.gravity,
            lever: a.kin.dx_b,
            coulomb_pos: a.capacity,
            coulomb_neg: a.capacity,
        }
    }

    #[inline]
    fn drive(&self, iq: f64) -> f64 {
        self.commanded_torque(iq)
    }

    fn drive_lag(&self) -> Option<f64> {
        self.current_lag()
    }

    #[inline]
    fn smooth_force(&self, a: &AngleTerms, q: f64, qd: f64, drive: f64) -> f64 {
        self.smooth_torque(a, q, qd, drive)
    }

    /// The slider's dead centres sin(theta) = 0, where |xB'| has a corner, when slider
    /// Coulomb friction is present.
    fn kink(&self, q: f64) -> f64 {
        let fx = self.effects();
        let slider_coulomb = (self.reading == SliderFrictionReading::Coulomb
            && self.params.load.f_b > 0.0)
            || fx.slider_coulomb_friction.is_some_and(|e| e.f_c > 0.0);
        if slider_coulomb {
            q.sin()
        } else {
            1.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_params(rng: &mut ChaCha8Rng) -> Params {
        let mut p = Params::paper();
        p.mechanism.m1 = rng.random_range(0.05..1.0);
        p.mechanism.m2 = rng.random_range(0.05..1.0);
        p.mechanism.m3 = rng.random_range(0.05..1.0);
        p.mechanism.r = rng.random_range(0.01..0.1);
        p.mechanism.l = p.mechanism.r * rng.random_range(1.2..8.0);
        p
    }

    /// The printed M-hat and N-hat of Eq. 35 (docs/physics.md#equation-of-motion: they are right).
    fn paper_eq35(p: &Params, th: f64) -> (f64, f64) {
        let m = &p.mechanism;
        let (m1, m2, m3, r, l) = (m.m1, m.m2, m.m3, m.r, m.l);
        let (s, co) = th.sin_cos();
        let c = (l * l - r * r * s * s).sqrt();
        let mhat = ((2.0 * m3 + m2) + m3 / c * r * co) * (r.powi(3) / c * co * s * s)
            + (m2 + m3) * r * r * s * s
            + m2 / 3.0 * (l / c).powi(2) * (r * co).powi(2)
            + 0.5 * m1 * r * r
            + p.motor.jm;
        let nhat = m2
            * r
            * r
            * s
            * co
            * (1.0 - l * l / (3.0 * c * c)
                + r / c * co
                + (l * r).powi(2) / (3.0 * c.powi(4)) * co * co
                + r.powi(3) / (2.0 * c.powi(3)) * co * s * s)
            - m2 * r.powi(3) / (2.0 * c) * s.powi(3)
            + m3 * r
                * r
                * s
                * co
                * (1.0 - r * r / (c * c) * s * s
                    + r * r / (c * c) * co * co
                    + 2.0 * r / c * co
                    + r.powi(4) * co * co * s * s / c.powi(4)
                    + r.powi(3) / c.powi(3) * s * s * co)
            - m3 * r.powi(3) / c * s.powi(3);
        (mhat, nhat)
    }

    #[test]
    fn matches_printed_eq35() {
        let mut rng = ChaCha8Rng::seed_from_u64(35);
        for _ in 0..2000 {
            let p = random_params(&mut rng);
            let model = Model::new(&p).unwrap();
            let th = rng.random_range(-10.0..10.0);
            let (mh, nh) = paper_eq35(&p, th);
            let a = model.angle_terms(th);
            assert!((a.inertia - mh).abs() <= 1e-13 * mh.abs(), "M at {th}");
            let scale = mh; // N-hat is of the order of M
            assert!((a.half_slope - nh).abs() <= 1e-12 * scale, "N at {th}");
            let g = 0.5 * p.mechanism.m2 * p.g * p.mechanism.r * th.cos();
            assert!((a.gravity - g).abs() < 1e-15);
        }
    }

    /// (1/2) M' really is half the derivative of M: finite difference of M(theta).
    #[test]
    fn half_slope_is_half_the_derivative_of_inertia() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..500 {
            let p = random_params(&mut rng);
            let model = Model::new(&p).unwrap();
            let th = rng.random_range(-7.0..7.0);
            let h = 1e-5;
            let fd = (model.inertia(th + h) - model.inertia(th - h)) / (2.0 * h);
            let scale = model.inertia(th);
            assert!(
                (0.5 * fd - model.half_inertia_slope(th)).abs() < 1e-9 * scale,
                "theta {th}"
            );
        }
    }

    /// Gravity torque is the derivative of the potential energy (all conservative effects on).
    #[test]
    fn conservative_torques_derive_from_the_potential() {
        let mut p = Params::paper();
        p.load.f_e = 0.4;
        p.effects = serde_json::from_str(
            r#"{"crank_imbalance": {"mu_e": 0.002, "psi": 0.7},
                "torque_ripple": {"a": 0.004, "k": 5, "psi": 0.2},
                "slider_spring": {"k_s": 30.0, "x0": 0.22},
                "external_slider_force": {"f_e": -0.3}}"#,
        )
        .unwrap();
        let model = Model::new(&p).unwrap();
        for i in 0..200 {
            let th = -6.0 + 0.061 * i as f64;
            let h = 1e-6;
            let dv = (model.potential_energy(th + h) - model.potential_energy(th - h)) / (2.0 * h);
            let a = model.angle_terms(th);
            // smooth torque at rest with no motor = -dV/dtheta
            let d = model.smooth_torque(&a, th, 0.0, 0.0);
            assert!((d + dv).abs() < 1e-8, "theta {th}: {d} vs {}", -dv);
        }
    }
}
