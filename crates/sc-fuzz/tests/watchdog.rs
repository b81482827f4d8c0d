//! The fuzzer's watchdog clock (issue 16): a hang is wall time *and* CPU time past the limit.

use std::time::{Duration, Instant};

use sc_fuzz::{hung, process_cpu_time};

fn process_cpu_time_counts_the_work_of_this_process() {
    let c0 = process_cpu_time().expect("/proc/self/stat is readable on Linux");
    // Spin (a loop the optimiser cannot remove): the clock must advance by 50 ms of CPU
    // within 5 s of wall time, however busy the machine.
    let t0 = Instant::now();
    let mut x = 0u64;
    let mut c1 = c0;
    while c1 < c0 + Duration::from_millis(50) && t0.elapsed() < Duration::from_secs(5) {
        for _ in 0..10_000 {
            x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
        }
        c1 = process_cpu_time().unwrap();
    }
    assert!(
        c1 >= c0 + Duration::from_millis(50),
        "{c0:?} -> {c1:?} in {:?}",
        t0.elapsed()
    );
}

/// One test for both halves, alone in its own test binary: the CPU clock is the whole
/// process's, so a busy test running beside this one would count as this run's work.
#[test]
fn a_run_is_hung_only_when_it_also_burnt_the_limit_in_cpu_time() {
    process_cpu_time_counts_the_work_of_this_process();
    let limit = Duration::from_millis(30);
    // Within the limit: never hung.
    assert!(!hung(Instant::now(), process_cpu_time(), limit));
    // Past the limit in wall time but asleep (no CPU burnt): a starved run, not hung...
    let started = Instant::now();
    let cpu = process_cpu_time();
    std::thread::sleep(Duration::from_millis(60));
    assert!(!hung(started, cpu, limit));
    // ...until 20 x the limit of wall time has passed.
    std::thread::sleep(limit * 20);
    assert!(hung(started, cpu, limit));
    // Without a CPU clock, wall time decides.
    assert!(hung(started, None, limit));
}
