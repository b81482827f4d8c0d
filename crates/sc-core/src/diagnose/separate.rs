//! Which input would separate confounded effects: how alike two candidates look on some data
//! is the largest canonical correlation between their regressor columns once the base columns
//! (masses) are projected out (1: the data cannot tell them apart). For a confounded group,
//! the experiment designer ([`crate::experiment`]) proposes the input under which the rivals'
//! predictions differ most, and says how it compares with the old fixed menu of profiles.

use nalgebra::DMatrix;
use serde::Serialize;

use super::candidates::Candidate;
use super::design::{Design, Subset};
use super::report::MeasurementModel;
use crate::experiment::{design_input, DesignOptions, Limits, Noise, Problem, Rival};
use crate::params::Params;
use crate::regressor::Column;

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

/// A proposed experiment: the designer's input for a confounded group
/// ([`crate::experiment`]), or the old menu's best profile when that separates better.
#[derive(Debug, Clone, Serialize)]
pub struct Separation {
    /// The input profile (an `--input` spec of `sc simulate`; held at each sample).
    pub input: String,
    /// `designed`, `menu` (a menu profile separates better than the search found) or `none`
    /// (no input separates any pair).
    pub chosen: &'static str,
    /// Canonical correlation of the pair on the diagnosed data.
    pub likeness_here: f64,
    /// The largest likeness of any two rivals on a run of the extended model under the
    /// designed input (1: indistinguishable).
    pub likeness_there: f64,
    /// False when no input separates any pair of the group (each imitates the others under
    /// every profile tried: they differ only through known terms, or not at all, and knowing
    /// another parameter would tell them apart).
    pub separable: bool,
    /// The weakest separable pair's expected delta BIC under the proposal (positive: the
    /// data would reject the wrong rival).
    pub delta_bic: Option<f64>,
    /// The old menu's best profile under the same limits.
    pub menu_input: Option<String>,
    /// ... its weakest pair's expected delta BIC.
    pub menu_delta_bic: Option<f64>,
    /// Pairs no input separates.
    pub inseparable: Vec<(String, String)>,
}

/// The search effort inside a diagnosis (the full effort is `sc design-input`'s).
fn quick() -> DesignOptions {
    DesignOptions {
        population: 8,
        generations: 6,
        search_rows: 500,
        polish_halvings: 0,
        ..DesignOptions::default()
    }
}

/// The designer's proposal for the group of `leader` (the final model `model`) and its
/// confounded `rivals` (each with its model in the leader's place, if fitted), within the
/// data's own limits: `level` (largest |iq|, A), 1.5 times `speed` (largest |omega|, rad/s),
/// `duration` and `dt` (s). None when the designer cannot run.
#[allow(clippy::too_many_arguments)]
pub fn propose(
    leader: (&Candidate, &Params),
    rivals: &[(Candidate, Option<Params>)],
    base: &[Column],
    limits: (f64, f64, f64, f64),
    noise: Noise,
    measurement: Option<MeasurementModel>,
    here: f64,
) -> Option<Separation> {
    let (level, speed, duration, dt) = limits;
    let mut list = vec![Rival {
        candidate: leader.0.clone(),
        params: Some(leader.1.clone()),
    }];
    list.extend(rivals.iter().map(|(c, p)| Rival {
        candidate: c.clone(),
        params: p.clone(),
    }));
    let problem = Problem {
        rivals: list,
        base: base.to_vec(),
        limits: Limits {
            max_current_a: if level > 0.0 { level } else { 0.4 },
            max_speed_rad_s: if speed > 0.0 {
                1.5 * speed
            } else {
                f64::INFINITY
            },
            duration_s: duration,
            dt_s: dt,
            omega_measured: measurement.is_none_or(|m| m.omega_measured),
        },
        noise,
        measurement,
    };
    let d = design_input(&problem, &quick()).ok()?;
    let menu = d
        .menu
        .iter()
        .find(|m| Some(&m.input) == d.best_menu.as_ref())
        .and_then(|m| m.discrimination.as_ref());
    let proposal = if d.chosen == "menu" {
        menu.unwrap_or(&d.designed)
    } else {
        &d.designed
    };
    Some(Separation {
        input: d.input.clone(),
        chosen: d.chosen,
        likeness_here: here,
        likeness_there: proposal.likeness.unwrap_or(1.0),
        separable: d.chosen != "none",
        delta_bic: proposal.min_delta_bic,
        menu_input: d.best_menu.clone(),
        menu_delta_bic: menu.and_then(|m| m.min_delta_bic),
        inseparable: d.inseparable.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::candidates::{all, all_columns};
    use crate::diagnose::pieces::Piece;
    use crate::input::Input;
    use crate::simulate::{simulate, SimOptions};

    fn design_for(spec: &str) -> Design {
        let p = Params::paper();
        let input = Input::parse(spec, 2.0).unwrap();
        let sim = simulate(&p, &input, &SimOptions::default()).unwrap();
        let piece = Piece {
            name: spec.into(),
            raw: sim.trace.clone(),
            trace: sim.trace,
            omega_measured: true,
            reading: crate::identify::job::Intersample::Zoh,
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
