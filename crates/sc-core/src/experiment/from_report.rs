//! A design problem from a diagnosis report (docs/formats.md#diagnosis-report-json): the
//! rivals are a finding and its confounded group (or the effects the user names), each with
//! the model the diagnosis fitted for it; the noise is the one the extended model leaves;
//! the limits default to what the diagnosed data did.

use serde::Serialize;
use serde_json::Value;

use super::{ExperimentError, Limits, Noise, Problem, Rival};
use crate::diagnose::candidates::{all, Candidate};
use crate::diagnose::report::MeasurementModel;
use crate::params::Params;
use crate::regressor::Column;

/// What the user sets instead of the report's defaults.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// The finding (index into the report's findings, then its partial findings).
    pub finding: Option<usize>,
    /// Rival effects by name (`torque_ripple:2` for a ripple of order 2).
    pub rivals: Option<Vec<String>>,
    /// The known model (geometry, masses, motor) in place of the report's extended model; the
    /// report's effects are kept.
    pub params: Option<Params>,
    /// Current limit, A.
    pub max_current_a: Option<f64>,
    /// Speed limit, rad/s.
    pub max_speed_rad_s: Option<f64>,
    /// Duration, s.
    pub duration_s: Option<f64>,
    /// Sample period, s.
    pub dt_s: Option<f64>,
    /// Whether omega is measured.
    pub omega_measured: Option<bool>,
}

/// Where the problem came from, for the summary.
#[derive(Debug, Clone, Serialize)]
pub struct Origin {
    /// The finding's effect (its index among findings then partial findings), if any.
    pub finding: Option<String>,
    /// The rivals' labels.
    pub rivals: Vec<String>,
    /// How alike the finding's group was on the diagnosed data (its `separation`).
    pub likeness_before: Option<f64>,
    /// The menu proposal the report made.
    pub report_proposal: Option<String>,
    /// How the limits were set.
    pub notes: Vec<String>,
}

fn field<'a>(v: &'a Value, path: &str) -> Result<&'a Value, ExperimentError> {
    let mut cur = v;
    for part in path.split('.') {
        cur = match part.parse::<usize>() {
            Ok(i) => cur.get(i),
            Err(_) => cur.get(part),
        }
        .ok_or_else(|| ExperimentError::Report(format!("{path}: missing")))?;
    }
    Ok(cur)
}

fn number(v: &Value, path: &str) -> Result<f64, ExperimentError> {
    field(v, path)?
        .as_f64()
        .ok_or_else(|| ExperimentError::Report(format!("{path}: not a number")))
}

/// A candidate by name: `id`, or `torque_ripple:K`; `k` fills a ripple's order when the name
/// has none.
pub fn candidate(name: &str, k: Option<u32>) -> Result<Candidate, ExperimentError> {
    let (id, order) = match name.split_once(':') {
        Some((id, k)) => {
            let k: u32 = k.trim().parse().map_err(|_| {
                ExperimentError::Option(format!(
                    "rival {name}: the order after ':' must be a whole number"
                ))
            })?;
            (id.trim(), Some(k))
        }
        None => (name.trim(), k),
    };
    let known: Vec<Candidate> = all();
    if !known.iter().any(|c| c.id == id) {
        let mut ids: Vec<&str> = known.iter().map(|c| c.id).collect();
        ids.dedup();
        return Err(ExperimentError::Option(format!(
            "unknown effect {id:?} (expected one of: {})",
            ids.join(", ")
        )));
    }
    if id == "torque_ripple" && order.is_none() {
        return Err(ExperimentError::Option(
            "torque_ripple needs its order: torque_ripple:K (K = 1..12)".into(),
        ));
    }
    known
        .into_iter()
        .find(|c| c.id == id && (c.k.is_none() || c.k == order))
        .ok_or_else(|| {
            ExperimentError::Option(format!("{name}: the ripple's order must be in 1..=12"))
        })
}

