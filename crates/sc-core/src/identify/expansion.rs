//! The equation error of Eq. 36 for a plain template (no effect but crank_viscous_damping),
//! expanded in powers of `q = 1/sqrt(l^2 - r^2 sin^2(theta))` so that everything that depends
//! only on the data is computed once: the paper RGA's fitness (Eq. 37a) then costs one square
//! root, one division, 17 multiplications and 13 additions per sample (before squaring).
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
//! coefficients times data columns (`Columns`); the coefficients of the `theta_dd` and
//! `theta_d^2` columns coincide up to `q^2` (B is half of A's slope), which merges them.
//! The tests keep the expansion equal to the general residual of [`crate::Model::residual`].

/// Partial sums per lane in the sums (four doubles: one AVX2 register).
const LANES: usize = 4;

/// Samples per block of the kernels (a multiple of [`LANES`]; 2 KiB of residuals).
const BLOCK: usize = 256;

/// `let name = &self.name[range];` for each column named: local slices of one length, so that
/// the kernels' loops index them without bounds checks and vectorise (a struct of slices, or
/// indexing the `Vec`s, measured 25 % slower).
macro_rules! cut {
    ($self:ident, $r:ident; $($col:ident),* $(,)?) => {
        $(let $col = &$self.$col[$r.clone()];)*
    };
}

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
    /// [`LANES`] samples, the tail of each block apart, in a fixed order. The same bits on
    /// every machine, with or without AVX2: every operation is an exactly rounded IEEE one
    /// (no fused multiply-add).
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

    /// The equation errors E_i (Eq. 36, N m) of samples `start..start + e.len()` into `e`.
    #[inline(always)]
    fn residuals(&self, c: &Coefficients, start: usize, e: &mut [f64]) {
        // Local slices of e's length: the loop vectoriser needs the bounds proven and the
        // columns in registers.
        let n = e.len();
        let r = start..start + n;
        cut!(self, r; s2, alpha, q0_mass, cos, omega, y0, slider, q1_mass, q1_slider, q2_mass,
            q2_rod, q3, q4_mass, q4_rod);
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

/// Sums of the normal equations of [`Columns::normal`], in the order of its `free` argument.
#[derive(Debug, Clone, Default)]
pub(crate) struct NormalSums {
    /// X^T X (upper triangle filled, a <= b).
    pub gram: [[f64; 4]; 4],
    /// X^T y.
    pub xty: [f64; 4],
    /// y^T y.
    pub yty: f64,
}

impl Columns {
    /// Normal equations of the regressor columns x_1, x_2, x_3 (the masses) and x_4 = theta_d
    /// (C_d) of Eq. 42/51 at the geometry r, l (m), g (m/s^2), for the columns listed in
    /// `free` (indices 0-3); `known` holds the values of the others (kg, N m s/rad; ignored
    /// for the free ones), whose terms move into y. The columns are the expansion's mass
    /// parts with unit masses, and `y = y0 - r (1 + k) f` minus the known terms, so
    /// `X p - y` is the residual of [`Columns::sse`].
    pub(crate) fn normal(
        &self,
        r: f64,
        l: f64,
        g: f64,
        known: [f64; 4],
        free: &[usize],
    ) -> NormalSums {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above).
                return unsafe { self.normal_avx2(r, l, g, known, free) };
            }
        }
        self.normal_body(r, l, g, known, free)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn normal_avx2(
        &self,
        r: f64,
        l: f64,
        g: f64,
        known: [f64; 4],
        free: &[usize],
    ) -> NormalSums {
        self.normal_body(r, l, g, known, free)
    }

    #[inline(always)]
    fn normal_body(&self, r: f64, l: f64, g: f64, known: [f64; 4], free: &[usize]) -> NormalSums {
        let mut known = known;
        for &k in free {
            known[k] = 0.0;
        }
        let unit = |k: usize| {
            let mut m = [0.0; 3];
            m[k] = 1.0;
            Coefficients::new(m, r, l, 0.0, g)
        };
        let (m2, m3) = (unit(1), unit(2));
        let half_r2 = 0.5 * r * r;
        let n = self.len();
        let mut x = [[0.0f64; BLOCK]; 3];
        let mut y = [0.0f64; BLOCK];
        let mut out = NormalSums::default();
        for start in (0..n).step_by(BLOCK) {
            let len = BLOCK.min(n - start);
            let [x1, x2, x3] = &mut x;
            let (x1, x2, x3, yb) = (
                &mut x1[..len],
                &mut x2[..len],
                &mut x3[..len],
                &mut y[..len],
            );
            let unit = Unit {
                m2: &m2,
                m3: &m3,
                half_r2,
                known,
            };
            self.mass_columns(&unit, start, x1, x2, x3, yb);
            let omega = &self.omega[start..start + len];
            let col = |k: usize| -> &[f64] {
                if k < 3 {
                    &x[k][..len]
                } else {
                    omega
                }
            };
            let yb = &y[..len];
            for (a, &ka) in free.iter().enumerate() {
                for (b, &kb) in free.iter().enumerate().skip(a) {
                    out.gram[a][b] += dot(col(ka), col(kb));
                }
                out.xty[a] += dot(col(ka), yb);
            }
            out.yty += dot(yb, yb);
        }
        out
    }

    /// The mass columns x_1, x_2, x_3 and y (see [`Columns::normal`]) of samples
    /// `start..start + y.len()`.
    #[inline(always)]
    fn mass_columns(
        &self,
        unit: &Unit,
        start: usize,
        x1: &mut [f64],
        x2: &mut [f64],
        x3: &mut [f64],
        y: &mut [f64],
    ) {
        let n = y.len();
        let r = start..start + n;
        let (m2, m3, half_r2, known) = (unit.m2, unit.m3, unit.half_r2, unit.known);
        let (x1, x2, x3) = (&mut x1[..n], &mut x2[..n], &mut x3[..n]);
        cut!(self, r; s2, alpha, q0_mass, cos, omega, y0, slider, q1_mass, q1_slider, q2_mass,
            q2_rod, q3, q4_mass, q4_rod);
        let c = m2;
        for i in 0..n {
            let q = 1.0 / (c.ll - c.r2 * s2[i]).sqrt();
            let a = half_r2 * alpha[i];
            let b = c.p0 * alpha[i]
                + c.p2 * q0_mass[i]
                + c.gravity * cos[i]
                + q * (c.p3 * q1_mass[i]
                    + q * (c.p4 * q2_mass[i]
                        + c.p5 * q2_rod[i]
                        + q * (c.q3 * q3[i] + q * (c.q4 * q4_mass[i] + c.q5 * q4_rod[i]))));
            let d = m3.p2 * q0_mass[i]
                + q * (m3.p3 * q1_mass[i]
                    + q * (m3.p4 * q2_mass[i] + q * (m3.q3 * q3[i] + q * (m3.q4 * q4_mass[i]))));
            x1[i] = a;
            x2[i] = b;
            x3[i] = d;
            y[i] = y0[i]
                - c.r * slider[i]
                - q * (c.r2 * q1_slider[i])
                - known[0] * a
                - known[1] * b
                - known[2] * d
                - known[3] * omega[i];
        }
    }
}

