//! Multiple shooting on exact data: the states are found, the block Jacobian is the dense
//! one, and a joint fit from wrong masses and wrong states reaches the truth.

use super::*;
use crate::identify::polish::jacobian;
use crate::identify::refine::{channel_from, segments, SEGMENT_S};
use crate::input::Input;
use crate::integrate::Method;
use crate::simulate::{simulate, SimOptions};
use crate::trace::Trace;

/// The paper's mechanism under a held square wave (1 ms samples, 1.5 s), integrated tightly;
/// omega dropped when `with_omega` is false.
fn square_trace(with_omega: bool) -> Trace {
    let opts = SimOptions {
        t_end: 1.5,
        dt: 1e-3,
        method: Method::adaptive(1e-11),
        ..SimOptions::default()
    };
    let times = opts.sample_times().unwrap();
    let input = Input::parse("square:amp=0.5,period=1,offset=0.1", 1.5)
        .unwrap()
        .held(&times);
    let mut tr = simulate(&Params::paper(), &input, &opts).unwrap().trace;
    tr.alpha = None;
    tr.x_b = None;
    tr.v_b = None;
    if !with_omega {
        tr.omega = None;
    }
    tr
}

/// Windows whose recorded first speed is off by `dw` rad/s (as a differentiated speed is).
fn windows(tr: &Trace, dw: f64) -> Vec<(Trace, f64)> {
    let full = square_trace(true);
    segments(tr, SEGMENT_S)
        .into_iter()
        .map(|w| {
            let k = full
                .t
                .iter()
                .position(|t| (t - w.t[0]).abs() < 1e-9)
                .unwrap();
            let w0 = full.omega.as_ref().unwrap()[k] + dw;
            (w, w0)
        })
        .collect()
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

#[test]
fn states_are_recovered_from_theta_alone() {
    let tr = square_trace(false);
    let wins = windows(&tr, 0.3);
    let chans: Vec<Channel> = wins.iter().map(|(w, w0)| channel_from(w, *w0)).collect();
    let p = Params::paper();
    let mut r_meas = vec![0.0; chans.iter().map(|c| c.count()).sum()];
    assert!(crate::identify::refine::output_errors(
        &p,
        &chans,
        &mut r_meas
    ));
    let (r, states) = fit_states(&p, &chans).unwrap();
    let full = square_trace(true);
    for ((w, _), s) in wins.iter().zip(&states) {
        let k = full
            .t
            .iter()
            .position(|t| (t - w.t[0]).abs() < 1e-9)
            .unwrap();
        assert!((s[0] - full.theta[k]).abs() < 1e-7, "theta {s:?}");
        assert!(
            (s[1] - full.omega.as_ref().unwrap()[k]).abs() < 1e-4,
            "omega {s:?}"
        );
    }
    // The weighted errors are in units of the (floored) noise: compare with the start.
    assert!(
        rms(&r) < 1e-3 * rms(&r_meas),
        "{} vs {}",
        rms(&r),
        rms(&r_meas)
    );
}

/// The block Jacobian equals dense central differences of the same residuals, with the
/// parameter's box closed and, as the masses' is in refinement, open above (where a step
/// sized from the box's width would be infinite and the column a secant to the bound).
#[test]
fn block_jacobian_is_the_dense_one() {
    let tr = square_trace(true);
    let wins = windows(&tr, 0.05);
    let chans: Vec<Channel> = wins.iter().map(|(w, w0)| channel_from(w, *w0)).collect();
    let make = |x: &[f64]| {
        let mut p = Params::paper();
        p.mechanism.m3 = x[0];
        Some(p)
    };
    let opts = LmOptions {
        max_iter: 0,
        ..LmOptions::default()
    };
    for upper in [5.0, f64::INFINITY] {
        let shot = fit_joint(make, &[0.7], (&[0.0], &[upper]), &chans, &opts).unwrap();
        // Dense central differences of the same residual function at the same point (in a
        // closed box, so that the reference's step is the parameter's own size).
        let mut z = shot.x.clone();
        for s in &shot.states {
            z.extend_from_slice(s);
        }
        let n = shot.residuals.len();
        let f = |z: &[f64], out: &mut [f64]| {
            let states: Vec<State> = z[1..].chunks_exact(2).map(|c| [c[0], c[1]]).collect();
            errors(&make(&z[..1]).unwrap(), &chans, &states, out)
        };
        let mut lo = vec![0.0];
        let mut hi = vec![5.0];
        for ch in &chans {
            let (a, b) = state_box(ch);
            lo.extend_from_slice(&a);
            hi.extend_from_slice(&b);
        }
        let dense = jacobian(&f, &z, &shot.residuals, &lo, &hi, 1e-6);
        let scale = dense.amax();
        let diff = (&dense - &shot.jacobian).amax();
        // Forward against central differences over m3: O(h) apart.
        assert!(diff < 1e-4 * scale, "upper {upper}: {diff} vs {scale}");
        assert_eq!(shot.jacobian.nrows(), n);
    }
}

/// Output error with estimated states reaches the truth on a noise-free square wave from
/// masses 30 % off and first speeds 0.3 rad/s off (issue: "refinement on a noise-free
/// square wave reaches the truth"), and ends below its start.
#[test]
fn joint_fit_reaches_the_truth_on_a_square_wave() {
    for with_omega in [true, false] {
        let tr = square_trace(with_omega);
        let wins = windows(&tr, 0.3);
        let chans: Vec<Channel> = wins.iter().map(|(w, w0)| channel_from(w, *w0)).collect();
        let truth = Params::paper();
        let make = |x: &[f64]| {
            let mut p = Params::paper();
            p.mechanism.m1 = x[0];
            p.mechanism.m2 = x[1];
            p.mechanism.m3 = x[2];
            Some(p)
        };
        let x0 = [
            truth.mechanism.m1 * 1.3,
            truth.mechanism.m2 * 0.7,
            truth.mechanism.m3 * 1.3,
        ];
        let opts = LmOptions {
            max_iter: 60,
            ftol: 1e-14,
            xtol: 1e-12,
            fd_step: 1e-6,
            gtol: 0.0,
            geodesic: false,
        };
        let shot = fit_joint(make, &x0, (&[0.0; 3], &[5.0; 3]), &chans, &opts).unwrap();
        let m = truth.mechanism;
        for (est, t) in shot.x.iter().zip([m.m1, m.m2, m.m3]) {
            assert!(
                ((est - t) / t).abs() < 1e-4,
                "omega measured {with_omega}: {:?}",
                shot.x
            );
        }
        assert!(shot.cost.1 <= shot.cost.0);
    }
}

/// The encoder's zero is found from the dynamics alone (each window's initial angle is free
/// too), and a prior row pulls it as a Gaussian prior does: a loose one leaves the data's
/// answer, a tight one holds the centre, and the row is in the residuals and the cost.
#[test]
fn the_encoder_zero_is_fitted_under_its_prior() {
    let zero = 3e-3;
    let mut tr = square_trace(true);
    tr.theta.iter_mut().for_each(|t| *t += zero);
    let wins = windows(&tr, 0.0);
    let chans: Vec<Channel> = wins.iter().map(|(w, w0)| channel_from(w, *w0)).collect();
    let make = |x: &[f64]| {
        Some(Params {
            theta_offset: x[0],
            ..Params::paper()
        })
    };
    let opts = LmOptions {
        max_iter: 40,
        ftol: 1e-14,
        xtol: 1e-12,
        fd_step: 1e-6,
        gtol: 0.0,
        geodesic: false,
    };
    let n: usize = chans.iter().map(|c| c.count()).sum();
    let fit = |sigma: f64| -> (f64, Shot) {
        let prior = Prior {
            index: 0,
            centre: 0.0,
            sigma,
        };
        let shot = fit_joint_with_priors(make, &[0.0], (&[-0.2], &[0.2]), &chans, &opts, &[prior])
            .unwrap();
        assert_eq!(shot.residuals.len(), n + 1);
        assert_eq!(shot.residuals[n], shot.x[0] / sigma);
        let sse: f64 = shot.residuals.iter().map(|r| r * r).sum();
        assert!((shot.cost.1 - sse).abs() <= 1e-9 * sse.max(1e-300));
        (shot.x[0], shot)
    };
    let (loose, shot) = fit(1e3);
    assert!((loose - zero).abs() < 1e-6, "loose prior: {loose:e}");
    // The data's information about the zero, the states marginalised: 1 / (J'J)^-1 [0, 0]
    // without the prior's row. A prior of that same information halves the estimate (the
    // problem is nearly linear over such a small shift), and one of 99 times it keeps 1 %.
    let jd = shot.jacobian.rows(0, n).into_owned();
    let info = 1.0 / (jd.transpose() * &jd).try_inverse().expect("full rank")[(0, 0)];
    let (half, _) = fit(1.0 / info.sqrt());
    assert!(
        (half / zero - 0.5).abs() < 0.01,
        "equal information: {half:e}"
    );
    let (tight, _) = fit(1.0 / (99.0 * info).sqrt());
    assert!(
        (tight / zero - 0.01).abs() < 0.001,
        "99 times the information: {tight:e}"
    );
}
