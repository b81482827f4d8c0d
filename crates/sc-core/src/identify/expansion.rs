//! The equation error of Eq. 36 for a plain template (no effect but crank_viscous_damping),
//! expanded in powers of `q = 1/sqrt(l^2 - r^2 sin^2(theta))` so that everything that depends
//! only on the data is computed once: the paper RGA's fitness (Eq. 37a) then costs one square
//! root, one division, 17 multiplications and 13 additions per sample.
//!
//! # Derivation
//!
//! Write `s = sin(theta)`, `c = cos(theta)`, `k = r c q` (Eq. 5's `phi'`) and
//! `k' = -r (l^2 - r^2) s q^3`. With the disk (A.2), the rod (A.3) and the slider (A.4) the
//! inertia of Eq. 35 without `J_m` is
//!
//! `A = m1 r^2/2 + m2 r^2 c^2/4 + r^2 s^2 T + m2 (l^2/12) k^2`,
//! `T = m2 (1 + k/2)^2 + m3 (1 + k)^2 = c0 + c1 k + e2 k^2`
//!
//! with `c0 = m2 + m3`, `c1 = m2 + 2 m3`, `e2 = m2/4 + m3`, and half its slope is
//!
//! `B = r^2 s c (T - m2/4) + k' (r^2 s^2 (d0 + e2 k) + m2 (l^2/12) k)`, `d0 = m2/2 + m3`.
//!
//! The slider terms of Eq. 35 are `-F_E x_B' + f_b |x_B'| sgn(theta_dot)` with
//! `x_B' = -r s (1 + k)`; since `|k| <= r/l < 1`, `1 + k > 0`, so they are
//! `r (1 + k) f` with the data column `f = f_e s + f_b |s| sgn(theta_dot)`. So
//!
//! `E = A theta_dd + B theta_d^2 + m2 g r c/2 + C_d theta_d - y0 + r (1 + k) f`
//!
//! with `y0 = K_t i_q - B_m theta_d - J_m theta_dd`. Putting `k`, `k^2 = r^2 c^2 q^2`,
//! `k' = -r (l^2 - r^2) s q^3` in and collecting powers of `q` gives
//! `E = t0 + q (t1 + q (t2 + q (t3 + q t4)))` where every `t_j` is a sum of parameter
//! coefficients times data columns ([`Columns`]); the coefficients of the `theta_dd` and
//! `theta_d^2` columns coincide up to `q^2` (B is half of A's slope), which merges them.
//! The tests keep the expansion equal to the general residual of [`crate::Model::residual`].

/// The data-only columns of the expansion (structure of arrays, one entry per sample).
#[derive(Debug, Clone, Default)]
pub(crate) struct Columns {
    /// s^2.
    s2: Vec<f64>,
    /// theta_dd, rad/s^2.
    alpha: Vec<f64>,
    /// s^2 theta_dd + s c theta_d^2.
    q0_mass: Vec<f64>,
    /// c.
    cos: Vec<f64>,
    /// theta_d, rad/s.
    omega: Vec<f64>,
    /// y0 = K_t i_q - B_m theta_d - J_m theta_dd, N m.
    y0: Vec<f64>,
    /// f = f_e s + f_b |s| sgn(theta_dot), N.
    slider: Vec<f64>,
    /// s^2 c theta_dd + s c^2 theta_d^2.
    q1_mass: Vec<f64>,
    /// c f, N.
    q1_slider: Vec<f64>,
    /// s^2 c^2 theta_dd + s c^3 theta_d^2.
    q2_mass: Vec<f64>,
    /// c^2 theta_dd.
    q2_rod: Vec<f64>,
    /// s^3 theta_d^2.
    q3: Vec<f64>,
    /// s^3 c theta_d^2.
    q4_mass: Vec<f64>,
    /// s c theta_d^2.
    q4_rod: Vec<f64>,
}

