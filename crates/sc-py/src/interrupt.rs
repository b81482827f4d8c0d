//! Ctrl-C during a long call: the work runs without the GIL on a worker thread while the
//! calling thread waits in short slices and runs Python's signal handlers between them. On
//! KeyboardInterrupt (or any exception a handler raises) it raises sc-core's cancellation
//! flag ([`sc_core::cancel`]), which every integrator step and GA generation polls, waits
//! for the worker to stop (milliseconds), and raises the exception.

use std::sync::{mpsc, Mutex};
use std::time::Duration;

use pyo3::prelude::*;

/// How long the calling thread waits between two checks of Python's signal handlers.
const SLICE: Duration = Duration::from_millis(20);

/// Run `work` as [`Python::detach`] does, interruptible by Ctrl-C (see the module docs). A
/// panic in `work` is resumed on the calling thread (PyO3 turns it into `PanicException`).
pub(crate) fn detach<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce() -> PyResult<T> + Send,
{
    sc_core::cancel::clear();
    std::thread::scope(|scope| {
        // The worker holds the sender until it ends: the channel's closing says it ended.
        let (tx, rx) = mpsc::channel::<()>();
        // Shared with the detached closure below (a Receiver is Send, not Sync).
        let rx = Mutex::new(rx);
        let worker = scope.spawn(move || {
            let _ended = tx;
            work()
        });
        let recv = || {
            rx.lock()
                .unwrap_or_else(|e| e.into_inner())
                .recv_timeout(SLICE)
        };
        while let Err(mpsc::RecvTimeoutError::Timeout) = py.detach(recv) {
            if let Err(e) = py.check_signals() {
                sc_core::cancel::request();
                let _ = py.detach(|| worker.join());
                sc_core::cancel::clear();
                return Err(e);
            }
        }
        match py.detach(|| worker.join()) {
            Ok(result) => result,
            Err(panic) => std::panic::resume_unwind(panic),
        }
    })
}
