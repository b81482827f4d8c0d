//! Experiment design for a direct-drive axis: the open-loop force profile u(t) under which rival
//! friction structures (viscous, Coulomb, offset, asymmetric, ripple) predict measurably
//! different data, within the force limit, a speed limit and the stroke.
//!
//! The same search as the crank's ([`super::search`]) over the same family of inputs (an offset
//! plus octave sines, here in N). The criterion is the axis equation `u = X p`
//! ([`crate::axis::regressor`]): each rival with a model is simulated open loop under the
//! force ([`crate::axis::simulate_axis`], RK4, stick-slip included), and every other rival, its
//! whole structure refitted (mass and every effect of its model), is fitted by least squares
//! to the truth's exact rows, on the moving samples only (at rest static friction holds any
//! force up to f_c, as in the axis fits). The misfit over the force-error noise variance is the
//! expected chi-square, turned into evidence and delta BIC as for the crank. The noise is the
//! given one (the closed loop and the IDIM preprocessing of a real record are not replicated:
//! this is the open-loop model's design).

use nalgebra::DMatrix;
use serde::Serialize;

use super::criterion::{Discrimination, PairScore};
use super::search::{search, Discriminator, Found, Span};
use super::{DesignOptions, ExperimentError, MenuEntry, Noise};
use crate::axis::fit::{coefficients, Samples};
use crate::axis::regressor::{columns_of, AxisColumn};
use crate::axis::{simulate_axis, AxisModel, AxisParams};
use crate::input::Input;
use crate::simulate::SimOptions;

/// One rival structure of an axis.
#[derive(Debug, Clone)]
pub struct AxisRival {
    /// Its label (an effect identifier, or a structure's name).
    pub label: String,
    /// The columns of its whole model (mass first), refitted when it is the fitted rival.
    pub columns: Vec<AxisColumn>,
    /// The columns that tell it from the others (its own effect's), for the likeness.
    pub own: Vec<AxisColumn>,
    /// The model to simulate when it is the truth; None: only ever refitted.
    pub params: Option<AxisParams>,
}

impl AxisRival {
    /// The rival whose model is `params`, told apart by the columns of its effect `effect`
    /// (ripple: of its period).
    pub fn of(effect: &str, params: AxisParams) -> Option<AxisRival> {
        let period = params.effects.position_ripple.map_or(1.0, |r| r.period);
        Some(AxisRival {
            label: effect.to_string(),
            columns: columns_of(&params).0,
            own: AxisColumn::of_effect(effect, period)?,
            params: Some(params),
        })
    }
}

/// The rig's limits for an axis experiment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AxisLimits {
    /// Largest |u| the drive may apply, N.
    pub max_force_n: f64,
    /// Largest |q_d|, m/s (infinite: none).
    pub max_speed_m_s: f64,
    /// Largest travel, max q - min q, m (the stroke).
    pub stroke_m: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Sample period, s.
    pub dt_s: f64,
}

/// What to design for.
#[derive(Debug, Clone)]
pub struct AxisProblem {
    /// The rivals (at least two, at least one with a model).
    pub rivals: Vec<AxisRival>,
    /// The limits.
    pub limits: AxisLimits,
    /// The force-error noise a right model leaves (N) and effective samples per sample.
    pub noise: Noise,
}

/// The designed force profile.
#[derive(Debug, Clone, Serialize)]
pub struct AxisInputDesign {
    /// The force profile, an `--input` spec in N (`sines:`, or the menu profile's).
    pub input: String,
    /// `designed`, `menu` or `none`.
    pub chosen: &'static str,
    /// The sample times, s (not in the JSON).
    #[serde(skip)]
    pub t_s: Vec<f64>,
    /// The force at each sample, held to the next, N (not in the JSON).
    #[serde(skip)]
    pub u_n: Vec<f64>,
    /// The designed profile's figures (`peak_input` in N, `peak_speed` in m/s, `peak_travel`
    /// in m).
    pub designed: Discrimination,
    /// The menu under the same limits.
    pub menu: Vec<MenuEntry>,
    /// The best menu profile.
    pub best_menu: Option<String>,
    /// Designed minus best menu, weakest pair's expected delta BIC.
    pub gain_over_menu: Option<f64>,
    /// Pairs no profile separates.
    pub inseparable: Vec<(String, String)>,
    /// The limits respected.
    pub limits: AxisLimits,
    /// The noise assumed.
    pub noise: Noise,
    /// Criterion evaluations.
    pub evaluations: u64,
    /// Wall time, s.
    pub elapsed_s: f64,
    /// Remarks.
    pub notes: Vec<String>,
}

/// Samples slower than this fraction of the fastest are at rest (left out of the rows).
const AT_REST: f64 = 0.01;

