//! The crate's parallel loops, and where they run.
//!
//! Every parallel loop in the crate goes over fixed chunks, so its result does not depend on
//! how many threads run it. [`for_each`], [`collect`] and [`extend`] take rayon's indexed
//! parallel iterators and run them where the calling thread's [`Runner`] says:
//!
//! - `threads: 1`, [`Runner::Serial`]: in order on the calling thread, through rayon's producer
//!   interface; no thread pool is touched, not even rayon's global one.
//! - `threads: n ≥ 2` (or 0: one per CPU, at most [`AUTO_THREADS_MAX`]), [`Runner::Team`]: the
//!   calling thread and `n − 1` helper threads of the filter's own share the loop's pieces,
//!   each thread its own share first, then the others' (see [`Pieces`]). Between loops the
//!   helpers spin for [`SPIN`], then sleep.
//!
//! [`join`] runs two independent jobs, one on the caller and one on a helper when the
//! filter has one.
//!
//! Both replace rayon's pool as the filter used it: the update handed to a pool thread, the
//! caller asleep until it was done, and the other threads woken at each loop. On this
//! project's 2-core VM waking a parked thread costs tens of µs: a median of 89 µs of a 0.97
//! ms one-thread likelihood-field update (5000 particles × 60 beams) was the handoff, and on
//! 2 threads the update took 0.40 ms where the team takes 0.34 (criterion
//! `update_lf_5000x60`, 0.53 ms on one thread).
//!
//! Outside a runner (the standalone models and casters called from Python, the tables a filter
//! builds when it is made) the loops are rayon's, on a pool of this crate's own ([`pool`]), or
//! on the rayon pool the caller runs in.
//!
//! **After `fork`** only the forking thread exists in the child; a pool's or a team's threads do
//! not. rayon's global pool, once started in the parent, never works in the child (its jobs
//! wait for threads that are not there: a `Localizer` built in a child forked from a process
//! that had built one hung for ever). So the crate never uses rayon's global pool; its own pool
//! is made again in a process that did not make it (by process id), and a team made in another
//! process runs its loops on the calling thread alone (the same results: the pieces are fixed).

use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use rayon::iter::plumbing::{Producer, ProducerCallback};
use rayon::prelude::*;

/// How this thread runs the crate's parallel loops now.
#[derive(Clone)]
enum Mode {
    /// rayon's (on the pool the thread is in, or this crate's [`pool`]).
    Rayon,
    /// In order on this thread.
    Serial,
    /// Shared between this thread and a [`Team`]'s helpers.
    Team(Arc<Team>),
}

