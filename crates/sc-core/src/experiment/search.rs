//! The search every mechanism kind shares: the old menu scored, the separable pairs found,
//! the sines family searched by the seeded RGA and polished, and the proposal chosen. A kind
//! supplies a [`Discriminator`]: its rivals and the figures of an input.

use super::criterion::Discrimination;
use super::profile;
use super::{DesignOptions, ExperimentError, MenuEntry};

/// A fitted rival that imitates all but this share of the truth's signature under every menu
/// profile cannot be told from it by any input: the pair does not count.
pub const INSEPARABLE_SHARE: f64 = 1e-9;
use crate::identify::rga::{evolve_from, RgaOptions};
use crate::input::Input;

/// A kind's rivals and how an input separates them.
pub trait Discriminator: Sync {
    /// The ordered pairs (truth, fitted) as rival indices.
    fn pairs(&self) -> &[(usize, usize)];
    /// A rival's label.
    fn label(&self, rival: usize) -> String;
    /// The figures of `input` (held at the samples), rows thinned to every `thin`-th, the
    /// pairs flagged by `separable` (all separable when empty), the likeness when
    /// `with_likeness`.
    fn evaluate(
        &self,
        input: &Input,
        thin: usize,
        separable: &[bool],
        with_likeness: bool,
    ) -> Result<Discrimination, String>;
}

/// The experiment's input level, duration, sample period and speed limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Span {
    /// The input's limit (current, A; an axis's force, N).
    pub level: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Sample period, s.
    pub dt_s: f64,
    /// The speed limit (rad/s; m/s), for the penalty of infeasible runs.
    pub max_speed: f64,
    /// The travel limit (an axis's stroke, m; infinite for a crank), for the same penalty.
    pub max_travel: f64,
}

/// What the search found.
pub struct Found {
    /// The proposed `--input` spec.
    pub input: String,
    /// `designed`, `menu` or `none`.
    pub chosen: &'static str,
    /// The sample times, s.
    pub t_s: Vec<f64>,
    /// The proposal held at each sample.
    pub samples: Input,
    /// The designed profile's figures.
    pub designed: Discrimination,
    /// The menu.
    pub menu: Vec<MenuEntry>,
    /// The best menu profile.
    pub best_menu: Option<String>,
    /// Designed minus best menu, weakest pair's expected delta BIC.
    pub gain_over_menu: Option<f64>,
    /// Pairs no profile separates.
    pub inseparable: Vec<(String, String)>,
    /// Criterion evaluations.
    pub evaluations: u64,
    /// Remarks.
    pub notes: Vec<String>,
}

/// The search's objective for figures `d` (> 1 within the limits, in (0, 0.5] beyond them).
fn objective(d: &Discrimination, d_ref: Option<f64>, span: &Span, w: f64) -> f64 {
    if !d.within_limits {
        let over = |v: f64, limit: f64| {
            if limit.is_finite() && v > limit {
                (v - limit) / limit
            } else {
                0.0
            }
        };
        let excess = over(d.peak_speed, span.max_speed)
            + d.peak_travel.map_or(0.0, |t| over(t, span.max_travel));
        return 0.5 * (-excess).exp();
    }
    let bonus = match (d.d_s, d_ref) {
        (Some(a), Some(b)) => (w * (a - b)).clamp(-20.0, 20.0).exp(),
        _ => 1.0,
    };
    1.0 + d.min_evidence.ln_1p() * bonus
}