/// The unit-mass coefficients and known values of [`Columns::mass_columns`].
struct Unit<'a> {
    /// Coefficients of m2 = 1 (the others 0).
    m2: &'a Coefficients,
    /// Coefficients of m3 = 1.
    m3: &'a Coefficients,
    /// r^2/2, m^2 (x_1 = r^2/2 theta_dd).
    half_r2: f64,
    /// Values of the known columns (0 for the free ones).
    known: [f64; 4],
}

/// The dot product of `a` and `b` (same length) in [`LANES`] partial sums, then the tail.
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; LANES];
    let (ca, cb) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(u, v)| u * v)
        .sum();
    for (u, v) in ca.zip(cb) {
        for j in 0..LANES {
            acc[j] += u[j] * v[j];
        }
    }
    acc.iter().sum::<f64>() + tail
}

impl Columns {
    /// Every sample's equation error E_i (Eq. 36, N m) into `e` (as [`Columns::sse`] computes
    /// them; the same bits with or without AVX2).
    pub(crate) fn residuals_into(&self, c: &Coefficients, e: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above).
                return unsafe { self.residuals_into_avx2(c, e) };
            }
        }
        self.residuals_into_body(c, e)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn residuals_into_avx2(&self, c: &Coefficients, e: &mut [f64]) {
        self.residuals_into_body(c, e)
    }

    #[inline(always)]
    fn residuals_into_body(&self, c: &Coefficients, e: &mut [f64]) {
        for start in (0..self.len()).step_by(BLOCK) {
            let end = (start + BLOCK).min(self.len());
            self.residuals(c, start, &mut e[start..end]);
        }
    }
}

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
    /// for the sum of squares and the normal equations,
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
            let known = [0.2, 0.3, 0.6, 3e-4];
            let free = [2, 0, 3];
            let (fast, base) = (
                cols.normal(0.03, 0.2, 9.81, known, &free),
                cols.normal_body(0.03, 0.2, 9.81, known, &free),
            );
            let bits = |n: &NormalSums| {
                let mut b: Vec<u64> = n.gram.iter().flatten().map(|v| v.to_bits()).collect();
                b.extend(n.xty.iter().map(|v| v.to_bits()));
                b.push(n.yty.to_bits());
                b
            };
            assert_eq!(bits(&fast), bits(&base), "n = {}", cols.len());
        }
    }
}
