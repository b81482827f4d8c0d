//! The classical fourth-order Runge-Kutta step (the paper's integrator, Sec. 2.4 after Eq. 35).

use nalgebra::SVector;

use super::{Stepper, System};

/// Classical RK4: k1 = f(t, y), k2 = f(t + h/2, y + h k1/2), k3 = f(t + h/2, y + h k2/2),
/// k4 = f(t + h, y + h k3), y1 = y + h (k1 + 2 k2 + 2 k3 + k4)/6.
pub(crate) struct Rk4;

impl<const N: usize> Stepper<N> for Rk4 {
    const STAGES: u64 = 4;

    #[inline]
    fn step<S: System<N>>(
        &self,
        sys: &S,
        t: f64,
        y: &SVector<f64, N>,
        h: f64,
        t_cap: f64,
        mode: S::Mode,
    ) -> (SVector<f64, N>, f64) {
        let (t_mid, t_end) = ((t + 0.5 * h).min(t_cap), (t + h).min(t_cap));
        let k1 = sys.derivative(t, y, mode);
        let k2 = sys.derivative(t_mid, &(y + k1 * (0.5 * h)), mode);
        let k3 = sys.derivative(t_mid, &(y + k2 * (0.5 * h)), mode);
        let k4 = sys.derivative(t_end, &(y + k3 * h), mode);
        (y + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0), 0.0)
    }
}
