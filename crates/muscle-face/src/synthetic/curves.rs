//! Keyframed curves over frame indices and the ramps of muscle vectors built from them.

use super::SynthError;
use face::MuscleVector;

/// Values that can be keyframed: linear interpolation between two of them.
pub trait Interpolate: Clone {
    /// `self` at `t = 0`, `other` at `t = 1`, linear in between.
    fn lerp(&self, other: &Self, t: f32) -> Self;
}

impl Interpolate for MuscleVector {
    fn lerp(&self, other: &Self, t: f32) -> Self {
        let contractions = self.contractions.iter().zip(&other.contractions).map(|(a, b)| a + (b - a) * t).collect();
        Self { contractions, jaw: self.jaw + (other.jaw - self.jaw) * t }
    }
}

/// A value at a frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Keyframe<T> {
    /// Frame index, from 0.
    pub frame: usize,
    /// The value there.
    pub value: T,
}

/// A keyframed curve over frame indices: linear between keyframes, held constant before the
/// first and after the last.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve<T> {
    pub(super) keyframes: Vec<Keyframe<T>>,
}

impl<T: Interpolate> Curve<T> {
    /// The same value at every frame.
    pub fn constant(value: T) -> Self {
        Self { keyframes: vec![Keyframe { frame: 0, value }] }
    }

    /// A curve through `keyframes`, which must be non-empty with strictly increasing frames.
    pub fn new(keyframes: Vec<Keyframe<T>>) -> Result<Self, SynthError> {
        if keyframes.is_empty() {
            return Err(SynthError::Spec("a curve needs at least one keyframe".into()));
        }
        if let Some(pair) = keyframes.windows(2).find(|w| w[1].frame <= w[0].frame) {
            return Err(SynthError::Spec(format!(
                "keyframes must have increasing frames, found {} after {}",
                pair[1].frame, pair[0].frame
            )));
        }
        Ok(Self { keyframes })
    }

    /// The keyframes, in frame order.
    pub fn keyframes(&self) -> &[Keyframe<T>] {
        &self.keyframes
    }

    /// The value at `frame`.
    pub fn at(&self, frame: usize) -> T {
        let after = self.keyframes.partition_point(|k| k.frame <= frame);
        if after == 0 {
            return self.keyframes[0].value.clone();
        }
        let before = &self.keyframes[after - 1];
        match self.keyframes.get(after) {
            None => before.value.clone(),
            Some(next) => {
                let t = (frame - before.frame) as f32 / (next.frame - before.frame) as f32;
                before.value.lerp(&next.value, t)
            }
        }
    }
}

/// Neutral at frame `start`, rising linearly to `peak` over `rise_frames`, held for
/// `hold_frames`, back to neutral over `fall_frames`. Each of the three spans is at least one
/// frame long.
pub fn ramp_keyframes(
    neutral: &MuscleVector,
    peak: &MuscleVector,
    start: usize,
    rise_frames: usize,
    hold_frames: usize,
    fall_frames: usize,
) -> Vec<Keyframe<MuscleVector>> {
    let top = start + rise_frames.max(1);
    let end_of_hold = top + hold_frames;
    let mut keys =
        vec![Keyframe { frame: start, value: neutral.clone() }, Keyframe { frame: top, value: peak.clone() }];
    if end_of_hold > top {
        keys.push(Keyframe { frame: end_of_hold, value: peak.clone() });
    }
    keys.push(Keyframe { frame: end_of_hold + fall_frames.max(1), value: neutral.clone() });
    keys
}

/// Neutral → `peak` → neutral over `frame_count` frames (at least 3): frame 0 and the last
/// frame are neutral; the rise and the fall take 40 % of the frames each and the peak is held
/// in between.
pub fn ramp_there_and_back(neutral: &MuscleVector, peak: &MuscleVector, frame_count: usize) -> Curve<MuscleVector> {
    Curve { keyframes: ramp_segment(neutral, peak, 0, frame_count.max(3)) }
}

/// Keyframes of one there-and-back ramp over frames `start..start + frame_count`.
fn ramp_segment(
    neutral: &MuscleVector,
    peak: &MuscleVector,
    start: usize,
    frame_count: usize,
) -> Vec<Keyframe<MuscleVector>> {
    let span = frame_count - 1;
    let rise = ((span as f32 * 0.4).round() as usize).max(1);
    let fall = rise.min(span.saturating_sub(rise)).max(1);
    let hold = span.saturating_sub(rise + fall);
    ramp_keyframes(neutral, peak, start, rise, hold, fall)
}

/// One there-and-back ramp per peak, back to back, `frames_each` frames (at least 3) per
/// ramp, the neutral frame between two ramps shared: `1 + peaks.len() · (frames_each − 1)`
/// frames in all, starting and ending neutral.
pub fn ramp_tour(neutral: &MuscleVector, peaks: &[MuscleVector], frames_each: usize) -> Curve<MuscleVector> {
    let frames_each = frames_each.max(3);
    let mut keyframes: Vec<Keyframe<MuscleVector>> = vec![Keyframe { frame: 0, value: neutral.clone() }];
    for (k, peak) in peaks.iter().enumerate() {
        let segment = ramp_segment(neutral, peak, k * (frames_each - 1), frames_each);
        keyframes.extend(segment.into_iter().skip(1));
    }
    Curve { keyframes }
}

/// Frames a [`ramp_tour`] of `peak_count` peaks takes.
pub fn ramp_tour_frames(peak_count: usize, frames_each: usize) -> usize {
    1 + peak_count * (frames_each.max(3) - 1)
}

/// The weighted sum `Σ wᵢ vᵢ` of muscle vectors, each contraction and the jaw clamped to
/// [0, 1]: a mixture of expressions. All vectors must have the same length.
pub fn mix(parts: &[(&MuscleVector, f32)]) -> MuscleVector {
    let len = parts.first().map_or(0, |(v, _)| v.contractions.len());
    let mut out = MuscleVector { contractions: vec![0.0; len], jaw: 0.0 };
    for (vector, weight) in parts {
        assert_eq!(vector.contractions.len(), len, "mixed muscle vectors must have the same length");
        for (o, c) in out.contractions.iter_mut().zip(&vector.contractions) {
            *o += weight * c;
        }
        out.jaw += weight * vector.jaw;
    }
    for c in &mut out.contractions {
        *c = c.clamp(0.0, 1.0);
    }
    out.jaw = out.jaw.clamp(0.0, 1.0);
    out
}