thread_local! {
    static MODE: RefCell<Mode> = const { RefCell::new(Mode::Rayon) };
    /// This thread's place in its team: 0 for the caller (any thread that is not a helper),
    /// `k` for helper `k`.
    static MEMBER: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// Runs `f` in `mode` (restored on return and on unwinding).
fn with_mode<T>(mode: Mode, f: impl FnOnce() -> T) -> T {
    struct Restore(Option<Mode>);
    impl Drop for Restore {
        fn drop(&mut self) {
            if let Some(m) = self.0.take() {
                MODE.with(|s| *s.borrow_mut() = m);
            }
        }
    }
    let _restore = Restore(Some(MODE.with(|s| s.replace(mode))));
    f()
}

fn mode() -> Mode {
    let m = MODE.with(|s| s.borrow().clone());
    if matches!(m, Mode::Rayon) && rayon::current_thread_index().is_none() && pool().is_none() {
        // No pool of ours could be started (no threads to spare): in order, here.
        return Mode::Serial;
    }
    m
}

/// Runs `f` with this crate's parallel loops run in order on this thread (restored on return
/// and on unwinding).
pub(crate) fn serial<T>(f: impl FnOnce() -> T) -> T {
    with_mode(Mode::Serial, f)
}

/// Whether this thread is inside [`serial`].
#[cfg(test)]
pub(crate) fn is_serial() -> bool {
    matches!(mode(), Mode::Serial)
}

/// How long a helper spins for the next loop before it sleeps. A filter update's loops follow
/// each other within tens of µs; waking a sleeping thread took about as long on this project's
/// VM, and most of it was lost each time.
pub const SPIN: Duration = Duration::from_micros(200);

/// A loop's work, shared with the helpers: a pointer to a closure on the caller's stack, valid
/// while the loop runs (the caller waits for every helper inside it before it returns). The
/// helpers find it through a thin pointer to this slot, also on the caller's stack.
struct Job(*const (dyn Fn() + Sync));

/// What a team's threads share. The hand-off of a job is lock-free: the caller publishes the
/// job, then bumps the epoch; a helper that sees the epoch move counts itself in `active`,
/// then reads the job (null once the caller has withdrawn it); the caller withdraws the job,
/// then waits for `active` to fall to 0. All in one total order (`SeqCst`): a helper either
/// counts itself before the caller looks at `active` (and is waited for) or reads the job
/// after it was withdrawn. The mutex and the condition variable are only for sleeping.
struct Shared {
    /// The current job's slot, null between jobs.
    job: AtomicPtr<Job>,
    /// Bumped for each job; helpers spin on it.
    epoch: AtomicU64,
    /// Helpers inside the current job.
    active: AtomicUsize,
    /// A helper's part of the job panicked.
    panicked: AtomicBool,
    shutdown: AtomicBool,
    /// Helpers asleep (or about to sleep) on `wake`, under `sleep`.
    asleep: AtomicUsize,
    sleep: Mutex<()>,
    wake: Condvar,
}

/// Helper threads that spin between a filter's loops (then sleep), and run the loops' pieces
/// with the calling thread. Dropped with its last runner: the helpers exit.
pub(crate) struct Team {
    shared: Arc<Shared>,
    helpers: Vec<std::thread::JoinHandle<()>>,
    threads: usize,
    /// The process that started the helpers: in a child forked from it they do not exist.
    pid: u32,
}

impl std::fmt::Debug for Team {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Team({} threads)", self.threads)
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Team {
    /// A team of `threads` threads: the caller and `threads − 1` helpers.
    fn new(threads: usize) -> std::io::Result<Arc<Team>> {
        let shared = Arc::new(Shared {
            job: AtomicPtr::new(std::ptr::null_mut()),
            epoch: AtomicU64::new(0),
            active: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            shutdown: AtomicBool::new(false),
            asleep: AtomicUsize::new(0),
            sleep: Mutex::new(()),
            wake: Condvar::new(),
        });
        let mut team = Team { shared, helpers: Vec::new(), threads, pid: std::process::id() };
        for k in 1..threads {
            let shared = Arc::clone(&team.shared);
            let h = std::thread::Builder::new().name(format!("sievemcl-{k}")).spawn(move || {
                MEMBER.with(|m| m.set(k));
                serial(|| helper(&shared))
            })?;
            team.helpers.push(h);
        }
        Ok(Arc::new(team))
    }

    /// Runs `work` on this thread and on every helper, returning when all are done with it.
    /// `work` itself shares out the pieces ([`Pieces`]), so a helper that arrives late finds
    /// fewer or none.
    fn run(&self, work: &(dyn Fn() + Sync)) {
        if self.pid != std::process::id() {
            // A forked child: no helper will come (and the state they shared may have been
            // copied mid-change). This thread takes every piece.
            return serial(work);
        }
        let sh = &*self.shared;
        // SAFETY: the 'static is a lie kept by `Close` below: the job is withdrawn and every
        // helper inside it has left before this function returns or unwinds.
        let slot = Job(unsafe {
            std::mem::transmute::<*const (dyn Fn() + Sync + '_), *const (dyn Fn() + Sync)>(
                work as *const (dyn Fn() + Sync),
            )
        });
        sh.job.store(&slot as *const Job as *mut Job, Ordering::SeqCst);
        sh.epoch.fetch_add(1, Ordering::SeqCst);
        if sh.asleep.load(Ordering::SeqCst) > 0 {
            // Under the lock: a helper that counted itself asleep checks the epoch under it
            // before it waits, so it sees this job or is waiting for this notification.
            let _g = lock(&sh.sleep);
            sh.wake.notify_all();
        }
        struct Close<'a>(&'a Shared);
        impl Drop for Close<'_> {
            fn drop(&mut self) {
                self.0.job.store(std::ptr::null_mut(), Ordering::SeqCst);
                // No helper enters from here on (see `Shared`).
                while self.0.active.load(Ordering::SeqCst) > 0 {
                    std::hint::spin_loop();
                }
            }
        }
        let close = Close(sh);
        serial(work);
        drop(close);
        if sh.panicked.swap(false, Ordering::SeqCst) {
            panic!("a parallel loop panicked on a helper thread");
        }
    }
}

impl Drop for Team {
    /// Tells the helpers to exit, without waiting for them (as a rayon pool does): a process
    /// forked after the team started has no helper threads to wait for, nor to tell (and its
    /// copy of the lock may have been taken by one at the fork: it is left alone).
    fn drop(&mut self) {
        if self.pid != std::process::id() {
            return;
        }
        self.shared.shutdown.store(true, Ordering::SeqCst);
        let _g = lock(&self.shared.sleep);
        self.shared.wake.notify_all();
    }
}

