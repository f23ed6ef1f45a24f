//! The solver: [`Solver::settle_batch`] brings B independent simulations of one tissue to
//! their quasi-static equilibrium, [`Solver::advance`] integrates their dynamics in time; what
//! drives a simulation ([`Drive`]), its state ([`TissueState`]) and what a solve reports or
//! why it failed.

use crate::cpu;
use crate::cpu::settle::SimulationBuffers;
use crate::gpu::GpuSettle;
use crate::host::{Control, Mode, SettleUniforms, StepReport};
use crate::layered::Tissue;
use rayon::prelude::*;

/// What drives one simulation: per node an applied force, a rest target for the nodal
/// restoration (and, for skull nodes, their prescribed position), and the outward skull
/// normal used by the skull penetration constraint.
#[derive(Clone, Debug, PartialEq)]
pub struct Drive {
    /// Applied force per node (N).
    pub applied_force_n: Vec<[f32; 3]>,
    /// Rest target per node (cm); skull nodes are held exactly here.
    pub rest_target_cm: Vec<[f32; 3]>,
    /// Outward skull normal per node (only fascia nodes use it).
    pub skull_normal: Vec<[f32; 3]>,
}

impl Drive {
    /// No applied force, rest targets at the rest positions.
    pub fn at_rest(tissue: &Tissue) -> Self {
        let n = tissue.surface_count();
        let skull_normal = (0..3).flat_map(|_| tissue.normals.iter().copied()).collect::<Vec<_>>();
        debug_assert_eq!(skull_normal.len(), 3 * n);
        Self {
            applied_force_n: vec![[0.0; 3]; tissue.node_count()],
            rest_target_cm: tissue.rest_positions_cm.clone(),
            skull_normal,
        }
    }

    fn check(&self, tissue: &Tissue, simulation: usize) -> Result<(), SolveError> {
        let n = tissue.node_count();
        for (what, len) in [
            ("applied_force_n", self.applied_force_n.len()),
            ("rest_target_cm", self.rest_target_cm.len()),
            ("skull_normal", self.skull_normal.len()),
        ] {
            if len != n {
                return Err(SolveError::Shape { simulation, what, expected: n, found: len });
            }
        }
        let all = self.applied_force_n.iter().chain(&self.rest_target_cm).chain(&self.skull_normal);
        if all.flatten().any(|c| !c.is_finite()) {
            return Err(SolveError::NonFiniteInput { simulation });
        }
        Ok(())
    }
}

/// Positions and per-step displacements of every node of one simulation.
#[derive(Clone, Debug, PartialEq)]
pub struct TissueState {
    /// Node positions (cm).
    pub positions_cm: Vec<[f32; 3]>,
    /// Displacement in the last step (cm); the velocity times the time step.
    pub steps_cm: Vec<[f32; 3]>,
}

impl TissueState {
    /// Every node at rest, not moving.
    pub fn at_rest(tissue: &Tissue) -> Self {
        Self { positions_cm: tissue.rest_positions_cm.clone(), steps_cm: vec![[0.0; 3]; tissue.node_count()] }
    }

    /// The epidermal (skin surface) positions: the first n nodes.
    pub fn surface_cm<'a>(&'a self, tissue: &Tissue) -> &'a [[f32; 3]] {
        &self.positions_cm[..tissue.surface_count()]
    }

    /// How far apart two states of one tissue are: the largest distance between a node's
    /// positions, relative to the node's distance from the origin in `reference` (at least
    /// 1 cm, so nodes near the origin are measured in cm).
    pub fn max_relative_distance(&self, reference: &TissueState) -> f32 {
        self.positions_cm
            .iter()
            .zip(&reference.positions_cm)
            .map(|(p, q)| {
                let (p, q) = (glam::Vec3::from(*p), glam::Vec3::from(*q));
                p.distance(q) / q.length().max(1.0)
            })
            .fold(0.0, f32::max)
    }
}

/// The outcome of a settle.
#[derive(Clone, Debug, PartialEq)]
pub struct SettleReport {
    /// Steps taken, over every attempt (a retried settle's failed attempts included).
    pub steps: u32,
    /// Largest net force on a free node at the end (N); below the tolerance.
    pub max_residual_n: f32,
    /// Energy at each residual check (N·cm), first to last.
    pub energy_history_n_cm: Vec<f32>,
    /// Largest net force on a free node at each check (N), first to last.
    pub residual_history_n: Vec<f32>,
    /// The relaxation the settle converged with (lower than the parameter's after a retry).
    pub relaxation: f32,
}

impl SolveError {
    /// The simulation of the batch the error is about, if it is about one.
    pub fn simulation(&self) -> Option<usize> {
        match self {
            SolveError::Unstable { simulation, .. }
            | SolveError::NotConverged { simulation, .. }
            | SolveError::Shape { simulation, .. }
            | SolveError::NonFiniteInput { simulation } => Some(*simulation),
            SolveError::BatchMismatch { .. } | SolveError::Gpu(_) => None,
        }
    }

    /// The same error, naming simulation `index` of the caller's batch.
    fn for_simulation(self, index: usize) -> Self {
        match self {
            SolveError::Unstable { steps, reason, .. } => SolveError::Unstable { simulation: index, steps, reason },
            SolveError::NotConverged { steps, residual_n, tolerance_n, .. } => {
                SolveError::NotConverged { simulation: index, steps, residual_n, tolerance_n }
            }
            other => other,
        }
    }
}