/// Evaluates force profiles for one axis problem.
pub struct AxisEvaluator<'p> {
    problem: &'p AxisProblem,
    pairs: Vec<(usize, usize)>,
}

/// A truth's run: the moving samples' rows.
struct Run {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    u: Vec<f64>,
    /// Moving samples in all (before thinning).
    moving: usize,
}

impl<'p> AxisEvaluator<'p> {
    /// The evaluator of `problem`.
    pub fn new(problem: &'p AxisProblem) -> AxisEvaluator<'p> {
        let n = problem.rivals.len();
        let pairs = (0..n)
            .filter(|i| problem.rivals[*i].params.is_some())
            .flat_map(|i| (0..n).filter(move |j| *j != i).map(move |j| (i, j)))
            .collect();
        AxisEvaluator { problem, pairs }
    }

    /// Largest canonical correlation of the two rivals' own columns on `run`, the mass and
    /// the columns both models share projected out; None when the run holds too few moving
    /// samples to tell (a stuck axis says nothing about separability).
    fn likeness(&self, run: &Run, a: usize, b: usize) -> Option<f64> {
        let (ra, rb) = (&self.problem.rivals[a], &self.problem.rivals[b]);
        let mut base = vec![AxisColumn::Mass];
        for c in &ra.columns {
            if rb.columns.contains(c) && !ra.own.contains(c) && !rb.own.contains(c) {
                base.push(*c);
            }
        }
        let matrix = |cols: &[AxisColumn]| {
            DMatrix::from_fn(run.q.len(), cols.len(), |i, k| {
                cols[k].value(run.q[i], run.qd[i], run.qdd[i])
            })
        };
        // An orthonormal basis of the directions of `m` whose size is above 1e-9 of `scale`
        // (a column the others already span leaves only round-off, which must not count).
        let basis = |m: DMatrix<f64>, scale: f64| -> Option<DMatrix<f64>> {
            if m.nrows() <= m.ncols() || m.ncols() == 0 || m.iter().any(|v| !v.is_finite()) {
                return None;
            }
            let svd = m.svd(true, false);
            let u = svd.u?;
            let keep: Vec<usize> = (0..svd.singular_values.len())
                .filter(|i| svd.singular_values[*i] > 1e-9 * scale)
                .collect();
            (!keep.is_empty())
                .then(|| DMatrix::from_fn(u.nrows(), keep.len(), |i, j| u[(i, keep[j])]))
        };
        if run.q.len() < 10 * (base.len() + ra.own.len() + rb.own.len()) {
            return None;
        }
        let xb = matrix(&base);
        let Some(q) = basis(xb.clone(), xb.norm()) else {
            return Some(1.0);
        };
        let resid = |cols: &[AxisColumn]| {
            let x = matrix(cols);
            basis(&x - &q * (q.transpose() * &x), x.norm())
        };
        Some(match (resid(&ra.own), resid(&rb.own)) {
            (Some(qa), Some(qb)) => (qa.transpose() * qb).singular_values().max().min(1.0),
            _ => 1.0,
        })
    }
}

impl Discriminator for AxisEvaluator<'_> {
    fn pairs(&self) -> &[(usize, usize)] {
        &self.pairs
    }

    fn label(&self, rival: usize) -> String {
        self.problem.rivals[rival].label.clone()
    }

