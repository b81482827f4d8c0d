//! The axis equation in linear-in-parameters form, `u = sum_k x_k(q, q_d, q_dd) p_k`, for
//! least squares (IDIM-LS). Each column is `d(residual)/d(p_k)` of
//! [`crate::mechanism::Mechanism::equation_residual`] of [`super::AxisModel`], so `X p - u`
//! equals that residual exactly (tested).

use std::f64::consts::TAU;

use super::params::{
    AsymmetricFriction, AxisParams, CoulombFriction, OffsetForce, PositionRipple, ViscousFriction,
};

/// A linear coefficient of the axis equation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AxisColumn {
    /// m, kg: column q_dd.
    Mass,
    /// f_v, N s/m (`viscous_friction`): column q_d.
    Viscous,
    /// f_c, N (`coulomb_friction`): column sgn(q_d).
    Coulomb,
    /// f_0, N (`offset_force`): column 1.
    Offset,
    /// f_c_pos, N (`asymmetric_friction`): column `[q_d > 0]`.
    CoulombPos,
    /// f_c_neg, N (`asymmetric_friction`): column `-[q_d < 0]`.
    CoulombNeg,
    /// f_v_pos, N s/m (`asymmetric_friction`): column `q_d [q_d > 0]`.
    ViscousPos,
    /// f_v_neg, N s/m (`asymmetric_friction`): column `q_d [q_d < 0]`.
    ViscousNeg,
    /// a cos(psi), N (`position_ripple` of the given period, m): column sin(2 pi q / period).
    RippleSin(f64),
    /// a sin(psi), N (`position_ripple` of the given period, m): column cos(2 pi q / period).
    RippleCos(f64),
}

impl AxisColumn {
    /// Stable short name.
    pub fn name(&self) -> &'static str {
        match self {
            AxisColumn::Mass => "m",
            AxisColumn::Viscous => "f_v",
            AxisColumn::Coulomb => "f_c",
            AxisColumn::Offset => "f_0",
            AxisColumn::CoulombPos => "f_c_pos",
            AxisColumn::CoulombNeg => "f_c_neg",
            AxisColumn::ViscousPos => "f_v_pos",
            AxisColumn::ViscousNeg => "f_v_neg",
            AxisColumn::RippleSin(_) => "a_cos_psi",
            AxisColumn::RippleCos(_) => "a_sin_psi",
        }
    }

    /// The column's value at one sample.
    #[inline]
    pub fn value(&self, q: f64, qd: f64, qdd: f64) -> f64 {
        let pos = if qd > 0.0 { 1.0 } else { 0.0 };
        let neg = if qd < 0.0 { 1.0 } else { 0.0 };
        match *self {
            AxisColumn::Mass => qdd,
            AxisColumn::Viscous => qd,
            AxisColumn::Coulomb => pos - neg,
            AxisColumn::Offset => 1.0,
            AxisColumn::CoulombPos => pos,
            AxisColumn::CoulombNeg => -neg,
            AxisColumn::ViscousPos => qd * pos,
            AxisColumn::ViscousNeg => qd * neg,
            AxisColumn::RippleSin(period) => (TAU * q / period).sin(),
            AxisColumn::RippleCos(period) => (TAU * q / period).cos(),
        }
    }

    /// The column over a record.
    pub fn over(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
        (0..q.len())
            .map(|k| self.value(q[k], qd[k], qdd[k]))
            .collect()
    }

    /// The columns of an effect identifier (ripple: at `period`, m).
    pub fn of_effect(id: &str, period: f64) -> Option<Vec<AxisColumn>> {
        Some(match id {
            "viscous_friction" => vec![AxisColumn::Viscous],
            "coulomb_friction" => vec![AxisColumn::Coulomb],
            "offset_force" => vec![AxisColumn::Offset],
            "asymmetric_friction" => vec![
                AxisColumn::CoulombPos,
                AxisColumn::CoulombNeg,
                AxisColumn::ViscousPos,
                AxisColumn::ViscousNeg,
            ],
            "position_ripple" => vec![AxisColumn::RippleSin(period), AxisColumn::RippleCos(period)],
            _ => return None,
        })
    }
}

/// The columns that describe `params` (mass first, then every present effect's), and their
/// coefficients: the inverse of [`params_from`].
pub fn columns_of(params: &AxisParams) -> (Vec<AxisColumn>, Vec<f64>) {
    let fx = &params.effects;
    let mut cols = vec![AxisColumn::Mass];
    let mut vals = vec![params.mechanism.m];
    if let Some(e) = fx.viscous_friction {
        cols.push(AxisColumn::Viscous);
        vals.push(e.f_v);
    }
    if let Some(e) = fx.coulomb_friction {
        cols.push(AxisColumn::Coulomb);
        vals.push(e.f_c);
    }
    if let Some(e) = fx.offset_force {
        cols.push(AxisColumn::Offset);
        vals.push(e.f_0);
    }
    if let Some(e) = fx.asymmetric_friction {
        cols.extend([
            AxisColumn::CoulombPos,
            AxisColumn::CoulombNeg,
            AxisColumn::ViscousPos,
            AxisColumn::ViscousNeg,
        ]);
        vals.extend([e.f_c_pos, e.f_c_neg, e.f_v_pos, e.f_v_neg]);
    }
    if let Some(e) = fx.position_ripple {
        cols.extend([
            AxisColumn::RippleSin(e.period),
            AxisColumn::RippleCos(e.period),
        ]);
        vals.extend([e.a * e.psi.cos(), e.a * e.psi.sin()]);
    }
    (cols, vals)
}

/// Axis parameters from column coefficients (the mass column is required; absent effects
/// stay absent). Coulomb levels are taken as estimated, so a negative estimate shows up in
/// validation as an error naming the field.
pub fn params_from(cols: &[AxisColumn], coef: &[f64]) -> AxisParams {
    let mut p = AxisParams::inertia_only(f64::NAN);
    let mut asym = AsymmetricFriction {
        f_c_pos: 0.0,
        f_c_neg: 0.0,
        f_v_pos: 0.0,
        f_v_neg: 0.0,
    };
    let mut has_asym = false;
    let (mut rs, mut rc, mut period) = (0.0, 0.0, None);
    for (c, &v) in cols.iter().zip(coef) {
        match *c {
            AxisColumn::Mass => p.mechanism.m = v,
            AxisColumn::Viscous => p.effects.viscous_friction = Some(ViscousFriction { f_v: v }),
            AxisColumn::Coulomb => p.effects.coulomb_friction = Some(CoulombFriction { f_c: v }),
            AxisColumn::Offset => p.effects.offset_force = Some(OffsetForce { f_0: v }),
            AxisColumn::CoulombPos => (asym.f_c_pos, has_asym) = (v, true),
            AxisColumn::CoulombNeg => (asym.f_c_neg, has_asym) = (v, true),
            AxisColumn::ViscousPos => (asym.f_v_pos, has_asym) = (v, true),
            AxisColumn::ViscousNeg => (asym.f_v_neg, has_asym) = (v, true),
            AxisColumn::RippleSin(pp) => (rs, period) = (v, Some(pp)),
            AxisColumn::RippleCos(pp) => (rc, period) = (v, Some(pp)),
        }
    }
    if has_asym {
        p.effects.asymmetric_friction = Some(asym);
    }
    if let Some(period) = period {
        p.effects.position_ripple = Some(PositionRipple {
            a: rs.hypot(rc),
            period,
            psi: rc.atan2(rs),
        });
    }
    p
}