/// A solve that failed. Never returned with positions: the state is left as it was given.
#[derive(Debug, thiserror::Error)]
pub enum SolveError {
    /// Non-finite values or growing energy: the integration diverged.
    #[error("simulation {simulation} diverged after {steps} steps: {reason}")]
    Unstable {
        /// Index in the batch.
        simulation: usize,
        /// Steps taken when it was detected.
        steps: u32,
        /// What was seen.
        reason: String,
    },
    /// The residual did not fall below the tolerance within the step limit.
    #[error(
        "simulation {simulation} did not converge in {steps} steps: residual {residual_n:e} N > tolerance {tolerance_n:e} N"
    )]
    NotConverged {
        /// Index in the batch.
        simulation: usize,
        /// Steps taken.
        steps: u32,
        /// Residual reached (N).
        residual_n: f32,
        /// Tolerance (N).
        tolerance_n: f32,
    },
    /// An input of the wrong length.
    #[error("simulation {simulation}: {what} has {found} entries, the tissue has {expected} nodes")]
    Shape {
        /// Index in the batch.
        simulation: usize,
        /// Which input.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        found: usize,
    },
    /// A NaN or infinite input.
    #[error("simulation {simulation}: the drive or the state contains a NaN or infinite value")]
    NonFiniteInput {
        /// Index in the batch.
        simulation: usize,
    },
    /// States and drives of different counts.
    #[error("{states} states but {drives} drives")]
    BatchMismatch {
        /// States given.
        states: usize,
        /// Drives given.
        drives: usize,
    },
    /// The GPU failed.
    #[error("GPU: {0}")]
    Gpu(String),
}

/// A settle is declared unstable when its energy rises above the energy it started with by
/// more than its own magnitude (plus [`ENERGY_SLACK_N_CM`]), or a node moves more than
/// [`MAX_STEP_CM`] in one step. A diverging solve soon passes both bounds; a converging one
/// can raise its energy a little (a momentum step overshoots; the skull constraint pushes
/// fascia out when the jaw moves the skull into it), which is why small rises are allowed.
pub const ENERGY_START_FRACTION: f32 = 1.0;
/// Absolute slack of the energy check (N·cm).
pub const ENERGY_SLACK_N_CM: f32 = 1e-3;
/// No node of a converging solve moves this far in one step (cm).
pub const MAX_STEP_CM: f32 = 1.0;
/// How often a failed settle is retried with half the relaxation.
pub const SETTLE_RETRIES: usize = 3;

/// A settle whose best residual over its last [`STALL_WINDOW_CHECKS`] checks is not 20 %
/// below its best before them has fallen into an oscillation (a spring flipping between its
/// branches, a node chattering on the skull) that the momentum sustains; it is stopped and
/// retried rather than run to `max_steps`. The slowest converging settles seen still gain a
/// factor of about two in that many checks.
pub const STALL_WINDOW_CHECKS: usize = 16;

fn residual_stalls(history: &[f32]) -> Option<String> {
    if history.len() < 2 * STALL_WINDOW_CHECKS {
        return None;
    }
    let (before, recent) = history.split_at(history.len() - STALL_WINDOW_CHECKS);
    let best_before = before.iter().copied().fold(f32::INFINITY, f32::min);
    let best_recent = recent.iter().copied().fold(f32::INFINITY, f32::min);
    (best_recent > 0.8 * best_before).then(|| {
        format!(
            "the residual stalled at {best_recent:e} N (it was {best_before:e} N {STALL_WINDOW_CHECKS} checks before)"
        )
    })
}

/// A settle whose residual, at [`RISE_CHECKS_ABOVE_START`] or more of its last
/// [`RISE_WINDOW_CHECKS`] checks, was above its start's, or at [`RISE_CHECKS_ABOVE_BEST`] or
/// more of them above both [`RISE_FACTOR`] times the best it had reached before them and a
/// [`RISE_FACTOR`]th of its start's, is not converging but swinging: the momentum feeds a node
/// whose Jacobi scale its strain has made optimistic (the prisms' share of the scale is their
/// rest stiffness, which a stretched prism exceeds). It is stopped and retried at once, as a
/// stall is, rather than after the stall window's 32 checks. On a long real sequence (472
/// frames of MediaPipe landmarks) 21 first attempts swung so, between 0.1 and 9 N from their
/// third check on, and are stopped after a few checks where the stall window took 775 to
/// 1,075 steps, with `estimate`'s outputs byte for byte the same. A rise below the start's
/// must last three checks of four: a settle can pass through two (frame 48 of the shipped
/// smile's muscle curves, settled in order from `face::WarmStart`, rises from 2.9e-3 N to
/// 3.8e-2 N for two checks and converges at 225 steps; stopped at the second, it took 575
/// with its retry).
pub const RISE_WINDOW_CHECKS: usize = 4;
/// See [`RISE_WINDOW_CHECKS`].
pub const RISE_CHECKS_ABOVE_START: usize = 2;
/// See [`RISE_WINDOW_CHECKS`].
pub const RISE_CHECKS_ABOVE_BEST: usize = 3;
/// See [`RISE_WINDOW_CHECKS`].
pub const RISE_FACTOR: f32 = 10.0;