    fn evaluate(
        &self,
        input: &Input,
        thin: usize,
        separable: &[bool],
        with_likeness: bool,
    ) -> Result<Discrimination, String> {
        let AxisProblem {
            rivals,
            limits,
            noise,
        } = self.problem;
        let thin = thin.max(1);
        let opts = SimOptions {
            t_end: limits.duration_s,
            dt: limits.dt_s,
            ..SimOptions::default()
        };
        let (mut peak_speed, mut peak_force, mut travel) = (0.0f64, 0.0f64, 0.0f64);
        let mut runs: Vec<Option<Run>> = Vec::with_capacity(rivals.len());
        for r in rivals {
            let Some(p) = &r.params else {
                runs.push(None);
                continue;
            };
            let model = AxisModel::new(p).map_err(|e| format!("{}: {e}", r.label))?;
            let sim =
                simulate_axis(&model, input, &opts).map_err(|e| format!("{}: {e}", r.label))?;
            let fastest = sim.qd.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            peak_speed = peak_speed.max(fastest);
            peak_force = sim.u.iter().fold(peak_force, |a, v| a.max(v.abs()));
            let (lo, hi) = sim
                .q
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(*v), b.max(*v))
                });
            travel = travel.max(hi - lo);
            let moving: Vec<usize> = (0..sim.q.len())
                .filter(|k| sim.qd[*k].abs() > AT_REST * fastest)
                .collect();
            let pick = |v: &[f64]| moving.iter().step_by(thin).map(|k| v[*k]).collect();
            runs.push(Some(Run {
                q: pick(&sim.q),
                qd: pick(&sim.qd),
                qdd: pick(&sim.qdd),
                u: pick(&sim.u),
                moving: moving.len(),
            }));
        }
        if !(peak_speed.is_finite() && travel.is_finite()) {
            return Err("the simulation diverged".into());
        }
        let var = noise.equation_rms * noise.equation_rms;
        let mut pairs = Vec::with_capacity(self.pairs.len());
        // Per truth: its own signature (what its structure without its effect cannot fit)
        // and the floor its whole structure leaves.
        let own_fits: Vec<Option<(f64, f64)>> = runs
            .iter()
            .enumerate()
            .map(|(i, run)| {
                let run = run.as_ref()?;
                let data = [Samples {
                    q: &run.q,
                    qd: &run.qd,
                    qdd: &run.qdd,
                    u: &run.u,
                }];
                let sse = |cols: &[AxisColumn]| coefficients(&data, cols).map_or(0.0, |f| f.1);
                let alone: Vec<AxisColumn> = rivals[i]
                    .columns
                    .iter()
                    .filter(|c| !rivals[i].own.contains(c))
                    .copied()
                    .collect();
                Some((sse(&alone), sse(&rivals[i].columns)))
            })
            .collect();
        for (k, &(i, j)) in self.pairs.iter().enumerate() {
            let run = runs[i].as_ref().expect("a truth has a run");
            let n = run.moving.max(2) as f64;
            let n_eff = (n * noise.effective_fraction).max(2.0);
            let data = [Samples {
                q: &run.q,
                qd: &run.qd,
                qdd: &run.qdd,
                u: &run.u,
            }];
            let sse = coefficients(&data, &rivals[j].columns).map_or(0.0, |(_, sse)| sse);
            let (signature, floor) = own_fits[i].expect("a truth has a run");
            let chi2 = sse * thin as f64 / var;
            let evidence = n_eff * (chi2 / n).ln_1p();
            let dk = rivals[j].columns.len() as f64 - rivals[i].columns.len() as f64;
            pairs.push(PairScore {
                truth: rivals[i].label.clone(),
                fitted: rivals[j].label.clone(),
                chi2,
                evidence,
                delta_bic: evidence + dk * n_eff.ln(),
                separable: separable.get(k).copied().unwrap_or(true),
                likeness: if with_likeness {
                    self.likeness(run, i, j)
                } else {
                    None
                },
                share: super::criterion::share(
                    sse - floor,
                    signature - floor,
                    run.u.iter().map(|v| v * v).sum::<f64>(),
                ),
            });
        }
        let counted = pairs.iter().filter(|p| p.separable);
        let min_delta_bic = counted.clone().map(|p| p.delta_bic).reduce(f64::min);
        let min_evidence = counted.map(|p| p.evidence).reduce(f64::min).unwrap_or(0.0);
        let likeness = pairs.iter().filter_map(|p| p.likeness).reduce(f64::max);
        Ok(Discrimination {
            pairs,
            min_delta_bic,
            min_evidence,
            d_s: None,
            likeness,
            peak_input: peak_force,
            peak_speed,
            peak_travel: Some(travel),
            within_limits: peak_speed <= limits.max_speed_m_s && travel <= limits.stroke_m,
            noise: *noise,
        })
    }
}

