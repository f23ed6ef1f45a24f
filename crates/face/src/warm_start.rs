//! Where to start the next settle of a run of settles whose muscle vector moves a little at a
//! time (a slider dragged, a timeline played): from the last settled state, carried by the
//! jaw ([`Face::carried_state`]), and moved on along the line through the last two settled
//! states as far as the new vector goes along the line through their vectors.
//!
//! A settle's steps go with the logarithm of how far its start is from its equilibrium, and a
//! slider's next value is nearly where the line through its last two would put it, so the
//! settle starts nearer: over zygomaticus major's steps of 0.02 from 0.04 to 0.24 the first
//! residual is about a third of the carried state's (0.0061 against 0.018 N at the median;
//! 1.1 to 5.5 times smaller). Only the part of the change along the last change is
//! predicted; a change across it (another slider) starts from the carried state as before.
//! Tried and not kept: a quadratic through the last three states when their vectors lie on
//! one line, whose first residuals were no smaller (the states it mixes are settled only to
//! the force tolerance, and it weighs them 3, −3 and 1).

use crate::{Face, MuscleVector};
use glam::Vec3;
use tissue::{Drive, TissueState};

/// The furthest the prediction goes along the last change, in lengths of that change: a jump
/// far along the same line (a preset after a small drag) is not extrapolated further than
/// the response is nearly linear.
pub const MAX_SECANT_SHARE: f32 = 2.0;

/// A settled state with what it was settled under.
#[derive(Clone, Debug, PartialEq)]
struct Settled {
    muscles: MuscleVector,
    drive: Drive,
    state: TissueState,
}

/// The last two settled states of a run of settles; see the module documentation.
#[derive(Clone, Debug, PartialEq)]
pub struct WarmStart {
    last: Settled,
    before: Option<Settled>,
    /// The furthest the prediction goes along the last change; 0 carries the last state only.
    max_secant_share: f32,
}

impl WarmStart {
    /// A run that starts from `face` at rest.
    pub fn at_rest(face: &Face) -> Self {
        let muscles = MuscleVector::neutral(&face.layout);
        let drive = face.drive(&muscles);
        let state = TissueState::at_rest(&face.tissue);
        Self { last: Settled { muscles, drive, state }, before: None, max_secant_share: MAX_SECANT_SHARE }
    }

    /// The same without the prediction: every settle starts from the last settled state
    /// carried by the jaw (for comparison).
    pub fn without_prediction(self) -> Self {
        Self { max_secant_share: 0.0, ..self }
    }

    /// The last settled state.
    pub fn last_state(&self) -> &TissueState {
        &self.last.state
    }

    /// How far along the last change (`last − before`, in its lengths) the change from the
    /// last vector to `to` goes: its projection on the last change, clamped to ±
    /// [`MAX_SECANT_SHARE`]; 0 without a last change or without the prediction.
    pub fn secant_share(&self, to: &MuscleVector) -> f32 {
        let Some(before) = &self.before else { return 0.0 };
        let (mut along, mut old_squared) = (0.0f32, 0.0f32);
        for ((last, before), to) in self.last.muscles.values().zip(before.muscles.values()).zip(to.values()) {
            let old = last - before;
            along += old * (to - last);
            old_squared += old * old;
        }
        if old_squared <= f32::EPSILON {
            return 0.0;
        }
        (along / old_squared).clamp(-self.max_secant_share, self.max_secant_share)
    }

    /// The state to settle `to`, driven by `drive` (`face.drive(to)`), from: the last settled
    /// state carried by the jaw to `drive`'s rest targets, every node moved on by
    /// [`WarmStart::secant_share`] of how far the last change moved it from its rest target.
    pub fn start(&self, face: &Face, to: &MuscleVector, drive: &Drive) -> TissueState {
        let mut start = face.carried_state(&self.last.state, &self.last.drive, drive);
        let share = self.secant_share(to);
        if let (Some(before), true) = (&self.before, share != 0.0) {
            let offset = |settled: &Settled, i: usize| {
                Vec3::from(settled.state.positions_cm[i]) - Vec3::from(settled.drive.rest_target_cm[i])
            };
            for (i, position) in start.positions_cm.iter_mut().enumerate() {
                let moved = offset(&self.last, i) - offset(before, i);
                *position = (Vec3::from(*position) + share * moved).to_array();
            }
        }
        start
    }

    /// Records `state`, settled for `muscles` under `drive`, as the last settled state.
    pub fn settled(&mut self, muscles: MuscleVector, drive: &Drive, state: TissueState) {
        let next = Settled { muscles, drive: drive.clone(), state };
        self.before = Some(std::mem::replace(&mut self.last, next));
    }
}