fn residual_rises(history: &[f32]) -> Option<String> {
    if history.len() <= RISE_WINDOW_CHECKS {
        return None;
    }
    let (before, recent) = history.split_at(history.len() - RISE_WINDOW_CHECKS);
    let best = before.iter().copied().fold(f32::INFINITY, f32::min);
    let start = history[0];
    let threshold = (RISE_FACTOR * best).max(start / RISE_FACTOR).min(start);
    let above = |limit: f32| recent.iter().filter(|&&r| r > limit).count();
    let (above_start, above_best) = (above(start), above(threshold));
    let largest = recent.iter().copied().fold(0.0, f32::max);
    (above_start >= RISE_CHECKS_ABOVE_START || above_best >= RISE_CHECKS_ABOVE_BEST).then(|| {
        format!(
            "the residual swung from {best:e} N back up to {largest:e} N (at {above_start} of the last {RISE_WINDOW_CHECKS} checks above its start's {start:e} N, at {above_best} above {threshold:e} N, {RISE_FACTOR} times its best or a {RISE_FACTOR}th of its start's)"
        )
    })
}

fn energy_diverges(history: &[f32], latest: f32) -> Option<String> {
    let first = *history.first()?;
    (latest > first + ENERGY_START_FRACTION * first.abs() + ENERGY_SLACK_N_CM)
        .then(|| format!("the energy grew above its starting value {first:e} to {latest:e} N·cm"))
}

/// How one pass of [`Solver::run`] steps: the settle's relaxation, its step limit, and whether
/// a stalled residual ends it early.
#[derive(Clone, Copy, Debug)]
struct Attempt {
    relaxation: f32,
    max_steps: u32,
    stop_on_stall: bool,
}

enum Engine {
    /// The CPU twin, with the springs and elements grouped for its SIMD lanes, and what a
    /// candidate settle method precomputed when settles take one ([`Solver::with_method`]).
    Cpu(cpu::settle::Lanes, Option<Box<CpuMethod>>),
    Gpu(Box<GpuSettle>),
}

/// A CPU settle method other than the kernel's, with what it precomputed.
enum CpuMethod {
    QuasiNewton(cpu::quasi_newton::RestStiffness),
    TangentQuasiNewton,
    JacobiQuasiNewton,
    TwoLevel(cpu::two_level::CoarseSpace),
}

/// Where a quasi-Newton settle takes its first guess of the inverse stiffness from.
#[derive(Clone, Copy)]
enum Guess<'a> {
    /// The tissue's rest stiffness, factored once.
    Rest(&'a cpu::quasi_newton::RestStiffness),
    /// The stiffness at each settle's start, factored per settle.
    Tangent,
    /// The Jacobi steps' per-node scale.
    JacobiScale,
}

/// How the CPU backend settles. The GPU backend always takes the kernel's momentum-Jacobi
/// steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SettleMethod {
    /// The kernel's momentum-Jacobi steps, as its CPU twin.
    Jacobi,
    /// Limited-memory BFGS started from the rest stiffness's exact inverse
    /// (`cpu/quasi_newton.rs`). A candidate kept for its measurements (`bench`): the face's
    /// large rotations leave the rest stiffness far from the tangent one, and most presets
    /// stall or run out of evaluations; a settle that fails is an error, as with the Jacobi
    /// steps, with no retry.
    QuasiNewton,
    /// The kernel's Jacobi steps, a coarse correction from a smoothed-aggregation space of the
    /// rest stiffness after every residual check (`cpu/two_level.rs`). A candidate kept for its
    /// measurements (`bench`): the correction helps where the strain is small and slows the
    /// others, since the rest stiffness misjudges the strained tissue's soft modes too; it
    /// fails on AU18, and on frame 357 of a long real sequence (472 frames of MediaPipe
    /// landmarks: residual 4.6 N after 4,000 steps).
    TwoLevel,
    /// Limited-memory BFGS as [`SettleMethod::QuasiNewton`], started from the exact inverse of
    /// the stiffness at each settle's start (`RestStiffness::tangent` in `cpu/quasi_newton.rs`,
    /// assembled and factored per settle). A candidate kept for its measurements
    /// (`cargo run --release -p muscle-face --example sequence_settles -- MUSCLES.csv`):
    /// warm-started from the last frame of a sequence, it settled 35 of the shipped smile's 72
    /// frames (median 11 evaluations; the Jacobi steps' median over all 72: 77 steps) and 329
    /// of 472 frames of a long real sequence (median 17; the Jacobi steps: 91), but every
    /// settle factors the stiffness of the 2,808 free coordinates by the envelope Cholesky,
    /// and its median frame took 27.7 ms where the Jacobi steps' took 4.0 ms (the smile; the
    /// long sequence 28.3 against 4.6, one run), and on strained frames its steps stop
    /// lowering the energy or run out of evaluations. From rest it is
    /// [`SettleMethod::QuasiNewton`].
    TangentQuasiNewton,
    /// Limited-memory BFGS as [`SettleMethod::QuasiNewton`], its first guess of the inverse
    /// stiffness the Jacobi steps' per-node scale at the last point (`FirstGuess::JacobiScale`
    /// in `cpu/quasi_newton.rs`): nothing factored, a force evaluation costs about two Jacobi
    /// steps. A candidate kept for its measurements (`sequence_settles`, as above): it settled
    /// 52 of the shipped smile's 72 frames (median 69 evaluations against the Jacobi steps'
    /// 77 steps, 7.3 ms against 4.0 ms) and 445 of the long sequence's 472 (median 74, 7.5 ms
    /// against 4.6 ms); with 4 curvature pairs instead of 8 it settled 71 of the smile's, median
    /// 98; with 16 or 32, 49 and 51 (measured when the Jacobi steps ended at a check). The
    /// per-node scale leaves it the Jacobi steps' conditioning, which the curvature pairs of a
    /// few steps do not mend.
    JacobiQuasiNewton,
}