/// Search the input that separates the rivals of `ev` best within `span` (module doc of
/// [`super`]).
pub fn search(
    ev: &impl Discriminator,
    span: &Span,
    opts: &DesignOptions,
) -> Result<Found, ExperimentError> {
    let times = crate::simulate::SimOptions {
        t_end: span.duration_s,
        dt: span.dt_s,
        ..Default::default()
    }
    .sample_times()
    .map_err(|e| ExperimentError::Option(e.to_string()))?;
    let held = |input: &Input| input.held(&times);
    let mut evaluations = 0u64;
    let mut notes = Vec::new();

    // 1. The menu under the same limits.
    let mut menu = Vec::with_capacity(profile::MENU);
    for kind in 0..profile::MENU {
        let mut entry: Option<MenuEntry> = None;
        let mut last = String::new();
        for scale in [1.0, 0.75, 0.5, 0.25] {
            let spec =
                profile::menu_spec(kind, span.level * scale, span.duration_s).expect("a menu kind");
            last = spec.clone();
            let input = Input::parse(&spec, span.duration_s)
                .map_err(|e| ExperimentError::Option(format!("menu profile {spec}: {e}")))?;
            evaluations += 1;
            match ev.evaluate(&held(&input), 1, &[], true) {
                Ok(d) if d.within_limits => {
                    entry = Some(MenuEntry {
                        input: spec,
                        discrimination: Some(d),
                        note: None,
                    });
                    break;
                }
                Ok(_) => continue,
                Err(e) => {
                    entry = Some(MenuEntry {
                        input: spec,
                        discrimination: None,
                        note: Some(e),
                    });
                    break;
                }
            }
        }
        menu.push(entry.unwrap_or(MenuEntry {
            input: last,
            discrimination: None,
            note: Some("exceeds a limit at every level tried".into()),
        }));
    }

    // 2. The separable pairs: those under which some menu profile leaves the fitted rival a
    //    share of the truth's signature it cannot imitate.
    let npairs = ev.pairs().len();
    let separable: Vec<bool> = (0..npairs)
        .map(|k| {
            let shares: Vec<f64> = menu
                .iter()
                .filter_map(|m| m.discrimination.as_ref())
                .map(|d| d.pairs[k].share)
                .collect();
            shares.is_empty() || shares.iter().any(|s| *s > INSEPARABLE_SHARE)
        })
        .collect();
    let mut inseparable: Vec<(String, String)> = Vec::new();
    for (k, &(i, j)) in ev.pairs().iter().enumerate() {
        let (a, b) = (ev.label(i), ev.label(j));
        if !separable[k] {
            inseparable.push((a, b));
        }
    }
    for d in menu.iter_mut().filter_map(|m| m.discrimination.as_mut()) {
        *d = rescored(d.clone(), &separable);
    }
    let best_menu = menu
        .iter()
        .filter(|m| m.discrimination.is_some())
        .max_by(|a, b| {
            let e = |m: &MenuEntry| m.discrimination.as_ref().map_or(0.0, |d| d.min_evidence);
            e(a).total_cmp(&e(b))
        })
        .cloned();
    let d_ref = best_menu
        .as_ref()
        .and_then(|m| m.discrimination.as_ref())
        .and_then(|d| d.d_s);

    // 3. The search, on thinned rows, from the menu multisine among random members.
    let family = profile::Family::new(span.duration_s, span.dt_s, span.level);
    let thin = times.len().div_ceil(opts.search_rows).max(1);
    let bounds = family.bounds();
    let judge = |genes: &[f64], thin: usize| -> f64 {
        match ev.evaluate(&held(&family.input(genes)), thin, &separable, false) {
            Ok(d) => objective(&d, d_ref, span, opts.ds_weight),
            Err(_) => 0.0,
        }
    };
    let any_separable = separable.iter().any(|s| *s);
    let starts: Vec<Vec<f64>> = family.menu_multisine().into_iter().collect();
    let mut best: Vec<f64> = starts.first().cloned().unwrap_or_else(|| {
        let mut g = vec![0.0; family.len()];
        g[0] = span.level;
        g
    });
    if any_separable {
        let rga = RgaOptions {
            population: opts.population,
            generations: opts.generations,
            seed: opts.seed,
            ..RgaOptions::default()
        };
        let run = evolve_from(&bounds, &starts, |g: &[f64]| judge(g, thin), &rga, |_| true)
            .map_err(|e| ExperimentError::Option(e.to_string()))?;
        evaluations += run.evaluations;
        // 4. Polish gene by gene on the same rows: a pattern search with halving steps.
        let (polished, n) = pattern_search(&run.best, &bounds, 0.125, opts.polish_halvings, |g| {
            judge(g, thin)
        });
        evaluations += n;
        best = polished;
    } else {
        notes.push(
            "no profile separates any pair of rivals (each imitates the others' data under \
             every profile tried): no experiment can tell them apart; knowing another \
             parameter would"
                .into(),
        );
    }
    let designed_input = family.input(&best);
    let designed_held = held(&designed_input);
    evaluations += 1;
    let designed = ev
        .evaluate(&designed_held, 1, &separable, true)
        .map_err(ExperimentError::Simulation)?;
    if !designed.within_limits {
        notes.push(format!(
            "the designed run exceeds a limit (peak speed {:.4} against {:.4}, travel {} \
             against {}): no feasible profile was found",
            designed.peak_speed,
            span.max_speed,
            designed
                .peak_travel
                .map_or_else(|| "-".to_string(), |t| format!("{t:.4}")),
            if span.max_travel.is_finite() {
                format!("{:.4}", span.max_travel)
            } else {
                "-".to_string()
            }
        ));
    }
    let menu_best = best_menu.as_ref().and_then(|m| m.discrimination.as_ref());
    let gain_over_menu = match (
        designed.min_delta_bic,
        menu_best.and_then(|d| d.min_delta_bic),
    ) {
        (Some(a), Some(b)) => Some(a - b),
        _ => None,
    };
    let menu_wins = !designed.within_limits
        || menu_best.is_some_and(|m| m.min_evidence > designed.min_evidence);
    let (input, chosen, samples) = match (&best_menu, menu_wins, any_separable) {
        (_, _, false) => (designed_input.to_string(), "none", designed_held),
        (Some(m), true, _) => {
            notes.push(format!(
                "the menu profile {} separates the rivals better than the search found: it \
                 is the proposal",
                m.input
            ));
            let input = Input::parse(&m.input, span.duration_s)
                .map_err(|e| ExperimentError::Option(e.to_string()))?;
            (m.input.clone(), "menu", held(&input))
        }
        _ => (designed_input.to_string(), "designed", designed_held),
    };
    Ok(Found {
        input,
        chosen,
        t_s: times,
        samples,
        designed,
        best_menu: best_menu.map(|m| m.input),
        menu,
        gain_over_menu,
        inseparable,
        evaluations,
        notes,
    })
}

