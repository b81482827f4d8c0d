//! Unit tests of the differentiators, with the accuracy table.

use super::*;
use crate::{simulate, Input, Method, Params, SimOptions};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

/// Gaussian noise like 4096-count encoder quantisation: 2 pi / 4096 / sqrt(12) rad.
const THETA_NOISE: f64 = TAU / 4096.0 / 3.464_101_615_137_754_6;
/// Gaussian noise on a measured speed, rad/s.
const OMEGA_NOISE: f64 = 0.01;

fn run(params: &Params, spec: &str, dt: f64) -> Trace {
    let input = Input::parse(spec, 2.0).unwrap();
    let opts = SimOptions {
        dt,
        method: Method::adaptive(1e-12),
        ..SimOptions::default()
    };
    simulate(params, &input, &opts).unwrap().trace
}

/// The paper's Sec. 5.2 run (alpha has small corners at the slider's dead centres).
fn paper_run(dt: f64) -> Trace {
    run(&Params::paper(), "const:0.4", dt)
}

/// A smooth run: no slider friction, sine current.
fn smooth_run(dt: f64) -> Trace {
    let mut p = Params::paper();
    p.load.f_b = 0.0;
    run(&p, "sine:offset=0.3,amp=0.3,freq=2", dt)
}

/// Standard normal deviate by Box-Muller.
fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (TAU * u2).cos()
}

fn noisy(v: &[f64], sigma: f64, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    v.iter().map(|x| x + sigma * gauss(&mut rng)).collect()
}

fn rel_rms(est: &[f64], truth: &[f64]) -> f64 {
    assert_eq!(est.len(), truth.len());
    let e: f64 = est.iter().zip(truth).map(|(a, b)| (a - b).powi(2)).sum();
    let t: f64 = truth.iter().map(|b| b * b).sum();
    (e / t).sqrt()
}

/// Relative RMS errors of omega and alpha of `out` against `truth` on the trimmed samples.
fn errors(out: &Trace, truth: &Trace, m: usize) -> (f64, f64) {
    let n = truth.len();
    let w = &truth.omega.as_ref().unwrap()[m..n - m];
    let a = &truth.alpha.as_ref().unwrap()[m..n - m];
    (
        rel_rms(out.omega.as_ref().unwrap(), w),
        rel_rms(out.alpha.as_ref().unwrap(), a),
    )
}

/// Only theta (and iq) measured.
fn theta_only(truth: &Trace, sigma: f64, seed: u64) -> Trace {
    Trace {
        theta: noisy(&truth.theta, sigma, seed),
        omega: None,
        alpha: None,
        ..truth.clone()
    }
}

/// theta and omega measured, alpha not.
fn with_omega(truth: &Trace, sigma: f64, seed: u64) -> Trace {
    Trace {
        omega: Some(noisy(truth.omega.as_ref().unwrap(), sigma, seed)),
        alpha: None,
        ..truth.clone()
    }
}

// ---- coefficients ---------------------------------------------------------------------

const FILTERS: [(usize, usize); 10] = [
    (1, 2),
    (2, 2),
    (2, 3),
    (3, 4),
    (4, 6),
    (4, 8),
    (5, 5),
    (10, 3),
    (25, 6),
    (60, 4),
];

#[test]
fn coefficients_differentiate_polynomials_up_to_the_order_exactly() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let dt = 0.013;
    for (m, p) in FILTERS {
        let f = SgFilter::new(m, p).unwrap();
        // a random polynomial of degree p in (t - t_c), t_c = a few windows in
        let a: Vec<f64> = (0..=p).map(|_| 2.0 * rng.random::<f64>() - 1.0).collect();
        let n = 2 * m + 1 + 5;
        let tc = 1.7;
        let y: Vec<f64> = (0..n)
            .map(|i| {
                let x = (i as f64 - m as f64 - 2.0) * dt; // t - tc at sample i
                a.iter().rev().fold(0.0, |acc, c| acc * x + c) + 0.0 * tc
            })
            .collect();
        for deriv in 0..=p.min(2) {
            let out = f.apply(&y, deriv, dt);
            assert_eq!(out.len(), n - 2 * m);
            for (k, v) in out.iter().enumerate() {
                let x = (k as f64 - 2.0) * dt;
                // d^deriv/dx^deriv of sum a_i x^i
                let exact: f64 = (deriv..=p)
                    .map(|i| {
                        let fall: f64 = (0..deriv).map(|q| (i - q) as f64).product();
                        a[i] * fall * x.powi((i - deriv) as i32)
                    })
                    .sum();
                let scale = (0..=p).map(|i| a[i].abs()).sum::<f64>() / dt.powi(deriv as i32);
                assert!(
                    (v - exact).abs() <= 1e-9 * scale,
                    "m {m} p {p} deriv {deriv} sample {k}: {v} vs {exact}"
                );
            }
        }
    }
}

