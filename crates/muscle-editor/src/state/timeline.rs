//! A sequence on a timeline: the muscle vector of every frame (as estimated, smoothed, or as
//! edited by hand), the frame each was estimated from, and the playhead.
//!
//! Smoothing is a centred Gaussian over the estimated frames (`smoothing_frames` is its
//! standard deviation in frames; 0 is off), zero-phase, so a smoothed curve does not lag the
//! face. A frame edited by hand keeps its edit whatever the smoothing; reverting the edit
//! gives it back to the curve.

use super::reference::Reference;
use face::MuscleVector;
use std::path::PathBuf;

/// Largest smoothing offered (frames).
pub const MAX_SMOOTHING_FRAMES: f32 = 10.0;

/// One frame of the timeline.
#[derive(Clone, Debug, PartialEq)]
pub struct TimelineFrame {
    /// Its number in the input.
    pub frame: usize,
    /// The vector as estimated (or as read from a result folder).
    pub estimated: MuscleVector,
    /// The vector as edited by hand, if it was.
    pub edit: Option<MuscleVector>,
    /// The frame the face is compared with (its image is read from `image_path` when shown).
    pub reference: Reference,
    /// Where its image is, for frames read from a folder.
    pub image_path: Option<PathBuf>,
}

/// A sequence; see the module documentation.
#[derive(Clone, Debug, PartialEq)]
pub struct Timeline {
    /// What it is called (the input's name).
    pub name: String,
    /// Frames per second, for playing and for the exported animation.
    pub fps: f32,
    /// The frames, in order.
    pub frames: Vec<TimelineFrame>,
    /// Frames of the input not estimated: (first, last, reason).
    pub missing: Vec<(usize, usize, String)>,
    /// The frame at the playhead (an index into `frames`).
    pub current: usize,
    /// Whether it is playing.
    pub playing: bool,
    /// The smoothing's standard deviation (frames), 0 for none.
    pub smoothing_frames: f32,
    /// How the neutral frame's markers were matched, for a sequence of marker frames.
    pub markers: Option<MarkerMatching>,
    /// The camera's focal length (px) the estimate took its rigid head pose through, when a
    /// landmark file's turning head told it (`pipeline::focal_from_landmarks`); `None`: the
    /// affine camera.
    pub focal_px: Option<f32>,
    smoothed: Vec<MuscleVector>,
}

/// A marker sequence's matching of its neutral frame's markers to the feature points, and the
/// correction being picked: two vertices whose markers are to be exchanged (see
/// [`muscle_face::frames::MarkerSwap`]) before the sequence is estimated again.
#[derive(Clone, Debug, PartialEq)]
pub struct MarkerMatching {
    /// The frames folder, estimated again with the corrections.
    pub source: PathBuf,
    /// The matching, with the corrections it was made with (`result.swapped`).
    pub result: muscle_face::frames::NeutralMatch,
    /// The two vertices picked for the next swap.
    pub picked: [Option<u32>; 2],
    /// Whether the matching is shown (its window, and the markers labelled on the neutral
    /// frame).
    pub shown: bool,
}

impl MarkerMatching {
    /// The corrections to estimate with next: those made so far and the picked pair, when
    /// two different vertices are picked.
    pub fn next_swaps(&self) -> Option<Vec<muscle_face::frames::MarkerSwap>> {
        match self.picked {
            [Some(a), Some(b)] if a != b => Some(self.result.swapped.iter().copied().chain([(a, b)]).collect()),
            _ => None,
        }
    }
}

impl Timeline {
    /// A timeline of `frames` (at least one) at `fps`, at its first frame, not smoothed.
    pub fn new(name: String, fps: f32, frames: Vec<TimelineFrame>, missing: Vec<(usize, usize, String)>) -> Self {
        let smoothed = frames.iter().map(|f| f.estimated.clone()).collect();
        Self {
            name,
            fps,
            frames,
            missing,
            current: 0,
            playing: false,
            smoothing_frames: 0.0,
            markers: None,
            focal_px: None,
            smoothed,
        }
    }