/// A helper's loop: spin on the epoch, then sleep; run each new job once. The epoch starts at
/// 0 (a job that began before this thread did is joined all the same).
fn helper(t: &Shared) {
    let mut seen = 0;
    loop {
        let start = Instant::now();
        let mut spins = 0u32;
        // Spin for a new epoch, then sleep on the condvar.
        while t.epoch.load(Ordering::SeqCst) == seen {
            if t.shutdown.load(Ordering::SeqCst) {
                return;
            }
            spins = spins.wrapping_add(1);
            if !spins.is_multiple_of(64) || start.elapsed() < SPIN {
                std::hint::spin_loop();
                continue;
            }
            let mut g = lock(&t.sleep);
            t.asleep.fetch_add(1, Ordering::SeqCst);
            while t.epoch.load(Ordering::SeqCst) == seen && !t.shutdown.load(Ordering::SeqCst) {
                g = t.wake.wait(g).unwrap_or_else(|e| e.into_inner());
            }
            t.asleep.fetch_sub(1, Ordering::SeqCst);
            drop(g);
            if t.shutdown.load(Ordering::SeqCst) {
                return;
            }
        }
        seen = t.epoch.load(Ordering::SeqCst);
        t.active.fetch_add(1, Ordering::SeqCst);
        let slot = t.job.load(Ordering::SeqCst);
        if !slot.is_null() {
            // SAFETY: the caller keeps the slot and its work alive until `active` is back to
            // 0, and it withdrew neither before this helper counted itself (see `Shared`).
            let work = unsafe { (*slot).0 };
            let ok =
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| unsafe { (*work)() }));
            if ok.is_err() {
                t.panicked.store(true, Ordering::SeqCst);
            }
        }
        t.active.fetch_sub(1, Ordering::SeqCst);
    }
}

/// A team loop is cut into this many pieces per thread (fewer when it has fewer items). The
/// last piece of a loop keeps the other threads waiting: at 4 a thread, half a piece of the
/// likelihood field's loop at 5000 particles × 60 beams was 20 µs, and an update on 2
/// threads took 4 % longer than at 16 (`update_lf_5000x60`); claiming a piece costs one
/// uncontended lock.
const PIECES_PER_THREAD: usize = 16;

/// The pieces of a team loop: contiguous runs of items. Member `t` of `T` threads first
/// claims the pieces of its own share (the `t`-th of `T` contiguous runs of pieces, so the
/// same particles go to the same thread loop after loop and stay in its cache), then helps
/// with the others'. Each share has its own cursor, so a thread that comes late and finds
/// nothing left reads one counter a share, not every piece.
struct Pieces<P> {
    pieces: Vec<Mutex<Option<P>>>,
    /// Each piece's first item and number of items.
    offsets: Vec<usize>,
    lens: Vec<usize>,
    cursors: Vec<Cursor>,
    threads: usize,
}

/// The next unclaimed piece of a share, relative to its start, on its own cache line.
#[repr(align(128))]
struct Cursor(AtomicUsize);

impl<P: Producer> Pieces<P> {
    /// About [`PIECES_PER_THREAD`] pieces per thread of `threads`, each of at least one item.
    fn new(producer: P, len: usize, threads: usize) -> Self {
        let threads = threads.max(1);
        let n = len.min(PIECES_PER_THREAD * threads).max(1);
        let mut pieces = Vec::with_capacity(n);
        let (mut offsets, mut lens) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let (mut rest, mut left) = (Some(producer), len);
        for k in 0..n {
            let take = left / (n - k);
            let (a, b) = rest.take().map(|r| r.split_at(take)).unzip();
            pieces.push(Mutex::new(a));
            offsets.push(len - left);
            lens.push(take);
            rest = b;
            left -= take;
        }
        let cursors = (0..threads).map(|_| Cursor(AtomicUsize::new(0))).collect();
        Pieces { pieces, offsets, lens, cursors, threads }
    }

    /// The pieces of member `t`'s share.
    fn share(&self, t: usize) -> std::ops::Range<usize> {
        let n = self.pieces.len();
        (t * n / self.threads)..((t + 1) * n / self.threads)
    }

    /// Claims pieces until none is left, running `run(k, piece)` on each: this thread's share,
    /// then the others'.
    fn work(&self, run: &(impl Fn(usize, P) + Sync)) {
        let me = MEMBER.with(|m| m.get()) % self.threads;
        for d in 0..self.threads {
            let t = (me + d) % self.threads;
            let share = self.share(t);
            loop {
                let k = share.start + self.cursors[t].0.fetch_add(1, Ordering::Relaxed);
                if k >= share.end {
                    break;
                }
                // Each index is claimed once: the lock is never contended.
                let piece = lock(&self.pieces[k]).take();
                if let Some(p) = piece {
                    run(k, p);
                }
            }
        }
    }
}