/// Settles or advances batches of simulations of one tissue on one backend.
pub struct Solver {
    tissue: std::sync::Arc<Tissue>,
    engine: Engine,
}

impl std::fmt::Debug for Solver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Solver").field("backend", &self.backend_name()).finish()
    }
}

impl Solver {
    /// A solver for `tissue` on `backend`.
    pub fn new(tissue: std::sync::Arc<Tissue>, backend: ::gpu::Backend) -> Self {
        let engine = match backend {
            ::gpu::Backend::Cpu => Engine::Cpu(cpu::settle::Lanes::new(&tissue), None),
            ::gpu::Backend::Gpu(context) => Engine::Gpu(Box::new(GpuSettle::new(context, &tissue))),
        };
        Self { tissue, engine }
    }

    /// The same solver settling by `method` on the CPU backend (no change on the GPU). The
    /// candidates factor what they need of the tissue's rest stiffness here, once; they settle
    /// without the Jacobi steps' retries.
    pub fn with_method(mut self, method: SettleMethod) -> Result<Self, crate::envelope::NotPositiveDefinite> {
        if let Engine::Cpu(_, rest) = &mut self.engine {
            *rest = match method {
                SettleMethod::Jacobi => None,
                SettleMethod::QuasiNewton => {
                    Some(Box::new(CpuMethod::QuasiNewton(cpu::quasi_newton::RestStiffness::new(&self.tissue)?)))
                }
                SettleMethod::TwoLevel => {
                    Some(Box::new(CpuMethod::TwoLevel(cpu::two_level::CoarseSpace::new(&self.tissue)?)))
                }
                SettleMethod::TangentQuasiNewton => Some(Box::new(CpuMethod::TangentQuasiNewton)),
                SettleMethod::JacobiQuasiNewton => Some(Box::new(CpuMethod::JacobiQuasiNewton)),
            };
        }
        Ok(self)
    }

    /// The settle method in use.
    pub fn method(&self) -> SettleMethod {
        match &self.engine {
            Engine::Cpu(_, Some(method)) => match **method {
                CpuMethod::QuasiNewton(_) => SettleMethod::QuasiNewton,
                CpuMethod::TwoLevel(_) => SettleMethod::TwoLevel,
                CpuMethod::TangentQuasiNewton => SettleMethod::TangentQuasiNewton,
                CpuMethod::JacobiQuasiNewton => SettleMethod::JacobiQuasiNewton,
            },
            _ => SettleMethod::Jacobi,
        }
    }

    /// The tissue it solves.
    pub fn tissue(&self) -> &std::sync::Arc<Tissue> {
        &self.tissue
    }

    /// "cpu" or the GPU adapter.
    pub fn backend_name(&self) -> String {
        match &self.engine {
            Engine::Cpu(..) => "cpu".into(),
            Engine::Gpu(g) => format!("gpu: {}", g.context().describe()),
        }
    }

    /// Settles one simulation; see [`Solver::settle_batch`].
    pub fn settle(&mut self, state: &mut TissueState, drive: &Drive) -> Result<SettleReport, SolveError> {
        let mut reports = self.settle_batch(std::slice::from_mut(state), std::slice::from_ref(drive))?;
        Ok(reports.remove(0))
    }

    /// Brings every simulation to the quasi-static equilibrium of its drive, warm-started from
    /// the given states. Convergence: the largest net force on any free node is below
    /// `params.force_tolerance_n`. The steps watch it at every step: a dispatch ends after the
    /// step that started from a state within it, and its report then measures the state that
    /// step reached (within it as well, nearly always; if not, the steps go on). The energy,
    /// swing and stall rules read those reports, one every `params.check_interval_steps`
    /// steps. Each simulation stops at its own step, so a batch gives the same result as
    /// single runs.
    ///
    /// A simulation that diverges, swings (see [`RISE_WINDOW_CHECKS`]), stalls (see
    /// [`STALL_WINDOW_CHECKS`]) or does not converge is retried from its given state with half
    /// the relaxation and twice the step limit, up to [`SETTLE_RETRIES`] times (large strains
    /// make the Jacobi scale optimistic); its report's steps count every attempt. If it still
    /// fails, the error names it and every state is left untouched.
    pub fn settle_batch(
        &mut self,
        states: &mut [TissueState],
        drives: &[Drive],
    ) -> Result<Vec<SettleReport>, SolveError> {
        let Engine::Cpu(lanes, Some(method)) = &self.engine else { return self.settle_jacobi(states, drives) };
        let mut work = states.to_vec();
        let outcomes = match &**method {
            CpuMethod::QuasiNewton(rest) => self.settle_quasi_newton(lanes, Guess::Rest(rest), &mut work, drives)?,
            CpuMethod::TangentQuasiNewton => self.settle_quasi_newton(lanes, Guess::Tangent, &mut work, drives)?,
            CpuMethod::JacobiQuasiNewton => self.settle_quasi_newton(lanes, Guess::JacobiScale, &mut work, drives)?,
            CpuMethod::TwoLevel(coarse) => self.settle_two_level(lanes, coarse, &mut work, drives)?,
        };
        let reports = outcomes.into_iter().collect::<Result<Vec<_>, _>>()?;
        states.clone_from_slice(&work);
        Ok(reports)
    }

