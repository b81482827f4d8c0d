//! Slider-crank kinematics (paper Eqs. 2-9), written in terms of derivatives with respect to
//! the crank angle theta ("levers"), so that every velocity is `lever * theta_dot`.
//!
//! Frame: O = disk centre, X along the slider guide, Y up; theta is the crank angle from +X,
//! counter-clockwise positive; phi is the rod angle with X, `r sin(theta) = l sin(phi)` (Eq. 4),
//! the slider B on the +X side (cos(phi) > 0).

/// The geometry: crank radius `r` and rod length `l`, in metres (`l > r`).
///
/// ```
/// use sc_core::kinematics::Geometry;
/// let g = Geometry { r: 0.03, l: 0.217 };
/// let k = g.at(0.0);
/// assert!((k.x_b - 0.247).abs() < 1e-15); // top dead centre: x_B = r + l
/// assert_eq!(k.dx_b, 0.0);                // the slider is at rest there
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    /// Crank radius |OA|, m.
    pub r: f64,
    /// Rod length |AB|, m.
    pub l: f64,
}

/// Everything that depends on theta alone. Primes are d/dtheta.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    /// sin(theta).
    pub sin: f64,
    /// cos(theta).
    pub cos: f64,
    /// c = sqrt(l^2 - r^2 sin^2 theta) = l cos(phi), m.
    pub c: f64,
    /// k = dphi/dtheta = r cos(theta) / c (Eq. 8 divided by theta_dot).
    pub k: f64,
    /// k' = d^2 phi/dtheta^2 = -r (l^2 - r^2) sin(theta) / c^3.
    pub dk: f64,
    /// Slider position x_B = r cos(theta) + c, m (Eq. 3).
    pub x_b: f64,
    /// Slider lever x_B' = -r sin(theta) (1 + k), m/rad: v_B = x_B' theta_dot (Eq. 6), and a
    /// slider force F along +X gives the crank torque F x_B'.
    pub dx_b: f64,
    /// x_B'' = -r cos(theta) (1 + k) - r sin(theta) k', m/rad^2 (Eq. 7: a_B = x_B'' w^2 + x_B' alpha).
    pub d2x_b: f64,
    /// Rod centre of mass lever x_2' = -r sin(theta) (1 + k/2), m/rad (from Eq. 2).
    pub dx_2: f64,
    /// Rod centre of mass lever y_2' = (r/2) cos(theta), m/rad (from Eq. 2 with Eq. 4).
    pub dy_2: f64,
    /// x_2'' = -r cos(theta) (1 + k/2) - (r/2) sin(theta) k', m/rad^2.
    pub d2x_2: f64,
    /// y_2'' = -(r/2) sin(theta), m/rad^2.
    pub d2y_2: f64,
}

impl Geometry {
    /// All theta-dependent kinematic quantities at crank angle `theta` (rad).
    #[inline]
    pub fn at(&self, theta: f64) -> Kinematics {
        // One range reduction for both (std's sin_cos calls sin and cos apart).
        let (sin, cos) = libm::sincos(theta);
        self.at_sin_cos(sin, cos)
    }

    /// [`Geometry::at`] from a precomputed sin(theta), cos(theta) (the hot path of
    /// identification, where the angles are fixed and the geometry varies).
    #[inline]
    pub fn at_sin_cos(&self, sin: f64, cos: f64) -> Kinematics {
        let (r, l) = (self.r, self.l);
        let rs = r * sin;
        let c = (l * l - rs * rs).sqrt();
        let k = r * cos / c;
        let dk = -r * (l * l - r * r) * sin / (c * c * c);
        Kinematics {
            sin,
            cos,
            c,
            k,
            dk,
            x_b: r * cos + c,
            dx_b: -rs * (1.0 + k),
            d2x_b: -r * cos * (1.0 + k) - rs * dk,
            dx_2: -rs * (1.0 + 0.5 * k),
            dy_2: 0.5 * r * cos,
            d2x_2: -r * cos * (1.0 + 0.5 * k) - 0.5 * rs * dk,
            d2y_2: -0.5 * rs,
        }
    }

    /// Rod angle phi (rad), Eq. 5.
    pub fn phi(&self, theta: f64) -> f64 {
        (self.r * theta.sin() / self.l).asin()
    }

    /// Slider position x_B (m), Eq. 3.
    pub fn slider_position(&self, theta: f64) -> f64 {
        self.at(theta).x_b
    }

    /// Slider lever x_B'(theta) (m/rad).
    pub fn lever(&self, theta: f64) -> f64 {
        self.at(theta).dx_b
    }

