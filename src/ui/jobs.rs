//! Sweeps in the background: a worker thread runs the engine and streams each setup's
//! results back; the UI polls every frame, shows progress and can cancel.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::sync::{Arc, OnceLock};

use crate::engine::{Backend, BackendChoice, SweepStatus, run_sweep};
use crate::sweep::plan::{SetupResult, SweepPlan};

/// The backend, opened once on first use by whichever job needs it first.
#[derive(Clone, Default)]
pub struct SharedBackend {
    cell: Arc<OnceLock<Result<Arc<Backend>, String>>>,
}

impl SharedBackend {
    /// The backend (GPU if one opens, else the CPU twin), opening it if needed.
    pub fn get(&self) -> Result<Arc<Backend>, String> {
        self.cell
            .get_or_init(|| {
                Backend::open(BackendChoice::Auto)
                    .map(|(backend, _warning)| Arc::new(backend))
                    .map_err(|e| e.to_string())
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

/// What a job sends back.
pub enum JobEvent {
    /// One setup is done.
    Setup(Box<SetupResult>),
    /// The job ended: how, or why it failed.
    Finished(Result<SweepStatus, String>),
}

/// A running sweep.
pub struct SweepJob {
    cancel: Arc<AtomicBool>,
    done: Arc<AtomicU64>,
    total: Arc<AtomicU64>,
    events: Receiver<JobEvent>,
    finished: bool,
}

impl SweepJob {
    /// Starts `plan` on a worker thread; `wake` is called whenever there is news (the UI
    /// passes a repaint request).
    pub fn start(
        plan: SweepPlan,
        backend: SharedBackend,
        wake: impl Fn() + Send + 'static,
    ) -> Self {
        let cancel = Arc::new(AtomicBool::new(false));
        let done = Arc::new(AtomicU64::new(0));
        let total = Arc::new(AtomicU64::new(plan.total_solves()));
        let (sender, events) = channel();
        let job = Self {
            cancel: cancel.clone(),
            done: done.clone(),
            total: total.clone(),
            events,
            finished: false,
        };
        std::thread::spawn(move || {
            let outcome = backend.get().and_then(|backend| {
                run_sweep(
                    &plan,
                    &backend,
                    &cancel,
                    &mut |d, t| {
                        done.store(d, Ordering::Relaxed);
                        total.store(t, Ordering::Relaxed);
                        wake();
                    },
                    &mut |result| {
                        sender
                            .send(JobEvent::Setup(Box::new(result)))
                            .map_err(|_| "the explorer closed".to_owned())?;
                        wake();
                        Ok(())
                    },
                )
                .map_err(|e| e.to_string())
            });
            // The receiver may be gone (explorer closed); nothing is left to tell then.
            let _ = sender.send(JobEvent::Finished(outcome));
            wake();
        });
        job
    }

    /// Asks the worker to stop after its current chunk.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Fraction of solves done, in [0, 1].
    pub fn progress(&self) -> (u64, u64) {
        (
            self.done.load(Ordering::Relaxed),
            self.total.load(Ordering::Relaxed),
        )
    }

    /// Events that arrived since the last call.
    pub fn poll(&mut self) -> Vec<JobEvent> {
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
                        events.push(JobEvent::Finished(Err(
                            "the sweep worker stopped unexpectedly".to_owned(),
                        )));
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