/// Design the force profile for `problem` (module doc).
pub fn design_axis_input(
    problem: &AxisProblem,
    opts: &DesignOptions,
) -> Result<AxisInputDesign, ExperimentError> {
    let start = std::time::Instant::now();
    let l = &problem.limits;
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(ExperimentError::Option(format!(
                "{name} must be a positive number, got {v}"
            )))
        }
    };
    positive("max_force", l.max_force_n)?;
    positive("stroke", l.stroke_m)?;
    positive("duration", l.duration_s)?;
    positive("dt", l.dt_s)?;
    positive("noise", problem.noise.equation_rms)?;
    if l.max_speed_m_s.is_nan() || l.max_speed_m_s <= 0.0 {
        return Err(ExperimentError::Option(format!(
            "max_speed must be positive, got {}",
            l.max_speed_m_s
        )));
    }
    if l.duration_s < 10.0 * l.dt_s || l.duration_s / l.dt_s > 2e6 {
        return Err(ExperimentError::Option(format!(
            "duration {} s at dt {} s: between 10 and 2,000,000 samples are needed",
            l.duration_s, l.dt_s
        )));
    }
    if problem.rivals.len() < 2 || problem.rivals.iter().all(|r| r.params.is_none()) {
        return Err(ExperimentError::Option(
            "at least two rivals are needed, one of them with a model to simulate".into(),
        ));
    }
    let ev = AxisEvaluator::new(problem);
    let span = Span {
        level: l.max_force_n,
        duration_s: l.duration_s,
        dt_s: l.dt_s,
        max_speed: l.max_speed_m_s,
        max_travel: l.stroke_m,
    };
    let Found {
        input,
        chosen,
        t_s,
        samples,
        designed,
        menu,
        best_menu,
        gain_over_menu,
        inseparable,
        evaluations,
        notes,
    } = search(&ev, &span, opts)?;
    let u_n = t_s.iter().map(|t| samples.iq(*t)).collect();
    Ok(AxisInputDesign {
        input,
        chosen,
        t_s,
        u_n,
        designed,
        menu,
        best_menu,
        gain_over_menu,
        inseparable,
        limits: *l,
        noise: problem.noise,
        evaluations,
        elapsed_s: start.elapsed().as_secs_f64(),
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::axis::params::{CoulombFriction, OffsetForce, ViscousFriction};

    /// An axis of 10 kg with a viscous friction and either a Coulomb friction or an offset
    /// force of the same size.
    fn rivals() -> Vec<AxisRival> {
        let mut coulomb = AxisParams::inertia_only(10.0);
        coulomb.effects.viscous_friction = Some(ViscousFriction { f_v: 40.0 });
        coulomb.effects.coulomb_friction = Some(CoulombFriction { f_c: 5.0 });
        let mut offset = coulomb.clone();
        offset.effects.coulomb_friction = None;
        offset.effects.offset_force = Some(OffsetForce { f_0: 5.0 });
        vec![
            AxisRival::of("coulomb_friction", coulomb).unwrap(),
            AxisRival::of("offset_force", offset).unwrap(),
        ]
    }

    fn problem(stroke: f64) -> AxisProblem {
        AxisProblem {
            rivals: rivals(),
            limits: AxisLimits {
                max_force_n: 20.0,
                max_speed_m_s: 0.5,
                stroke_m: stroke,
                duration_s: 4.0,
                dt_s: 1e-3,
            },
            noise: Noise {
                equation_rms: 0.5,
                effective_fraction: 0.5,
            },
        }
    }

    /// Under a force that keeps the axis moving one way, sgn(q_d) is the constant 1: a Coulomb
    /// friction and an offset force are the same column. Reversals separate them.
    #[test]
    fn coulomb_and_offset_are_alike_one_way_and_told_apart_by_reversals() {
        let p = problem(10.0);
        let ev = AxisEvaluator::new(&p);
        let one_way = Input::parse("const:15", 4.0).unwrap();
        let d = ev.evaluate(&one_way, 1, &[], true).unwrap();
        assert!(d.likeness.unwrap() > 1.0 - 1e-9, "{d:?}");
        assert!(d.pairs.iter().all(|p| p.chi2 < 1e-12), "{d:?}");
        let reversing = Input::parse("sine:amp=15,freq=1", 4.0).unwrap();
        let d = ev.evaluate(&reversing, 1, &[], true).unwrap();
        assert!(d.likeness.unwrap() < 0.9, "{d:?}");
        assert!(d.pairs.iter().all(|p| p.delta_bic > 100.0), "{d:?}");
    }

    /// The design separates them better than every menu profile, within the force limit, the
    /// speed limit and a short stroke.
    #[test]
    fn the_design_beats_the_menu_within_the_stroke() {
        let p = problem(0.2);
        let d = design_axis_input(&p, &DesignOptions::default()).unwrap();
        assert_eq!(d.chosen, "designed", "{:?}", d.notes);
        let x = &d.designed;
        assert!(x.within_limits, "{x:?}");
        assert!(
            x.peak_travel.unwrap() <= 0.2 && x.peak_speed <= 0.5,
            "{x:?}"
        );
        assert!(d.u_n.iter().all(|u| u.abs() <= 20.0 + 1e-12));
        let menu = d
            .menu
            .iter()
            .filter_map(|m| m.discrimination.as_ref())
            .filter_map(|m| m.min_delta_bic)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(
            x.min_delta_bic.unwrap() > menu.max(0.0),
            "{x:?} menu {menu}"
        );
        println!(
            "axis design: weakest pair's expected delta BIC {:.1} against the menu's {menu:.1}, \
             travel {:.3} m, peak speed {:.3} m/s, {} evaluations",
            x.min_delta_bic.unwrap(),
            x.peak_travel.unwrap(),
            x.peak_speed,
            d.evaluations
        );
        assert!(Input::parse(&d.input, 4.0).is_ok());
    }

    #[test]
    fn bad_limits_are_named() {
        let mut p = problem(0.05);
        p.limits.stroke_m = -1.0;
        let e = design_axis_input(&p, &DesignOptions::default()).unwrap_err();
        assert!(e.to_string().contains("stroke"), "{e}");
    }
}
