//! Reading an encoder's angle: the lattice of counts it lies on, exactly (a quantised angle)
//! or under additive noise (a quantised angle with electrical noise on top), and the centring
//! of each count (docs/formats.md#measurement-effects).

use std::collections::HashMap;
use std::f64::consts::{PI, TAU};

use rayon::prelude::*;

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
    // A divisor finer than u32::MAX counts per revolution ends the search (an angle off any
    // lattice gets there within a few steps; Euclid's loop would start again from the next
    // step).
    let finest = 2.0 * PI / f64::from(u32::MAX);
    let q = steps.iter().copied().try_fold(steps[0], |q, d| {
        let g = gcd(q, d);
        (g >= finest).then_some(g)
    })?;
    let n = (2.0 * PI / q).round();
    if !(2.0..=f64::from(u32::MAX)).contains(&n) {
        return None;
    }
    let q_n = 2.0 * PI / n;
    ((q_n / q - 1.0).abs() < 1e-6 && whole(q_n)).then_some(n as u32)
}

/// An angle's encoder lattice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lattice {
    /// Counts per revolution N (a count is 2 pi / N rad).
    pub counts: u32,
    /// Standard deviation of the noise on top of the counts, rad (0 on an exact lattice).
    pub noise: f64,
}

impl Lattice {
    /// Read `theta`, counts on this lattice, as the middle of each count: half a count added.
    pub fn centre(&self, theta: &mut [f64]) {
        let half = PI / f64::from(self.counts);
        theta.iter_mut().for_each(|t| *t += half);
    }

    /// The note of a trace read as the middle of each count ([`centre_counts`]).
    pub fn note(&self) -> String {
        let under = match self.noise > 0.0 {
            true => format!(" under noise of about {:.1e} rad", self.noise),
            false => String::new(),
        };
        format!(
            "theta lies on an encoder lattice of {} counts per revolution{under}: read as the \
             middle of each count (half a count, {:.3e} rad, added)",
            self.counts,
            PI / f64::from(self.counts)
        )
    }
}

