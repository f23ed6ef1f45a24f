//! Undo and redo of the muscle vector, one step per gesture.
//!
//! A gesture (a slider drag, from press to release) is one step however many frames it
//! changes the vector in: [`History::begin_gesture`] remembers the vector as it was, and
//! [`History::end_gesture`] records it once if the gesture changed anything. An edit outside
//! a gesture (a click on a slider, a preset, a key press, a loaded file) is a step of its own
//! ([`History::record`]).

use face::MuscleVector;

/// Steps kept for undo; older ones are forgotten.
pub const UNDO_LIMIT: usize = 256;

/// The undo and redo stacks.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct History {
    undo: Vec<MuscleVector>,
    redo: Vec<MuscleVector>,
    gesture_start: Option<MuscleVector>,
}

impl History {
    /// Starts a gesture at `current`. A gesture already open stays open from where it began.
    pub fn begin_gesture(&mut self, current: &MuscleVector) {
        if self.gesture_start.is_none() {
            self.gesture_start = Some(current.clone());
        }
    }

    /// Ends the open gesture: one step back to where it began, if it changed `current`.
    pub fn end_gesture(&mut self, current: &MuscleVector) {
        if let Some(start) = self.gesture_start.take()
            && start != *current
        {
            self.push(start);
        }
    }

    /// Whether a gesture is open.
    pub fn in_gesture(&self) -> bool {
        self.gesture_start.is_some()
    }

    /// Records an edit that left `before`: a step of its own, or nothing inside a gesture
    /// (the gesture's start is its step).
    pub fn record(&mut self, before: MuscleVector) {
        if !self.in_gesture() {
            self.push(before);
        }
    }

    /// The vector before the last step, given the `current` one (which becomes redoable), or
    /// `None` when there is nothing to undo. An open gesture is ended first.
    pub fn undo(&mut self, current: &MuscleVector) -> Option<MuscleVector> {
        self.end_gesture(current);
        let previous = self.undo.pop()?;
        self.redo.push(current.clone());
        Some(previous)
    }

    /// The vector the last undo left, given the `current` one, or `None`.
    pub fn redo(&mut self, current: &MuscleVector) -> Option<MuscleVector> {
        self.end_gesture(current);
        let next = self.redo.pop()?;
        self.undo.push(current.clone());
        Some(next)
    }

    /// Steps that can be undone.
    pub fn undo_len(&self) -> usize {
        self.undo.len()
    }

    /// Steps that can be redone.
    pub fn redo_len(&self) -> usize {
        self.redo.len()
    }

    fn push(&mut self, before: MuscleVector) {
        if self.undo.len() == UNDO_LIMIT {
            self.undo.remove(0);
        }
        self.undo.push(before);
        self.redo.clear();
    }
}