    /// [`Solver::settle_batch`] by the kernel's momentum-Jacobi steps.
    fn settle_jacobi(&mut self, states: &mut [TissueState], drives: &[Drive]) -> Result<Vec<SettleReport>, SolveError> {
        let mut work = states.to_vec();
        let params = &self.tissue.params;
        // Only the first attempt stops early on a stall: it is the one that oscillates, and the
        // slower retries must be given their whole step limit.
        let mut attempt = Attempt { relaxation: params.relaxation, max_steps: params.max_steps, stop_on_stall: true };
        let mut outcomes = self.run(&mut work, drives, Mode::Settle, None, attempt)?;
        // Per simulation, the steps its failed attempts took.
        let mut spent = vec![0u32; states.len()];
        for _ in 0..SETTLE_RETRIES {
            let failed: Vec<usize> = (0..outcomes.len()).filter(|&b| outcomes[b].is_err()).collect();
            if failed.is_empty() {
                break;
            }
            for &b in &failed {
                if let Err(SolveError::Unstable { steps, .. } | SolveError::NotConverged { steps, .. }) = &outcomes[b] {
                    spent[b] += steps;
                }
            }
            // Half the step needs about twice the steps.
            attempt = Attempt {
                relaxation: 0.5 * attempt.relaxation,
                max_steps: attempt.max_steps.saturating_mul(2),
                stop_on_stall: false,
            };
            let mut retry_states: Vec<TissueState> = failed.iter().map(|&b| states[b].clone()).collect();
            let retry_drives: Vec<Drive> = failed.iter().map(|&b| drives[b].clone()).collect();
            let retried = self.run(&mut retry_states, &retry_drives, Mode::Settle, None, attempt)?;
            for ((&b, outcome), state) in failed.iter().zip(retried).zip(retry_states) {
                if outcome.is_ok() {
                    work[b] = state;
                }
                outcomes[b] = outcome.map_err(|e| e.for_simulation(b));
            }
        }
        let mut reports = outcomes.into_iter().collect::<Result<Vec<_>, _>>()?;
        for (report, spent) in reports.iter_mut().zip(spent) {
            report.steps += spent;
        }
        states.clone_from_slice(&work);
        Ok(reports)
    }

    /// Integrates the dynamics for `steps` time steps of `params.time_step_s` each.
    pub fn advance(
        &mut self,
        states: &mut [TissueState],
        drives: &[Drive],
        steps: u32,
    ) -> Result<Vec<SettleReport>, SolveError> {
        let mut work = states.to_vec();
        let attempt = Attempt { relaxation: self.tissue.params.relaxation, max_steps: steps, stop_on_stall: false };
        let outcomes = self.run(&mut work, drives, Mode::Dynamics, Some(steps), attempt)?;
        let reports = outcomes.into_iter().collect::<Result<Vec<_>, _>>()?;
        states.clone_from_slice(&work);
        Ok(reports)
    }

    /// The kernel's uniforms for a batch.
    fn uniforms(&self, batch_size: usize, mode: Mode, relaxation: f32) -> SettleUniforms {
        let tissue = &self.tissue;
        let params = &tissue.params;
        SettleUniforms {
            node_count: tissue.node_count() as u32,
            batch_size: batch_size as u32,
            spring_links_offset: tissue.spring_links_offset,
            element_links_offset: tissue.element_links_offset,
            mode: mode as u32,
            time_step_s: params.time_step_s,
            damping_n_s_per_cm: params.damping_n_s_per_cm,
            relaxation,
            momentum: params.momentum,
            skull_gap_cm: params.skull_gap_cm,
            surface_count: tissue.surface_count() as u32,
            element_count: tissue.elements.len() as u32,
            spring_count: tissue.springs.len() as u32,
            force_tolerance_n: match mode {
                Mode::Settle => params.force_tolerance_n,
                Mode::Dynamics => 0.0,
            },
            _pad: [0; 2],
        }
    }

    /// Settles each simulation of a batch on the calling threads by `settle`, given its index,
    /// the batch's uniforms (at `relaxation`) and its buffers, which returns its report and the
    /// displacement half it ended in: per simulation that report or why it failed, a settled
    /// simulation's state written into `states`. The candidate methods' one driver.
    fn settle_each(
        &self,
        states: &mut [TissueState],
        drives: &[Drive],
        relaxation: f32,
        settle: impl Fn(usize, &SettleUniforms, &mut SimulationBuffers) -> Result<(SettleReport, usize), SolveError> + Sync,
    ) -> Result<Vec<Result<SettleReport, SolveError>>, SolveError> {
        let tissue = &*self.tissue;
        check_batch(tissue, states, drives)?;
        let uniforms = self.uniforms(states.len(), Mode::Settle, relaxation);
        Ok(states
            .par_iter_mut()
            .zip(drives.par_iter())
            .enumerate()
            .map(|(b, (state, drive))| {
                let mut buffers = initial_buffers(tissue, state, drive);
                let (report, half) = settle(b, &uniforms, &mut buffers)?;
                store_state(tissue, state, &buffers.displacements_cm[half], &buffers.steps_cm);
                Ok(report)
            })
            .collect())
    }

