//! A long job on its own thread (an estimation, an export), so the UI stays live: it shows
//! how far the job is, and the user can stop it. One job runs at a time.

use muscle_face::pipeline::Progress;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, TryRecvError};

/// How far a job is, shared between its thread and the UI.
#[derive(Debug, Default)]
struct Shared {
    done: AtomicUsize,
    /// `usize::MAX` while unknown.
    total: AtomicUsize,
    stop: AtomicBool,
}

/// The [`Progress`] a job's work reports to.
pub struct JobProgress {
    shared: Arc<Shared>,
    notify: Arc<dyn Fn() + Send + Sync>,
}

impl std::fmt::Debug for JobProgress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("JobProgress").field("shared", &self.shared).finish()
    }
}

impl Progress for JobProgress {
    fn start(&mut self, frames: Option<usize>) {
        self.shared.done.store(0, Ordering::Relaxed);
        self.shared.total.store(frames.unwrap_or(usize::MAX), Ordering::Relaxed);
        (self.notify)();
    }

    fn advance(&mut self, frames: usize) {
        self.shared.done.fetch_add(frames, Ordering::Relaxed);
        (self.notify)();
    }

    fn should_stop(&self) -> bool {
        self.shared.stop.load(Ordering::Relaxed)
    }
}

/// A job running; `T` is what it ends with.
#[derive(Debug)]
pub struct Job<T> {
    /// What it does, e.g. "Estimating the photographs".
    pub label: String,
    shared: Arc<Shared>,
    result: Receiver<T>,
}

impl<T: Send + 'static> Job<T> {
    /// Starts `work` on a thread; `notify` is called whenever it moves on and when it ends
    /// (the app passes `egui::Context::request_repaint`).
    pub fn start(
        label: impl Into<String>,
        notify: Arc<dyn Fn() + Send + Sync>,
        work: impl FnOnce(&mut JobProgress) -> T + Send + 'static,
    ) -> Self {
        let shared = Arc::new(Shared { total: AtomicUsize::new(usize::MAX), ..Shared::default() });
        let (sender, result) = mpsc::channel();
        let mut progress = JobProgress { shared: shared.clone(), notify: notify.clone() };
        std::thread::Builder::new()
            .name("job".into())
            .spawn(move || {
                let outcome = work(&mut progress);
                let _ = sender.send(outcome);
                notify();
            })
            .expect("a job's thread starts");
        Self { label: label.into(), shared, result }
    }

    /// Frames done and the total, when known.
    pub fn progress(&self) -> (usize, Option<usize>) {
        let total = self.shared.total.load(Ordering::Relaxed);
        (self.shared.done.load(Ordering::Relaxed), (total != usize::MAX).then_some(total))
    }

    /// Asks the job to stop; it ends at its next frame with its error.
    pub fn stop(&self) {
        self.shared.stop.store(true, Ordering::Relaxed);
    }

    /// Whether it was asked to stop.
    pub fn is_stopping(&self) -> bool {
        self.shared.stop.load(Ordering::Relaxed)
    }

    /// What it ended with, once it has; `Err(())` if its thread died without an answer.
    pub fn try_finish(&self) -> Option<Result<T, ()>> {
        match self.result.try_recv() {
            Ok(outcome) => Some(Ok(outcome)),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(Err(())),
        }
    }

    /// Waits for the end (tests and benchmarks, never the UI).
    pub fn wait(self) -> Option<T> {
        self.result.recv().ok()
    }
}