/// One sample's inputs to [`Columns::push`].
pub(crate) struct Sample {
    /// sin(theta).
    pub sin: f64,
    /// cos(theta).
    pub cos: f64,
    /// theta_d, rad/s.
    pub omega: f64,
    /// theta_dd, rad/s^2.
    pub alpha: f64,
    /// y0, N m.
    pub y0: f64,
}

impl Columns {
    /// Append one sample; `f_b`, `f_e` (N) are the template's slider friction and push.
    pub(crate) fn push(&mut self, x: &Sample, f_b: f64, f_e: f64) {
        let (s, c, a) = (x.sin, x.cos, x.alpha);
        let w2 = x.omega * x.omega;
        let sgn = if x.omega > 0.0 {
            1.0
        } else if x.omega < 0.0 {
            -1.0
        } else {
            0.0
        };
        let f = f_e * s + f_b * s.abs() * sgn;
        self.s2.push(s * s);
        self.alpha.push(a);
        self.q0_mass.push(s * s * a + s * c * w2);
        self.cos.push(c);
        self.omega.push(x.omega);
        self.y0.push(x.y0);
        self.slider.push(f);
        self.q1_mass.push(s * s * c * a + s * c * c * w2);
        self.q1_slider.push(c * f);
        self.q2_mass.push(s * s * c * c * a + s * c * c * c * w2);
        self.q2_rod.push(c * c * a);
        self.q3.push(s * s * s * w2);
        self.q4_mass.push(s * s * s * c * w2);
        self.q4_rod.push(s * c * w2);
    }

    /// Number of samples.
    pub(crate) fn len(&self) -> usize {
        self.s2.len()
    }

    /// Sum of squared equation errors for `c`, N^2 m^2: per-lane partial sums over groups of
    /// [`LANES`] samples, the tail of each block apart, in a fixed order (the same bits on every machine,
    /// with or without AVX2: every operation is an exactly rounded IEEE one, no fused
    /// multiply-add).
    pub(crate) fn sse(&self, c: &Coefficients) -> f64 {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above).
                return unsafe { self.sse_avx2(c) };
            }
        }
        self.sse_body(c)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn sse_avx2(&self, c: &Coefficients) -> f64 {
        self.sse_body(c)
    }

    #[inline(always)]
    fn sse_body(&self, c: &Coefficients) -> f64 {
        let n = self.len();
        // Residuals of a block into a buffer that stays in L1 (a branch-free map, which the
        // loop vectoriser turns into AVX2), then their squares into LANES partial sums.
        let mut buf = [0.0f64; BLOCK];
        let mut acc = [0.0f64; LANES];
        let mut tail = 0.0;
        for start in (0..n).step_by(BLOCK) {
            let e = &mut buf[..BLOCK.min(n - start)];
            self.residuals(c, start, e);
            let chunks = e.chunks_exact(LANES);
            tail += chunks.remainder().iter().map(|v| v * v).sum::<f64>();
            for ch in chunks {
                for j in 0..LANES {
                    acc[j] += ch[j] * ch[j];
                }
            }
        }
        acc.iter().sum::<f64>() + tail
    }
}

/// Samples per block of [`Columns::sse`] (a multiple of [`LANES`]; 2 KiB of residuals).
const BLOCK: usize = 256;

