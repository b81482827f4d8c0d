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

/// Per-sample evaluations (of an equation-error row, or of a lattice's phase) below which a
/// loop runs on the calling thread: about half a millisecond of work.
pub const MIN_PARALLEL_WORK: usize = 200_000;

/// Whether `work` per-sample evaluations are worth the thread pool ([`MIN_PARALLEL_WORK`]),
/// and the pool has more than one thread.
pub fn pays(work: usize) -> bool {
    work >= MIN_PARALLEL_WORK && rayon::current_num_threads() > 1
}

#[cfg(test)]
mod tests {
    use super::*;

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
