//! The operating-system calls phongref makes, as safe functions: the signal
//! dispositions the command line wants, the address-space limit the
//! memory budget respects, and the huge-page advice the BVH gives for its
//! arrays. Each is a no-op (or answers "unknown") where the OS (anything but Linux
//! here) does not offer it.
//!
//! Promise: the only `unsafe` on the way to the OS (the C calls themselves);
//! nothing here changes memory contents or what a program computes.

use std::mem::MaybeUninit;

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