#[test]
fn coefficients_are_symmetric_or_antisymmetric_and_obey_the_sum_rules() {
    let dt = 0.002;
    for (m, p) in FILTERS {
        let f = SgFilter {
            half_window: m,
            order: p,
        };
        for deriv in 0..=p.min(3) {
            let c = f.coefficients(deriv, dt);
            assert_eq!(c.len(), 2 * m + 1);
            let sign = if deriv % 2 == 0 { 1.0 } else { -1.0 };
            for j in 1..=m {
                assert_eq!(c[m + j], sign * c[m - j], "m {m} p {p} deriv {deriv} j {j}");
            }
            // moments: sum_j c_j (j dt)^k / k! = [k == deriv] for k <= p (and k = p + 1 when
            // the parity of p + 1 differs from deriv's)
            let top = if (p + 1 + deriv) % 2 == 1 { p + 1 } else { p };
            for k in 0..=top {
                let kf: f64 = (1..=k).map(|q| q as f64).product();
                let moment: f64 = (0..=2 * m)
                    .map(|i| c[i] * ((i as f64 - m as f64) * dt).powi(k as i32) / kf)
                    .sum();
                let expect = if k == deriv { 1.0 } else { 0.0 };
                let scale: f64 = (0..=2 * m)
                    .map(|i| (c[i] * ((i as f64 - m as f64) * dt).powi(k as i32) / kf).abs())
                    .sum();
                assert!(
                    (moment - expect).abs() <= 1e-11 * scale.max(1.0),
                    "m {m} p {p} deriv {deriv} k {k}: {moment}"
                );
            }
        }
    }
}

#[test]
fn coefficients_match_the_classic_tables() {
    // Savitzky & Golay (1964), 5 points: quadratic first derivative (-2, -1, 0, 1, 2) / 10,
    // quadratic second derivative (2, -1, -2, -1, 2) / 7; 7-point quartic smoothing
    // (5, -30, 75, 131, 75, -30, 5) / 231.
    let cases: [(usize, usize, usize, Vec<f64>, f64); 3] = [
        (2, 2, 1, vec![-2.0, -1.0, 0.0, 1.0, 2.0], 10.0),
        (2, 2, 2, vec![2.0, -1.0, -2.0, -1.0, 2.0], 7.0),
        (
            3,
            4,
            0,
            vec![5.0, -30.0, 75.0, 131.0, 75.0, -30.0, 5.0],
            231.0,
        ),
    ];
    for (m, p, d, num, den) in cases {
        let c = SgFilter {
            half_window: m,
            order: p,
        }
        .coefficients(d, 1.0);
        for (c, e) in c.iter().zip(&num) {
            assert!(
                (c - e / den).abs() < 1e-14,
                "{m} {p} {d}: {c} vs {}",
                e / den
            );
        }
    }
    // and dt scales them as dt^-deriv
    let f = SgFilter {
        half_window: 2,
        order: 2,
    };
    let (c1, c01) = (f.coefficients(2, 1.0), f.coefficients(2, 0.1));
    for (a, b) in c1.iter().zip(&c01) {
        assert!((a * 100.0 - b).abs() < 1e-12);
    }
}

#[test]
fn degenerate_filters_do_not_panic() {
    // derivative beyond the order: zero
    let f = SgFilter {
        half_window: 3,
        order: 2,
    };
    assert!(f.coefficients(3, 1.0).iter().all(|&c| c == 0.0));
    // m = 0: identity
    let f0 = SgFilter {
        half_window: 0,
        order: 3,
    };
    assert_eq!(f0.coefficients(0, 1.0), vec![1.0]);
    assert_eq!(f0.coefficients(1, 1.0), vec![0.0]);
    assert_eq!(f0.apply(&[1.0, 2.0], 0, 1.0), vec![1.0, 2.0]);
    // window too short for the order: interpolation of order 2m
    let short = SgFilter {
        half_window: 1,
        order: 5,
    };
    let c = short.coefficients(1, 1.0);
    assert!((c[0] + 0.5).abs() < 1e-15 && c[1] == 0.0 && (c[2] - 0.5).abs() < 1e-15);
    assert!(SgFilter::new(1, 5).is_err());
    // signal shorter than the window
    assert!(SgFilter {
        half_window: 5,
        order: 2
    }
    .apply(&[1.0; 4], 1, 1.0)
    .is_empty());
    // bad dt gives non-finite numbers, no panic
    let _ = SgFilter {
        half_window: 2,
        order: 2,
    }
    .apply(&[1.0; 9], 1, 0.0);
    assert_eq!(estimate_noise(&[]), 0.0);
    assert_eq!(estimate_noise(&[1.0; 5]), 0.0);
}

