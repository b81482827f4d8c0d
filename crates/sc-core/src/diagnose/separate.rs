//! Which input would separate two confounded effects: how alike two candidates look on some
//! data is the largest canonical correlation between their regressor columns once the base
//! columns (masses) are projected out (1: the data cannot tell them apart). For a confounded
//! pair, sc simulates the extended model under a handful of standard input profiles and
//! proposes the one whose data makes them least alike.

use nalgebra::DMatrix;
use serde::Serialize;

use super::candidates::Candidate;
use super::design::{Design, Subset};
use super::pieces::Piece;
use crate::input::Input;
use crate::params::Params;
use crate::regressor::Column;
use crate::simulate::{simulate, SimOptions};

/// Orthonormal basis of the columns of `a` after projecting out the span of `q` (orthonormal),
/// dropping directions below 1e-9 of the largest.
fn residual_basis(a: &DMatrix<f64>, q: Option<&DMatrix<f64>>) -> Option<DMatrix<f64>> {
    let r = match q {
        Some(q) => a - q * (q.transpose() * a),
        None => a.clone(),
    };
    // Checked: finite input, an iteration cap (None otherwise).
    let svd = crate::identify::lsq::svd(r, true, false, "the likeness basis").ok()?;
    let u = svd.u?;
    let smax = svd.singular_values.max();
    if smax <= 0.0 {
        return None;
    }
    let keep: Vec<usize> = (0..svd.singular_values.len())
        .filter(|i| svd.singular_values[*i] > 1e-9 * smax)
        .collect();
    Some(DMatrix::from_fn(u.nrows(), keep.len(), |i, j| {
        u[(i, keep[j])]
    }))
}

/// The columns a candidate moves on `design` (the lag: the derivative of y in T_c).
fn candidate_matrix(design: &Design, c: &Candidate, t_c: f64) -> DMatrix<f64> {
    if c.lag {
        let h = 1e-3 * t_c;
        let (a, b) = (design.lagged_kt_iq(t_c + h), design.lagged_kt_iq(t_c));
        return DMatrix::from_fn(design.len(), 1, |i, _| (a[i] - b[i]) / h);
    }
    let idx: Vec<usize> = c
        .columns
        .iter()
        .map(|col| design.index(*col).expect("design has every column"))
        .collect();
    let (_, x) = design.system(&Subset {
        cols: idx,
        t_c: None,
        zero: Vec::new(),
    });
    x
}

/// Largest canonical correlation of candidates `a` and `b` on `design` with the base columns
/// `base` projected out; 1 when either is absent from the data.
pub fn likeness(design: &Design, base: &[usize], a: &Candidate, b: &Candidate, t_c: f64) -> f64 {
    let q = if base.is_empty() {
        None
    } else {
        let (_, xb) = design.system(&Subset {
            cols: base.to_vec(),
            t_c: None,
            zero: Vec::new(),
        });
        residual_basis(&xb, None)
    };
    let (Some(qa), Some(qb)) = (
        residual_basis(&candidate_matrix(design, a, t_c), q.as_ref()),
        residual_basis(&candidate_matrix(design, b, t_c), q.as_ref()),
    ) else {
        return 1.0;
    };
    let m = qa.transpose() * qb;
    m.singular_values().max().min(1.0)
}

/// A proposed experiment.
#[derive(Debug, Clone, Serialize)]
pub struct Separation {
    /// The input profile (an `--input` spec of `sc simulate`).
    pub input: String,
    /// Canonical correlation of the pair on the diagnosed data.
    pub likeness_here: f64,
    /// ... on a 2 s run of the extended model under `input`, 1 ms samples.
    pub likeness_there: f64,
    /// False when they stay alike (likeness >= 0.99) under every profile tried: no input
    /// separates them; they differ only through known terms (e.g. a torque-constant error
    /// and a damping when the masses are free), so knowing another parameter would.
    pub separable: bool,
}

