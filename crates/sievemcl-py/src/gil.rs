//! Releasing the GIL around the core's work, safely at interpreter exit.
//!
//! When the interpreter exits, Python before 3.14 ends a daemon thread that takes the GIL back
//! (`PyEval_RestoreThread`) with `pthread_exit`: a forced unwind of the thread's stack, which
//! aborts the process (`FATAL: exception not rethrown`, SIGABRT) when it meets this binding's
//! Rust frames (PyO3 catches unwinding at its boundary, and a forced unwind must not be
//! caught). So a daemon thread inside `Localizer.update` at exit killed the process. Python
//! 3.14 makes such a thread wait for ever instead (CPython gh-87135), and so does PyO3's own
//! `detach` in releases after the 0.27 this crate builds with (PyO3 #6085, which checks
//! `Py_IsFinalizing` first). [`detach`] does it on every Python version, without the gap
//! between that check and taking the GIL:
//!
//! - the module registers [`at_exit`] with `atexit`, which Python runs before it starts ending
//!   threads; it raises [`EXITING`], then lets the threads already on their way back to Python
//!   (counted in [`RETURNING`]) take the GIL back, while Python still gives it normally;
//! - a thread whose work ends after that waits for ever where it is, in Rust, holding nothing
//!   of Python's; the process exits around it. Its work's result is lost, as the thread's
//!   would be.
//!
//! The exchange is Dekker's: a thread counts itself in [`RETURNING`], then reads [`EXITING`];
//! the hook raises [`EXITING`], then reads [`RETURNING`] (all `SeqCst`), so either the thread
//! sees the flag and waits, or the hook sees the thread and waits for it to be back.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::OnceLock;
use std::thread::ThreadId;
use std::time::{Duration, Instant};

use pyo3::prelude::*;

/// Raised by [`at_exit`]: the interpreter is exiting.
static EXITING: AtomicBool = AtomicBool::new(false);
/// Threads past the end of their work, taking the GIL back.
static RETURNING: AtomicUsize = AtomicUsize::new(0);
/// The thread that ran [`at_exit`] (it finalizes the interpreter: it never waits).
static EXIT_THREAD: OnceLock<ThreadId> = OnceLock::new();
/// How long [`at_exit`] waits for the threads on their way back (each needs only the GIL).
const RETURN_WAIT: Duration = Duration::from_secs(10);

/// `f()` with the GIL released, as `py.detach(f)` (`Send`: PyO3's `Ungil` outside nightly); a thread that finishes `f` once the
/// interpreter is exiting does not come back (see the module docs).
pub fn detach<T, F>(py: Python<'_>, f: F) -> T
where
    F: Send + FnOnce() -> T,
    T: Send,
{
    let r = py.detach(move || {
        let r = f();
        RETURNING.fetch_add(1, Ordering::SeqCst);
        if EXITING.load(Ordering::SeqCst) && EXIT_THREAD.get() != Some(&std::thread::current().id())
        {
            RETURNING.fetch_sub(1, Ordering::SeqCst);
            loop {
                std::thread::park();
            }
        }
        r
    });
    RETURNING.fetch_sub(1, Ordering::SeqCst);
    r
}

/// Registered with `atexit` when the module is imported (see the module docs).
#[pyfunction]
fn _at_exit(py: Python<'_>) {
    let _ = EXIT_THREAD.set(std::thread::current().id());
    EXITING.store(true, Ordering::SeqCst);
    py.detach(|| {
        let t0 = Instant::now();
        while RETURNING.load(Ordering::SeqCst) > 0 && t0.elapsed() < RETURN_WAIT {
            std::thread::sleep(Duration::from_millis(1));
        }
    });
}

/// Registers [`_at_exit`] with Python's `atexit`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let hook = wrap_pyfunction!(_at_exit, m)?;
    m.py().import("atexit")?.call_method1("register", (hook,))?;
    Ok(())
}