/// `params` with effect `out` removed and `id` set to `values` (`k` made an integer).
fn swapped(
    params: &Params,
    out: &str,
    id: &str,
    values: &serde_json::Map<String, Value>,
) -> Result<Params, ExperimentError> {
    let mut fx =
        serde_json::to_value(params.effects).map_err(|e| ExperimentError::Report(e.to_string()))?;
    let obj = fx.as_object_mut().expect("effects serialise to an object");
    obj.remove(out);
    let mut vals = values.clone();
    if let Some(k) = vals.get("k").and_then(Value::as_f64) {
        vals.insert("k".into(), Value::from(k.round() as u64));
    }
    obj.insert(id.into(), Value::Object(vals));
    let mut p = params.clone();
    p.effects = serde_json::from_value(fx)
        .map_err(|e| ExperimentError::Report(format!("rival {id}: {e}")))?;
    p.validate()
        .map_err(|e| ExperimentError::Report(format!("rival {id}: {e}")))?;
    Ok(p)
}

/// The design problem of `report` (a diagnosis report's JSON) with `o` applied, and where it
/// came from.
pub fn problem(report: &Value, o: &Overrides) -> Result<(Problem, Origin), ExperimentError> {
    let mechanism = field(report, "mechanism")?.as_str().unwrap_or("");
    if mechanism != "slider_crank" {
        return Err(ExperimentError::Report(format!(
            "mechanism: {mechanism:?}; sc design-input designs for slider_crank reports"
        )));
    }
    let mut extended: Params =
        serde_json::from_value(field(report, "extended.parameters")?.clone())
            .map_err(|e| ExperimentError::Report(format!("extended.parameters: {e}")))?;
    if let Some(p) = &o.params {
        let effects = extended.effects;
        extended = p.clone();
        extended.effects = effects;
    }
    // The findings, then the partial findings (an unexplained residual's).
    let mut findings: Vec<&Value> = Vec::new();
    for list in ["findings", "partial_findings"] {
        if let Some(a) = report.get(list).and_then(Value::as_array) {
            findings.extend(a.iter());
        }
    }
    let group = |f: &Value| -> Vec<String> {
        let mut g = vec![f
            .get("effect")
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_string()];
        if let Some(c) = f.get("confounded_with").and_then(Value::as_array) {
            g.extend(c.iter().filter_map(Value::as_str).map(String::from));
        }
        g
    };
    let named_ids: Option<Vec<String>> = o.rivals.as_ref().map(|r| {
        r.iter()
            .map(|n| n.split(':').next().unwrap_or("").trim().to_string())
            .collect()
    });
    let chosen: Option<usize> = match (o.finding, &named_ids) {
        (Some(i), _) => {
            if i >= findings.len() {
                return Err(ExperimentError::Option(format!(
                    "finding {i}: the report has {} findings",
                    findings.len()
                )));
            }
            Some(i)
        }
        (None, Some(ids)) => findings
            .iter()
            .position(|f| group(f).iter().any(|g| ids.contains(g)))
            .or((!findings.is_empty()).then_some(0)),
        (None, None) => findings.iter().position(|f| group(f).len() > 1),
    };
    let Some(fi) = chosen else {
        return Err(ExperimentError::Report(
            "findings: no finding has a confounded group; name the rivals with --rivals".into(),
        ));
    };
    let f = findings[fi];
    let lead = f
        .get("effect")
        .and_then(Value::as_str)
        .ok_or_else(|| ExperimentError::Report(format!("findings.{fi}.effect: missing")))?
        .to_string();
    let lead_k = f
        .get("parameters")
        .and_then(|p| p.get("k"))
        .and_then(Value::as_f64)
        .map(|k| k.round() as u32);
    let fitted: Vec<(String, serde_json::Map<String, Value>)> = f
        .get("rivals")
        .and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .filter_map(|r| {
                    Some((
                        r.get("effect")?.as_str()?.to_string(),
                        r.get("parameters")?.as_object()?.clone(),
                    ))
                })
                .collect()
        })
        .unwrap_or_default();
    let names: Vec<String> = match &o.rivals {
        Some(r) => r.clone(),
        None => group(f),
    };
    let mut rivals: Vec<Rival> = Vec::new();
    for name in &names {
        let id = name.split(':').next().unwrap_or("").trim();
        let fit = fitted.iter().find(|(e, _)| e == id);
        let k = if id == lead {
            lead_k
        } else {
            fit.and_then(|(_, p)| p.get("k"))
                .and_then(Value::as_f64)
                .map(|k| k.round() as u32)
        };
        let cand = candidate(name, k)?;
        let params = if id == lead && (cand.k.is_none() || cand.k == lead_k) {
            Some(extended.clone())
        } else {
            match fit {
                Some((_, values)) if cand.k.is_none() || cand.k == k => {
                    Some(swapped(&extended, &lead, id, values)?)
                }
                _ => None,
            }
        };
        if rivals.iter().any(|r| r.candidate == cand) {
            continue;
        }
        rivals.push(Rival {
            candidate: cand,
            params,
        });
    }
    // The noise of the extended model.
    let equation_rms = number(report, "residual.equation_rms")?;
    let effective = number(report, "residual.effective_samples")?;
    let pieces = field(report, "data")?
        .as_array()
        .ok_or_else(|| ExperimentError::Report("data: not a list".into()))?;
    let held: f64 = pieces
        .iter()
        .filter(|p| p.get("role").and_then(Value::as_str) == Some("holdout"))
        .filter_map(|p| p.get("samples").and_then(Value::as_f64))
        .sum();
    let effective_fraction = if held > 0.0 {
        (effective / held).clamp(1e-6, 1.0)
    } else {
        1.0
    };
    let measurement = report
        .get("residual")
        .and_then(|r| r.get("measurement"))
        .filter(|m| !m.is_null())
        .map(|m| -> Result<MeasurementModel, ExperimentError> {
            let counts = match m.get("counts_per_rev") {
                None | Some(Value::Null) => None,
                Some(c) => Some(
                    c.as_u64()
                        .filter(|c| *c > 0 && *c <= u32::MAX as u64)
                        .ok_or_else(|| {
                            ExperimentError::Report(
                                "residual.measurement.counts_per_rev: not a count".into(),
                            )
                        })? as u32,
                ),
            };
            Ok(MeasurementModel {
                counts_per_rev: counts,
                theta_noise_rad: number(m, "theta_noise_rad")?,
                omega_noise_rad_s: number(m, "omega_noise_rad_s")?,
                omega_measured: m
                    .get("omega_measured")
                    .and_then(Value::as_bool)
                    .ok_or_else(|| {
                        ExperimentError::Report(
                            "residual.measurement.omega_measured: missing".into(),
                        )
                    })?,
            })
        })
        .transpose()?;
    // The limits: the user's, or what the data did.
    let mut notes = Vec::new();
    let mut duration = 0.0;
    let mut dt: Option<f64> = None;
    let mut iq_max: Option<f64> = None;
    let mut w_max: Option<f64> = None;
    let mut omega_measured = true;
    for p in pieces {
        let span = field(p, "span_s")?;
        let (a, b) = (number(span, "0")?, number(span, "1")?);
        let n = number(p, "samples")?;
        if n >= 2.0 {
            dt.get_or_insert((b - a) / (n - 1.0));
            duration += (b - a) * n / (n - 1.0);
        }
        if let Some(v) = p.get("iq_abs_max").and_then(Value::as_f64) {
            iq_max = Some(iq_max.map_or(v, |m| m.max(v)));
        }
        if let Some(v) = p.get("omega_abs_max").and_then(Value::as_f64) {
            w_max = Some(w_max.map_or(v, |m| m.max(v)));
        }
        if p.get("omega_measured").and_then(Value::as_bool) == Some(false) {
            omega_measured = false;
        }
    }
    let max_current_a = match (o.max_current_a, iq_max) {
        (Some(v), _) => v,
        (None, Some(v)) if v > 0.0 => {
            notes.push(format!(
                "current limit {v:.4} A: the largest |iq| of the diagnosed data"
            ));
            v
        }
        _ => {
            return Err(ExperimentError::Report(
                "data: no iq_abs_max (a report from before sc design-input): give the \
                 current limit (--max-current)"
                    .into(),
            ))
        }
    };
    let max_speed_rad_s = match (o.max_speed_rad_s, w_max) {
        (Some(v), _) => v,
        (None, Some(v)) if v > 0.0 => {
            notes.push(format!(
                "speed limit {:.3} rad/s: 1.5 times the fastest the diagnosed data went",
                1.5 * v
            ));
            1.5 * v
        }
        _ => {
            notes.push("no speed limit".into());
            f64::INFINITY
        }
    };
    let dt_s = o.dt_s.or(dt).ok_or_else(|| {
        ExperimentError::Report("data: no piece with two samples (give --dt)".into())
    })?;
    let duration_s = o.duration_s.unwrap_or(duration);
    if o.duration_s.is_none() {
        notes.push(format!(
            "duration {duration_s:.3} s: the diagnosed data's (estimation and held out)"
        ));
    }
    if o.dt_s
        .is_some_and(|v| (v - dt.unwrap_or(v)).abs() > 1e-9 * v)
    {
        notes.push(
            "the sample period differs from the diagnosed data's: the noise assumed (theirs) \
             makes the expected delta BIC only indicative"
                .into(),
        );
    }
    // The free base: the masses the diagnosis freed (r, l, c_d stay at their values).
    let free: Vec<String> = report
        .get("free")
        .and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .filter_map(Value::as_str)
                .map(String::from)
                .collect()
        })
        .unwrap_or_else(|| vec!["m1".into(), "m2".into(), "m3".into()]);
    let mut base = Vec::new();
    for name in &free {
        match name.as_str() {
            "m1" => base.push(Column::M1),
            "m2" => base.push(Column::M2),
            "m3" => base.push(Column::M3),
            other => notes.push(format!(
                "{other} was free in the diagnosis; the design holds it at its value"
            )),
        }
    }
    let separation = f.get("separation");
    let origin = Origin {
        finding: Some(format!("{lead} (finding {fi})")),
        rivals: rivals.iter().map(Rival::label).collect(),
        likeness_before: separation
            .and_then(|s| s.get("likeness_here"))
            .and_then(Value::as_f64),
        report_proposal: separation
            .and_then(|s| s.get("input"))
            .and_then(Value::as_str)
            .map(String::from),
        notes,
    };
    Ok((
        Problem {
            rivals,
            base,
            limits: Limits {
                max_current_a,
                max_speed_rad_s,
                duration_s,
                dt_s,
                omega_measured: o.omega_measured.unwrap_or(omega_measured),
            },
            noise: Noise {
                equation_rms,
                effective_fraction,
            },
            measurement: measurement.map(|m| MeasurementModel {
                omega_measured: o.omega_measured.unwrap_or(m.omega_measured),
                ..m
            }),
        },
        origin,
    ))
}

