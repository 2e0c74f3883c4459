//! The vector env's runtime: a pool of persistent worker threads that run one job together with
//! the calling thread, each with the index of the thread that runs it (0 is the caller). The
//! pool knows nothing of envs: a job is any `Fn(usize)`.
//!
//! The hand-off is sized for steps of a few tens of µs: a worker that finished a job spins on
//! its mailbox for up to [`SPIN`] before it parks (a futex wait), so a vector env stepped in a
//! loop hands work over without a wake-up, and an idle one parks its workers within [`SPIN`]
//! and uses no CPU. The caller, having run its own share of the job, spins for the workers'
//! results for up to [`SPIN`], then parks until they wake it. A job that may run on any thread
//! ([`Pool::run_any_thread`]: the vector env's steps claimed from a shared counter) is taken back
//! from every worker that has not started it when the caller's share ends, and run on the
//! caller: a worker the OS has descheduled (another busy process on its core) then costs nothing,
//! where waiting for it cost a scheduler slice per batch. Waits spin with a CPU hint only, never
//! `sched_yield`, unless the pool has more threads than the machine has cores: a yield hands the
//! core to any runnable process, niced ones included, for a whole slice. A panic that escapes a job on a
//! worker is caught there: that worker is gone, and the pool reports [`WorkerLost`] for this and
//! every later job.

use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::{JoinHandle, Thread};
use std::time::{Duration, Instant};

/// How long a worker (or the waiting caller) spins before it parks: a few env steps' worth, so
/// a vector env stepped in a loop never sleeps between steps, and an idle one sleeps soon.
pub const SPIN: Duration = Duration::from_micros(200);

/// A posted operation: run with the index of the thread that runs it (0 is the caller).
type Job = Arc<dyn Fn(usize) + Send + Sync>;

/// A worker thread of the pool is gone: a job panicked on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct WorkerLost;

/// One wait iteration: a CPU spin hint (a hand-off on free cores takes well under a µs). Only a
/// pool with more threads than cores (`may_yield`) then yields, so that a waiting thread gives
/// its core to a thread of its own pool; on a busy machine with enough cores a yield hands the
/// core to another process for a scheduler slice, and the batch waits that long.
#[inline]
pub(crate) fn relax(spins: u32, may_yield: bool) {
    if spins < 256 || !may_yield {
        std::hint::spin_loop();
    } else {
        std::thread::yield_now();
    }
}

/// Mailbox states.
const IDLE: u8 = 0;
const POSTED: u8 = 1;
const DONE: u8 = 2;
/// A worker took the posted job and is running it.
const RUNNING: u8 = 4;
/// The job itself panicked (a panic the job catches never gets here); the worker is gone.
const LOST: u8 = 3;

/// One worker's mailbox: the posted job, the state of the hand-off, and who to wake.
struct Mailbox {
    state: AtomicU8,
    job: Mutex<Option<Job>>,
    /// Set by the caller before it parks waiting for this worker's result.
    caller_waiting: AtomicBool,
    caller: Mutex<Option<Thread>>,
    shutdown: AtomicBool,
    /// Whether waits may yield the core (the pool has more threads than the machine has cores).
    may_yield: bool,
}

impl Mailbox {
    fn new(may_yield: bool) -> Self {
        Self {
            state: AtomicU8::new(IDLE),
            job: Mutex::new(None),
            caller_waiting: AtomicBool::new(false),
            caller: Mutex::new(None),
            shutdown: AtomicBool::new(false),
            may_yield,
        }
    }

    /// Takes the posted job back if the worker has not started it (the caller then runs it).
    fn revoke(&self) -> Option<Job> {
        self.state.compare_exchange(POSTED, IDLE, Ordering::SeqCst, Ordering::SeqCst).ok()?;
        lock(&self.job).take()
    }

