//! Cancellation of long work: a token that whoever started the work (a
//! signal handler, a user interface, a Python binding's Ctrl-C) sets, and
//! that the work checks often enough to stop within a moment.
//!
//! ```
//! use phongref::{Cancel, Error};
//!
//! let cancel = Cancel::new();
//! let worker = cancel.clone(); // moved to the thread that renders
//! assert!(worker.check().is_ok());
//! cancel.cancel();             // from anywhere, any thread
//! assert!(matches!(worker.check(), Err(Error::Cancelled)));
//! ```
//!
//! What checks a token: [`crate::Prepared::render_cancellable`] (between
//! tiles, pixel samples and light samples), the rasterizer's
//! [`crate::Rasterizer::draw_timed_cancellable`] (between frames and
//! passes), [`crate::report::run`] (between renders, through
//! [`crate::report::Config::cancel`]). Cancelled work returns
//! [`crate::Error::Cancelled`] and nothing else: no partial image, and no
//! file is written. A write already under way when the process receives a
//! termination signal that [`crate::os::cancel_on_termination`] watches is
//! abandoned too: its temporary file is removed, the destination untouched.
//!
//! Promise: checking is an atomic load (free next to a ray); a token once
//! cancelled stays cancelled; clones share one state.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use crate::error::{Error, Result};

/// A cancellation token: cheap to clone (clones share one flag), `Send`
/// and `Sync`; [`Cancel::default`] is a fresh token nobody has cancelled.
#[derive(Clone, Debug, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    /// A token not cancelled.
    pub fn new() -> Cancel {
        Cancel::default()
    }

    /// Asks the work holding this token (or a clone) to stop.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// True once [`Cancel::cancel`] was called on this token or a clone.
    #[inline]
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    /// `Err(Error::Cancelled)` once cancelled, else `Ok(())`.
    #[inline]
    pub fn check(&self) -> Result<()> {
        if self.is_cancelled() {
            Err(Error::Cancelled)
        } else {
            Ok(())
        }
    }

    /// The shared flag, for the signal handler of [`crate::os`].
    pub(crate) fn flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clones_share_the_flag_and_it_stays_set() {
        let a = Cancel::new();
        let b = a.clone();
        assert!(!b.is_cancelled() && b.check().is_ok());
        a.cancel();
        assert!(b.is_cancelled());
        assert!(matches!(b.check(), Err(Error::Cancelled)));
        assert!(!Cancel::new().is_cancelled(), "a new token is fresh");
    }
}
