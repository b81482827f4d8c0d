//! The Butterworth design (preprocess/butter.rs): each step against its defining property,
//! and the sections, initial states and frequency response against scipy
//! (tests/fixtures/butter_scipy.json, from make_butter_fixture.py).

use std::f64::consts::PI;

use nalgebra::Complex;

use super::super::butter::{
    analog_poles, bilinear_lowpass, lowpass_sections, numpy_div, prewarp, sections, Section,
};
use super::super::filter::{padlen, sosfilt_zi};

pub(super) const FIXTURE: &str = include_str!("../../../tests/fixtures/butter_scipy.json");

/// The fixture, parsed.
pub(super) fn fixture() -> serde_json::Value {
    serde_json::from_str(FIXTURE).expect("butter_scipy.json parses")
}

/// A JSON array of numbers as a vector.
pub(super) fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

/// The frequency response of the cascade at `w` rad/sample, H(e^{i w}): each section's
/// numerator and denominator evaluated in z^-1 = e^{-i w} by Horner's rule from the highest
/// power, then the product of the ratios.
pub(super) fn response(sos: &[Section], w: f64) -> Complex<f64> {
    let zm1 = Complex::new(w.cos(), -w.sin());
    let horner = |c: &[f64; 3]| (Complex::new(c[2], 0.0) * zm1 + c[1]) * zm1 + c[0];
    sos.iter().fold(Complex::new(1.0, 0.0), |h, s| {
        h * (horner(&s.b) / horner(&s.a))
    })
}

/// [`response`] rounded as scipy's `sosfreqz(sos, worN=[w])` rounds it on x86-64: w taken
/// through 2 pi w / fs (default fs = 2 pi), numpy's complex division, and numpy's complex
/// product, whose AVX2 loop fuses (re = fma(ar, br, -ai bi), im = fma(ar, bi, ai br)).
/// Near the cutoff at 1e-3 of the Nyquist frequency the denominators are small differences of
/// O(1) terms (|1 + a1 z^-1 + a2 z^-2| ~ 1e-5), so the plain product's rounding alone moves
/// H by 5.6e-12 there; this one reproduces the fixture's values to the bit.
fn scipy_sosfreqz(sos: &[Section], w: f64) -> Complex<f64> {
    let mul = |a: Complex<f64>, b: Complex<f64>| {
        Complex::new(
            a.re.mul_add(b.re, -(a.im * b.im)),
            a.re.mul_add(b.im, a.im * b.re),
        )
    };
    let w = 2.0 * PI * w / (2.0 * PI);
    let zm1 = Complex::new(w.cos(), -w.sin());
    let horner = |c: &[f64; 3]| mul(mul(Complex::new(c[2], 0.0), zm1) + c[1], zm1) + c[0];
    sos.iter().fold(Complex::new(1.0, 0.0), |h, s| {
        mul(h, numpy_div(horner(&s.b), horner(&s.a)))
    })
}

/// The transfer function of poles `p`, zeros `z` and gain `k` at the complex point `s`.
fn zpk_at(z: &[Complex<f64>], p: &[Complex<f64>], k: f64, s: Complex<f64>) -> Complex<f64> {
    let num = z.iter().fold(Complex::new(k, 0.0), |acc, z| acc * (s - z));
    p.iter().fold(num, |acc, p| acc / (s - p))
}

#[test]
fn analog_prototype_is_the_maximally_flat_all_pole_filter() {
    for order in 1..=10 {
        let p = analog_poles(order);
        assert_eq!(p.len(), order);
        for (j, pj) in p.iter().enumerate() {
            // on the unit circle, in the left half plane, pi / N apart, conjugate symmetric
            assert!(
                (pj.norm() - 1.0).abs() < 1e-15,
                "order {order}: |p| = {}",
                pj.norm()
            );
            assert!(pj.re < 0.0, "order {order}: pole {pj} not stable");
            assert_eq!(*pj, p[order - 1 - j].conj());
            if j > 0 {
                let step = (pj / p[j - 1]).arg();
                assert!(
                    (step - PI / order as f64).abs() < 1e-14,
                    "order {order}: step {step}"
                );
            }
        }
        if order % 2 == 1 {
            assert_eq!(p[order / 2], Complex::new(-1.0, 0.0));
        }
        // |H(i W)|^2 = 1 / (1 + W^(2N)) with H(s) = 1 / prod(s - p) (prod(-p) = 1): 1/2 at the
        // cutoff 1 rad/s, 1 at DC, 1 / (1 + 4^N) an octave above.
        for (w, expected) in [
            (0.0, 1.0),
            (1.0, 0.5),
            (2.0, 1.0 / (1.0 + 4f64.powi(order as i32))),
            (0.5, 1.0 / (1.0 + 0.25f64.powi(order as i32))),
        ] {
            let h = zpk_at(&[], &p, 1.0, Complex::new(0.0, w));
            let g2 = h.norm_sqr();
            assert!(
                (g2 - expected).abs() < 1e-14 * expected,
                "order {order} at {w} rad/s: |H|^2 {g2}, expected {expected}"
            );
        }
    }
}

