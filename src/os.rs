//! The operating-system calls phongref makes, as safe functions: the signal
//! dispositions the command line wants (SIGPIPE, SIGXFSZ, and SIGINT /
//! SIGTERM turned into a [`Cancel`]), the address-space limit the memory
//! budget respects, and the huge-page advice the BVH gives for its arrays.
//! Each is a no-op (or answers "unknown") where the OS (anything but Linux
//! here) does not offer it.
//!
//! Promise: the only `unsafe` on the way to the OS (the C calls themselves);
//! nothing here changes memory contents or what a program computes.

use std::mem::MaybeUninit;
use std::sync::atomic::{AtomicBool, AtomicI32, AtomicPtr, Ordering};

use crate::cancel::Cancel;

/// Size of a huge page (x86-64 and most Linux configurations): the
/// alignment [`advise_huge_pages`] works in.
pub(crate) const HUGE_PAGE: usize = 2 << 20;

/// Makes a write to a closed pipe end the process quietly, as it ends
/// other Unix filters (`phongref ... | head`), instead of a panic in
/// `println!` (Rust's start-up code ignores SIGPIPE, so the write fails).
/// Call it before any thread starts.
pub fn restore_default_sigpipe() {
    #[cfg(target_os = "linux")]
    // SAFETY: setting a signal's disposition to the default action touches
    // no memory of ours; before threads start it races with nothing.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// Makes a write past the file-size limit (`ulimit -f`) fail with `EFBIG`,
/// an I/O error like any other, instead of killing the process with
/// SIGXFSZ mid-write. Call it before any thread starts.
pub fn ignore_sigxfsz() {
    #[cfg(target_os = "linux")]
    // SAFETY: as in `restore_default_sigpipe`.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}

/// Asks the OS to back the whole huge pages within `region` (memory not
/// yet written, typically a fresh allocation's spare capacity) with huge
/// pages (Linux transparent huge pages in `madvise` mode). Only how its
/// pages are backed changes, never what they hold.
pub(crate) fn advise_huge_pages<T>(region: &mut [MaybeUninit<T>]) {
    let start = region.as_ptr() as usize;
    let lo = start.next_multiple_of(HUGE_PAGE);
    let hi = (start + std::mem::size_of_val(region)) / HUGE_PAGE * HUGE_PAGE;
    #[cfg(target_os = "linux")]
    if hi > lo {
        // SAFETY: the range lies within `region`, memory we own; the
        // advice changes how its pages are backed, not their contents.
        unsafe {
            libc::madvise(lo as *mut libc::c_void, hi - lo, libc::MADV_HUGEPAGE);
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (lo, hi);
}

/// The soft limit on this process's address space (`ulimit -v`,
/// `RLIMIT_AS`) in bytes; `None` when there is none (or it is unknown).
pub fn address_space_limit() -> Option<u64> {
    #[cfg(target_os = "linux")]
    {
        let mut limit = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        // SAFETY: getrlimit writes one `rlimit` into the struct we own and
        // passes by pointer; it touches nothing else.
        let ok = unsafe { libc::getrlimit(libc::RLIMIT_AS, &mut limit) } == 0;
        (ok && limit.rlim_cur != libc::RLIM_INFINITY).then_some(limit.rlim_cur)
    }
    #[cfg(not(target_os = "linux"))]
    None
}

/// The termination signal received, 0 while none was.
static SIGNAL: AtomicI32 = AtomicI32::new(0);

/// The flag of the token the handler sets: a leaked `Arc`'s, so it is
/// valid for the rest of the process.
static FLAG: AtomicPtr<AtomicBool> = AtomicPtr::new(std::ptr::null_mut());

/// The handler of SIGINT and SIGTERM: only atomics and async-signal-safe
/// calls. The first signal records itself and sets the token; a second
/// one (the work did not stop, or the user insists) ends the process by
/// the signal's default action, as if there were no handler.
#[cfg(target_os = "linux")]
extern "C" fn on_termination(signal: libc::c_int) {
    let first = SIGNAL
        .compare_exchange(0, signal, Ordering::SeqCst, Ordering::SeqCst)
        .is_ok();
    let flag = FLAG.load(Ordering::SeqCst);
    if !flag.is_null() {
        // SAFETY: `flag` came from `Arc::into_raw` and is never released,
        // so it points to a live `AtomicBool`; a store is signal-safe.
        unsafe { (*flag).store(true, Ordering::SeqCst) };
    }
    if !first {
        // SAFETY: signal and raise are async-signal-safe (POSIX); with the
        // default disposition restored the raised signal ends the process.
        unsafe {
            libc::signal(signal, libc::SIG_DFL);
            libc::raise(signal);
        }
    }
}

/// Makes SIGINT (Ctrl-C) and SIGTERM cancel `cancel` instead of killing the
/// process, so that work checking the token stops cleanly (its temporary
/// files removed, no output touched) and the command line can exit with
/// the conventional status ([`termination_signal`]). A second signal ends
/// the process at once. Process-wide: the token of the latest call is the
/// one set. Also makes a write under way give up
/// ([`termination_requested`]).
pub fn cancel_on_termination(cancel: &Cancel) {
    let flag = std::sync::Arc::into_raw(cancel.flag()) as *mut AtomicBool;
    // The previous token's flag (if any) stays leaked: the handler may be
    // reading it at this very moment.
    FLAG.store(flag, Ordering::SeqCst);
    #[cfg(target_os = "linux")]
    for signal in [libc::SIGINT, libc::SIGTERM] {
        let handler: extern "C" fn(libc::c_int) = on_termination;
        // SAFETY: the handler only touches atomics and calls
        // async-signal-safe functions; glibc's signal() installs it with
        // SA_RESTART, so interrupted system calls resume.
        unsafe {
            libc::signal(signal, handler as libc::sighandler_t);
        }
    }
}

/// The first termination signal received since [`cancel_on_termination`]
/// (`libc::SIGINT` = 2, `SIGTERM` = 15), if any.
pub fn termination_signal() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// True once a termination signal watched by [`cancel_on_termination`]
/// was received: atomic writes ([`crate::film`]) abandon their temporary
/// file then, whichever token the work holds.
pub fn termination_requested() -> bool {
    SIGNAL.load(Ordering::Relaxed) != 0
}
