//! The settle thread: owns the [`tissue::Solver`] and the last settled state, so the UI
//! never waits for a solve.
//!
//! The UI [requests](SettleWorker::request) the latest muscle vector whenever it changes;
//! the thread takes the newest request waiting and drops the older ones (a drag sends one a
//! frame, faster than a solve can follow, and only where the slider is now matters), starts
//! from its last state carried by the jaw and moved on along its last change
//! ([`face::WarmStart`]: a slider's next value is nearly where its last two point, so the
//! settle starts near its end), settles, and sends back every node's position with the time
//! the solve took. A solve that fails from the warm start is tried once more from the drive's
//! rest targets ([`face::Face::start_state`]); if that fails too, the reply says why and the
//! last settled state stays.

use face::{Face, MuscleVector, WarmStart};
use std::sync::mpsc::{self, Receiver, Sender, TryRecvError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tissue::Solver;

/// A settled face.
#[derive(Clone, Debug, PartialEq)]
pub struct Settled {
    /// The request it answers.
    pub request: u64,
    /// The vector settled.
    pub muscles: MuscleVector,
    /// Every node's position, cm (surface vertex v: epidermis v, fascia n + v, skull 2n + v).
    pub positions_cm: Vec<[f32; 3]>,
    /// Wall time of the solve (ms).
    pub solve_ms: f32,
    /// Solver steps taken.
    pub steps: u32,
}

/// What the settle thread sends back.
#[derive(Clone, Debug, PartialEq)]
pub enum Reply {
    /// The face settled.
    Settled(Settled),
    /// The solve failed; the face shown stays as it was.
    Failed {
        /// The request it answers.
        request: u64,
        /// The solver's error.
        message: String,
    },
}

impl Reply {
    /// The request this answers.
    pub fn request(&self) -> u64 {
        match self {
            Reply::Settled(settled) => settled.request,
            Reply::Failed { request, .. } => *request,
        }
    }
}

struct Request {
    id: u64,
    muscles: MuscleVector,
}

/// The handle the UI holds; dropping it stops the thread.
#[derive(Debug)]
pub struct SettleWorker {
    requests: Option<Sender<Request>>,
    replies: Receiver<Reply>,
    last_request: u64,
    thread: Option<JoinHandle<()>>,
}

impl SettleWorker {
    /// Starts the thread for `face` on `backend`; `notify` is called after every reply is
    /// sent (the app passes `egui::Context::request_repaint`).
    pub fn spawn(face: std::sync::Arc<Face>, backend: gpu::Backend, notify: impl Fn() + Send + 'static) -> Self {
        let warm = WarmStart::at_rest(&face);
        Self::spawn_with(face, backend, warm, notify)
    }

    /// [`SettleWorker::spawn`] with the run's first warm start given (the benchmark compares
    /// [`WarmStart::without_prediction`] with the default).
    pub fn spawn_with(
        face: std::sync::Arc<Face>,
        backend: gpu::Backend,
        warm: WarmStart,
        notify: impl Fn() + Send + 'static,
    ) -> Self {
        let (request_tx, request_rx) = mpsc::channel::<Request>();
        let (reply_tx, reply_rx) = mpsc::channel::<Reply>();
        let thread = std::thread::Builder::new()
            .name("settle".into())
            .spawn(move || settle_loop(face, backend, warm, request_rx, reply_tx, notify))
            .expect("the settle thread starts");
        Self { requests: Some(request_tx), replies: reply_rx, last_request: 0, thread: Some(thread) }
    }

    /// Asks for `muscles` to be settled; returns the request's id (increasing from 1).
    /// Returns `None` when the thread has stopped.
    pub fn request(&mut self, muscles: MuscleVector) -> Option<u64> {
        self.last_request += 1;
        let id = self.last_request;
        self.requests.as_ref()?.send(Request { id, muscles }).ok()?;
        Some(id)
    }

    /// The id of the last request sent.
    pub fn last_request(&self) -> u64 {
        self.last_request
    }

    /// Every reply that has come in since the last call, oldest first, without waiting; and
    /// whether the thread has stopped.
    pub fn replies(&self) -> (Vec<Reply>, bool) {
        let mut replies = Vec::new();
        loop {
            match self.replies.try_recv() {
                Ok(reply) => replies.push(reply),
                Err(TryRecvError::Empty) => return (replies, false),
                Err(TryRecvError::Disconnected) => return (replies, true),
            }
        }
    }

    /// Waits up to `timeout` for the next reply (benchmarks and tests; the UI only as long as a
    /// frame can spare, see `EditorApp::show_settled_now`).
    pub fn wait_reply(&self, timeout: Duration) -> Option<Reply> {
        self.replies.recv_timeout(timeout).ok()
    }
}

impl Drop for SettleWorker {
    fn drop(&mut self) {
        self.requests = None;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

fn settle_loop(
    face: std::sync::Arc<Face>,
    backend: gpu::Backend,
    mut warm: WarmStart,
    requests: Receiver<Request>,
    replies: Sender<Reply>,
    notify: impl Fn(),
) {
    let mut solver = Solver::new(face.tissue.clone(), backend);
    while let Ok(mut request) = requests.recv() {
        while let Ok(newer) = requests.try_recv() {
            request = newer;
        }
        let next_drive = face.drive(&request.muscles);
        let started = Instant::now();
        let mut next = warm.start(&face, &request.muscles, &next_drive);
        let result = solver.settle(&mut next, &next_drive).or_else(|_| {
            next = face.start_state(&next_drive);
            solver.settle(&mut next, &next_drive)
        });
        let solve_ms = started.elapsed().as_secs_f32() * 1e3;
        let reply = match result {
            Ok(report) => {
                let positions_cm = next.positions_cm.clone();
                warm.settled(request.muscles.clone(), &next_drive, next);
                Reply::Settled(Settled {
                    request: request.id,
                    muscles: request.muscles,
                    positions_cm,
                    solve_ms,
                    steps: report.steps,
                })
            }
            Err(error) => Reply::Failed { request: request.id, message: error.to_string() },
        };
        if replies.send(reply).is_err() {
            return;
        }
        notify();
    }
}