#[test]
fn prewarping_lands_the_analog_cutoff_on_the_digital_one() {
    // The bilinear transform z = (4 + s) / (4 - s) maps s = i W onto the unit circle at the
    // angle 2 atan(W / 4); prewarp(wn) must land at pi wn rad/sample.
    for wn in [1e-6, 1e-3, 0.02, 0.2, 0.5, 0.9, 0.999] {
        let w = prewarp(wn);
        let z = numpy_div(Complex::new(4.0, w), Complex::new(4.0, -w));
        assert!((z.norm() - 1.0).abs() < 1e-15);
        assert!(
            (z.arg() - PI * wn).abs() < 1e-15 * PI * wn.max(0.01),
            "wn {wn}: lands at {} rad/sample",
            z.arg()
        );
    }
}

#[test]
fn bilinear_design_has_unit_dc_gain_and_half_power_at_the_cutoff() {
    for order in 1..=10 {
        for wn in [1e-3, 0.02, 0.2, 0.5, 0.9] {
            let wo = prewarp(wn);
            let (poles, k) = bilinear_lowpass(&analog_poles(order), wo);
            let zeros = vec![Complex::new(-1.0, 0.0); order];
            for p in &poles {
                assert!(p.norm() < 1.0, "order {order}, wn {wn}: pole {p} outside");
                // maps back to wo times a prototype pole: s = 4 (z - 1) / (z + 1)
                let s = (p - 1.0) / (p + 1.0) * 4.0 / wo;
                assert!(
                    (s.norm() - 1.0).abs() < 1e-12 / wn,
                    "order {order}, wn {wn}: {s}"
                );
            }
            let dc = zpk_at(&zeros, &poles, k, Complex::new(1.0, 0.0));
            let tol = 1e-13 / (wn * wn);
            assert!(
                (dc.re - 1.0).abs() < tol && dc.im.abs() < tol,
                "DC gain {dc}"
            );
            let at_cutoff = zpk_at(&zeros, &poles, k, Complex::from_polar(1.0, PI * wn));
            assert!(
                (at_cutoff.norm_sqr() - 0.5).abs() < tol,
                "order {order}, wn {wn}: |H(cutoff)|^2 = {}",
                at_cutoff.norm_sqr()
            );
        }
    }
}

#[test]
fn sections_factor_the_design_with_scipys_pairing() {
    for order in 1..=10 {
        for wn in [1e-3, 0.02, 0.2, 0.5, 0.9] {
            let (poles, k) = bilinear_lowpass(&analog_poles(order), prewarp(wn));
            let sos = sections(&poles, k);
            assert_eq!(sos.len(), order.div_ceil(2));
            let first_order = sos.iter().filter(|s| s.a[2] == 0.0).count();
            assert_eq!(
                first_order,
                order % 2,
                "order {order}: first-order denominators"
            );
            for (i, s) in sos.iter().enumerate() {
                assert_eq!(s.a[0], 1.0);
                // stable: the roots of z^2 + a1 z + a2 inside the unit circle
                assert!(s.a[2].abs() < 1.0 && s.a[1].abs() < 1.0 + s.a[2], "{s:?}");
                let unit = if i == 0 { k } else { 1.0 };
                let b = [s.b[0] / unit, s.b[1] / unit, s.b[2] / unit];
                assert!(
                    b == [1.0, 2.0, 1.0] || b == [1.0, 1.0, 0.0],
                    "order {order}, wn {wn}: numerator {b:?}"
                );
            }
            // sections closest to the unit circle last: their a2 (the radius squared of a
            // complex pair) grows along the cascade
            let radii: Vec<f64> = sos
                .iter()
                .map(|s| {
                    if s.a[2] == 0.0 {
                        s.a[1].abs()
                    } else {
                        s.a[2].sqrt()
                    }
                })
                .collect();
            assert!(radii
                .windows(2)
                .all(|r| (1.0 - r[0]).abs() >= (1.0 - r[1]).abs()));
            // the cascade is the zpk design at any frequency
            let zeros = vec![Complex::new(-1.0, 0.0); order];
            for w in [0.0, 0.5 * PI * wn, PI * wn, 2.0, 3.0] {
                let from_zpk = zpk_at(&zeros, &poles, k, Complex::from_polar(1.0, w));
                let from_sos = response(&sos, w);
                assert!(
                    (from_zpk - from_sos).norm() < 1e-13 / (wn * wn),
                    "order {order}, wn {wn}, w {w}: {from_zpk} vs {from_sos}"
                );
            }
        }
    }
}

#[test]
fn padding_counts_one_tap_less_for_an_odd_order() {
    // 3 (2 ceil(N / 2) + 1), less 3 for an odd order
    for (order, pad) in [(1, 6), (2, 9), (3, 12), (4, 15), (5, 18), (6, 21), (10, 33)] {
        assert_eq!(padlen(&lowpass_sections(order, 0.2)), pad, "order {order}");
    }
}