    /// Settles by the quasi-Newton method, from `rest` or, when `None`, from each start's own
    /// tangent stiffness: per simulation its report or why it failed, the settled states in
    /// `states`.
    fn settle_quasi_newton(
        &self,
        lanes: &cpu::settle::Lanes,
        guess: Guess,
        states: &mut [TissueState],
        drives: &[Drive],
    ) -> Result<Vec<Result<SettleReport, SolveError>>, SolveError> {
        let tissue = &*self.tissue;
        let params = &tissue.params;
        self.settle_each(states, drives, params.relaxation, |b, uniforms, buffers| {
            let SimulationBuffers { displacements_cm: [displacements, _], steps_cm, loads, sums } = buffers;
            let tangent;
            let first_guess = match guess {
                Guess::Rest(rest) => cpu::quasi_newton::FirstGuess::Factored(rest),
                Guess::Tangent => {
                    tangent = cpu::quasi_newton::RestStiffness::tangent(tissue, uniforms, loads, displacements)
                        .map_err(|e| SolveError::Unstable {
                            simulation: b,
                            steps: 0,
                            reason: format!("the start's stiffness: {e}"),
                        })?;
                    cpu::quasi_newton::FirstGuess::Factored(&tangent)
                }
                Guess::JacobiScale => cpu::quasi_newton::FirstGuess::JacobiScale,
            };
            let outcome = cpu::quasi_newton::settle(
                tissue,
                lanes,
                first_guess,
                uniforms,
                loads,
                displacements,
                sums,
                params.force_tolerance_n,
                cpu::quasi_newton::MAX_EVALUATIONS,
            );
            let steps = outcome.evaluations;
            let max_residual_n = *outcome.residual_history_n.last().expect("the start is recorded");
            match outcome.failure {
                Some(cpu::quasi_newton::Failure::Unstable(reason)) => {
                    return Err(SolveError::Unstable { simulation: b, steps, reason });
                }
                Some(cpu::quasi_newton::Failure::OutOfEvaluations) => {
                    return Err(SolveError::NotConverged {
                        simulation: b,
                        steps,
                        residual_n: max_residual_n,
                        tolerance_n: params.force_tolerance_n,
                    });
                }
                None => {}
            }
            // A quasi-Newton settle carries no momentum.
            steps_cm.iter_mut().for_each(|u| *u = [0.0; 4]);
            let report = SettleReport {
                steps,
                max_residual_n,
                energy_history_n_cm: outcome.energy_history_n_cm,
                residual_history_n: outcome.residual_history_n,
                relaxation: params.relaxation,
            };
            Ok((report, 0))
        })
    }

    /// Settles by the two-level method: per simulation its report or why it failed, the settled
    /// states in `states`.
    fn settle_two_level(
        &self,
        lanes: &cpu::settle::Lanes,
        coarse: &cpu::two_level::CoarseSpace,
        states: &mut [TissueState],
        drives: &[Drive],
    ) -> Result<Vec<Result<SettleReport, SolveError>>, SolveError> {
        let tissue = &*self.tissue;
        let params = &tissue.params;
        // The best of the smoothers measured (momentum 0.5 or 0.85, relaxation 1 or 1.4, 5, 10
        // or 25 steps, the momentum kept or dropped after a correction): the Jacobi settle's own.
        let relaxation = params.relaxation;
        let smoothing = params.check_interval_steps;
        self.settle_each(states, drives, relaxation, |b, uniforms, buffers| {
            let mut control = Control::default();
            let (mut steps, mut residuals, mut energies) = (0u32, Vec::new(), Vec::new());
            let mut forces = Vec::new();
            loop {
                let report = cpu::settle::settle(tissue, lanes, uniforms, buffers, &mut control);
                steps += report.steps_taken;
                if report.non_finite != 0 {
                    return Err(SolveError::Unstable {
                        simulation: b,
                        steps,
                        reason: "a position or force became NaN or infinite".into(),
                    });
                }
                residuals.push(report.max_residual_n);
                energies.push(report.energy_n_cm);
                if report.max_residual_n <= params.force_tolerance_n {
                    break;
                }
                if steps >= params.max_steps {
                    return Err(SolveError::NotConverged {
                        simulation: b,
                        steps,
                        residual_n: report.max_residual_n,
                        tolerance_n: params.force_tolerance_n,
                    });
                }
                let half = control.parity as usize;
                let SimulationBuffers { displacements_cm, loads, sums, .. } = &mut *buffers;
                steps += cpu::two_level::correct(
                    tissue,
                    lanes,
                    coarse,
                    uniforms,
                    loads,
                    &mut displacements_cm[half],
                    sums,
                    &mut forces,
                );
                sums.reported_half = None;
                control.iterations = smoothing;
            }
            let report = SettleReport {
                steps,
                max_residual_n: *residuals.last().expect("the start is recorded"),
                energy_history_n_cm: energies,
                residual_history_n: residuals,
                relaxation,
            };
            Ok((report, control.parity as usize))
        })
    }

