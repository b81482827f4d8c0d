//! The real-coded genetic algorithm of the paper's Sec. 3.1, with its operators configurable,
//! offspring bred and evaluated in parallel with rayon, and every draw taken from a counter-based stream
//! (seed, purpose, generation, index), so a run is bit-identical for any thread count.
//!
//! One generation (steps 5-9): roulette-wheel selection of a mating pool (Eq. 39), arithmetic
//! crossover of consecutive pool pairs with probability p_c (Eq. 40, one alpha per gene),
//! uniform mutation of each offspring gene with probability p_m (Eq. 41), then the new
//! population is the best of parents and offspring. Fitness is D / sum E_i^2 (Eq. 37a).

use rand::RngExt;
use rayon::prelude::*;
use serde::Serialize;

use super::rng::{stream, Purpose};
use super::IdentifyError;

/// Operators and sizes. The defaults are the paper's (population 200, 100 generations,
/// p_c = 1, p_m = 0.08).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RgaOptions {
    /// Population size (even).
    pub population: usize,
    /// Generations.
    pub generations: usize,
    /// Crossover probability p_c.
    pub crossover: f64,
    /// Mutation probability p_m per gene.
    pub mutation: f64,
    /// The constant D of Eq. 37a.
    pub d: f64,
    /// Seed of every random stream.
    pub seed: u64,
}

impl Default for RgaOptions {
    fn default() -> Self {
        RgaOptions {
            population: 200,
            generations: 100,
            crossover: 1.0,
            mutation: 0.08,
            d: 1.0,
            seed: 0,
        }
    }
}

impl RgaOptions {
    /// Check the options.
    pub fn validate(&self) -> Result<(), IdentifyError> {
        let bad = |option, reason: String| Err(IdentifyError::Option { option, reason });
        if self.population < 2 || self.population % 2 != 0 {
            return bad(
                "pop",
                format!("must be an even number >= 2, got {}", self.population),
            );
        }
        if self.generations == 0 {
            return bad("gens", "must be at least 1".into());
        }
        if !(0.0..=1.0).contains(&self.crossover) {
            return bad(
                "crossover",
                format!("must be in [0, 1], got {}", self.crossover),
            );
        }
        if !(0.0..=1.0).contains(&self.mutation) {
            return bad(
                "mutation",
                format!("must be in [0, 1], got {}", self.mutation),
            );
        }
        if !(self.d > 0.0 && self.d.is_finite()) {
            return bad("d", format!("must be positive, got {}", self.d));
        }
        Ok(())
    }
}

/// One generation's record (the paper's Figs. 6 and 8).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Generation {
    /// Generation number (0 = the initial population).
    pub generation: usize,
    /// Best fitness.
    pub best_fitness: f64,
    /// Mean fitness.
    pub mean_fitness: f64,
    /// The best individual's genes.
    pub best: Vec<f64>,
}

/// The outcome of a run.
#[derive(Debug, Clone)]
pub struct RgaResult {
    /// The best individual's genes.
    pub best: Vec<f64>,
    /// Its fitness.
    pub fitness: f64,
    /// One record per generation.
    pub history: Vec<Generation>,
    /// Fitness evaluations.
    pub evaluations: u64,
}

/// Run the RGA on genes within `bounds`, maximising `fitness` (>= 0; 0 for infeasible).
/// `observe` sees every generation (progress bars, cancellation: return false to stop).
pub fn evolve<F>(
    bounds: &[(f64, f64)],
    fitness: F,
    opts: &RgaOptions,
    observe: impl FnMut(&Generation) -> bool,
) -> Result<RgaResult, IdentifyError>
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    evolve_from(bounds, &[], fitness, opts, observe)
}