#[test]
fn numpy_division_is_a_division() {
    let cases = [
        (Complex::new(1.0, 2.0), Complex::new(3.0, -4.0)),
        (Complex::new(-0.5, 0.25), Complex::new(1e-3, 7.0)),
        (Complex::new(2.0, 0.0), Complex::new(5.0, 0.0)),
    ];
    for (a, b) in cases {
        let q = numpy_div(a, b);
        assert!((q * b - a).norm() < 1e-15 * a.norm(), "{a} / {b} = {q}");
    }
    // a real quotient is the real division times the reciprocal, as numpy rounds it
    assert_eq!(
        numpy_div(Complex::new(3.0, 0.0), Complex::new(7.0, 0.0)).re,
        3.0 * (1.0 / 7.0)
    );
    let nan = numpy_div(Complex::new(1.0, 0.0), Complex::new(0.0, 0.0));
    assert!(nan.re.is_nan() && nan.im.is_nan());
}

/// For each design case of the fixture: (order, cutoff_hz, fs_hz, the case).
fn design_cases() -> Vec<(usize, f64, f64, serde_json::Value)> {
    let doc = fixture();
    doc["design"]
        .as_array()
        .expect("design cases")
        .iter()
        .map(|c| {
            (
                c["order"].as_u64().expect("order") as usize,
                c["cutoff_hz"].as_f64().expect("cutoff"),
                c["fs_hz"].as_f64().expect("fs"),
                c.clone(),
            )
        })
        .collect()
}

#[test]
fn sections_match_scipy_butter_sos() {
    let mut worst = 0.0_f64;
    for (order, cutoff_hz, fs_hz, case) in design_cases() {
        let sos = lowpass_sections(order, cutoff_hz / (0.5 * fs_hz));
        let reference: Vec<Vec<f64>> = case["sos"].as_array().unwrap().iter().map(floats).collect();
        assert_eq!(sos.len(), reference.len(), "order {order}");
        // The same sections in the same order (scipy's pairing), to round-off: a coefficient
        // relative to the largest of its polynomial.
        for (s, r) in sos.iter().zip(&reference) {
            for (mine, theirs) in [(&s.b[..], &r[..3]), (&s.a[..], &r[3..])] {
                let scale = theirs.iter().fold(0.0_f64, |m, c| m.max(c.abs()));
                for (c, t) in mine.iter().zip(theirs) {
                    let e = (c - t).abs() / scale;
                    worst = worst.max(e);
                    assert!(
                        e < 1e-14,
                        "order {order}, {cutoff_hz} Hz at {fs_hz} Hz: {s:?} vs {r:?}"
                    );
                }
            }
        }
    }
    eprintln!("sections: largest relative deviation from scipy {worst:.2e}");
}

#[test]
fn initial_states_match_scipy_sosfilt_zi() {
    let mut worst = 0.0_f64;
    for (order, cutoff_hz, fs_hz, case) in design_cases() {
        let sos = lowpass_sections(order, cutoff_hz / (0.5 * fs_hz));
        let zi = sosfilt_zi(&sos);
        let reference: Vec<Vec<f64>> = case["zi"].as_array().unwrap().iter().map(floats).collect();
        for ((z, r), s) in zi.iter().zip(&reference).zip(&sos) {
            // The steady state is ill-conditioned for poles near z = 1: a coefficient's
            // rounding (1e-16) moves it by 1e-16 / (1 + a1 + a2) relative.
            let cond = 1.0 / (s.a[0] + s.a[1] + s.a[2]);
            let scale = r[0].abs().max(r[1].abs());
            for (a, b) in z.iter().zip(r) {
                let e = (a - b).abs() / scale;
                worst = worst.max(e);
                assert!(
                    e < 1e-14 * cond.max(1.0),
                    "order {order}, {cutoff_hz} Hz at {fs_hz} Hz: zi {z:?} vs {r:?}"
                );
            }
        }
    }
    eprintln!("sosfilt_zi: largest relative deviation from scipy {worst:.2e}");
}

#[test]
fn frequency_response_matches_scipy_sosfreqz() {
    let mut worst = 0.0_f64;
    for (order, cutoff_hz, fs_hz, case) in design_cases() {
        let sos = lowpass_sections(order, cutoff_hz / (0.5 * fs_hz));
        let w = floats(&case["w"]);
        let (re, im) = (floats(&case["h_re"]), floats(&case["h_im"]));
        for ((&w, &re), &im) in w.iter().zip(&re).zip(&im) {
            let e = (scipy_sosfreqz(&sos, w) - Complex::new(re, im)).norm();
            worst = worst.max(e);
            assert!(
                e < 1e-12,
                "order {order}, {cutoff_hz} Hz at {fs_hz} Hz, w {w}: error {e:e}"
            );
        }
        // and the design's promises at DC and at the cutoff, |H| = 1 and 1 / sqrt(2)
        let wn = cutoff_hz / (0.5 * fs_hz);
        let tol = 1e-14 / (wn * wn);
        assert!((response(&sos, 0.0).norm() - 1.0).abs() < tol);
        let g = response(&sos, PI * wn).norm();
        assert!(
            (g - 0.5f64.sqrt()).abs() < tol,
            "order {order}, wn {wn}: |H(cutoff)| = {g}"
        );
    }
    eprintln!("sosfreqz: largest deviation from scipy {worst:.2e}");
}