/// `d` with its pairs' separability set from `separable` and the minima recomputed.
fn rescored(mut d: Discrimination, separable: &[bool]) -> Discrimination {
    for (p, s) in d.pairs.iter_mut().zip(separable) {
        p.separable = *s;
    }
    let counted = d.pairs.iter().filter(|p| p.separable);
    d.min_delta_bic = counted.clone().map(|p| p.delta_bic).reduce(f64::min);
    d.min_evidence = counted.map(|p| p.evidence).reduce(f64::min).unwrap_or(0.0);
    d
}

/// Most passes of the polishing pattern search.
const MAX_PASSES: usize = 8;

/// Maximise `f` from `x0` one coordinate at a time: try +-`step` times each bound's width,
/// keep what improves, halve the step after a pass without improvement, `passes` halvings
/// (and at most [`MAX_PASSES`] passes in all). Returns the best point and the evaluations
/// made.
fn pattern_search(
    x0: &[f64],
    bounds: &[(f64, f64)],
    step: f64,
    passes: usize,
    f: impl Fn(&[f64]) -> f64,
) -> (Vec<f64>, u64) {
    let mut x = x0.to_vec();
    let mut fx = f(&x);
    let mut n = 1u64;
    let mut h = step;
    let mut halvings = 0;
    for _ in 0..MAX_PASSES {
        if halvings >= passes {
            break;
        }
        let mut improved = false;
        for k in 0..x.len() {
            for dir in [1.0, -1.0] {
                let mut y = x.clone();
                let (lo, hi) = bounds[k];
                y[k] = (y[k] + dir * h * (hi - lo)).clamp(lo, hi);
                if y[k] == x[k] {
                    continue;
                }
                let fy = f(&y);
                n += 1;
                if fy > fx {
                    x = y;
                    fx = fy;
                    improved = true;
                    break;
                }
            }
        }
        if !improved {
            h *= 0.5;
            halvings += 1;
        }
    }
    (x, n)
}
