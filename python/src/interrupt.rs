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

use phongref::Cancel;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

/// How often the waiting thread takes the GIL back to run signal handlers.
pub const SIGNAL_CHECK: Duration = Duration::from_millis(50);

/// Runs `job` with a fresh cancellation token on another thread, without
/// the GIL; returns its result, or the exception a signal handler raised
/// meanwhile, after cancelling the job and waiting for it to stop (within
/// moments: the library checks the token between tiles, samples, light
/// samples and frames), so no interrupted render keeps a core busy. A
/// panic in the job resumes here (PyO3 raises it as `PanicException`).
///
/// Signals are only delivered to Python's main thread: called from another
/// thread, the job runs to its end.
pub fn run<T: Send + 'static>(
    py: Python<'_>,
    job: impl FnOnce(&Cancel) -> T + Send + 'static,
) -> PyResult<T> {
    let cancel = Cancel::new();
    let (tx, mut rx) = mpsc::channel();
    let token = cancel.clone();
    let worker = std::thread::Builder::new()
        .name("phongref".into())
        .spawn(move || {
            // Fails only when the caller was interrupted and left.
            let _ = tx.send(job(&token));
        })
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start a thread: {e}")))?;
    loop {
        let (back, got) = py.detach(move || {
            let got = rx.recv_timeout(SIGNAL_CHECK);
            (rx, got)
        });
        rx = back;
        match got {
            Ok(done) => return Ok(done),
            Err(RecvTimeoutError::Disconnected) => {
                // The job panicked without a result.
                return match py.detach(move || worker.join()) {
                    Err(panic) => std::panic::resume_unwind(panic),
                    Ok(()) => Err(PyRuntimeError::new_err("the job ended without a result")),
                };
            }
            Err(RecvTimeoutError::Timeout) => {
                if let Err(raised) = py.check_signals() {
                    cancel.cancel();
                    // Its result (Error::Cancelled, or a finished image
                    // when the signal came last) is thrown away.
                    let _ = py.detach(move || worker.join());
                    return Err(raised);
                }
            }
        }
    }
}
