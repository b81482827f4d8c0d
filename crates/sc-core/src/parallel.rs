//! When running on the thread pool pays. A parallel iterator started from outside the pool
//! hands its job to a pool thread, which has to be woken, and waits for it to finish: tens of
//! microseconds on a busy 2-core machine, more than a small task takes. So the hot paths of
//! identification (the grid of [`crate::identify::varpro`], its reduced problem's Jacobian,
//! the lattice search of [`crate::encoder`]) run on the calling thread below a minimum amount
//! of work. The result is the same either way: every parallel reduction in the crate is
//! ordered (results bit-identical for any thread count).
//!
//! Measured on a 2-core machine (`cargo bench -p sc-core --bench fitness`, BENCHMARKS.md):
//! the default identification of the paper trace took 1.10 ms with the grid and the Jacobian
//! on the pool and 0.70 ms with them on the calling thread.

use rayon::prelude::*;
use std::time::{Duration, Instant};

/// Per-sample evaluations (of an equation-error row, or of a lattice's phase) below which a
/// loop runs on the calling thread: about half a millisecond of work.
pub const MIN_PARALLEL_WORK: usize = 200_000;

/// Whether `work` per-sample evaluations are worth the thread pool ([`MIN_PARALLEL_WORK`]),
/// and the pool has more than one thread.
pub fn pays(work: usize) -> bool {
    work >= MIN_PARALLEL_WORK && rayon::current_num_threads() > 1
}

/// Wall time of remaining work below which [`ordered_map`] stays on the calling thread:
/// waking the pool (or, the first time, starting it) costs tens to hundreds of microseconds.
pub const MIN_PARALLEL_TIME: Duration = Duration::from_micros(500);

/// `f(0), f(1), ..., f(n - 1)` in order, for items whose cost is not known in advance (a
/// Jacobian column of a residual that may be an equation error or a whole simulation). The
/// first item runs on the calling thread and is timed; the rest go to the pool only when they
/// would take at least [`MIN_PARALLEL_TIME`] at that rate and the pool has more than one
/// thread. The result does not depend on the choice: every item is computed by one thread
/// and the results are collected in order.
pub fn ordered_map<T, F>(n: usize, f: F) -> Vec<T>
where
    T: Send,
    F: Fn(usize) -> T + Sync,
{
    if n == 0 {
        return Vec::new();
    }
    let start = Instant::now();
    let first = f(0);
    let took = start.elapsed();
    let mut out = Vec::with_capacity(n);
    out.push(first);
    if rest_pays(took, n) {
        let tail: Vec<T> = (1..n).into_par_iter().map(&f).collect();
        out.extend(tail);
    } else {
        out.extend((1..n).map(&f));
    }
    out
}

/// Whether the `n - 1` items after a first one that took `first` are worth the pool
/// ([`ordered_map`]).
fn rest_pays(first: Duration, n: usize) -> bool {
    let rest = first.saturating_mul(u32::try_from(n.saturating_sub(1)).unwrap_or(u32::MAX));
    rest >= MIN_PARALLEL_TIME && rayon::current_num_threads() > 1
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rest of the items go to a pool of several threads when they would take half a
    /// millisecond at the first one's rate; the results are the same, in order, either way.
    #[test]
    fn ordered_map_keeps_order_and_sends_only_slow_items_to_the_pool() {
        let on = |threads: usize, first_us: u64, n: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| rest_pays(Duration::from_micros(first_us), n))
        };
        assert!(!on(2, 1, 6));
        assert!(!on(2, 99, 6));
        assert!(on(2, 100, 6));
        assert!(!on(2, 10_000, 1));
        assert!(!on(1, 10_000, 6));
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        for sleep in [Duration::ZERO, Duration::from_millis(1)] {
            let got = pool.install(|| {
                ordered_map(6, |i| {
                    std::thread::sleep(sleep);
                    i * i
                })
            });
            assert_eq!(got, vec![0, 1, 4, 9, 16, 25]);
        }
        assert!(ordered_map(0, |i| i).is_empty());
    }

    /// Small work stays on the calling thread; large work goes to a pool of more than one
    /// thread only.
    #[test]
    fn only_large_work_on_a_pool_of_several_threads_pays() {
        let on = |threads: usize, work: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| pays(work))
        };
        assert!(!on(2, 0));
        assert!(!on(2, MIN_PARALLEL_WORK - 1));
        assert!(on(2, MIN_PARALLEL_WORK));
        assert!(!on(1, 10 * MIN_PARALLEL_WORK));
    }
}