// ---- noise ------------------------------------------------------------------------------

fn sci(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.1e}"))
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn noise_estimate_of_white_noise_and_of_clean_motion() {
    let white = noisy(&vec![3.0; 20_000], 0.5, 11);
    let s = estimate_noise(&white);
    println!("white noise 0.5: estimated {s:.4}");
    assert!((s / 0.5 - 1.0).abs() < 0.03, "{s}");

    let fine = paper_run(1e-3);
    let by_k = noise_by_order(&fine.theta);
    let noisy_est = estimate_noise(&theta_only(&fine, THETA_NOISE, 1).theta);
    let coarse_k = noise_by_order(&paper_run(2e-2).theta);
    let coarse = estimate_noise(&paper_run(2e-2).theta);
    println!("paper run, clean theta at 1 ms, k = 4..=12: {}", sci(&by_k));
    println!(
        "paper run, clean theta at 20 ms, k = 4..=12: {}",
        sci(&coarse_k)
    );
    println!(
        "paper run, theta at 1 ms with {THETA_NOISE:.2e} rad noise: estimated {noisy_est:.2e}"
    );
    // at 1 ms the motion's share is far below encoder noise already at k = 4
    assert!(by_k[0] < 1e-7 && by_k[2] < 1e-9, "{by_k:?}");
    assert!(estimate_noise(&fine.theta) < 1e-13);
    assert!((noisy_est / THETA_NOISE - 1.0).abs() < 0.1, "{noisy_est}");
    // at 20 ms it is not: the harmonics reach the Nyquist frequency
    assert!(coarse > 1e-3, "{coarse}");
    assert!(coarse_k[2] < 0.8 * coarse_k[0]);
}

// ---- complete_derivatives -----------------------------------------------------------------

/// One row of the accuracy table: (run, dt s, source, noisy, omega bound, alpha bound).
type Row = (&'static str, f64, &'static str, bool, f64, f64);

/// Bounds: the measured errors (printed by the test, copied to the module documentation)
/// with a margin of about 1.5. The noise is seeded, so the numbers are reproducible.
const ACCURACY: [Row; 20] = [
    ("paper", 1e-3, "theta", false, 1e-7, 2e-5),
    ("paper", 1e-3, "omega", false, 0.0, 3.5e-5),
    ("paper", 1e-3, "theta", true, 2.5e-3, 5e-2),
    ("paper", 1e-3, "omega", true, 0.0, 1.2e-2),
    ("paper", 1e-3, "counts", true, 2.5e-3, 5e-2),
    ("paper", 2e-2, "theta", false, 1e-2, 7e-2),
    ("paper", 2e-2, "omega", false, 0.0, 0.2),
    ("paper", 2e-2, "theta", true, 1e-2, 8e-2),
    ("paper", 2e-2, "omega", true, 0.0, 0.2),
    ("paper", 2e-2, "counts", true, 1e-2, 9e-2),
    ("smooth", 1e-3, "theta", false, 1e-9, 1e-8),
    ("smooth", 1e-3, "omega", false, 0.0, 3e-8),
    ("smooth", 1e-3, "theta", true, 4e-3, 6e-2),
    ("smooth", 1e-3, "omega", true, 0.0, 1.2e-2),
    ("smooth", 1e-3, "counts", true, 4e-3, 6.5e-2),
    ("smooth", 2e-2, "theta", false, 2.5e-2, 0.12),
    ("smooth", 2e-2, "omega", false, 0.0, 0.25),
    ("smooth", 2e-2, "theta", true, 2.5e-2, 0.12),
    ("smooth", 2e-2, "omega", true, 0.0, 0.25),
    ("smooth", 2e-2, "counts", true, 2.5e-2, 0.12),
];