    /// The worker's loop: wait for a job (spin, then park), run it as thread `tid`, report.
    fn serve(&self, tid: usize) {
        loop {
            let t0 = Instant::now();
            let mut spins = 0u32;
            while self.state.load(Ordering::Acquire) != POSTED {
                if self.shutdown.load(Ordering::Acquire) {
                    return;
                }
                spins += 1;
                if spins.is_multiple_of(64) && t0.elapsed() > SPIN {
                    // The poster always unparks after posting, so a job posted after the check
                    // above leaves a token and this returns at once.
                    std::thread::park();
                } else {
                    relax(spins, self.may_yield);
                }
            }
            // Claim the job; the caller may have taken it back in the meantime (`revoke`).
            if self.state.compare_exchange(POSTED, RUNNING, Ordering::SeqCst, Ordering::SeqCst).is_err() {
                continue;
            }
            let job = lock(&self.job).take();
            // The job (and what it holds) is dropped before DONE is published.
            let ok = match job {
                Some(job) => std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || job(tid))).is_ok(),
                None => true,
            };
            self.state.store(if ok { DONE } else { LOST }, Ordering::SeqCst);
            if self.caller_waiting.load(Ordering::SeqCst)
                && let Some(t) = lock(&self.caller).as_ref()
            {
                t.unpark();
            }
            if !ok {
                return;
            }
        }
    }

    /// The caller's wait for the posted job: spin, then park until the worker wakes it.
    /// Returns false if the worker is gone.
    fn wait_done(&self) -> bool {
        let t0 = Instant::now();
        let mut spins = 0u32;
        loop {
            match self.state.load(Ordering::Acquire) {
                DONE => break,
                LOST => return false,
                _ => {}
            }
            spins += 1;
            if spins.is_multiple_of(64) && t0.elapsed() > SPIN {
                *lock(&self.caller) = Some(std::thread::current());
                self.caller_waiting.store(true, Ordering::SeqCst);
                while !matches!(self.state.load(Ordering::SeqCst), DONE | LOST) {
                    // The timeout only guards against a lost wake-up; the worker unparks us.
                    std::thread::park_timeout(Duration::from_millis(5));
                }
                self.caller_waiting.store(false, Ordering::SeqCst);
            } else {
                relax(spins, self.may_yield);
            }
        }
        self.state.store(IDLE, Ordering::Release);
        true
    }
}

/// Locks a mutex, ignoring poisoning (every panic under these locks is caught and reported).
pub(crate) fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// One worker thread and its mailbox.
struct Worker {
    mailbox: Arc<Mailbox>,
    handle: Option<JoinHandle<()>>,
}

impl Worker {
    /// Posts a job; the worker must be idle (the caller waits for every job it posts).
    fn post(&self, job: Job) -> Result<(), WorkerLost> {
        if self.mailbox.state.load(Ordering::Acquire) == LOST {
            return Err(WorkerLost);
        }
        *lock(&self.mailbox.job) = Some(job);
        self.mailbox.state.store(POSTED, Ordering::SeqCst);
        if let Some(h) = &self.handle {
            // Cheap when the worker is spinning (no syscall unless it is parked).
            h.thread().unpark();
        }
        Ok(())
    }
}

/// The calling thread and `threads - 1` persistent workers, running one job at a time together.
/// Dropping the pool stops and joins its workers.
pub(crate) struct Pool {
    /// The workers, as threads `1..=workers.len()`.
    workers: Vec<Worker>,
}

impl std::fmt::Debug for Pool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pool").field("threads", &self.threads()).finish_non_exhaustive()
    }
}

impl Pool {
    /// Starts a pool of `threads` threads in all (the caller included, so `threads - 1` workers;
    /// 0 counts as 1), worker `tid` named `name(tid)`. If a worker cannot be started, those
    /// already started are stopped and joined, and the error is returned.
    pub(crate) fn new(threads: usize, mut name: impl FnMut(usize) -> String) -> std::io::Result<Self> {
        let mut pool = Self { workers: Vec::with_capacity(threads.saturating_sub(1)) };
        let may_yield = threads > std::thread::available_parallelism().map_or(1, |n| n.get());
        for tid in 1..threads {
            let mailbox = Arc::new(Mailbox::new(may_yield));
            let mb = Arc::clone(&mailbox);
            let handle = std::thread::Builder::new().name(name(tid)).spawn(move || mb.serve(tid))?;
            pool.workers.push(Worker { mailbox, handle: Some(handle) });
        }
        Ok(pool)
    }

    /// The number of threads running each job (the caller's included).
    pub(crate) fn threads(&self) -> usize {
        self.workers.len() + 1
    }