    /// Runs a batch; per simulation its report or why it failed. Failed simulations' states
    /// are left as given; errors about the inputs or the device fail the whole batch.
    fn run(
        &mut self,
        states: &mut [TissueState],
        drives: &[Drive],
        mode: Mode,
        fixed_steps: Option<u32>,
        attempt: Attempt,
    ) -> Result<Vec<Result<SettleReport, SolveError>>, SolveError> {
        let Attempt { relaxation, max_steps, stop_on_stall } = attempt;
        let tissue = self.tissue.clone();
        let params = &tissue.params;
        check_batch(&tissue, states, drives)?;
        let batch_size = states.len();
        if batch_size == 0 {
            return Ok(Vec::new());
        }
        let node_count = tissue.node_count();
        let uniforms = self.uniforms(batch_size, mode, relaxation);
        let mut buffers: Vec<SimulationBuffers> =
            states.iter().zip(drives).map(|(state, drive)| initial_buffers(&tissue, state, drive)).collect();
        if let Engine::Gpu(gpu) = &mut self.engine {
            let mut loads = Vec::with_capacity(3 * batch_size * node_count);
            let mut packed = Vec::with_capacity(3 * batch_size * node_count);
            for b in &buffers {
                loads.extend_from_slice(&b.loads);
            }
            for half in 0..2 {
                for b in &buffers {
                    packed.extend_from_slice(&b.displacements_cm[half]);
                }
            }
            for b in &buffers {
                packed.extend_from_slice(&b.steps_cm);
            }
            gpu.upload(&uniforms, &loads, &packed);
        }

        let interval = fixed_steps.map_or(params.check_interval_steps, |s| s.min(params.check_interval_steps));
        let limit = fixed_steps.unwrap_or(max_steps);
        let mut controls = vec![Control::default(); batch_size];
        let mut steps = vec![0u32; batch_size];
        let mut done = vec![false; batch_size];
        let mut histories: Vec<Vec<f32>> = vec![Vec::new(); batch_size];
        let mut residuals: Vec<Vec<f32>> = vec![Vec::new(); batch_size];
        let mut failures: Vec<Option<SolveError>> = (0..batch_size).map(|_| None).collect();
        let mut first = true;
        while first || done.iter().any(|d| !d) {
            for b in 0..batch_size {
                controls[b].iterations = if done[b] || first { 0 } else { interval.min(limit - steps[b]) };
            }
            let reports = match &mut self.engine {
                // A finished simulation's report is not read: the twin skips it (the kernel's
                // workgroup reports it anyway, within the same dispatch).
                Engine::Cpu(lanes, _) => buffers
                    .par_iter_mut()
                    .zip(controls.par_iter_mut())
                    .zip(done.par_iter())
                    .map(|((buffer, control), &done)| match done {
                        true => StepReport::default(),
                        false => cpu::settle::settle(&tissue, lanes, &uniforms, buffer, control),
                    })
                    .collect::<Vec<_>>(),
                Engine::Gpu(gpu) => {
                    let reports = gpu.run_chunk(&controls).map_err(SolveError::Gpu)?;
                    for (control, report) in controls.iter_mut().zip(&reports) {
                        control.parity = (control.parity + report.steps_taken) % 2;
                        control.iterations = 0;
                    }
                    reports
                }
            };
            for b in 0..batch_size {
                if done[b] {
                    continue;
                }
                let report = reports[b];
                steps[b] += report.steps_taken;
                let diverged = if report.non_finite != 0 {
                    Some("a position or force became NaN or infinite".to_string())
                } else if report.max_step_cm > MAX_STEP_CM {
                    Some(format!("a node moved {:.2} cm in one step", report.max_step_cm))
                } else if mode == Mode::Settle {
                    energy_diverges(&histories[b], report.energy_n_cm)
                } else {
                    None
                };
                if let Some(reason) = diverged {
                    failures[b] = Some(SolveError::Unstable { simulation: b, steps: steps[b], reason });
                    done[b] = true;
                    continue;
                }
                histories[b].push(report.energy_n_cm);
                residuals[b].push(report.max_residual_n);
                if stop_on_stall
                    && report.max_residual_n > params.force_tolerance_n
                    && let Some(reason) = residual_rises(&residuals[b]).or_else(|| residual_stalls(&residuals[b]))
                {
                    failures[b] = Some(SolveError::Unstable { simulation: b, steps: steps[b], reason });
                    done[b] = true;
                    continue;
                }
                let finished = match fixed_steps {
                    Some(_) => steps[b] >= limit,
                    None => report.max_residual_n <= params.force_tolerance_n,
                };
                if finished {
                    done[b] = true;
                } else if steps[b] >= limit {
                    failures[b] = Some(SolveError::NotConverged {
                        simulation: b,
                        steps: steps[b],
                        residual_n: report.max_residual_n,
                        tolerance_n: params.force_tolerance_n,
                    });
                    done[b] = true;
                }
            }
            first = false;
        }

        if let Engine::Gpu(gpu) = &mut self.engine {
            let packed = gpu.download(batch_size, node_count).map_err(SolveError::Gpu)?;
            let plane = batch_size * node_count;
            for (b, buffer) in buffers.iter_mut().enumerate() {
                let half = controls[b].parity as usize;
                let start = half * plane + b * node_count;
                buffer.displacements_cm[half].copy_from_slice(&packed[start..start + node_count]);
                let start = 2 * plane + b * node_count;
                buffer.steps_cm.copy_from_slice(&packed[start..start + node_count]);
            }
        }
        for (b, (state, buffer)) in states.iter_mut().zip(&buffers).enumerate() {
            if failures[b].is_some() {
                continue;
            }
            let half = controls[b].parity as usize;
            store_state(&tissue, state, &buffer.displacements_cm[half], &buffer.steps_cm);
        }
        Ok(histories
            .into_iter()
            .zip(steps)
            .zip(residuals)
            .zip(failures)
            .map(|(((energy_history_n_cm, steps), residual_history_n), failure)| match failure {
                Some(error) => Err(error),
                None => Ok(SettleReport {
                    steps,
                    max_residual_n: residual_history_n.last().copied().unwrap_or(0.0),
                    energy_history_n_cm,
                    residual_history_n,
                    relaxation,
                }),
            })
            .collect())
    }
}

