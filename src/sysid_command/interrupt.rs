//! Running a command's work so that SIGINT/SIGTERM ends the command at once: the work runs on a
//! thread of its own (and is asked to stop through the same flag), while the calling thread
//! watches the flag and gives up on the work as soon as it is raised. Reading a large file or
//! one least-squares fit of a million samples cannot be interrupted inside, so waiting for the
//! work to notice the flag could take most of a second; the command must not.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::Arc;
use std::time::Duration;

/// How often the flag is looked at: the command stops within this of a signal.
const POLL: Duration = Duration::from_millis(10);
/// How long stopped work gets to wind down (clear its progress bar) before it is left behind.
const GRACE: Duration = Duration::from_millis(50);

/// How the work ended.
pub(crate) enum Outcome<T> {
    /// It finished (before the flag was raised, or in spite of it).
    Done(T),
    /// The flag was raised first.
    Stopped,
    /// The work panicked (the panic message is already on stderr).
    Panicked,
}

/// Runs `work` on a thread of its own until it is done or `stop` is raised.
pub(crate) fn run_until_stopped<T: Send + 'static>(
    stop: &Arc<AtomicBool>,
    work: impl FnOnce() -> T + Send + 'static,
) -> Outcome<T> {
    let (tx, rx) = mpsc::channel();
    let spawned = std::thread::Builder::new()
        .name("upright-work".into())
        .spawn(move || {
            // The receiver may be gone (the command was stopped): nothing to report to then.
            let _ = tx.send(work());
        });
    if spawned.is_err() {
        return Outcome::Panicked;
    }
    loop {
        match rx.recv_timeout(POLL) {
            Ok(done) => return Outcome::Done(done),
            Err(RecvTimeoutError::Disconnected) => return Outcome::Panicked,
            Err(RecvTimeoutError::Timeout) if stop.load(Ordering::Relaxed) => {
                // The work sees the same flag; let it end cleanly if it can do so at once.
                let _ = rx.recv_timeout(GRACE);
                return Outcome::Stopped;
            }
            Err(RecvTimeoutError::Timeout) => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finished_work_is_returned() {
        let stop = Arc::new(AtomicBool::new(false));
        assert!(matches!(run_until_stopped(&stop, || 7), Outcome::Done(7)));
    }

    #[test]
    fn a_raised_flag_leaves_work_that_never_ends_behind() {
        // The work blocks until the test ends: only the flag can end the wait.
        let stop = Arc::new(AtomicBool::new(true));
        let (_keep, blocked) = mpsc::channel::<()>();
        let outcome = run_until_stopped(&stop, move || blocked.recv().is_ok());
        assert!(matches!(outcome, Outcome::Stopped));
    }

    #[test]
    fn a_panic_in_the_work_is_reported() {
        let stop = Arc::new(AtomicBool::new(false));
        let outcome = run_until_stopped(&stop, || -> u8 { panic!("work panicked on purpose") });
        assert!(matches!(outcome, Outcome::Panicked));
    }
}