    /// Runs `job(tid)` once on every thread `tid` of the pool (0 on the calling thread) and
    /// returns when all have finished and every copy of `job` is dropped, so what they wrote is
    /// visible to the caller. If a worker is gone (a job panicked on it, this time or before),
    /// returns [`WorkerLost`]: the caller's share is not run once a post has failed, and every
    /// job posted is still waited for. A panic in the caller's share is resumed once the workers
    /// have finished.
    pub(crate) fn run(&self, job: impl Fn(usize) + Send + Sync + 'static) -> Result<(), WorkerLost> {
        self.run_inner(Arc::new(job), false)
    }

    /// As [`run`](Self::run), for a job whose share may run on any thread (`job(tid)` on the
    /// caller's thread does what it would on worker `tid`, e.g. it claims work from a shared
    /// counter): once the caller's share is done, every worker that has not started its share
    /// gives it back and the caller runs it, instead of waiting for a worker that the OS has not
    /// scheduled yet.
    pub(crate) fn run_any_thread(&self, job: impl Fn(usize) + Send + Sync + 'static) -> Result<(), WorkerLost> {
        self.run_inner(Arc::new(job), true)
    }

    fn run_inner(&self, job: Job, any_thread: bool) -> Result<(), WorkerLost> {
        let mut posted = 0;
        let mut lost = false;
        for w in &self.workers {
            if w.post(Arc::clone(&job)).is_err() {
                lost = true;
                break;
            }
            posted += 1;
        }
        let mut caller = if lost { Ok(()) } else { std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job(0))) };
        drop(job);
        // Every posted job is waited for (or taken back and run here), even after a loss, so no
        // worker is left busy. After a failed post no share runs on the caller, its own included.
        let post_failed = lost;
        for (i, w) in self.workers[..posted].iter().enumerate() {
            match any_thread.then(|| w.mailbox.revoke()).flatten() {
                Some(share) if post_failed => drop(share),
                Some(share) => {
                    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| share(i + 1)));
                    drop(share);
                    if caller.is_ok() {
                        caller = r;
                    }
                }
                None => lost |= !w.mailbox.wait_done(),
            }
        }
        if let Err(p) = caller {
            std::panic::resume_unwind(p);
        }
        if lost { Err(WorkerLost) } else { Ok(()) }
    }
}