/// The accuracy of the automatic choice: relative RMS errors of omega and alpha against the
/// simulated truth on the trimmed samples, for the paper's run and a smooth one, at 1 ms and
/// 20 ms, clean and noisy (theta: Gaussian 4.4e-4 rad, or true 4096-count quantisation
/// "counts"; omega: Gaussian 0.01 rad/s). Prints the table of the module documentation.
#[test]
fn accuracy_table() {
    println!("| run | dt | from | noise | m, p | omega rel. RMS error | alpha rel. RMS error |");
    println!("|---|---|---|---|---|---|---|");
    let mut failures = Vec::new();
    let q = TAU / 4096.0;
    let mut cache: Vec<(&str, f64, Trace)> = Vec::new();
    for (name, dt, from, noise, bound_w, bound_a) in ACCURACY {
        let truth = match cache.iter().find(|(n, d, _)| *n == name && *d == dt) {
            Some((_, _, t)) => t.clone(),
            None => {
                let t = if name == "paper" {
                    paper_run(dt)
                } else {
                    smooth_run(dt)
                };
                cache.push((name, dt, t.clone()));
                t
            }
        };
        let tr = match from {
            "theta" => theta_only(&truth, if noise { THETA_NOISE } else { 0.0 }, 1),
            "omega" => with_omega(&truth, if noise { OMEGA_NOISE } else { 0.0 }, 2),
            _ => Trace {
                theta: truth.theta.iter().map(|th| (th / q).round() * q).collect(),
                omega: None,
                alpha: None,
                ..truth.clone()
            },
        };
        let (out, rep) = complete_derivatives(&tr, WindowChoice::Auto).unwrap();
        assert_eq!(rep.trimmed, rep.half_window);
        assert!(rep.order == AUTO_ORDER || rep.order == 2 * rep.half_window);
        let (ew, ea) = errors(&out, &truth, rep.trimmed);
        let noise_text = match (from, noise) {
            (_, false) => "clean".to_string(),
            ("theta", true) => "4.4e-4 rad".to_string(),
            ("omega", true) => "0.01 rad/s".to_string(),
            _ => "4096 counts".to_string(),
        };
        let omega_text = if from == "omega" {
            "(measured)".to_string()
        } else {
            format!("{ew:.1e}")
        };
        println!(
            "| {name} | {} ms | {from} | {noise_text} | {}, {} | {omega_text} | {ea:.1e} |",
            dt * 1e3,
            rep.half_window,
            rep.order
        );
        for note in &rep.notes {
            println!("|   note: {note} |");
        }
        if from != "omega" && ew >= bound_w {
            failures.push(format!("{name} {dt} {from} {noise}: omega {ew:.2e}"));
        }
        if ea >= bound_a {
            failures.push(format!("{name} {dt} {from} {noise}: alpha {ea:.2e}"));
        }
        // short windows on clean data, wider ones on noisy data at 1 ms
        let m_min = AUTO_ORDER / 2 + 1;
        if !noise || dt > 1e-2 {
            assert_eq!(rep.half_window, m_min, "{name} {dt} {from} {noise}");
        } else {
            assert!(rep.half_window >= 4 * m_min, "{name} {dt} {from} {noise}");
        }
        // the coarse-sampling note appears exactly at 20 ms for theta
        if from != "omega" {
            let coarse = rep.notes.iter().any(|n| n.contains("coarse"));
            assert_eq!(
                coarse,
                dt > 1e-2,
                "{name} {dt} {from} {noise}: {:?}",
                rep.notes
            );
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn clean_1ms_omega_from_theta_within_1e_minus_6() {
    for truth in [paper_run(1e-3), smooth_run(1e-3)] {
        let (out, rep) =
            complete_derivatives(&theta_only(&truth, 0.0, 0), WindowChoice::Auto).unwrap();
        let (ew, _) = errors(&out, &truth, rep.trimmed);
        assert!(ew < 1e-6, "{ew}");
    }
}

#[test]
fn trims_every_channel_to_the_same_samples() {
    let truth = paper_run(1e-3);
    let tr = with_omega(&truth, OMEGA_NOISE, 3);
    let f = SgFilter::new(7, 3).unwrap();
    let (out, rep) = complete_derivatives(&tr, WindowChoice::Fixed(f)).unwrap();
    assert_eq!(rep.source, "alpha from measured omega");
    assert_eq!((rep.half_window, rep.order, rep.trimmed), (7, 3, 7));
    assert!((rep.dt - 1e-3).abs() < 1e-15);
    assert!(
        (rep.noise_rms / OMEGA_NOISE - 1.0).abs() < 0.1,
        "{}",
        rep.noise_rms
    );
    let n = tr.len();
    assert_eq!(out.len(), n - 14);
    assert_eq!(out.t[..], tr.t[7..n - 7]);
    assert_eq!(out.theta[..], tr.theta[7..n - 7]);
    assert_eq!(out.iq[..], tr.iq[7..n - 7]);
    assert_eq!(
        out.omega.as_ref().unwrap()[..],
        tr.omega.as_ref().unwrap()[7..n - 7]
    );
    assert_eq!(
        out.x_b.as_ref().unwrap()[..],
        tr.x_b.as_ref().unwrap()[7..n - 7]
    );
    assert_eq!(
        out.v_b.as_ref().unwrap()[..],
        tr.v_b.as_ref().unwrap()[7..n - 7]
    );
    assert_eq!(out.alpha.as_ref().unwrap().len(), n - 14);
    out.validate("out", 1).unwrap();

    // omega from theta, alpha measured and kept
    let tr = Trace {
        omega: None,
        ..truth.clone()
    };
    let (out, rep) = complete_derivatives(&tr, WindowChoice::Auto).unwrap();
    assert_eq!(rep.source, "omega from theta (alpha measured)");
    let m = rep.trimmed;
    assert_eq!(
        out.alpha.as_ref().unwrap()[..],
        truth.alpha.as_ref().unwrap()[m..n - m]
    );
    let (ew, _) = errors(&out, &truth, m);
    assert!(ew < 1e-6, "{ew}");
}

#[test]
fn nothing_to_do_when_both_are_measured() {
    let truth = paper_run(2e-2);
    let (out, rep) = complete_derivatives(&truth, WindowChoice::Auto).unwrap();
    assert_eq!(out, truth);
    assert_eq!(rep.trimmed, 0);
    assert_eq!(rep.half_window, 0);
    assert!(rep.source.starts_with("nothing"));
}

#[test]
fn errors_are_clear() {
    let truth = paper_run(1e-3);
    let mut tr = theta_only(&truth, 0.0, 0);
    tr.t[500] += 1e-4;
    let msg = complete_derivatives(&tr, WindowChoice::Auto)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("sample period is not uniform"), "{msg}");
    assert!(msg.contains("median 0.001"), "{msg}");

    let tr = theta_only(&truth, 0.0, 0);
    let low = SgFilter {
        half_window: 5,
        order: 1,
    };
    let msg = complete_derivatives(&tr, WindowChoice::Fixed(low))
        .unwrap_err()
        .to_string();
    assert_eq!(
        msg,
        "filter half_window = 5, order = 1: derivative 2 is needed, so the order must be \
         at least 2"
    );
    let tight = SgFilter {
        half_window: 1,
        order: 4,
    };
    let msg = complete_derivatives(&tr, WindowChoice::Fixed(tight))
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("too short for a polynomial of order 4"),
        "{msg}"
    );
    let wide = SgFilter {
        half_window: 2000,
        order: 4,
    };
    let msg = complete_derivatives(&tr, WindowChoice::Fixed(wide))
        .unwrap_err()
        .to_string();
    assert_eq!(
        msg,
        "2001 samples are too few: the filter window needs 4001"
    );

    let short = Trace {
        t: vec![0.0, 0.1, 0.2, 0.3, 0.4],
        theta: vec![0.0; 5],
        iq: vec![0.0; 5],
        ..Trace::default()
    };
    let msg = complete_derivatives(&short, WindowChoice::Auto)
        .unwrap_err()
        .to_string();
    assert_eq!(msg, "5 samples are too few: the filter window needs 9");
    let mut bad = short.clone();
    bad.theta[2] = f64::NAN;
    let msg = complete_derivatives(&bad, WindowChoice::Auto)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("column `theta`, sample 2: NaN is not finite"),
        "{msg}"
    );
    // a crank at rest: no noise, no motion; no panic, shortest window
    let rest = Trace {
        t: (0..50).map(|i| i as f64 * 0.01).collect(),
        theta: vec![1.0; 50],
        iq: vec![0.0; 50],
        ..Trace::default()
    };
    let (out, rep) = complete_derivatives(&rest, WindowChoice::Auto).unwrap();
    assert_eq!(rep.half_window, AUTO_ORDER / 2 + 1);
    assert!(out.omega.unwrap().iter().all(|&w| w == 0.0));
}