/// Counts per revolution that [`noisy_lattice`] tries: powers of two (64 to 2^22), and 1, 2,
/// 2.5, 3.6, 4, 5 and 8 times powers of ten (100 to 10^6): the resolutions encoders are sold
/// in, with quadrature decoding (4 times the lines) included.
pub fn common_counts() -> Vec<u32> {
    let mut out: Vec<u32> = (6..=22).map(|k| 1u32 << k).collect();
    for j in 2..=6 {
        for m in [10u32, 20, 25, 36, 40, 50, 80] {
            out.push(m * 10u32.pow(j) / 10);
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// Most samples [`noisy_lattice`] uses (evenly strided beyond this).
const LATTICE_SAMPLES: usize = 20_000;

/// The mean resultant length |mean(exp(i f theta))| of the angle at spatial frequency `f`
/// (cycles per radian times 2 pi: f = N for a lattice of N counts).
///
/// The phase f theta is reduced to one cycle before its sine and cosine: f theta reaches 10^8
/// rad at fine lattices, where the sine's own exact reduction costs several times the sine.
fn resultant(theta: &[f64], f: f64) -> f64 {
    let cycles_per_rad = f / TAU;
    let (s, c) = theta.iter().fold((0.0, 0.0), |(s, c), t| {
        let x = t * cycles_per_rad;
        // x less its integer part (a cast: `round` is a library call without SSE4.1).
        let (a, b) = (TAU * (x - (x as i64) as f64)).sin_cos();
        (s + a, c + b)
    });
    (s * s + c * c).sqrt() / theta.len() as f64
}

/// How [`integer_resultants`] raises exp(i theta) to every count: an addition chain. Slot 0
/// holds exponent 1; step k makes slot k + 1, of exponent `exponents[a] + exponents[b]`, as the
/// product of slots a and b (a square where a = b). The powers of two come first (each the
/// square of the one before), then each count in ascending order, as one product of two
/// exponents already made where there are two such, else as the largest exponent below it
/// times a chain for the rest. The common counts (m times powers of ten) then share most of
/// their products: 73 products per sample for the 52 [`common_counts`], against 192 by their
/// binary digits. Every count must be at least 1.
struct Chain {
    /// The exponent of each slot.
    exponents: Vec<u64>,
    /// The two slots whose product makes slot k + 1.
    steps: Vec<(usize, usize)>,
    /// The slot of each count, in the order given.
    slots: Vec<usize>,
    /// The slot of each exponent made.
    index: HashMap<u64, usize>,
}

impl Chain {
    fn new(counts: &[u32]) -> Chain {
        let mut chain = Chain {
            exponents: vec![1],
            steps: Vec::new(),
            slots: Vec::new(),
            index: HashMap::from([(1, 0)]),
        };
        let top = counts.iter().copied().max().map_or(1, u64::from);
        while let Some(&last) = chain.exponents.last().filter(|&&e| 2 * e <= top) {
            let k = chain.exponents.len() - 1;
            chain.push(2 * last, k, k);
        }
        let mut sorted: Vec<u64> = counts.iter().map(|&n| u64::from(n)).collect();
        sorted.sort_unstable();
        for n in sorted {
            chain.make(n);
        }
        chain.slots = counts
            .iter()
            .map(|&n| chain.slot(u64::from(n)).unwrap_or(0))
            .collect();
        chain
    }

    fn slot(&self, e: u64) -> Option<usize> {
        self.index.get(&e).copied()
    }

    fn push(&mut self, e: u64, a: usize, b: usize) -> usize {
        self.exponents.push(e);
        self.steps.push((a, b));
        self.index.insert(e, self.exponents.len() - 1);
        self.exponents.len() - 1
    }

    /// The slot of exponent `n` (at least 1), made if it is not there yet.
    fn make(&mut self, n: u64) -> usize {
        if let Some(k) = self.slot(n) {
            return k;
        }
        let pair = self
            .exponents
            .iter()
            .enumerate()
            .find_map(|(a, &e)| (e < n).then(|| self.slot(n - e).map(|b| (a, b))).flatten());
        if let Some((a, b)) = pair {
            return self.push(n, a, b);
        }
        // The largest exponent below n (slot 0 holds 1, so there is one), times the rest.
        let (a, e) = self
            .exponents
            .iter()
            .copied()
            .enumerate()
            .filter(|&(_, e)| e < n)
            .max_by_key(|&(_, e)| e)
            .unwrap_or((0, 1));
        let b = self.make(n - e);
        self.push(n, a, b)
    }
}

/// [`resultant`] at every integer frequency of `counts` at once, from one sine and cosine per
/// sample: exp(i N theta) is a product of powers of exp(i theta) along an addition chain
/// ([`Chain`]), made anew for each sample. A chain of products up to exponent N leaves a
/// relative error of about N times the unit round-off, a phase error of N ulps like that of
/// the product N theta itself, far below what a mean resultant needs.
fn integer_resultants(theta: &[f64], counts: &[u32]) -> Vec<f64> {
    let chain = Chain::new(counts);
    // Fixed chunks, summed in order below: the same result for any thread count. Within a
    // chunk, LANES samples at a time, lane by lane (the compiler's vector instructions), a
    // short last block padded with zeros (which add nothing).
    const LANES: usize = 8;
    let zero = [0.0f64; LANES];
    let chunk = |part: &[f64]| {
        let mut sums = vec![(zero, zero); counts.len()];
        let mut powers = vec![(zero, zero); chain.exponents.len()];
        for block in part.chunks(LANES) {
            let mut first = (zero, zero);
            for (l, t) in block.iter().enumerate() {
                // exp(i t), its angle reduced to one turn first.
                let turns = t / TAU;
                let (s, c) = (TAU * (turns - (turns as i64) as f64)).sin_cos();
                (first.0[l], first.1[l]) = (c, s);
            }
            powers[0] = first;
            for (k, &(a, b)) in chain.steps.iter().enumerate() {
                let ((pr, pi), (qr, qi)) = (powers[a], powers[b]);
                let mut z = (zero, zero);
                for l in 0..LANES {
                    z.0[l] = pr[l] * qr[l] - pi[l] * qi[l];
                    z.1[l] = pr[l] * qi[l] + pi[l] * qr[l];
                }
                powers[k + 1] = z;
            }
            for (sum, &k) in sums.iter_mut().zip(&chain.slots) {
                let (zr, zi) = powers[k];
                for l in 0..LANES {
                    sum.0[l] += zr[l];
                    sum.1[l] += zi[l];
                }
            }
        }
        sums.into_iter()
            .map(|(r, i)| (r.iter().sum::<f64>(), i.iter().sum::<f64>()))
            .collect::<Vec<_>>()
    };
    let sums: Vec<Vec<(f64, f64)>> = if crate::parallel::pays(theta.len() * counts.len()) {
        theta.par_chunks(512).map(chunk).collect()
    } else {
        theta.chunks(512).map(chunk).collect()
    };
    let mut total = vec![(0.0f64, 0.0f64); counts.len()];
    for part in sums {
        for (t, p) in total.iter_mut().zip(part) {
            t.0 += p.0;
            t.1 += p.1;
        }
    }
    total
        .into_iter()
        .map(|(c, s)| (c * c + s * s).sqrt() / theta.len() as f64)
        .collect()
}

/// The encoder lattice of an angle measured with noise on top of its counts, among the
/// [`common_counts`]: a lattice of N counts with Gaussian noise sigma gives the mean resultant
/// length R = |mean(exp(i N theta))| = exp(-N^2 sigma^2 / 2), far above the 1/sqrt(n) of an
/// angle off any lattice. It is found when R is at least 0.2 and 8/sqrt(n), and a peak: 4
/// times R at 0.71 N and at 1.37 N (an angle that dwells long at one place has a large R at
/// every frequency, falling with it). Of the lattices found the one with the largest R (the
/// coarsest) is taken, and sigma = sqrt(-2 ln R) / N. None with fewer than 100 samples.
pub fn noisy_lattice(theta: &[f64]) -> Option<Lattice> {
    if theta.len() < 100 || !theta.iter().all(|t| t.is_finite()) {
        return None;
    }
    let stride = theta.len().div_ceil(LATTICE_SAMPLES);
    let th: Vec<f64> = theta.iter().step_by(stride).copied().collect();
    let floor = 8.0 / (th.len() as f64).sqrt();
    let counts = common_counts();
    let heights = integer_resultants(&th, &counts);
    // The peak test only where the height test passes (most lattices fail it).
    let tall: Vec<(u32, f64)> = counts
        .into_iter()
        .zip(heights)
        .filter(|&(_, r)| r >= 0.2_f64.max(floor))
        .collect();
    let peak = |&(n, r): &(u32, f64)| {
        let f = f64::from(n);
        r > 4.0 * resultant(&th, 0.71 * f).max(resultant(&th, 1.37 * f))
    };
    let peaks: Vec<bool> = if crate::parallel::pays(2 * tall.len() * th.len()) {
        tall.par_iter().map(peak).collect()
    } else {
        tall.iter().map(peak).collect()
    };
    tall.into_iter()
        .zip(peaks)
        .filter_map(|(found, is_peak)| is_peak.then_some(found))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(n, r)| Lattice {
            counts: n,
            noise: (-2.0 * r.ln()).max(0.0).sqrt() / f64::from(n),
        })
}

/// The lattice of an angle: exact ([`encoder_counts`]), else under noise ([`noisy_lattice`]).
pub fn lattice(theta: &[f64]) -> Option<Lattice> {
    match encoder_counts(theta) {
        Some(counts) => Some(Lattice { counts, noise: 0.0 }),
        None => noisy_lattice(theta),
    }
}

/// Read an angle that lies on an encoder's lattice ([`lattice`], exact or under noise) as the
/// middle of each count: an incremental encoder reports the count it has reached (the angle
/// rounded down, as [`crate::measure::Measurement`] does), so the angle is on average half a
/// count above it. Left as it is, that half count is an offset of the crank angle, which
/// gravity and the geometry turn into a torque a model would have to invent. Returns the
/// lattice.
pub fn centre_counts(theta: &mut [f64]) -> Option<Lattice> {
    let lat = lattice(theta)?;
    lat.centre(theta);
    Some(lat)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::tests::truth;
    use crate::measure::Measurement;
    use crate::trace::Trace;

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
            .all(|w| w[1] - w[0] > 64.0 * 2.0 * PI / 4096.0));
        assert_eq!(encoder_counts(&coarse), Some(4096));
        // Centred: half a count up, the lattice kept, and the mean error gone.
        let m = Measurement {
            counts_per_rev: Some(4096),
            ..Measurement::default()
        };
        let mut th = m.apply(&tr).theta;
        assert_eq!(centre_counts(&mut th).map(|l| l.counts), Some(4096));
        let bias = th.iter().zip(&tr.theta).map(|(a, b)| a - b).sum::<f64>() / th.len() as f64;
        assert!(bias.abs() < 0.1 * 2.0 * PI / 4096.0, "{bias}");
    }

    /// Under noise smaller than a count, the lattice is still found, with the noise's level;
    /// an angle off any lattice, noisy or at rest for long, has none.
    /// The resultants from the power table equal the direct ones (a sine per sample and
    /// frequency) at every lattice tried, on and off a lattice.
    #[test]
    fn the_power_table_gives_the_direct_resultants() {
        let tr = truth();
        for m in [
            Measurement {
                counts_per_rev: Some(4096),
                theta_noise: 2e-4,
                ..Measurement::default()
            },
            Measurement::default(),
        ] {
            let th = m.apply(&tr).theta;
            let counts = common_counts();
            for (n, r) in counts.iter().zip(integer_resultants(&th, &counts)) {
                let direct = resultant(&th, f64::from(*n));
                assert!((r - direct).abs() < 1e-8, "{n}: {r} {direct}");
            }
        }
    }

    /// The addition chain makes every count, each slot the sum of the two it multiplies, in
    /// fewer than half the products of the binary method.
    #[test]
    fn the_chain_makes_every_count_in_few_products() {
        let counts = common_counts();
        let chain = Chain::new(&counts);
        assert_eq!(chain.exponents[0], 1);
        for (k, &(a, b)) in chain.steps.iter().enumerate() {
            assert!(a <= k && b <= k, "step {k} uses a later slot");
            assert_eq!(
                chain.exponents[k + 1],
                chain.exponents[a] + chain.exponents[b]
            );
        }
        for (&n, &slot) in counts.iter().zip(&chain.slots) {
            assert_eq!(chain.exponents[slot], u64::from(n));
        }
        let binary: u32 = 22 + counts.iter().map(|n| n.count_ones() - 1).sum::<u32>();
        assert!(
            2 * chain.steps.len() < binary as usize,
            "{} {binary}",
            chain.steps.len()
        );
        // Any counts, in any order, repeated.
        let odd = [7u32, 3, 1, 7, 1000, 999];
        let chain = Chain::new(&odd);
        for (&n, &slot) in odd.iter().zip(&chain.slots) {
            assert_eq!(chain.exponents[slot], u64::from(n));
        }
    }

    /// Long enough for the pool ([`crate::parallel::pays`]), the resultants are the same bits
    /// on one thread and on two.
    #[test]
    fn the_resultants_are_the_same_on_any_thread_count() {
        let counts = common_counts();
        let th: Vec<f64> = (0..5000)
            .map(|i| 0.37 * i as f64 + (i as f64).sin())
            .collect();
        assert!(th.len() * counts.len() >= crate::parallel::MIN_PARALLEL_WORK);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| integer_resultants(&th, &counts))
        };
        let (one, two) = (run(1), run(2));
        assert!(one
            .iter()
            .zip(&two)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
    }

    #[test]
    fn a_lattice_is_found_under_noise() {
        let tr = truth();
        for (n, sigma) in [(4096u32, 2e-4), (1000, 1e-3), (8192, 5e-5)] {
            let m = Measurement {
                counts_per_rev: Some(n),
                theta_noise: sigma,
                seed: 3,
                ..Measurement::default()
            };
            let th = m.apply(&tr).theta;
            assert_eq!(encoder_counts(&th), None);
            let lat = noisy_lattice(&th).expect("found");
            assert_eq!(lat.counts, n);
            assert!((lat.noise / sigma - 1.0).abs() < 0.15, "{n}: {}", lat.noise);
            assert_eq!(lattice(&th), Some(lat));
        }
        // Noise of half a count hides it.
        let m = Measurement {
            counts_per_rev: Some(4096),
            theta_noise: 0.5 * 2.0 * PI / 4096.0,
            seed: 3,
            ..Measurement::default()
        };
        assert_eq!(noisy_lattice(&m.apply(&tr).theta), None);
        // Off any lattice: noisy, and dwelling (at rest for half the record, then moving).
        let noisy = Measurement {
            theta_noise: 2e-4,
            seed: 3,
            ..Measurement::default()
        };
        assert_eq!(noisy_lattice(&noisy.apply(&tr).theta), None);
        let dwell: Vec<f64> = (0..2000)
            .map(|i| {
                if i < 1000 {
                    0.3
                } else {
                    0.3 + 1e-3 * (i - 1000) as f64
                }
            })
            .collect();
        assert_eq!(noisy_lattice(&dwell), None);
        assert_eq!(
            noisy_lattice(
                &noisy
                    .apply(&Trace {
                        theta: dwell.clone(),
                        ..tr.clone()
                    })
                    .theta[..2000]
            ),
            None
        );
        // The exact lattice wins where there is one.
        let exact = Measurement {
            counts_per_rev: Some(4096),
            ..Measurement::default()
        };
        assert_eq!(
            lattice(&exact.apply(&tr).theta),
            Some(Lattice {
                counts: 4096,
                noise: 0.0
            })
        );
    }

    /// Centring under noise removes the half-count bias too.
    #[test]
    fn centring_under_noise_removes_the_bias() {
        let tr = truth();
        let q = 2.0 * PI / 4096.0;
        let m = Measurement {
            counts_per_rev: Some(4096),
            theta_noise: 2e-4,
            seed: 5,
            ..Measurement::default()
        };
        let mut th = m.apply(&tr).theta;
        let bias = |th: &[f64]| {
            th.iter().zip(&tr.theta).map(|(a, b)| a - b).sum::<f64>() / th.len() as f64
        };
        assert!((bias(&th) + 0.5 * q).abs() < 0.1 * q, "{}", bias(&th));
        assert_eq!(centre_counts(&mut th).map(|l| l.counts), Some(4096));
        assert!(bias(&th).abs() < 0.1 * q, "{}", bias(&th));
    }
}
