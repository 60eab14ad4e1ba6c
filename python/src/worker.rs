//! A thread that owns one Rust object and runs calls on it: agents and compiled models are built in place on
//! the stack of the thread that runs them (a 10-qubit density model holds megabytes inline), which Python's
//! main thread cannot give, so each such object lives on its own thread with the runner's agent stack.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::mpsc::{channel, sync_channel, Receiver, Sender, TryRecvError};
use std::thread::JoinHandle;

type Job<S> = Box<dyn FnOnce(&mut S) + Send>;

/// The owning thread of an `S`, and the channel its calls go through.
pub struct Worker<S: 'static> {
    jobs: Option<Sender<Job<S>>>,
    thread: Option<JoinHandle<()>>,
}

/// Why a call did not come back with an answer.
pub fn gone(what: &str) -> String {
    format!("internal error: the {what} thread stopped (a bug in decohere: please report it)")
}

impl<S: 'static> Worker<S> {
    /// Builds the object with `make` on a new thread; `make`'s error comes back as the error.
    pub fn spawn<E: Send + 'static>(
        name: &str,
        make: impl FnOnce() -> Result<S, E> + Send + 'static,
    ) -> Result<Self, Result<E, String>> {
        let (jobs, inbox) = channel::<Job<S>>();
        let (built_tx, built_rx) = sync_channel::<Result<(), E>>(1);
        let thread = std::thread::Builder::new()
            .name(format!("decohere-{name}"))
            .stack_size(decohere::agent::AGENT_STACK)
            .spawn(move || {
                let mut object = match make() {
                    Ok(o) => {
                        let _ = built_tx.send(Ok(()));
                        o
                    }
                    Err(e) => {
                        let _ = built_tx.send(Err(e));
                        return;
                    }
                };
                // A panicking call drops its reply channel (the caller sees an error); the object may be
                // half-updated, but the thread keeps serving so the Python object stays usable for inspection.
                while let Some(job) = next(&inbox) {
                    let _ = catch_unwind(AssertUnwindSafe(|| job(&mut object)));
                }
            })
            .map_err(|e| Err(format!("cannot start the {name} thread: {e}")))?;
        match built_rx.recv() {
            Ok(Ok(())) => Ok(Worker { jobs: Some(jobs), thread: Some(thread) }),
            Ok(Err(e)) => Err(Ok(e)),
            Err(_) => Err(Err(gone(name))),
        }
    }

    /// Runs `f` on the object and returns its answer; `None` if the call panicked.
    pub fn call<R: Send + 'static>(&self, f: impl FnOnce(&mut S) -> R + Send + 'static) -> Option<R> {
        let (tx, rx) = sync_channel::<R>(1);
        let job: Job<S> = Box::new(move |s| {
            let _ = tx.send(f(s));
        });
        self.jobs.as_ref()?.send(job).ok()?;
        spin(|| rx.try_recv()).or_else(|| rx.recv().ok())
    }
}

/// How long either side polls before it sleeps. A Python loop calls the agent every few microseconds, and a
/// sleeping thread takes tens of microseconds to wake: polling briefly keeps a step's two hand-offs near the
/// cost of the call itself (measured: training steps per second from Python, see the README).
const SPIN: std::time::Duration = std::time::Duration::from_micros(60);

/// Polls `try_recv` for up to [`SPIN`]; `None` if nothing came.
fn spin<T, E>(mut try_recv: impl FnMut() -> Result<T, E>) -> Option<T> {
    let start = std::time::Instant::now();
    loop {
        for _ in 0..64 {
            if let Ok(v) = try_recv() {
                return Some(v);
            }
            std::hint::spin_loop();
        }
        if start.elapsed() > SPIN {
            return None;
        }
    }
}

/// The worker's next job: polled briefly, then waited for; `None` once the owner is gone.
fn next<S>(inbox: &Receiver<Job<S>>) -> Option<Job<S>> {
    match spin(|| inbox.try_recv().map_err(|e| e == TryRecvError::Disconnected)) {
        Some(job) => Some(job),
        None => inbox.recv().ok(),
    }
}

impl<S: 'static> Drop for Worker<S> {
    fn drop(&mut self) {
        // Closing the channel ends the thread's loop; joining frees its stack before Python goes on.
        self.jobs.take();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