/// The axis's limits that have no default in an axis report (the report says nothing of the
/// rig's force range or stroke).
#[derive(Debug, Clone, Copy, Default)]
pub struct AxisOverrides {
    /// Force limit, N.
    pub max_force_n: Option<f64>,
    /// Stroke (largest travel), m.
    pub stroke_m: Option<f64>,
}

/// Default duration of an axis experiment, s.
pub const AXIS_DURATION_S: f64 = 4.0;
/// Default sample period of an axis experiment, s (the EMPS rate).
pub const AXIS_DT_S: f64 = 1e-3;

/// The axis design problem of an axis diagnosis report: the rivals named in `o.rivals` (the
/// report's findings confound nothing on EMPS), the first of them present in the report's
/// final model (`parameters`) simulated as the truth, each other one its structure with the
/// first one's effect swapped for its own (refitted only); the noise the final model's
/// held-out force error; the limits from `o` and `axis` (`max_speed_rad_s` read as m/s).
pub fn axis_problem(
    report: &Value,
    o: &Overrides,
    axis: &AxisOverrides,
) -> Result<(super::axis::AxisProblem, Origin), ExperimentError> {
    use super::axis::{AxisLimits, AxisProblem, AxisRival};
    use crate::axis::regressor::{columns_of, AxisColumn};
    use crate::axis::AxisParams;
    let model: AxisParams = serde_json::from_value(field(report, "parameters")?.clone())
        .map_err(|e| ExperimentError::Report(format!("parameters: {e}")))?;
    model
        .validate()
        .map_err(|e| ExperimentError::Report(format!("parameters: {e}")))?;
    let Some(names) = &o.rivals else {
        return Err(ExperimentError::Option(
            "an axis report names no confounded group: name the rivals with --rivals (e.g. \
             coulomb_friction,offset_force)"
                .into(),
        ));
    };
    let present = model.effects.identifiers();
    let lead = names
        .iter()
        .map(|n| n.trim())
        .find(|n| present.contains(n))
        .ok_or_else(|| {
            ExperimentError::Option(format!(
                "none of the rivals {} is in the report's model (its effects: {})",
                names.join(", "),
                present.join(", ")
            ))
        })?
        .to_string();
    let period = model.effects.position_ripple.map_or(1.0, |r| r.period);
    let lead_cols = AxisColumn::of_effect(&lead, period).expect("a present effect");
    let mut rivals = Vec::new();
    for name in names {
        let id = name.trim();
        let own = AxisColumn::of_effect(id, period).ok_or_else(|| {
            ExperimentError::Option(format!(
                "unknown axis effect {id:?} (expected one of: {})",
                crate::axis::params::AXIS_EFFECTS.join(", ")
            ))
        })?;
        if rivals.iter().any(|r: &AxisRival| r.label == id) {
            continue;
        }
        if id == lead {
            rivals.push(AxisRival {
                label: id.to_string(),
                columns: columns_of(&model).0,
                own,
                params: Some(model.clone()),
            });
            continue;
        }
        let mut columns: Vec<AxisColumn> = columns_of(&model)
            .0
            .into_iter()
            .filter(|c| !lead_cols.contains(c))
            .collect();
        for c in &own {
            if !columns.contains(c) {
                columns.push(*c);
            }
        }
        rivals.push(AxisRival {
            label: id.to_string(),
            columns,
            own,
            params: None,
        });
    }
    let need = |v: Option<f64>, flag: &str| {
        v.ok_or_else(|| ExperimentError::Option(format!("an axis design needs {flag}")))
    };
    let mut notes = vec![format!(
        "{lead} (in the report's model) is simulated as the truth; the others are its \
         structure with {lead} swapped for their own effect, refitted only"
    )];
    let duration_s = o.duration_s.unwrap_or(AXIS_DURATION_S);
    let dt_s = o.dt_s.unwrap_or(AXIS_DT_S);
    if o.duration_s.is_none() || o.dt_s.is_none() {
        notes.push(format!("duration {duration_s} s at dt {dt_s} s"));
    }
    let noise = number(report, "residual.heldout_rms_force")?;
    Ok((
        AxisProblem {
            rivals,
            limits: AxisLimits {
                max_force_n: need(axis.max_force_n, "--max-force (N)")?,
                max_speed_m_s: need(o.max_speed_rad_s, "--max-speed (m/s)")?,
                stroke_m: need(axis.stroke_m, "--stroke (m)")?,
                duration_s,
                dt_s,
            },
            noise: Noise {
                equation_rms: noise,
                effective_fraction: 1.0,
            },
        },
        Origin {
            finding: Some(lead),
            rivals: names.iter().map(|n| n.trim().to_string()).collect(),
            likeness_before: None,
            report_proposal: None,
            notes,
        },
    ))
}