    /// The vector of frame `index`: its edit, or its estimate smoothed.
    pub fn muscles(&self, index: usize) -> MuscleVector {
        match &self.frames[index].edit {
            Some(edit) => edit.clone(),
            None => self.smoothed[index].clone(),
        }
    }

    /// The vector at the playhead.
    pub fn current_muscles(&self) -> MuscleVector {
        self.muscles(self.current)
    }

    /// The frame at the playhead.
    pub fn current_frame(&self) -> &TimelineFrame {
        &self.frames[self.current]
    }

    /// Sets the smoothing (frames, clamped to [0, [`MAX_SMOOTHING_FRAMES`]]).
    pub fn set_smoothing(&mut self, frames: f32) {
        let frames = if frames.is_finite() { frames.clamp(0.0, MAX_SMOOTHING_FRAMES) } else { 0.0 };
        self.smoothing_frames = frames;
        let estimated: Vec<MuscleVector> = self.frames.iter().map(|f| f.estimated.clone()).collect();
        self.smoothed = smooth(&estimated, frames);
    }

    /// The index of the frame numbered nearest `frame`.
    pub fn index_near(&self, frame: f64) -> usize {
        let after = self.frames.partition_point(|f| (f.frame as f64) < frame);
        match after {
            0 => 0,
            n if n == self.frames.len() => n - 1,
            n => {
                let (a, b) = (self.frames[n - 1].frame as f64, self.frames[n].frame as f64);
                if frame - a <= b - frame { n - 1 } else { n }
            }
        }
    }

    /// The curve of muscle `muscle` (`None`: the jaw) as (frame number, value) points.
    pub fn curve(&self, muscle: Option<usize>) -> Vec<[f64; 2]> {
        (0..self.frames.len())
            .map(|i| {
                let v = self.muscles(i);
                let value = match muscle {
                    Some(m) => v.contractions[m],
                    None => v.jaw,
                };
                [self.frames[i].frame as f64, f64::from(value)]
            })
            .collect()
    }

    /// Frames edited by hand.
    pub fn edited_frames(&self) -> usize {
        self.frames.iter().filter(|f| f.edit.is_some()).count()
    }

    /// The timeline's muscle curves CSV (`estimate`'s muscles.csv format), `header` first:
    /// every frame's vector as shown (edits and smoothing in).
    pub fn muscle_curves_csv(&self, header: &str) -> String {
        let mut text = header.to_string();
        for i in 0..self.frames.len() {
            text.push_str(&muscle_face::tracks::muscle_csv_row(self.frames[i].frame, &self.muscles(i)));
        }
        text
    }
}

/// `curves` smoothed by a centred Gaussian of standard deviation `sigma_frames` (0: as
/// they are), its weights renormalised where it runs past either end.
pub fn smooth(curves: &[MuscleVector], sigma_frames: f32) -> Vec<MuscleVector> {
    if sigma_frames <= 0.0 || curves.len() < 2 {
        return curves.to_vec();
    }
    let reach = (3.0 * sigma_frames).ceil() as isize;
    let weights: Vec<f32> = (-reach..=reach).map(|k| (-0.5 * (k as f32 / sigma_frames).powi(2)).exp()).collect();
    let n = curves.len() as isize;
    (0..n)
        .map(|i| {
            let mut sum = MuscleVector { contractions: vec![0.0; curves[0].contractions.len()], jaw: 0.0 };
            let mut total = 0.0;
            for (k, w) in (-reach..=reach).zip(&weights) {
                let j = i + k;
                if !(0..n).contains(&j) {
                    continue;
                }
                let v = &curves[j as usize];
                for (s, c) in sum.contractions.iter_mut().zip(&v.contractions) {
                    *s += w * c;
                }
                sum.jaw += w * v.jaw;
                total += w;
            }
            for s in &mut sum.contractions {
                *s /= total;
            }
            sum.jaw /= total;
            sum
        })
        .collect()
}