/// Standard profiles at the data's current level `a` (A).
fn profiles(a: f64) -> Vec<String> {
    let f = |x: f64| format!("{:.4}", x);
    vec![
        format!(
            "steps:t=0;0.5;1;1.5,v={};{};{};{}",
            f(0.25 * a),
            f(a),
            f(0.5 * a),
            f(0.75 * a)
        ),
        format!("square:amp={},period=1", f(a)),
        format!("sine:offset=0,amp={},freq=1", f(a)),
        format!("multisine:amp={},freqs=0.5;1;2;4,offset=0", f(2.0 * a)),
        format!("chirp:amp={},f0=0.2,f1=5,offset=0", f(a)),
        format!("const:{}", f(a)),
    ]
}

/// The profile under which `a` and `b` are least alike, simulated with `params`. None when
/// no profile can be simulated.
pub fn propose(
    params: &Params,
    base_columns: &[Column],
    columns: &[Column],
    pair: (&Candidate, &Candidate),
    t_c: f64,
    level: f64,
    here: f64,
) -> Option<Separation> {
    let level = if level > 0.0 { level } else { 0.4 };
    let mut best: Option<Separation> = None;
    for spec in profiles(level) {
        let Ok(input) = Input::parse(&spec, 2.0) else {
            continue;
        };
        let Ok(sim) = simulate(params, &input, &SimOptions::default()) else {
            continue;
        };
        let Some(design) = Design::new(params, &[Piece::exact(&spec, sim.trace)], columns) else {
            continue;
        };
        let base: Vec<usize> = base_columns
            .iter()
            .filter_map(|c| design.index(*c))
            .collect();
        let there = likeness(&design, &base, pair.0, pair.1, t_c);
        if best.as_ref().is_none_or(|b| there < b.likeness_there) {
            best = Some(Separation {
                input: spec,
                likeness_here: here,
                likeness_there: there,
                separable: there < super::forward::ALIKE,
            });
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::candidates::{all, all_columns};

    fn design_for(spec: &str) -> Design {
        let p = Params::paper();
        let input = Input::parse(spec, 2.0).unwrap();
        let sim = simulate(&p, &input, &SimOptions::default()).unwrap();
        let piece = Piece {
            name: spec.into(),
            raw: sim.trace.clone(),
            trace: sim.trace,
            omega_measured: true,
            lead_t: Vec::new(),
            lead_iq: Vec::new(),
            notes: Vec::new(),
        };
        Design::new(
            &p,
            &[piece],
            &all_columns(&[Column::M1, Column::M2, Column::M3]),
        )
        .unwrap()
    }

    /// Under a constant forward current the Coulomb torque's column sgn(th_d) and the torque
    /// constant's column -Kt iq are both constant: identical. Current steps of different
    /// levels separate them (sgn stays 1 while iq changes). (Only the first sample, at rest,
    /// has sgn = 0.)
    #[test]
    fn constant_current_confounds_coulomb_torque_and_torque_constant() {
        let c = all();
        let tau_c = c.iter().find(|c| c.id == "motor_coulomb_friction").unwrap();
        let eps = c.iter().find(|c| c.id == "torque_constant_error").unwrap();
        let damping = c.iter().find(|c| c.id == "crank_viscous_damping").unwrap();
        let d = design_for("const:0.4");
        let base = vec![0, 1, 2];
        let l = likeness(&d, &base, tau_c, eps, 0.0);
        assert!(l > 0.999, "{l}");
        // Damping differs from a constant only during the spin-up: alike, not identical.
        let l = likeness(&d, &base, damping, tau_c, 0.0);
        assert!(l > 0.9 && l < 0.9999, "{l}");
        let d = design_for("steps:t=0;0.5;1;1.5,v=0.1;0.4;0.2;0.3");
        let l = likeness(&d, &base, tau_c, eps, 0.0);
        assert!(l < 0.95, "{l}");
    }

    /// The k = 1 ripple spans exactly the imbalance's columns: always alike.
    #[test]
    fn first_order_ripple_is_an_imbalance() {
        let c = all();
        let imb = c.iter().find(|c| c.id == "crank_imbalance").unwrap();
        let r1 = c.iter().find(|c| c.k == Some(1)).unwrap();
        let r6 = c.iter().find(|c| c.k == Some(6)).unwrap();
        let d = design_for("sine:offset=0.3,amp=0.2,freq=1");
        assert!(likeness(&d, &[0, 1, 2], imb, r1, 0.0) > 0.999999);
        assert!(likeness(&d, &[0, 1, 2], imb, r6, 0.0) < 0.5);
    }
}