    /// Slider velocity v_B = x_B' theta_dot (m/s), Eq. 6.
    pub fn slider_velocity(&self, theta: f64, omega: f64) -> f64 {
        self.at(theta).dx_b * omega
    }

    /// Slider acceleration a_B = x_B'' theta_dot^2 + x_B' theta_ddot (m/s^2), Eq. 7.
    pub fn slider_acceleration(&self, theta: f64, omega: f64, alpha: f64) -> f64 {
        let k = self.at(theta);
        k.d2x_b * omega * omega + k.dx_b * alpha
    }

    /// Rod angular velocity phi_dot = r theta_dot cos(theta) / (l cos(phi)) (rad/s), Eq. 8
    /// (with the dot the PDF conversion lost, docs/physics.md#misprints, item 11).
    pub fn phi_dot(&self, theta: f64, omega: f64) -> f64 {
        self.at(theta).k * omega
    }

    /// Rod angular acceleration phi_ddot = k' theta_dot^2 + k theta_ddot (rad/s^2), Eq. 9.
    pub fn phi_ddot(&self, theta: f64, omega: f64, alpha: f64) -> f64 {
        let k = self.at(theta);
        k.dk * omega * omega + k.k * alpha
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: Geometry = Geometry { r: 0.03, l: 0.217 };

    /// Central difference of a scalar function, step h.
    fn fd(f: impl Fn(f64) -> f64, x: f64, h: f64) -> f64 {
        (f(x + h) - f(x - h)) / (2.0 * h)
    }

    #[test]
    fn constraint_eq4_holds() {
        for i in 0..100 {
            let th = -7.0 + 0.141 * i as f64;
            let k = G.at(th);
            let phi = G.phi(th);
            assert!((G.r * k.sin - G.l * phi.sin()).abs() < 1e-16);
            assert!((k.c - G.l * phi.cos()).abs() < 1e-15);
        }
    }

    #[test]
    fn levers_are_derivatives_of_positions() {
        let h = 1e-5;
        for i in 0..60 {
            let th = -3.0 + 0.1037 * i as f64;
            let k = G.at(th);
            let x2 = |t: f64| G.r * t.cos() + 0.5 * G.at(t).c;
            let y2 = |t: f64| 0.5 * G.l * G.phi(t).sin(); // Eq. 2 as printed
            let tol = 1e-9;
            assert!((fd(|t| G.at(t).x_b, th, h) - k.dx_b).abs() < tol);
            assert!((fd(|t| G.at(t).dx_b, th, h) - k.d2x_b).abs() < tol);
            assert!((fd(|t| G.phi(t), th, h) - k.k).abs() < tol);
            assert!((fd(|t| G.at(t).k, th, h) - k.dk).abs() < 1e-8);
            assert!((fd(x2, th, h) - k.dx_2).abs() < tol);
            assert!((fd(y2, th, h) - k.dy_2).abs() < tol);
            assert!((fd(|t| G.at(t).dx_2, th, h) - k.d2x_2).abs() < tol);
            assert!((fd(|t| G.at(t).dy_2, th, h) - k.d2y_2).abs() < tol);
        }
    }

    /// The paper's own printed forms of Eqs. 6-9 agree with the lever forms.
    #[test]
    fn paper_eqs_6_to_9() {
        let (r, l) = (G.r, G.l);
        for i in 0..50 {
            let th = -2.0 + 0.173 * i as f64;
            let (w, a) = (3.0 + 0.2 * i as f64, -40.0 + 3.0 * i as f64);
            let phi = G.phi(th);
            let phid = r * w * th.cos() / (l * phi.cos()); // Eq. 8
            let phidd = (r * a * phi.cos() * th.cos() + r * w * phid * th.cos() * phi.sin()
                - r * w * w * th.sin() * phi.cos())
                / (l * phi.cos().powi(2)); // Eq. 9
            let vb = -r * w * th.sin() - l * phid * phi.sin(); // Eq. 6
            let ab = -r * a * th.sin()
                - r * w * w * th.cos()
                - l * phidd * phi.sin()
                - l * phid * phid * phi.cos(); // Eq. 7
            assert!((G.phi_dot(th, w) - phid).abs() < 1e-12);
            assert!((G.phi_ddot(th, w, a) - phidd).abs() < 1e-10);
            assert!((G.slider_velocity(th, w) - vb).abs() < 1e-13);
            assert!((G.slider_acceleration(th, w, a) - ab).abs() < 1e-11);
        }
    }

    #[test]
    fn dead_centres() {
        let bdc = G.at(std::f64::consts::PI);
        assert!((bdc.x_b - (G.l - G.r)).abs() < 1e-15);
        assert!(bdc.dx_b.abs() < 1e-17);
    }
}