/// Refuses a batch whose states or drives do not fit the tissue or hold non-finite values.
fn check_batch(tissue: &Tissue, states: &[TissueState], drives: &[Drive]) -> Result<(), SolveError> {
    if states.len() != drives.len() {
        return Err(SolveError::BatchMismatch { states: states.len(), drives: drives.len() });
    }
    let node_count = tissue.node_count();
    for (simulation, (state, drive)) in states.iter().zip(drives).enumerate() {
        drive.check(tissue, simulation)?;
        for (what, len) in [("positions_cm", state.positions_cm.len()), ("steps_cm", state.steps_cm.len())] {
            if len != node_count {
                return Err(SolveError::Shape { simulation, what, expected: node_count, found: len });
            }
        }
        if state.positions_cm.iter().chain(&state.steps_cm).flatten().any(|c| !c.is_finite()) {
            return Err(SolveError::NonFiniteInput { simulation });
        }
    }
    Ok(())
}

/// Writes a simulation's positions (the rest positions plus `displacements`) and its steps into
/// `state`.
fn store_state(tissue: &Tissue, state: &mut TissueState, displacements: &[[f32; 4]], steps: &[[f32; 4]]) {
    state.positions_cm = displacements
        .iter()
        .zip(&tissue.rest_positions_cm)
        .map(|(d, r)| [r[0] + d[0], r[1] + d[1], r[2] + d[2]])
        .collect();
    state.steps_cm = steps.iter().map(|p| [p[0], p[1], p[2]]).collect();
}

fn initial_buffers(tissue: &Tissue, state: &TissueState, drive: &Drive) -> SimulationBuffers {
    let n = tissue.surface_count();
    let rest = &tissue.rest_positions_cm;
    let offset = |p: [f32; 3], i: usize| [p[0] - rest[i][0], p[1] - rest[i][1], p[2] - rest[i][2], 0.0];
    let mut displacements: Vec<[f32; 4]> = state.positions_cm.iter().enumerate().map(|(i, &p)| offset(p, i)).collect();
    // Skull nodes are where the drive puts them.
    for (i, displacement) in displacements.iter_mut().enumerate().skip(2 * n) {
        *displacement = offset(drive.rest_target_cm[i], i);
    }
    let mut loads = Vec::with_capacity(3 * tissue.node_count());
    for i in 0..tissue.node_count() {
        let [fx, fy, fz] = drive.applied_force_n[i];
        let [nx, ny, nz] = drive.skull_normal[i];
        loads.extend([[fx, fy, fz, 0.0], offset(drive.rest_target_cm[i], i), [nx, ny, nz, 0.0]]);
    }
    SimulationBuffers {
        displacements_cm: [displacements.clone(), displacements],
        steps_cm: state.steps_cm.iter().map(|p| [p[0], p[1], p[2], 0.0]).collect(),
        loads,
        sums: cpu::settle::NodeSums::new(tissue.node_count()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_converging_residual_never_rises_above_its_start() {
        // AU17 settled from rest, every 25 steps (README).
        let history = [9.1e-1, 5.8e-2, 5.7e-3, 2.1e-3, 1.3e-3, 6.6e-4, 3.4e-4, 1.7e-4, 8.8e-5];
        for n in 1..=history.len() {
            assert_eq!(residual_rises(&history[..n]), None, "after {n} checks");
        }
    }

    #[test]
    fn a_residual_swinging_far_above_its_best_is_caught_at_the_third_check_there() {
        // Frame 360 of a long real sequence, its muscle vector settled from rest: the first
        // attempt's checks (crates/face/tests/swinging_settle.rs).
        let history = [6.13, 6.62, 1.46, 3.12, 0.19, 1.42, 2.82, 2.67, 1.87, 2.66];
        // Eight checks: the best before the last four is 1.46 N, and none of them is above the
        // start's 6.13 N; at nine, two of the last four are above ten times the best, 0.19 N.
        assert_eq!(residual_rises(&history[..8]), None, "none above the start's residual yet");
        assert_eq!(residual_rises(&history[..9]), None, "two checks above ten times the best");
        let reason = residual_rises(&history).expect("three of the last four above ten times the best");
        assert!(reason.contains("at 3 above") && reason.contains("1.9e-1"), "{reason}");
        // One excursion in four is not a swing.
        assert_eq!(residual_rises(&[5e-1, 2e-1, 2e-2, 3e-1, 1e-2, 5e-3]), None);
    }

    #[test]
    fn a_residual_that_rises_for_two_checks_below_its_start_is_left_to_converge() {
        // Frame 48 of the shipped smile's muscle curves, settled in order from the last frame:
        // it rises thirteenfold for two checks and converges at its ninth.
        let history = [2.9e-1, 2.7e-2, 5.6e-3, 2.9e-3, 7.0e-3, 3.2e-2, 3.8e-2, 3.7e-3, 2.8e-4, 3.6e-5];
        for n in 1..=history.len() {
            assert_eq!(residual_rises(&history[..n]), None, "after {n} checks");
        }
        // Above its start at two checks of four, it is swinging.
        let reason =
            residual_rises(&[2.9e-1, 2.7e-2, 5.6e-3, 2.9e-3, 7.0e-3, 3.2e-1, 3.8e-1]).expect("above the start");
        assert!(reason.contains("at 2 of the last 4 checks above its start"), "{reason}");
    }
}
