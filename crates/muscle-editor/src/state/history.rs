//! Undo and redo, one step per gesture, of a snapshot of what is edited (the editor's is the
//! muscle vector and, on a timeline, the frame it belongs to).
//!
//! A gesture (a slider drag, from press to release) is one step however many frames it
//! changes the snapshot in: [`History::begin_gesture`] remembers the snapshot as it was, and
//! [`History::end_gesture`] records it once if the gesture changed anything. An edit outside
//! a gesture (a click on a slider, a preset, a key press, a loaded file) is a step of its own
//! ([`History::record`]).

/// Steps kept for undo; older ones are forgotten.
pub const UNDO_LIMIT: usize = 256;

/// The undo and redo stacks.
#[derive(Clone, Debug, PartialEq)]
pub struct History<T> {
    undo: Vec<T>,
    redo: Vec<T>,
    gesture_start: Option<T>,
}

impl<T> Default for History<T> {
    fn default() -> Self {
        Self { undo: Vec::new(), redo: Vec::new(), gesture_start: None }
    }
}

impl<T: Clone + PartialEq> History<T> {
    /// Starts a gesture at `current`. A gesture already open stays open from where it began.
    pub fn begin_gesture(&mut self, current: &T) {
        if self.gesture_start.is_none() {
            self.gesture_start = Some(current.clone());
        }
    }

    /// Ends the open gesture: one step back to where it began, if it changed `current`.
    pub fn end_gesture(&mut self, current: &T) {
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
    pub fn record(&mut self, before: T) {
        if !self.in_gesture() {
            self.push(before);
        }
    }

    /// The snapshot before the last step, given the `current` one (which becomes redoable), or
    /// `None` when there is nothing to undo. An open gesture is ended first.
    pub fn undo(&mut self, current: &T) -> Option<T> {
        self.end_gesture(current);
        let previous = self.undo.pop()?;
        self.redo.push(current.clone());
        Some(previous)
    }

    /// The snapshot the last undo left, given the `current` one, or `None`.
    pub fn redo(&mut self, current: &T) -> Option<T> {
        self.end_gesture(current);
        let next = self.redo.pop()?;
        self.undo.push(current.clone());
        Some(next)
    }

    /// The snapshot undo would return to.
    pub fn next_undo(&self) -> Option<&T> {
        self.undo.last()
    }

    /// The snapshot redo would return to.
    pub fn next_redo(&self) -> Option<&T> {
        self.redo.last()
    }

    /// Steps that can be undone.
    pub fn undo_len(&self) -> usize {
        self.undo.len()
    }

    /// Steps that can be redone.
    pub fn redo_len(&self) -> usize {
        self.redo.len()
    }

    fn push(&mut self, before: T) {
        if self.undo.len() == UNDO_LIMIT {
            self.undo.remove(0);
        }
        self.undo.push(before);
        self.redo.clear();
    }
}
