//! Sweeps in the background: a worker thread runs the engine and streams each setup's
//! results back; the UI polls every frame, shows progress and can cancel.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};
use std::sync::{Arc, OnceLock};

use crate::engine::{Backend, BackendChoice, SweepStatus, run_sweep};
use crate::gpu::context::GpuError;
use crate::sweep::schedule::{SetupResult, SweepSchedule};

/// Why a background job failed: its own error (shown with its chain of causes).
pub type JobError = Box<dyn std::error::Error + Send + Sync>;

/// The explorer closed while a job still had results to send.
#[derive(Debug, thiserror::Error)]
#[error("the explorer closed")]
pub struct ExplorerClosed;

/// The background worker ended without saying how.
#[derive(Debug, thiserror::Error)]
#[error("the background worker stopped unexpectedly")]
pub struct WorkerStopped;

/// The backend, opened once on first use by whichever job needs it first.
#[derive(Clone, Default)]
pub struct SharedBackend {
    cell: Arc<OnceLock<Result<Arc<Backend>, Arc<GpuError>>>>,
}

impl SharedBackend {
    /// The backend (GPU if one opens, else the CPU twin), opening it if needed.
    pub fn get(&self) -> Result<Arc<Backend>, Arc<GpuError>> {
        self.cell
            .get_or_init(|| {
                Backend::open(BackendChoice::Auto)
                    .map(|(backend, _warning)| Arc::new(backend))
                    .map_err(Arc::new)
            })
            .clone()
    }

    /// An already opened backend (the headless `render` shares its own with the views).
    pub fn from_backend(backend: Arc<Backend>) -> Self {
        let cell = OnceLock::new();
        let _ = cell.set(Ok(backend));
        Self {
            cell: Arc::new(cell),
        }
    }
}

/// What a job sends back: events while it runs, then how it ended.
pub enum JobEvent<E, T> {
    /// News from the worker (a sweep: one setup done).
    Event(E),
    /// The job ended: its result, or why it failed.
    Finished(Result<T, JobError>),
}

/// What the worker of a [`Job`] works with: the cancel flag, the progress counters and the
/// channel back to the UI.
pub struct JobContext<E, T> {
    cancel: Arc<AtomicBool>,
    done: Arc<AtomicU64>,
    total: Arc<AtomicU64>,
    sender: Sender<JobEvent<E, T>>,
    wake: Arc<dyn Fn() + Send + Sync>,
}

impl<E, T> JobContext<E, T> {
    /// Sends an event to the UI; fails when the UI has gone (the explorer closed).
    pub fn send(&self, event: E) -> Result<(), ExplorerClosed> {
        self.sender
            .send(JobEvent::Event(event))
            .map_err(|_| ExplorerClosed)?;
        (self.wake)();
        Ok(())
    }

    /// Reports `done` of `total` units of work.
    pub fn progress(&self, done: u64, total: u64) {
        self.done.store(done, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
        (self.wake)();
    }

    /// Set when the UI asks the job to stop.
    pub fn cancel_flag(&self) -> &AtomicBool {
        &self.cancel
    }
}

/// A job on a worker thread: it streams events of type `E`, reports progress, can be
/// cancelled, and ends with a `T` or an error. Every background job of the explorer is
/// one (sweeps, comparison panes, detours, exports).
pub struct Job<E, T> {
    cancel: Arc<AtomicBool>,
    done: Arc<AtomicU64>,
    total: Arc<AtomicU64>,
    events: Receiver<JobEvent<E, T>>,
    finished: bool,
}

impl<E: Send + 'static, T: Send + 'static> Job<E, T> {
    /// Starts `work` on a worker thread with `total` units of work to report; `wake` is
    /// called whenever there is news (the UI passes a repaint request).
    pub fn start(
        total: u64,
        wake: impl Fn() + Send + Sync + 'static,
        work: impl FnOnce(&JobContext<E, T>) -> Result<T, JobError> + Send + 'static,
    ) -> Self {
        let (sender, events) = channel();
        let context = JobContext {
            cancel: Arc::new(AtomicBool::new(false)),
            done: Arc::new(AtomicU64::new(0)),
            total: Arc::new(AtomicU64::new(total)),
            sender,
            wake: Arc::new(wake),
        };
        let job = Self {
            cancel: context.cancel.clone(),
            done: context.done.clone(),
            total: context.total.clone(),
            events,
            finished: false,
        };
        std::thread::spawn(move || {
            let outcome = work(&context);
            // The receiver may be gone (explorer closed); nothing is left to tell then.
            let _ = context.sender.send(JobEvent::Finished(outcome));
            (context.wake)();
        });
        job
    }
}

impl<E, T> Job<E, T> {
    /// Asks the worker to stop (a sweep stops after its current chunk).
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Units of work done and in all.
    pub fn progress(&self) -> (u64, u64) {
        (
            self.done.load(Ordering::Relaxed),
            self.total.load(Ordering::Relaxed),
        )
    }

    /// Events that arrived since the last call.
    pub fn poll(&mut self) -> Vec<JobEvent<E, T>> {
        let mut events = Vec::new();
        loop {
            match self.events.try_recv() {
                Ok(event) => {
                    if matches!(event, JobEvent::Finished(_)) {
                        self.finished = true;
                    }
                    events.push(event);
                }
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    if !self.finished {
                        self.finished = true;
                        events.push(JobEvent::Finished(Err(Box::new(WorkerStopped))));
                    }
                    break;
                }
            }
        }
        events
    }

    /// Whether the job has ended (its last event was polled).
    pub fn is_finished(&self) -> bool {
        self.finished
    }
}

/// A running sweep: setups stream in as they finish.
pub type SweepJob = Job<Box<SetupResult>, SweepStatus>;

/// Starts `plan` on a worker thread.
pub fn start_sweep(
    plan: SweepSchedule,
    backend: SharedBackend,
    wake: impl Fn() + Send + Sync + 'static,
) -> SweepJob {
    Job::start(plan.total_solves(), wake, move |job| {
        let backend = backend.get()?;
        Ok(run_sweep(
            &plan,
            &backend,
            job.cancel_flag(),
            &mut |done, total| job.progress(done, total),
            &mut |result| Ok(job.send(Box::new(result))?),
        )?)
    })
}

/// A job that sends nothing until it ends with a `T` (detours, exports).
pub type OneShot<T> = Job<(), T>;

impl<T> OneShot<T> {
    /// The outcome of the job in `slot` once it has ended (the slot is then emptied);
    /// `None` while it runs or when there is none.
    pub fn take_outcome(slot: &mut Option<Self>) -> Option<Result<T, JobError>> {
        let outcome = slot
            .as_mut()?
            .poll()
            .into_iter()
            .find_map(|event| match event {
                JobEvent::Finished(outcome) => Some(outcome),
                JobEvent::Event(()) => None,
            });
        if outcome.is_some() {
            *slot = None;
        }
        outcome
    }
}
