//! Cancellation of long computations: the iterative solvers ask a [`Cancel`] hook once per
//! iteration whether to stop, so that a signal handler's flag or Python's Ctrl-C can end a solve
//! of a large problem at once instead of after it has run its course.
//!
//! `no_std` and allocation-free: a hook is a borrowed `&dyn Cancel`, and the usual ones are an
//! [`AtomicBool`] (set by a signal handler or another thread), a closure `Fn() -> bool`, and
//! [`Never`], which the plain solver functions (`dare`, `care`, ...) use.

use core::sync::atomic::{AtomicBool, Ordering};

/// Something a long computation asks, once per iteration, whether it should stop.
pub trait Cancel {
    /// Whether the computation should stop now and return [`Cancelled`].
    fn cancelled(&self) -> bool;
}

/// A hook that never cancels: the behaviour of the solver functions without a hook.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Never;

impl Cancel for Never {
    fn cancelled(&self) -> bool {
        false
    }
}

/// A flag raised by a signal handler or another thread.
impl Cancel for AtomicBool {
    fn cancelled(&self) -> bool {
        self.load(Ordering::Relaxed)
    }
}

/// Any closure answering "stop now?".
impl<F: Fn() -> bool> Cancel for F {
    fn cancelled(&self) -> bool {
        self()
    }
}

/// A computation was stopped by its [`Cancel`] hook before it finished.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cancelled;

impl core::fmt::Display for Cancelled {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("cancelled before it finished")
    }
}

/// `Err(Cancelled)` when `cancel` asks to stop: the check every iteration makes with `?`.
pub fn check(cancel: &dyn Cancel) -> Result<(), Cancelled> {
    if cancel.cancelled() {
        Err(Cancelled)
    } else {
        Ok(())
    }
}
