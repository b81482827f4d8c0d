//! One stepwise-selection driver over a catalogue of effects, for every mechanism kind.
//!
//! A kind (the slider-crank, `crate::diagnose`; the linear axis, `crate::axis::diagnose`)
//! says how it fits and judges its models ([`SelectionProblem`]); [`select`] runs the same
//! steps for both:
//!
//! 1. **Forward.** From the baseline, every remaining candidate the kind finds worth judging
//!    extends the current model and is judged on held-out data ([`SelectionProblem::judge`]:
//!    the slider-crank screens by equation error and the score test and refits the shortlist
//!    by output error, the axis fits every column set by least squares). Of those that pay
//!    ([`SelectionProblem::pays`]), the best leads a group of its look-alikes
//!    ([`SelectionProblem::group`]), which leave the candidates together. The forward steps
//!    stop when none pays or `max_effects` are in.
//! 2. **Backward.** With two or more effects in, an effect accepted early can stop paying once
//!    later ones are in: while some effect's return to the model without it would not pay
//!    ([`SelectionProblem::return_gain`] at or above [`SelectionProblem::threshold`]), the
//!    one that would gain least is dropped, one step each.
//!
//! The driver decides the order and the bookkeeping; the criteria are the kind's.

/// A judged extension of the current model.
#[derive(Debug, Clone)]
pub struct Judged<M> {
    /// The candidate's index in the `remaining` list given to [`SelectionProblem::judge`].
    pub index: usize,
    /// The fitted model with it.
    pub model: M,
    /// Its held-out evidence against the current model (a delta BIC: negative is evidence for
    /// the extension).
    pub delta: f64,
}

/// The group a step selects: its leader and the look-alikes it cannot be told from.
#[derive(Debug, Clone)]
pub struct Group {
    /// The leader: an index into the paying list given to [`SelectionProblem::group`].
    pub leader: usize,
    /// The confounded rivals, in rank order, indices into the same list.
    pub rivals: Vec<usize>,
    /// What decided the order.
    pub ranked_by: &'static str,
}

/// What a step of [`select`] did.
#[derive(Debug, Clone)]
pub enum Event<C, M> {
    /// A forward step added `leader` (and set its rivals aside).
    Added {
        /// The effect added.
        leader: C,
        /// The rivals it could not be told from, in rank order.
        rivals: Vec<C>,
        /// What decided the order.
        ranked_by: &'static str,
        /// The model after the step.
        model: M,
        /// Its evidence against the model before.
        delta: f64,
    },
    /// A backward step dropped effect `id`.
    Removed {
        /// The effect dropped.
        id: &'static str,
        /// The model without it.
        model: M,
        /// What adding it back would gain (at or above the threshold: not enough).
        back: f64,
    },
}

impl<C, M> Event<C, M> {
    /// The model after the step.
    pub fn model(&self) -> &M {
        match self {
            Event::Added { model, .. } | Event::Removed { model, .. } => model,
        }
    }
}

/// How one mechanism kind fits and judges the models of its catalogue.
pub trait SelectionProblem {
    /// A catalogue candidate (an effect, or one variant of it).
    type Candidate: Clone;
    /// A fitted model.
    type Model: Clone;

    /// The effect identifier of a candidate (variants of one effect share it).
    fn id(&self, c: &Self::Candidate) -> &'static str;

    /// The effects of a model, in the order added.
    fn effects(&self, m: &Self::Model) -> Vec<&'static str>;

    /// The models `current` extended by each candidate of `remaining` worth judging at
    /// forward step `step` (0-based), fitted and judged. Candidates left out were not worth
    /// it (a kind may record why).
    fn judge(
        &mut self,
        step: usize,
        current: &Self::Model,
        remaining: &[Self::Candidate],
    ) -> Vec<Judged<Self::Model>>;

    /// Whether a judged extension by `c` earns its place; by default when its evidence is
    /// below the threshold.
    fn pays(&self, _current: &Self::Model, j: &Judged<Self::Model>, _c: &Self::Candidate) -> bool {
        j.delta < self.threshold()
    }