impl Columns {
    /// The equation errors E_i (Eq. 36, N m) of samples `start..start + e.len()` into `e`.
    #[inline(always)]
    fn residuals(&self, c: &Coefficients, start: usize, e: &mut [f64]) {
        // Local slices of e's length: the loop vectoriser needs the bounds proven and the
        // columns in registers.
        let n = e.len();
        let r = start..start + n;
        let (s2, alpha, q0_mass, cos, omega) = (
            &self.s2[r.clone()],
            &self.alpha[r.clone()],
            &self.q0_mass[r.clone()],
            &self.cos[r.clone()],
            &self.omega[r.clone()],
        );
        let (y0, slider, q1_mass, q1_slider, q2_mass) = (
            &self.y0[r.clone()],
            &self.slider[r.clone()],
            &self.q1_mass[r.clone()],
            &self.q1_slider[r.clone()],
            &self.q2_mass[r.clone()],
        );
        let (q2_rod, q3, q4_mass, q4_rod) = (
            &self.q2_rod[r.clone()],
            &self.q3[r.clone()],
            &self.q4_mass[r.clone()],
            &self.q4_rod[r.clone()],
        );
        for i in 0..n {
            let q = 1.0 / (c.ll - c.r2 * s2[i]).sqrt();
            let t0 = c.p0 * alpha[i] + c.p2 * q0_mass[i] + c.gravity * cos[i] + c.c_d * omega[i]
                - y0[i]
                + c.r * slider[i];
            let t1 = c.p3 * q1_mass[i] + c.r2 * q1_slider[i];
            let t2 = c.p4 * q2_mass[i] + c.p5 * q2_rod[i];
            let t3 = c.q3 * q3[i];
            let t4 = c.q4 * q4_mass[i] + c.q5 * q4_rod[i];
            e[i] = t0 + q * (t1 + q * (t2 + q * (t3 + q * t4)));
        }
    }
}

#[cfg(test)]
impl Columns {
    /// Every sample's equation error into `e` (as [`Columns::sse`] computes them).
    pub(crate) fn residuals_into(&self, c: &Coefficients, e: &mut [f64]) {
        for start in (0..self.len()).step_by(BLOCK) {
            let end = (start + BLOCK).min(self.len());
            self.residuals(c, start, &mut e[start..end]);
        }
    }
}

/// Partial sums per lane in [`Columns::sse`] (four doubles: one AVX2 register).
const LANES: usize = 4;

/// The parameter coefficients of the expansion for one candidate (see the module docs).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Coefficients {
    ll: f64,
    r: f64,
    r2: f64,
    p0: f64,
    p2: f64,
    p3: f64,
    p4: f64,
    p5: f64,
    q3: f64,
    q4: f64,
    q5: f64,
    gravity: f64,
    c_d: f64,
}

impl Coefficients {
    /// Masses m1, m2, m3 (kg), crank radius r and rod length l (m), C_d (N m s/rad) and
    /// g (m/s^2).
    pub(crate) fn new(m: [f64; 3], r: f64, l: f64, c_d: f64, g: f64) -> Self {
        let [m1, m2, m3] = m;
        let (ll, r2) = (l * l, r * r);
        let (r3, r4) = (r2 * r, r2 * r2);
        let rod = ll / 12.0;
        let slope = -r * (ll - r2);
        let (c1, e2, d0) = (m2 + 2.0 * m3, 0.25 * m2 + m3, 0.5 * m2 + m3);
        Coefficients {
            ll,
            r,
            r2,
            p0: 0.5 * m1 * r2 + 0.25 * m2 * r2,
            p2: r2 * (0.75 * m2 + m3),
            p3: r3 * c1,
            p4: r4 * e2,
            p5: m2 * rod * r2,
            q3: slope * r2 * d0,
            q4: slope * r3 * e2,
            q5: slope * m2 * rod * r,
            gravity: 0.5 * m2 * g * r,
            c_d,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX2 path and the baseline path give the same bits (the claim of [`Columns::sse`]),
    /// over lengths that leave every possible tail and span several blocks.
    #[test]
    fn avx2_and_baseline_paths_agree_bit_for_bit() {
        let mut cols = Columns::default();
        for i in 0..(3 * BLOCK + 7) {
            let t = 0.37 * i as f64;
            let x = Sample {
                sin: t.sin(),
                cos: t.cos(),
                omega: 30.0 * (0.011 * i as f64).sin(),
                alpha: 200.0 * (0.017 * i as f64).cos(),
                y0: 0.1 * (0.005 * i as f64).sin(),
            };
            cols.push(&x, 0.1, 0.3);
            let c = Coefficients::new([0.2, 0.3, 0.6], 0.03, 0.2, 3e-4, 9.81);
            let (fast, base) = (cols.sse(&c), cols.sse_body(&c));
            assert_eq!(fast.to_bits(), base.to_bits(), "n = {}", cols.len());
        }
    }
}
