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
    let rest = start
        .elapsed()
        .saturating_mul(u32::try_from(n - 1).unwrap_or(u32::MAX));
    let mut out = Vec::with_capacity(n);
    out.push(first);
    if rest >= MIN_PARALLEL_TIME && rayon::current_num_threads() > 1 {
        let tail: Vec<T> = (1..n).into_par_iter().map(&f).collect();
        out.extend(tail);
    } else {
        out.extend((1..n).map(&f));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Cheap items stay on the calling thread, slow ones go to the pool; the results are the
    /// same, in order, either way.
    #[test]
    fn ordered_map_keeps_order_and_runs_only_slow_items_on_the_pool() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let caller = std::thread::current().id();
        let run = |sleep: Duration| {
            pool.install(|| {
                ordered_map(6, |i| {
                    std::thread::sleep(sleep);
                    (i * i, std::thread::current().id())
                })
            })
        };
        let cheap = run(Duration::ZERO);
        let slow = run(Duration::from_millis(2));
        let values = |v: &[(usize, std::thread::ThreadId)]| -> Vec<usize> {
            v.iter().map(|x| x.0).collect()
        };
        assert_eq!(values(&cheap), vec![0, 1, 4, 9, 16, 25]);
        assert_eq!(values(&slow), values(&cheap));
        // `install` runs the closure on a pool thread: the "calling thread" is that one.
        let on_one = |v: &[(usize, std::thread::ThreadId)]| v.iter().all(|x| x.1 == v[0].1);
        assert!(on_one(&cheap), "cheap items stayed on one thread");
        assert!(!on_one(&slow), "slow items used both threads");
        assert_ne!(cheap[0].1, caller);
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