    /// The group of `paying` (ordered best first, each with its candidate) that the step
    /// selects; by default the best alone, ranked by the held-out data.
    fn group(
        &mut self,
        _current: &Self::Model,
        _paying: &[(&Judged<Self::Model>, &Self::Candidate)],
    ) -> Group {
        Group {
            leader: 0,
            rivals: Vec::new(),
            ranked_by: "held-out data",
        }
    }

    /// `current` refitted without effect `id`, for the backward step; None when it cannot be
    /// fitted or the effect may not leave (another effect refines it).
    fn without(
        &mut self,
        step: usize,
        current: &Self::Model,
        id: &'static str,
    ) -> Option<Self::Model>;

    /// The evidence for adding effect `id` back to `without` to make `with` (at or above the
    /// threshold: it no longer pays and is dropped).
    fn return_gain(
        &mut self,
        step: usize,
        id: &'static str,
        without: &Self::Model,
        with: &Self::Model,
    ) -> f64;

    /// Evidence below this pays (a delta BIC; -10 is "very strong" on the Kass-Raftery scale).
    fn threshold(&self) -> f64;
}

/// The steps [`select`] took.
#[derive(Debug, Clone)]
pub struct Path<C, M> {
    /// The model the selection started from.
    pub baseline: M,
    /// Its steps, in order.
    pub events: Vec<Event<C, M>>,
}

impl<C, M> Path<C, M> {
    /// The final model.
    pub fn current(&self) -> &M {
        self.events.last().map_or(&self.baseline, Event::model)
    }
}

/// Stepwise selection over `candidates` from `baseline`, adding at most `max_effects`
/// (forward steps, then backward steps; the module documentation says which).
pub fn select<P: SelectionProblem>(
    problem: &mut P,
    baseline: P::Model,
    mut remaining: Vec<P::Candidate>,
    max_effects: usize,
) -> Path<P::Candidate, P::Model> {
    let mut path = Path {
        baseline,
        events: Vec::new(),
    };
    for step in 0..max_effects {
        if remaining.is_empty() {
            break;
        }
        let current = path.current().clone();
        let judged = problem.judge(step, &current, &remaining);
        let mut paying: Vec<&Judged<P::Model>> = judged
            .iter()
            .filter(|j| problem.pays(&current, j, &remaining[j.index]))
            .collect();
        if paying.is_empty() {
            break;
        }
        paying.sort_by(|a, b| a.delta.total_cmp(&b.delta).then(a.index.cmp(&b.index)));
        let with: Vec<(&Judged<P::Model>, &P::Candidate)> =
            paying.iter().map(|j| (*j, &remaining[j.index])).collect();
        let group = problem.group(&current, &with);
        let lead = with[group.leader].0;
        let leader = remaining[lead.index].clone();
        let rivals: Vec<P::Candidate> = group
            .rivals
            .iter()
            .map(|k| remaining[with[*k].0.index].clone())
            .collect();
        let gone: Vec<&'static str> = rivals
            .iter()
            .chain([&leader])
            .map(|c| problem.id(c))
            .collect();
        let event = Event::Added {
            model: lead.model.clone(),
            delta: lead.delta,
            leader,
            rivals,
            ranked_by: group.ranked_by,
        };
        remaining.retain(|c| !gone.contains(&problem.id(c)));
        path.events.push(event);
    }
    backward(problem, &mut path);
    path
}