/// [`evolve`] with the first members of the initial population given (`starts`, each clamped
/// into `bounds`; at most the population's size are used): a known good point then survives
/// to the end (the new population is the best of parents and offspring), so the result is
/// never worse than the best start.
pub fn evolve_from<F>(
    bounds: &[(f64, f64)],
    starts: &[Vec<f64>],
    fitness: F,
    opts: &RgaOptions,
    mut observe: impl FnMut(&Generation) -> bool,
) -> Result<RgaResult, IdentifyError>
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    opts.validate()?;
    let n = opts.population;
    let seed = opts.seed;
    let feasible = |f: f64| if f.is_finite() && f > 0.0 { f } else { 0.0 };
    let score = |genes: &[Vec<f64>]| -> Vec<f64> {
        genes.par_iter().map(|g| feasible(fitness(g))).collect()
    };
    let mut pop: Vec<Vec<f64>> = (0..n)
        .map(|j| {
            if let Some(s) = starts.get(j).filter(|s| s.len() == bounds.len()) {
                return s
                    .iter()
                    .zip(bounds)
                    .map(|(x, (lo, hi))| x.clamp(*lo, *hi))
                    .collect();
            }
            let mut rng = stream(seed, Purpose::Init, 0, j as u64);
            bounds
                .iter()
                .map(|(lo, hi)| lo + rng.random::<f64>() * (hi - lo))
                .collect()
        })
        .collect();
    let mut fit = score(&pop);
    let mut evaluations = n as u64;
    let mut history = vec![record(0, &pop, &fit)];
    if !observe(&history[0]) || crate::cancel::requested() {
        return Ok(finish(pop, fit, history, evaluations));
    }
    for gen in 1..=opts.generations {
        let g = gen as u64;
        // Step 5: roulette wheel (Eq. 39).
        let total: f64 = fit.iter().sum();
        let cumulative: Vec<f64> = fit
            .iter()
            .scan(0.0, |acc, f| {
                *acc += f;
                Some(*acc)
            })
            .collect();
        let pick = |j: usize| {
            let mut rng = stream(seed, Purpose::Select, g, j as u64);
            let u: f64 = rng.random();
            if total > 0.0 {
                let target = u * total;
                cumulative.partition_point(|c| *c <= target).min(n - 1)
            } else {
                (u * n as f64) as usize % n
            }
        };
        // Steps 6-7: arithmetic crossover of pool pairs, then uniform mutation; step 8: the
        // offspring's fitness. Pair i is built from its own streams (pool places 2i and 2i+1,
        // crossover i, mutation 2i and 2i+1), so the pairs are bred and scored in parallel
        // with the same result as in sequence.
        let mutate = |child: &mut Vec<f64>, j: usize| {
            let mut rng = stream(seed, Purpose::Mutation, g, j as u64);
            for (k, (lo, hi)) in bounds.iter().enumerate() {
                if rng.random::<f64>() < opts.mutation {
                    child[k] = lo + rng.random::<f64>() * (hi - lo);
                }
            }
        };
        let pairs: Vec<[(f64, Vec<f64>); 2]> = (0..n / 2)
            .into_par_iter()
            .map(|i| {
                let (p1, p2) = (&pop[pick(2 * i)], &pop[pick(2 * i + 1)]);
                let mut rng = stream(seed, Purpose::Crossover, g, i as u64);
                let (mut c1, mut c2) = (p1.clone(), p2.clone());
                if rng.random::<f64>() < opts.crossover {
                    for k in 0..bounds.len() {
                        let a: f64 = rng.random();
                        c1[k] = (1.0 - a) * p1[k] + a * p2[k];
                        c2[k] = a * p1[k] + (1.0 - a) * p2[k];
                    }
                }
                mutate(&mut c1, 2 * i);
                mutate(&mut c2, 2 * i + 1);
                [(feasible(fitness(&c1)), c1), (feasible(fitness(&c2)), c2)]
            })
            .collect();
        evaluations += 2 * pairs.len() as u64;
        // Step 9: the best of parents and offspring (stable: ties keep parents first).
        let mut all: Vec<(f64, Vec<f64>)> = fit.into_iter().zip(pop).collect();
        all.extend(pairs.into_iter().flatten());
        all.sort_by(|a, b| b.0.total_cmp(&a.0));
        all.truncate(n);
        (fit, pop) = all.into_iter().unzip();
        history.push(record(gen, &pop, &fit));
        if !observe(history.last().expect("just pushed")) || crate::cancel::requested() {
            break;
        }
    }
    Ok(finish(pop, fit, history, evaluations))
}

fn record(generation: usize, pop: &[Vec<f64>], fit: &[f64]) -> Generation {
    let (ib, best) = fit
        .iter()
        .enumerate()
        .fold((0, f64::NEG_INFINITY), |acc, (i, f)| {
            if *f > acc.1 {
                (i, *f)
            } else {
                acc
            }
        });
    Generation {
        generation,
        best_fitness: best,
        mean_fitness: fit.iter().sum::<f64>() / fit.len() as f64,
        best: pop[ib].clone(),
    }
}

fn finish(
    pop: Vec<Vec<f64>>,
    fit: Vec<f64>,
    history: Vec<Generation>,
    evaluations: u64,
) -> RgaResult {
    let last = record(0, &pop, &fit);
    RgaResult {
        best: last.best,
        fitness: last.best_fitness,
        history,
        evaluations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth bowl: the RGA finds its maximum and is reproducible for a seed.
    #[test]
    fn finds_a_bowl_and_is_reproducible() {
        let bounds = [(0.0, 1.0), (-2.0, 2.0)];
        let f = |g: &[f64]| 1.0 / (1e-12 + (g[0] - 0.3).powi(2) + (g[1] + 0.7).powi(2));
        let opts = RgaOptions {
            population: 60,
            generations: 60,
            seed: 7,
            ..RgaOptions::default()
        };
        let a = evolve(&bounds, f, &opts, |_| true).unwrap();
        let b = evolve(&bounds, f, &opts, |_| true).unwrap();
        assert_eq!(a.best, b.best);
        assert_eq!(a.history, b.history);
        assert!(
            (a.best[0] - 0.3).abs() < 1e-3 && (a.best[1] + 0.7).abs() < 1e-3,
            "{:?}",
            a.best
        );
        // Best fitness never decreases (elitist step 9).
        assert!(a
            .history
            .windows(2)
            .all(|w| w[1].best_fitness >= w[0].best_fitness));
        let c = evolve(&bounds, f, &RgaOptions { seed: 8, ..opts }, |_| true).unwrap();
        assert_ne!(a.history, c.history);
    }

    #[test]
    fn bad_options_are_named() {
        let e = RgaOptions {
            population: 3,
            ..RgaOptions::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("pop"));
    }
}