impl Drop for Pool {
    fn drop(&mut self) {
        for w in &mut self.workers {
            w.mailbox.shutdown.store(true, Ordering::SeqCst);
            if let Some(h) = w.handle.take() {
                h.thread().unpark();
                let _ = h.join();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;

    /// Per-thread counters, one per pool thread.
    fn counters(n: usize) -> Arc<[AtomicUsize]> {
        (0..n).map(|_| AtomicUsize::new(0)).collect()
    }

    fn counts(c: &[AtomicUsize]) -> Vec<usize> {
        c.iter().map(|x| x.load(Ordering::Relaxed)).collect()
    }

    #[test]
    fn every_job_runs_exactly_once_per_thread_on_its_own_thread() {
        let pool = Pool::new(4, |tid| format!("pool-once-{tid}")).expect("pool");
        assert_eq!(pool.threads(), 4);
        let runs = counters(4);
        let ids: Arc<[Mutex<Vec<std::thread::ThreadId>>]> = (0..4).map(|_| Mutex::new(Vec::new())).collect();
        for round in 1..=50 {
            let (r, i) = (Arc::clone(&runs), Arc::clone(&ids));
            pool.run(move |tid| {
                r[tid].fetch_add(1, Ordering::Relaxed);
                lock(&i[tid]).push(std::thread::current().id());
            })
            .expect("run");
            assert_eq!(counts(&runs), vec![round; 4]);
        }
        // Thread 0 is the caller; each worker is one persistent thread of its own.
        let ids: Vec<Vec<_>> = ids.iter().map(|m| lock(m).clone()).collect();
        assert!(ids[0].iter().all(|id| *id == std::thread::current().id()));
        let firsts: std::collections::HashSet<_> = ids.iter().map(|v| v[0]).collect();
        assert_eq!(firsts.len(), 4);
        assert!(ids.iter().all(|v| v.iter().all(|id| *id == v[0])));
    }

    #[test]
    fn a_share_that_may_run_anywhere_runs_once_and_the_caller_takes_back_unstarted_ones() {
        let pool = Pool::new(3, |tid| format!("pool-any-{tid}")).expect("pool");
        let runs = counters(3);
        let on_caller = Arc::new(AtomicUsize::new(0));
        let caller = std::thread::current().id();
        for round in 1..=40 {
            // Parked workers take tens of µs to wake: the caller's empty share ends first, so it
            // takes their shares back (and runs them) in most rounds.
            std::thread::sleep(SPIN * 3);
            let (r, c) = (Arc::clone(&runs), Arc::clone(&on_caller));
            pool.run_any_thread(move |tid| {
                r[tid].fetch_add(1, Ordering::Relaxed);
                if tid > 0 && std::thread::current().id() == caller {
                    c.fetch_add(1, Ordering::Relaxed);
                }
            })
            .expect("run");
            assert_eq!(counts(&runs), vec![round; 3], "every share exactly once");
        }
        assert!(on_caller.load(Ordering::Relaxed) > 0, "no share was ever taken back");
        // A worker that was passed over still serves the next job, on its own thread.
        let ids: Arc<[Mutex<Option<std::thread::ThreadId>>]> = (0..3).map(|_| Mutex::new(None)).collect();
        let i = Arc::clone(&ids);
        pool.run(move |tid| *lock(&i[tid]) = Some(std::thread::current().id())).expect("run");
        let ids: Vec<_> = ids.iter().map(|m| lock(m).expect("ran")).collect();
        assert!(ids[0] == caller && ids[1] != caller && ids[2] != caller && ids[1] != ids[2]);
    }

    #[test]
    fn one_thread_runs_on_the_caller_only() {
        for threads in [0, 1] {
            let pool = Pool::new(threads, |_| unreachable!("no worker to name")).expect("pool");
            assert_eq!(pool.threads(), 1);
            let runs = counters(1);
            let r = Arc::clone(&runs);
            let caller = std::thread::current().id();
            pool.run(move |tid| {
                assert_eq!(std::thread::current().id(), caller);
                r[tid].fetch_add(1, Ordering::Relaxed);
            })
            .expect("run");
            assert_eq!(counts(&runs), vec![1]);
        }
    }

    #[test]
    fn results_are_visible_and_the_job_dropped_after_run() {
        let pool = Pool::new(3, |tid| format!("pool-vis-{tid}")).expect("pool");
        let out = counters(3 * 1000);
        let (o, keep) = (Arc::clone(&out), Arc::new(()));
        let k = Arc::clone(&keep);
        pool.run(move |tid| {
            let _ = &k;
            // Relaxed stores: only the hand-off orders them before the caller's reads.
            for j in 0..1000 {
                o[tid * 1000 + j].store(tid * 1000 + j + 1, Ordering::Relaxed);
            }
        })
        .expect("run");
        assert!(counts(&out).iter().enumerate().all(|(i, &x)| x == i + 1));
        // Every copy of the job (and what it captured) is dropped by the time `run` returns.
        assert_eq!(Arc::strong_count(&keep), 1);
        assert_eq!(Arc::strong_count(&out), 1);
    }

    #[test]
    fn a_caller_that_waits_past_spin_parks_and_is_woken() {
        let pool = Pool::new(3, |tid| format!("pool-slow-{tid}")).expect("pool");
        let runs = counters(3);
        for _ in 0..3 {
            let r = Arc::clone(&runs);
            let t0 = Instant::now();
            pool.run(move |tid| {
                if tid > 0 {
                    std::thread::sleep(SPIN * 10);
                }
                r[tid].fetch_add(1, Ordering::Relaxed);
            })
            .expect("run");
            let took = t0.elapsed();
            assert!(took >= SPIN * 10, "{took:?}");
            // Woken by the workers, not by the 5 ms park timeout piling up.
            assert!(took < Duration::from_millis(500), "{took:?}");
        }
        assert_eq!(counts(&runs), vec![3; 3]);
    }

    #[test]
    fn a_panicking_job_on_a_worker_loses_it_for_good() {
        let pool = Pool::new(3, |tid| format!("pool-lost-{tid}")).expect("pool");
        let r = pool.run(|tid| {
            if tid == 2 {
                panic!("a bug in a job");
            }
        });
        assert_eq!(r, Err(WorkerLost));
        // Worker 2 is gone: later jobs are refused, and never run on the caller or on it.
        let runs = counters(3);
        let c = Arc::clone(&runs);
        assert_eq!(pool.run(move |tid| _ = c[tid].fetch_add(1, Ordering::Relaxed)), Err(WorkerLost));
        assert_eq!(counts(&runs)[0], 0);
        assert_eq!(counts(&runs)[2], 0);
        // And dropping the pool still returns (joins the live worker and the finished one).
        drop(pool);
    }

    #[test]
    fn a_panic_in_the_callers_share_is_resumed_after_the_workers_finish() {
        let pool = Pool::new(3, |tid| format!("pool-cpanic-{tid}")).expect("pool");
        let runs = counters(3);
        let r = Arc::clone(&runs);
        let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            pool.run(move |tid| {
                if tid == 0 {
                    panic!("a bug on the caller");
                }
                std::thread::sleep(Duration::from_millis(2));
                r[tid].fetch_add(1, Ordering::Relaxed);
            })
        }));
        let payload = caught.expect_err("the caller's panic propagates");
        assert_eq!(payload.downcast_ref::<&str>(), Some(&"a bug on the caller"));
        assert_eq!(counts(&runs), vec![0, 1, 1]);
        // The pool is consistent and usable.
        let r = Arc::clone(&runs);
        pool.run(move |tid| _ = r[tid].fetch_add(1, Ordering::Relaxed)).expect("run after the panic");
        assert_eq!(counts(&runs), vec![1, 2, 2]);
    }

