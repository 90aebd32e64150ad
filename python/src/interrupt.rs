//! Long work off the GIL that Ctrl-C interrupts.
//!
//! [`run`] starts the work on a thread of its own and waits for it without
//! the GIL, taking the GIL back every [`SIGNAL_CHECK`] to let Python run
//! its signal handlers. When one raises (`KeyboardInterrupt` for SIGINT),
//! the work's [`Cancel`] token is set, the work stops soon after (the
//! renderer checks the token between tiles, samples and light samples)
//! and the exception propagates. Checking less often than per tile or row
//! keeps the GIL free for other Python threads: each check re-takes it.

use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::Duration;

use pyo3::prelude::*;

/// STAND-IN until the library's cancellation token is merged: set, but
/// nothing checks it yet.
#[derive(Default)]
pub struct Cancel(std::sync::atomic::AtomicBool);

impl Cancel {
    /// A token not cancelled.
    pub fn new() -> Cancel {
        Cancel::default()
    }
    /// Asks the work to stop.
    pub fn cancel(&self) {
        self.0.store(true, std::sync::atomic::Ordering::Relaxed);
    }
}

/// How often the waiting thread takes the GIL back to run signal handlers.
pub const SIGNAL_CHECK: Duration = Duration::from_millis(50);

/// Runs `job` with a fresh cancellation token on another thread, without
/// the GIL; returns its result, or the exception a signal handler raised
/// meanwhile (after cancelling the job and waiting for it to stop). A
/// panic in the job resumes here (PyO3 raises it as `PanicException`).
///
/// Signals are only delivered to Python's main thread: called from another
/// thread, the job runs to its end.
pub fn run<T: Send>(py: Python<'_>, job: impl FnOnce(&Cancel) -> T + Send) -> PyResult<T> {
    let cancel = &Cancel::new();
    std::thread::scope(|scope| {
        let (tx, mut rx) = mpsc::channel();
        let worker = scope.spawn(move || {
            // Only fails if the waiting side is gone, which it never is
            // before the join below.
            let _ = tx.send(job(cancel));
        });
        let outcome = loop {
            let (back, got) = py.detach(move || {
                let got = rx.recv_timeout(SIGNAL_CHECK);
                (rx, got)
            });
            rx = back;
            match got {
                Ok(done) => break Some(Ok(done)),
                // The job panicked: the join below resumes the panic.
                Err(RecvTimeoutError::Disconnected) => break None,
                Err(RecvTimeoutError::Timeout) => {
                    if let Err(raised) = py.check_signals() {
                        cancel.cancel();
                        break Some(Err(raised));
                    }
                }
            }
        };
        if let Err(panic) = py.detach(move || worker.join()) {
            std::panic::resume_unwind(panic);
        }
        match outcome {
            Some(outcome) => outcome,
            None => Err(pyo3::exceptions::PyRuntimeError::new_err(
                "the worker thread ended without a result",
            )),
        }
    })
}