/// The automatic choice against the best fixed filter (orders 6 and 8, every half-window up
/// to 60) at 1, 5 and 20 ms, clean and noisy, from theta and from omega: its alpha error is
/// within 1.35 times the best one (measured: 1.00 to 1.30).
#[test]
fn auto_window_is_near_the_best_fixed_filter() {
    let mut worst: f64 = 1.0;
    for dt in [1e-3, 5e-3, 2e-2] {
        for truth in [paper_run(dt), smooth_run(dt)] {
            for noise in [false, true] {
                for from_theta in [true, false] {
                    let tr = if from_theta {
                        theta_only(&truth, if noise { THETA_NOISE } else { 0.0 }, 1)
                    } else {
                        with_omega(&truth, if noise { OMEGA_NOISE } else { 0.0 }, 2)
                    };
                    let (out, rep) = complete_derivatives(&tr, WindowChoice::Auto).unwrap();
                    let (_, auto) = errors(&out, &truth, rep.trimmed);
                    let mut best = f64::INFINITY;
                    for order in [6usize, 8] {
                        for m in order / 2..=60.min(truth.len() / 4) {
                            let f = SgFilter::new(m, order).unwrap();
                            let (o, _) = complete_derivatives(&tr, WindowChoice::Fixed(f)).unwrap();
                            best = best.min(errors(&o, &truth, m).1);
                        }
                    }
                    let ratio = auto / best;
                    println!(
                        "dt {dt} noise {noise} from {}: auto m {} p {} alpha {auto:.2e}, \
                         best {best:.2e}, ratio {ratio:.2}",
                        if from_theta { "theta" } else { "omega" },
                        rep.half_window,
                        rep.order
                    );
                    worst = worst.max(ratio);
                }
            }
        }
    }
    assert!(worst < 1.35, "{worst}");
}