/// The backward steps of [`select`], appended to `path`: with two or more effects in, while
/// some effect's return would not pay, drop the one whose return would gain least.
pub fn backward<P: SelectionProblem>(problem: &mut P, path: &mut Path<P::Candidate, P::Model>) {
    loop {
        let current = path.current().clone();
        let effects = problem.effects(&current);
        if effects.len() < 2 {
            return;
        }
        let step = path.events.len();
        let mut worst: Option<(f64, &'static str, P::Model)> = None;
        for id in effects {
            let Some(without) = problem.without(step, &current, id) else {
                continue;
            };
            let back = problem.return_gain(step, id, &without, &current);
            if back >= problem.threshold() && worst.as_ref().is_none_or(|(b, _, _)| back > *b) {
                worst = Some((back, id, without));
            }
        }
        match worst {
            Some((back, id, model)) => path.events.push(Event::Removed { id, model, back }),
            None => return,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type Set = Vec<&'static str>;

    /// A toy kind: a model is a set of effects and its loss a price of 5 per effect plus what
    /// it leaves unexplained: 100 without `a` or its look-alike `a2`, 50 without `c` and 48
    /// without `d`, of which `b` explains all but 20 and 19.
    struct Toy {
        judged: Vec<usize>,
    }

    fn loss(m: &[&'static str]) -> f64 {
        let has = |e: &str| m.contains(&e);
        let part = |own: &str, alone: f64, beside_b: f64| match (has(own), has("b")) {
            (true, _) => 0.0,
            (false, true) => beside_b,
            (false, false) => alone,
        };
        let a = if has("a") || has("a2") { 0.0 } else { 100.0 };
        a + part("c", 50.0, 20.0) + part("d", 48.0, 19.0) + 5.0 * m.len() as f64
    }

    impl SelectionProblem for Toy {
        type Candidate = &'static str;
        type Model = Set;
        fn id(&self, c: &&'static str) -> &'static str {
            c
        }
        fn effects(&self, m: &Set) -> Vec<&'static str> {
            m.clone()
        }
        fn judge(&mut self, _: usize, cur: &Set, rem: &[&'static str]) -> Vec<Judged<Set>> {
            self.judged.push(rem.len());
            rem.iter()
                .enumerate()
                .map(|(index, c)| {
                    let mut model = cur.clone();
                    model.push(c);
                    let delta = loss(&model) - loss(cur);
                    Judged {
                        index,
                        model,
                        delta,
                    }
                })
                .collect()
        }
        /// Rivals: the look-alikes of the best (the same first letter) that pay as well.
        fn group(&mut self, _: &Set, paying: &[(&Judged<Set>, &&'static str)]) -> Group {
            let first = |k: usize| paying[k].1.chars().next();
            let rivals = (1..paying.len())
                .filter(|k| first(*k) == first(0) && paying[*k].0.delta == paying[0].0.delta)
                .collect();
            Group {
                leader: 0,
                rivals,
                ranked_by: "toy",
            }
        }
        fn without(&mut self, _: usize, cur: &Set, id: &'static str) -> Option<Set> {
            Some(cur.iter().copied().filter(|e| *e != id).collect())
        }
        fn return_gain(&mut self, _: usize, _: &'static str, without: &Set, with: &Set) -> f64 {
            loss(with) - loss(without)
        }
        fn threshold(&self) -> f64 {
            -10.0
        }
    }

    fn story(path: &Path<&'static str, Set>) -> Vec<String> {
        path.events
            .iter()
            .map(|e| match e {
                Event::Added {
                    leader,
                    rivals,
                    delta,
                    ..
                } => format!("+{leader}{rivals:?} {delta}"),
                Event::Removed { id, back, .. } => format!("-{id} {back}"),
            })
            .collect()
    }

    /// Forward: `a` (its look-alike `a2` set aside with it), then `b` (it explains most of `c`
    /// and `d`), `c` and `d`; backward: with `c` and `d` in, `b`'s return would cost 5, so it
    /// is dropped, and every other effect still pays.
    #[test]
    fn forward_then_backward_with_groups() {
        let mut toy = Toy { judged: Vec::new() };
        let path = select(&mut toy, Vec::new(), vec!["a", "a2", "b", "c", "d"], 5);
        assert_eq!(
            story(&path),
            ["+a[\"a2\"] -95", "+b[] -54", "+c[] -15", "+d[] -14", "-b 5"]
        );
        assert_eq!(path.current(), &vec!["a", "c", "d"]);
        assert_eq!(toy.judged, [5, 3, 2, 1]);
    }

    /// At most `max_effects` forward steps, none when nothing pays, and no backward step
    /// that does not pay its way.
    #[test]
    fn stops_at_max_effects_and_when_nothing_pays() {
        let mut toy = Toy { judged: Vec::new() };
        let path = select(&mut toy, Vec::new(), vec!["a", "b"], 1);
        assert_eq!(story(&path), ["+a[] -95"]);
        let mut toy = Toy { judged: Vec::new() };
        let path = select(&mut toy, vec!["a", "c", "d"], vec!["a2", "b"], 3);
        assert!(path.events.is_empty());
        assert_eq!(path.current(), &vec!["a", "c", "d"]);
    }
}
