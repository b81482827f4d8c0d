//! Cooperative cancellation: a process-wide flag that a front end raises when the user
//! interrupts (the wheel does on Ctrl-C, KeyboardInterrupt), and that the long loops poll.
//!
//! Every integrator step ([`crate::integrate`]) and every GA generation
//! ([`crate::identify::rga`]) checks [`requested`]; a run that sees it stops with
//! [`crate::SimError::Interrupted`] (a GA stops as if its observer had asked). The work in
//! between two checks is short (one step, one generation), so an interrupted call returns
//! within milliseconds. The flag is one relaxed atomic load per check.
//!
//! The flag is process-wide: a front end raises it only while it runs a call on behalf of a
//! user who interrupted, and lowers it ([`clear`]) before the next call.

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Ask every running computation to stop at its next check.
pub fn request() {
    REQUESTED.store(true, Ordering::Relaxed);
}

/// Lower the flag (before a new call).
pub fn clear() {
    REQUESTED.store(false, Ordering::Relaxed);
}

/// Whether a stop has been asked for.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}