/// Runs `a` and `b` and returns both results: in a team, `a` on this thread and `b` on a
/// helper (whichever member comes first takes what is left), each in order with its own loops
/// run in order ([`serial`]); otherwise one after the other (rayon's `join` outside a
/// runner). `a` and `b` must not depend on each other: with no free helper this thread runs
/// `a`, then `b`.
#[allow(clippy::disallowed_methods)] // The one place that calls rayon's join.
pub(crate) fn join<A, B, RA, RB>(a: A, b: B) -> (RA, RB)
where
    A: FnOnce() -> RA + Send,
    B: FnOnce() -> RB + Send,
    RA: Send,
    RB: Send,
{
    match mode() {
        Mode::Serial => (a(), b()),
        Mode::Rayon => in_pool(|| rayon::join(a, b)),
        Mode::Team(team) => {
            let (a, b) = (Mutex::new(Some(a)), Mutex::new(Some(b)));
            let (ra, rb) = (Mutex::new(None), Mutex::new(None));
            let run_a = || {
                let f = lock(&a).take();
                if let Some(f) = f {
                    *lock(&ra) = Some(f());
                }
            };
            let run_b = || {
                let f = lock(&b).take();
                if let Some(f) = f {
                    *lock(&rb) = Some(f());
                }
            };
            team.run(&|| {
                if MEMBER.with(|m| m.get()) == 0 {
                    run_a();
                    run_b();
                } else {
                    run_b();
                    run_a();
                }
            });
            fn take<T>(r: Mutex<Option<T>>) -> Option<T> {
                r.into_inner().unwrap_or_else(|e| e.into_inner())
            }
            // Both ran: `run` returns after every member has left the job, and the caller's
            // pass runs whatever no helper took.
            match (take(ra), take(rb)) {
                (Some(x), Some(y)) => (x, y),
                _ => unreachable!("a team's join returned before both sides ran"),
            }
        }
    }
}

/// `iter.for_each(f)`, in order on this thread inside [`serial`].
#[allow(clippy::disallowed_methods)] // The one place that calls rayon's consumer.
pub(crate) fn for_each<I, F>(iter: I, f: F)
where
    I: IndexedParallelIterator,
    F: Fn(I::Item) + Sync + Send,
{
    struct InOrder<F>(F);
    impl<T, F: Fn(T)> ProducerCallback<T> for InOrder<F> {
        type Output = ();
        fn callback<P: Producer<Item = T>>(self, producer: P) {
            producer.into_iter().for_each(self.0)
        }
    }
    struct Shared<F> {
        f: F,
        len: usize,
        team: Arc<Team>,
    }
    impl<T, F: Fn(T) + Sync> ProducerCallback<T> for Shared<F> {
        type Output = ();
        fn callback<P: Producer<Item = T>>(self, producer: P) {
            let pieces = Pieces::new(producer, self.len, self.team.threads);
            let run = |_: usize, p: P| p.into_iter().for_each(&self.f);
            self.team.run(&|| pieces.work(&run));
        }
    }
    match mode() {
        Mode::Serial => iter.with_producer(InOrder(f)),
        Mode::Team(team) if iter.len() > 1 => {
            let len = iter.len();
            iter.with_producer(Shared { f, len, team })
        }
        Mode::Team(_) => iter.with_producer(InOrder(f)),
        Mode::Rayon => in_pool(|| iter.for_each(f)),
    }
}

/// `iter.collect()` into a `Vec` in the iterator's order, on this thread inside [`serial`].
pub(crate) fn collect<I>(iter: I) -> Vec<I::Item>
where
    I: IndexedParallelIterator,
{
    let mut out = Vec::new();
    extend(&mut out, iter);
    out
}