    #[test]
    fn drop_joins_the_workers() {
        struct OnExit(Arc<AtomicUsize>);
        impl Drop for OnExit {
            fn drop(&mut self) {
                self.0.fetch_add(1, Ordering::SeqCst);
            }
        }
        thread_local! {
            static GUARD: std::cell::RefCell<Option<OnExit>> = const { std::cell::RefCell::new(None) };
        }
        let exited = Arc::new(AtomicUsize::new(0));
        let pool = Pool::new(4, |tid| format!("pool-drop-{tid}")).expect("pool");
        let e = Arc::clone(&exited);
        pool.run(move |tid| {
            if tid > 0 {
                GUARD.with(|g| *g.borrow_mut() = Some(OnExit(Arc::clone(&e))));
            }
        })
        .expect("run");
        assert_eq!(exited.load(Ordering::SeqCst), 0);
        drop(pool);
        // A worker's thread-locals are destroyed as it exits, before its join returns.
        assert_eq!(exited.load(Ordering::SeqCst), 3);
    }

    /// The scheduler state (`R`, `S`, ...) of this process's threads named `prefix*`.
    #[cfg(target_os = "linux")]
    fn thread_states(prefix: &str) -> Vec<char> {
        let mut states = Vec::new();
        for task in std::fs::read_dir("/proc/self/task").expect("procfs").flatten() {
            let comm = std::fs::read_to_string(task.path().join("comm")).unwrap_or_default();
            if !comm.starts_with(prefix) {
                continue;
            }
            let stat = std::fs::read_to_string(task.path().join("stat")).unwrap_or_default();
            // The state is the first field after the ')' that closes the thread name.
            if let Some(s) = stat.rsplit_once(')').and_then(|(_, r)| r.trim_start().chars().next()) {
                states.push(s);
            }
        }
        states
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn idle_workers_park() {
        let pool = Pool::new(4, |tid| format!("pool-park-{tid}")).expect("pool");
        pool.run(|_| {}).expect("run");
        // A spinning (or yielding) worker stays runnable (`R`); a parked one sleeps (`S`). Ask
        // for every worker asleep in 5 reads in a row, within a second.
        let t0 = Instant::now();
        let mut asleep = 0;
        while asleep < 5 {
            let s = thread_states("pool-park-");
            assert_eq!(s.len(), 3, "{s:?}");
            asleep = if s.iter().all(|&c| c == 'S') { asleep + 1 } else { 0 };
            assert!(t0.elapsed() < Duration::from_secs(1), "workers still not parked: {s:?}");
            std::thread::sleep(Duration::from_millis(2));
        }
        // And parked workers wake for the next job.
        let runs = counters(4);
        let r = Arc::clone(&runs);
        pool.run(move |tid| _ = r[tid].fetch_add(1, Ordering::Relaxed)).expect("run after parking");
        assert_eq!(counts(&runs), vec![1; 4]);
    }
}
