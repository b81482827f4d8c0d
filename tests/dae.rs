//! An independent two-coordinate formulation (phi, theta) with a Lagrange multiplier (the
//! paper's Eq. 27 in the corrected sign convention of docs/physics.md#misprints, item 1), written here from
//! the Lagrangian without any of sc-core's dynamics, against the reduced Eq. 35.

use nalgebra::{Matrix3, SVector, Vector3};
use sc_core::integrate::{integrate, Method, System};
use sc_core::{simulate, Input, Params, SimOptions};
use sc_workspace_tests::grid;

/// State (phi, theta, phi_dot, theta_dot).
struct Dae<'a> {
    p: &'a Params,
    input: &'a Input,
}

impl Dae<'_> {
    /// Accelerations and the multiplier from
    /// [[M, Phi_Q^T], [Phi_Q, 0]] [Q_dd; lambda] = [Q_gen - N; gamma].
    fn solve(&self, t: f64, y: &SVector<f64, 4>) -> Vector3<f64> {
        let m = &self.p.mechanism;
        let (m1, m2, m3, r, l) = (m.m1, m.m2, m.m3, m.r, m.l);
        let (jm, bm, kt, g) = (self.p.motor.jm, self.p.motor.bm, self.p.motor.kt, self.p.g);
        let (phi, th, phid, thd) = (y[0], y[1], y[2], y[3]);
        let (sp, cp) = phi.sin_cos();
        let (st, ct) = th.sin_cos();
        let a = m2 * l * l / 3.0 + m3 * l * l * sp * sp;
        let b = m1 * r * r / 2.0 + (m2 + m3) * r * r * st * st;
        let e = (m2 / 2.0 + m3) * r * l * st * sp;
        let kw = m3 * l * l * phid * phid * sp * cp
            + (m2 / 2.0 + m3) * r * l * thd * thd * ct * sp
            + 0.5 * m2 * g * l * cp;
        let pw = (m2 / 2.0 + m3) * r * l * phid * phid * st * cp
            + (m2 + m3) * r * r * thd * thd * st * ct;
        // Slider velocity from the two coordinates: x_B = r cos th + l cos phi.
        let vb = -r * st * thd - l * sp * phid;
        let f = self.p.load.f_e - self.p.load.f_b * vb.signum();
        let q_gen = [-f * l * sp, kt * self.input.iq(t) - bm * thd - f * r * st];
        let gamma = r * st * thd * thd - l * sp * phid * phid;
        let mat = Matrix3::new(a, e, -l * cp, e, b + jm, r * ct, -l * cp, r * ct, 0.0);
        let rhs = Vector3::new(q_gen[0] - kw, q_gen[1] - pw, gamma);
        mat.lu()
            .solve(&rhs)
            .expect("the constrained system is regular for l > r")
    }
}

impl System<4> for Dae<'_> {
    type Mode = ();
    fn initial_mode(&self, _: f64, _: &SVector<f64, 4>) {}
    fn derivative(&self, t: f64, y: &SVector<f64, 4>, _: ()) -> SVector<f64, 4> {
        let acc = self.solve(t, y);
        SVector::from([y[2], y[3], acc[0], acc[1]])
    }
    /// Slider dead centres (sin theta = 0): corners of the friction torque.
    fn kink(&self, y: &SVector<f64, 4>) -> f64 {
        y[1].sin()
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.input.next_breakpoint(t)
    }
}

/// Runs both formulations; returns (max |theta diff|, max |omega diff|, max constraint drift,
/// friction events of the reduced run).
fn compare(p: &Params, spec: &str, omega0: f64) -> (f64, f64, f64, u64) {
    let input = Input::parse(spec, 2.0).unwrap();
    let times = grid(2.0, 1e-3);
    // Consistent initial rod state: phi = asin(r sin th / l), phi_dot = k th_dot (th = 0 here).
    let (r, l) = (p.mechanism.r, p.mechanism.l);
    let y0 = SVector::from([0.0, 0.0, r / l * omega0, omega0]);
    let dae = integrate(
        &Dae { p, input: &input },
        &times,
        y0,
        Method::adaptive(1e-12),
    )
    .unwrap();
    let opts = SimOptions {
        method: Method::adaptive(1e-12),
        omega0,
        ..SimOptions::default()
    };
    let red = simulate(p, &input, &opts).unwrap();
    let omega = red.trace.omega.as_ref().unwrap();
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    for (k, y) in dae.states.iter().enumerate() {
        worst.0 = worst.0.max((y[1] - red.trace.theta[k]).abs());
        worst.1 = worst.1.max((y[3] - omega[k]).abs());
        worst.2 = worst.2.max((r * y[1].sin() - l * y[0].sin()).abs());
    }
    (worst.0, worst.1, worst.2, red.stats.events)
}

#[test]
fn agrees_with_the_reduced_model_on_the_paper_run() {
    let (dth, dw, drift, _) = compare(&Params::paper(), "const:0.4", 0.0);
    println!("Sec. 5.2: max|dtheta| = {dth:.1e} rad, max|domega| = {dw:.1e} rad/s, constraint drift {drift:.1e} m");
    assert!(dth <= 1e-8, "theta differs by {dth:e} rad");
    assert!(dw <= 1e-6);
    assert!(drift <= 1e-10);
}

#[test]
fn agrees_under_a_reversing_input_with_a_slider_load() {
    let mut p = Params::paper();
    p.load.f_e = 0.5;
    let (dth, dw, drift, reversals) = compare(&p, "sine:amp=0.8,freq=1.5", 0.0);
    assert!(
        reversals >= 3,
        "the input must reverse the crank ({reversals} events)"
    );
    println!("reversing sine, F_E = 0.5 N: max|dtheta| = {dth:.1e} rad, max|domega| = {dw:.1e} rad/s, drift {drift:.1e} m");
    assert!(dth <= 1e-8, "theta differs by {dth:e} rad");
    assert!(dw <= 1e-6);
    assert!(drift <= 1e-10);
}