/// `out.par_extend(iter)`, on this thread inside [`serial`].
#[allow(clippy::disallowed_methods)] // The one place that calls rayon's consumer.
pub(crate) fn extend<I>(out: &mut Vec<I::Item>, iter: I)
where
    I: IndexedParallelIterator,
{
    struct Append<'a, T>(&'a mut Vec<T>);
    impl<T> ProducerCallback<T> for Append<'_, T> {
        type Output = ();
        fn callback<P: Producer<Item = T>>(self, producer: P) {
            self.0.extend(producer.into_iter())
        }
    }
    struct Shared<'a, T> {
        out: &'a mut Vec<T>,
        len: usize,
        team: Arc<Team>,
    }
    /// The start of `out`'s spare capacity, written by the pieces.
    struct Spare<T>(*mut T);
    // SAFETY: each piece writes its own items (Send) to its own slots.
    unsafe impl<T: Send> Sync for Spare<T> {}
    impl<T> Spare<T> {
        /// Writes slot `i`.
        ///
        /// # Safety
        /// `i` is inside the reserved room and no other thread writes slot `i`.
        unsafe fn write(&self, i: usize, item: T) {
            unsafe { self.0.add(i).write(item) }
        }
    }
    impl<T: Send> ProducerCallback<T> for Shared<'_, T> {
        type Output = ();
        fn callback<P: Producer<Item = T>>(self, producer: P) {
            // Each piece writes its items straight into the spare capacity at its offset (no
            // vector a piece); the length is set once every item is there.
            let pieces = Pieces::new(producer, self.len, self.team.threads);
            self.out.reserve(self.len);
            let old = self.out.len();
            // SAFETY: `reserve` made room for `len` items after `old`.
            let spare = Spare(unsafe { self.out.as_mut_ptr().add(old) });
            // Per piece, the items it wrote (its own slot: no contended counter).
            let written: Vec<AtomicUsize> =
                (0..pieces.pieces.len()).map(|_| AtomicUsize::new(0)).collect();
            let run = |k: usize, p: P| {
                let mut n = 0;
                for (j, item) in p.into_iter().enumerate().take(pieces.lens[k]) {
                    // SAFETY: piece k's slots are [offset, offset + len), inside the room
                    // reserved, and no other piece writes them.
                    unsafe { spare.write(pieces.offsets[k] + j, item) };
                    n += 1;
                }
                written[k].store(n, Ordering::Relaxed);
            };
            self.team.run(&|| pieces.work(&run));
            // An indexed iterator yields exactly `len` items; should one not, the items
            // written leak rather than expose unwritten slots.
            let total: usize = written.iter().map(|w| w.load(Ordering::Relaxed)).sum();
            assert_eq!(total, self.len, "an indexed iterator's length was wrong");
            // SAFETY: the `len` slots after `old` are written.
            unsafe { self.out.set_len(old + self.len) };
        }
    }
    match mode() {
        Mode::Serial => {
            out.reserve(iter.len());
            iter.with_producer(Append(out))
        }
        Mode::Team(team) if iter.len() > 1 => {
            let len = iter.len();
            out.reserve(len);
            iter.with_producer(Shared { out, len, team })
        }
        Mode::Team(_) => iter.with_producer(Append(out)),
        Mode::Rayon => in_pool(|| out.par_extend(iter)),
    }
}

/// This crate's rayon pool, made by the process that uses it, and its process.
struct OwnPool {
    pid: u32,
    pool: rayon::ThreadPool,
}

/// The current [`OwnPool`] (null until the first loop outside a runner).
static POOL: AtomicPtr<OwnPool> = AtomicPtr::new(std::ptr::null_mut());

/// The rayon pool for loops outside a runner, as many threads as rayon's global pool would have
/// (`RAYON_NUM_THREADS`, else the CPUs), made by this process: the first call in a process
/// (the first after a `fork` too) starts it. None when its threads cannot be started.
///
/// A pool made by the parent of a forked process is left as it is, never dropped: its threads
/// are not in this process, and dropping it would signal them through state copied at the fork.
pub(crate) fn pool() -> Option<&'static rayon::ThreadPool> {
    let pid = std::process::id();
    loop {
        let current = POOL.load(Ordering::Acquire);
        // SAFETY: a published pool is never freed (see above), so the pointer stays valid.
        if let Some(own) = unsafe { current.as_ref() } {
            if own.pid == pid {
                return Some(&own.pool);
            }
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .thread_name(|k| format!("sievemcl-pool-{k}"))
            .build()
            .ok()?;
        let fresh = Box::into_raw(Box::new(OwnPool { pid, pool }));
        if POOL.compare_exchange(current, fresh, Ordering::AcqRel, Ordering::Acquire).is_err() {
            // Another thread of this process published one first: use that one.
            // SAFETY: `fresh` was never published.
            drop(unsafe { Box::from_raw(fresh) });
        }
    }
}

/// Runs `f` on the rayon pool the calling thread is in, else on [`pool`] (waiting for it).
/// [`mode`] says [`Mode::Serial`] where neither is.
fn in_pool<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    match pool() {
        Some(p) if rayon::current_thread_index().is_none() => p.install(f),
        _ => f(),
    }
}

/// Read-only data with a private copy for each helper of a team: [`get`](Self::get) on helper
/// `k` (1 ≤ k < [`AUTO_THREADS_MAX`]) returns its own copy, cloned by that helper the first
/// time it asks (so its first writes, and the copy, are in that core's cache); everywhere else
/// the shared original. Every copy is equal to the original, so no result depends on which
/// one a thread reads.
///
/// For small tables that every thread of a team reads all through a loop. On this project's
/// 2-core VM, two threads reading one 173 KiB table (the likelihood field's on the paper's
/// world) took 84–98 ns per particle in the model at times, each reading its own copy 77–79 ns, as
/// one thread alone (74–78 ns): the cause is not known (the table is never written; the VM
/// reports 2 MiB of L2 a core).
pub(crate) struct Replicated<T> {
    shared: T,
    copies: Option<Box<[std::sync::OnceLock<T>]>>,
}