/// Pooling takes no difference across the joins: white noise cut into stretches with large
/// jumps between them (a window's own offset and drift) gives the noise level, where the
/// stretches joined end to end give the jumps. One stretch pools to `estimate_noise` exactly.
#[test]
fn pooled_noise_ignores_the_joins_between_stretches() {
    let white = noisy(&vec![0.0; 4_000], 0.2, 3);
    let parts: Vec<Vec<f64>> = white
        .chunks(40)
        .enumerate()
        .map(|(k, c)| {
            c.iter()
                .enumerate()
                .map(|(i, v)| v + 50.0 * k as f64 + 0.3 * i as f64)
                .collect()
        })
        .collect();
    let slices: Vec<&[f64]> = parts.iter().map(Vec::as_slice).collect();
    let pooled = estimate_noise_pooled(&slices);
    assert!((pooled / 0.2 - 1.0).abs() < 0.05, "{pooled}");
    let joined: Vec<f64> = parts.concat();
    assert!(estimate_noise(&joined) > 2.0 * pooled);
    assert_eq!(estimate_noise_pooled(&[&white]), estimate_noise(&white));
    // beside: the smaller of the signal's own bound and the pooled leftovers
    assert_eq!(estimate_noise_beside(&joined, &parts), pooled);
    assert_eq!(estimate_noise_beside(&white, &[]), estimate_noise(&white));
}

/// The interchanged loops of `convolve` (stride 1) give the per-sample loop's result to the
/// bit (its stride-2 outputs are every other stride-1 output), for derivatives 0, 1 and 2.
#[test]
fn convolve_loop_orders_agree_to_the_bit() {
    let y: Vec<f64> = (0..301)
        .map(|i| (0.037 * i as f64).sin() * 1.3 + ((i * 7919) % 13) as f64 * 1e-3)
        .collect();
    for deriv in 0..=2 {
        for m in [2, 5, 17] {
            let c = SgFilter {
                half_window: m,
                order: 4,
            }
            .coefficients(deriv, 1e-3);
            let all = convolve(&c, m, deriv, &y, 1);
            let every_other = convolve(&c, m, deriv, &y, 2);
            assert_eq!(all.len(), y.len() - 2 * m);
            for (k, v) in every_other.iter().enumerate() {
                assert_eq!(
                    v.to_bits(),
                    all[2 * k].to_bits(),
                    "deriv {deriv}, m {m}, k {k}"
                );
            }
        }
    }
}