impl<T: Clone + Sync> Replicated<T> {
    /// `value`, copied for each helper that reads it when `replicate`, shared by all otherwise.
    pub(crate) fn new(value: T, replicate: bool) -> Self {
        let copies = replicate.then(|| (1..AUTO_THREADS_MAX).map(|_| Default::default()).collect());
        Replicated { shared: value, copies }
    }

    /// This thread's copy (see [`Replicated`]).
    #[inline]
    pub(crate) fn get(&self) -> &T {
        let k = MEMBER.with(|m| m.get());
        match self.copies.as_deref() {
            Some(copies) if k > 0 && k <= copies.len() => {
                copies[k - 1].get_or_init(|| self.shared.clone())
            }
            _ => &self.shared,
        }
    }

    /// The original.
    pub(crate) fn shared(&self) -> &T {
        &self.shared
    }
}

/// `threads: 0` takes at most this many threads. An update's loops have 20–400 chunks of 256
/// particles; spread over more threads, each thread's share no longer pays for waking it.
pub const AUTO_THREADS_MAX: usize = 8;

/// The thread count of `threads: 0`: that of the rayon pool the caller runs in, else
/// `RAYON_NUM_THREADS`, else the CPUs available to this process (rayon's rule, without
/// starting rayon's global pool), at most [`AUTO_THREADS_MAX`].
fn cpu_threads() -> usize {
    let n = if rayon::current_thread_index().is_some() {
        rayon::current_num_threads()
    } else {
        let env = std::env::var("RAYON_NUM_THREADS").ok().and_then(|v| v.parse::<usize>().ok());
        match env {
            Some(n) if n > 0 => n,
            _ => std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
    };
    n.min(AUTO_THREADS_MAX)
}

/// Where a filter's parallel loops run: its `threads` parameter.
#[derive(Debug, Clone)]
pub(crate) enum Runner {
    /// One thread: in order on the calling thread ([`serial`]), no pool.
    Serial,
    /// The calling thread and a [`Team`]'s helpers share every loop.
    Team(Arc<Team>),
}

impl Runner {
    /// `threads` threads; 0 for one per logical CPU (`RAYON_NUM_THREADS`, else the CPUs
    /// available to this process), serial where that is one. Err: the helper threads could
    /// not be started.
    pub(crate) fn new(threads: usize) -> std::io::Result<Self> {
        let n = match threads {
            0 => cpu_threads(),
            n => n,
        };
        if n <= 1 {
            return Ok(Runner::Serial);
        }
        Ok(Runner::Team(Team::new(n)?))
    }

    /// The threads its loops run on: 1, or the team's.
    pub(crate) fn threads(&self) -> usize {
        match self {
            Runner::Serial => 1,
            Runner::Team(team) => team.threads,
        }
    }

    /// Runs `f` on this thread with its parallel loops on this runner's threads.
    pub(crate) fn install<T: Send>(&self, f: impl FnOnce() -> T + Send) -> T {
        match self {
            Runner::Serial => serial(f),
            Runner::Team(team) => with_mode(Mode::Team(Arc::clone(team)), f),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serial_loops_give_rayons_results_without_a_pool() {
        let v: Vec<u64> = (0..10_000).collect();
        let run = || {
            let sums = collect(v.par_chunks(256).enumerate().map(|(c, s)| (c, s.iter().sum())));
            let mut out = vec![0u64; v.len()];
            for_each(out.par_chunks_mut(100).zip(v.par_chunks(100)), |(o, s)| {
                for (o, &s) in o.iter_mut().zip(s) {
                    *o = 3 * s + 1;
                }
            });
            let mut ext = vec![7u64];
            extend(&mut ext, v.par_iter().map(|&x| x * x));
            (sums, out, ext)
        };
        let parallel: (Vec<(usize, u64)>, _, _) = run();
        // Inside `serial` every loop runs on this thread: a pool thread index would be Some.
        let on_this_thread = serial(|| {
            let r = run();
            let mut seen = [false; 40];
            for_each(seen.par_chunks_mut(1), |s| {
                assert!(rayon::current_thread_index().is_none());
                s[0] = true;
            });
            assert!(seen.iter().all(|&s| s));
            r
        });
        assert_eq!(parallel, on_this_thread);
        assert!(!is_serial());
        // Restored after a panic inside too.
        let caught = std::panic::catch_unwind(|| serial(|| panic!("inside")));
        assert!(caught.is_err());
        assert!(!is_serial());
    }

    type Results = (Vec<(usize, u64)>, Vec<u64>, Vec<u64>);

    /// The three kinds of loop, their results and the threads they ran on.
    fn loops(v: &[u64]) -> (Results, Vec<String>) {
        let sums = collect(v.par_chunks(256).enumerate().map(|(c, s)| (c, s.iter().sum())));
        let mut out = vec![0u64; v.len()];
        let names = Mutex::new(Vec::new());
        for_each(out.par_chunks_mut(100).zip(v.par_chunks(100)), |(o, s)| {
            for (o, &s) in o.iter_mut().zip(s) {
                *o = 3 * s + 1;
            }
            // Some work per piece, so that a helper joins in.
            std::thread::sleep(Duration::from_micros(200));
            let me = std::thread::current().name().unwrap_or("?").to_string();
            lock(&names).push(me);
        });
        let mut ext = vec![7u64];
        extend(&mut ext, v.par_iter().map(|&x| x * x));
        let mut names = names.into_inner().unwrap();
        names.sort();
        names.dedup();
        ((sums, out, ext), names)
    }

    #[test]
    fn a_team_gives_the_serial_results_and_shares_the_work() {
        let v: Vec<u64> = (0..10_000).collect();
        let (want, _) = serial(|| loops(&v));
        let team = Runner::new(3).unwrap();
        for _ in 0..3 {
            let (got, names) = team.install(|| loops(&v));
            assert_eq!(got, want);
            // 100 pieces of 0.2 ms: the helpers take some.
            assert!(names.iter().any(|n| n.starts_with("sievemcl-")), "{names:?}");
        }
        // A pause long enough for the helpers to sleep, then again.
        std::thread::sleep(SPIN * 5);
        assert_eq!(team.install(|| loops(&v)).0, want);
        // Nested loops run serial inside a team's piece.
        team.install(|| {
            for_each((0..8usize).into_par_iter(), |_| assert!(is_serial()));
        });
    }

    #[test]
    fn each_helper_reads_its_own_equal_copy_of_a_replicated_table() {
        let table: Vec<u32> = (0..5000).map(|i| i * 7 + 1).collect();
        let team = Runner::new(3).unwrap();
        for replicate in [true, false] {
            let r = Replicated::new(table.clone(), replicate);
            let shared = r.shared().as_ptr() as usize;
            // (member, address of the table it read, its sum) for every piece.
            let seen = Mutex::new(Vec::new());
            for _ in 0..3 {
                team.install(|| {
                    for_each((0..60usize).into_par_iter(), |_| {
                        let t = r.get();
                        std::thread::sleep(Duration::from_micros(200));
                        let sum: u64 = t.iter().map(|&v| v as u64).sum();
                        lock(&seen).push((MEMBER.with(|m| m.get()), t.as_ptr() as usize, sum));
                    })
                });
            }
            let seen = seen.into_inner().unwrap();
            let want: u64 = table.iter().map(|&v| v as u64).sum();
            assert!(seen.iter().all(|&(_, _, sum)| sum == want));
            assert!(seen.iter().any(|&(m, _, _)| m > 0), "no helper took a piece");
            for &(m, addr, _) in &seen {
                // The caller reads the original; each helper one copy of its own, always the
                // same one, when replicated.
                let own = seen.iter().filter(|s| s.0 == m).all(|s| s.1 == addr);
                assert!(own, "member {m} read two tables");
                let other = seen.iter().any(|s| s.0 != m && s.1 == addr);
                assert_eq!(addr == shared, m == 0 || !replicate, "member {m}");
                assert!(!(replicate && other), "member {m} shares its copy");
            }
        }
        // Outside a team (and on the caller) the original.
        let r = Replicated::new(table.clone(), true);
        assert_eq!(r.get().as_ptr(), r.shared().as_ptr());
    }

    #[test]
    fn join_runs_both_sides_anywhere() {
        let v: Vec<u64> = (0..10_000).collect();
        let (want, _) = serial(|| loops(&v));
        let side = || {
            std::thread::sleep(Duration::from_millis(2));
            (loops(&v).0, std::thread::current().name().map(str::to_owned), is_serial())
        };
        // Serial, rayon's, and a team's: the same results.
        let (a, b) = serial(|| join(side, side));
        assert_eq!((a.0.clone(), b.0.clone()), (want.clone(), want.clone()));
        let (a, b) = join(side, side);
        assert_eq!((a.0, b.0), (want.clone(), want.clone()));
        let team = Runner::new(2).unwrap();
        let mut helper_took_b = false;
        for _ in 0..5 {
            let (a, b) = team.install(|| join(side, side));
            assert_eq!((&a.0, &b.0), (&want, &want));
            // Each side runs in order on one thread; `a` on the caller.
            assert!(a.2 && b.2);
            assert_eq!(a.1, std::thread::current().name().map(str::to_owned));
            helper_took_b |= b.1.as_deref() == Some("sievemcl-1");
        }
        assert!(helper_took_b, "the helper never took the second side in 5 joins of 2 ms");
        // A panic on either side reaches the caller; the team goes on.
        for k in 0..2 {
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                team.install(|| {
                    join(
                        || {
                            std::thread::sleep(Duration::from_millis(1));
                            assert!(k != 0, "side a");
                        },
                        || {
                            std::thread::sleep(Duration::from_millis(1));
                            assert!(k != 1, "side b");
                        },
                    )
                })
            }));
            assert!(r.is_err());
        }
        assert_eq!(team.install(|| join(side, side)).0 .0, want);
    }

    #[test]
    fn each_piece_runs_once_whatever_the_shares() {
        for threads in [2usize, 3, 5] {
            let team = Runner::new(threads).unwrap();
            for len in [1usize, 2, 7, 63, 64, 1000] {
                let hits: Vec<AtomicUsize> = (0..len).map(|_| AtomicUsize::new(0)).collect();
                team.install(|| {
                    for_each((0..len).into_par_iter(), |i| {
                        hits[i].fetch_add(1, Ordering::Relaxed);
                    })
                });
                assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 1), "{threads} {len}");
            }
        }
    }

    #[test]
    fn a_panic_in_a_team_loop_reaches_the_caller_and_the_team_goes_on() {
        let team = Runner::new(2).unwrap();
        for _ in 0..4 {
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                team.install(|| {
                    for_each((0..64usize).into_par_iter(), |i| {
                        std::thread::sleep(Duration::from_micros(50));
                        assert!(i != 37, "item 37");
                    })
                })
            }));
            assert!(r.is_err());
        }
        let v: Vec<u64> = (0..1000).collect();
        assert_eq!(team.install(|| loops(&v)).0, serial(|| loops(&v)).0);
    }

    /// A child forked after the parent ran loops on this crate's pool and on a team: rayon's
    /// global pool hung there for ever (issue 28). Both work in the child, with the same
    /// results, and so does a new team.
    #[cfg(target_os = "linux")]
    #[test]
    fn loops_work_in_a_forked_child() {
        let v: Vec<u64> = (0..10_000).collect();
        let want = serial(|| loops(&v)).0;
        let team = Runner::new(2).unwrap();
        assert_eq!(team.install(|| loops(&v)).0, want);
        assert_eq!(loops(&v).0, want); // outside a runner: the crate's pool
        assert!(pool().is_some());
        // SAFETY: the child runs this crate's loops and leaves by `_exit`.
        let pid = unsafe { libc::fork() };
        assert!(pid >= 0, "fork failed");
        if pid == 0 {
            let ok = loops(&v).0 == want
                && team.install(|| loops(&v)).0 == want
                && Runner::new(2).unwrap().install(|| loops(&v)).0 == want
                && join(|| loops(&v).0, || loops(&v).0) == (want.clone(), want.clone());
            // SAFETY: ends the child without running the parent's exit handlers.
            unsafe { libc::_exit(if ok { 0 } else { 1 }) };
        }
        let t0 = Instant::now();
        loop {
            let mut status = 0;
            // SAFETY: waits for our own child.
            let r = unsafe { libc::waitpid(pid, &mut status, libc::WNOHANG) };
            if r == pid {
                assert!(libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0, "{status}");
                break;
            }
            if t0.elapsed() > Duration::from_secs(120) {
                // SAFETY: our own child.
                unsafe { libc::kill(pid, libc::SIGKILL) };
                panic!("the forked child hung");
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    #[test]
    fn one_thread_is_serial_more_is_a_team() {
        assert!(matches!(Runner::new(1).unwrap(), Runner::Serial));
        assert!(Runner::new(1).unwrap().install(is_serial));
        let two = Runner::new(2).unwrap();
        assert!(matches!(&two, Runner::Team(t) if t.threads == 2));
        assert!(!two.install(is_serial));
        // Dropping a team ends its helpers.
        let helpers: Vec<std::thread::Thread> = match &two {
            Runner::Team(t) => t.helpers.iter().map(|h| h.thread().clone()).collect(),
            Runner::Serial => unreachable!(),
        };
        let shared = match &two {
            Runner::Team(t) => Arc::clone(&t.shared),
            Runner::Serial => unreachable!(),
        };
        drop(two);
        // Each helper holds the shared state until it exits.
        let t0 = Instant::now();
        while Arc::strong_count(&shared) > 1 {
            assert!(t0.elapsed() < Duration::from_secs(5), "helpers still running");
            std::thread::sleep(Duration::from_millis(1));
        }
        assert_eq!(helpers.len(), 1);
        let all = Runner::new(0).unwrap();
        assert_eq!(matches!(all, Runner::Serial), cpu_threads() == 1);
        // Inside a rayon pool, 0 is that pool's size.
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        assert!(matches!(one.install(|| Runner::new(0).unwrap()), Runner::Serial));
    }
}
