//! Estimation of a whole input, the one driver under every shell: `estimate` writes what it
//! yields to a folder ([`folder`]), `open_test` scores it against the truth, and the Muscle
//! Editor shows it.
//!
//! An [`Estimation`] opens an input (image frames on disk, in memory or in a video, their
//! points found as markers, followed by flow or as the face's landmarks; a tracks CSV, an
//! OpenFace CSV, points in memory, the shipped landmark track), reads past the frames before
//! the neutral one, fits the face to the neutral frame, and then hands out [`Event`]s in frame
//! order: frames estimated [`EstimateParams::frames_per_batch`] at a time (their settles share
//! the threads), and runs of frames that could not be estimated, with the reason.

pub mod folder;

use crate::estimate::{EstimateParams, FrameInput, FrameResult, Model, Sequence};
use crate::frames::{self, MarkerTracking, WorkingFrame};
use crate::tracks::{self, FramePoints, ReadLimits, TracksReader};
use anyhow::{Context, Result, bail};
use std::collections::{BTreeMap, VecDeque};
use std::path::{Path, PathBuf};

/// Where the frames come from.
#[derive(Clone, Debug)]
pub enum Input {
    /// A folder (its PNG/JPEG files in natural name order) or a glob of frames with coloured
    /// markers on the feature points.
    Frames(String),
    /// Frames with markers in memory, numbered, in order.
    Images {
        /// What to call the input in messages.
        name: String,
        /// The frames.
        frames: Vec<(usize, image::RgbImage)>,
    },
    /// 2D tracks, CSV `frame,index,x,y`.
    Tracks(PathBuf),
    /// 2D points in memory, frame by frame in increasing order (a landmark tracker's output,
    /// or a test's).
    Points {
        /// What to call the input in messages.
        name: String,
        /// The frames.
        frames: Vec<FramePoints>,
    },
    /// OpenFace 2.0 CSV.
    OpenFace(PathBuf),
    /// The shipped real landmark track (640×360).
    BuiltInTrack,
}

/// How the input is read.
#[derive(Clone, Debug, PartialEq)]
pub struct ReadOptions {
    /// The largest gap of frame numbers allowed in a tracks file; a larger one is taken for a
    /// typo and stops the run.
    pub max_gap_frames: usize,
    /// OpenFace rows with a lower `confidence` are frames without points.
    pub min_openface_confidence: f32,
    /// The tracks' source video size (px): points outside it are errors.
    pub image_size_px: Option<[u32; 2]>,
    /// Skip frames that cannot be read instead of stopping (they are listed).
    pub skip_bad_frames: bool,
    /// Keep each marker frame (at its working size) in its [`Event::Estimated`], for painting.
    pub keep_images: bool,
    /// Corrections of the neutral frame's marker matching (marker input), in order.
    pub marker_swaps: Vec<frames::MarkerSwap>,
    /// Image frames without markers: the neutral frame's points (px, by vertex), followed
    /// through the frames by optical flow ([`frames::FlowTracking`]).
    pub flow_neutral_points: Option<BTreeMap<u32, [f32; 2]>>,
    /// With flow: each feature point's motion is the mean over the §5 mask of this radius
    /// around it on the model's rest face ([`frames::FlowMasks`]; cm); 0 takes its own point.
    pub flow_mask_radius_cm: f32,
    /// Image frames without markers (unless `flow_neutral_points` is given): every frame's
    /// points are MediaPipe's 468 face landmarks, found by [`frames::LandmarkTracking`].
    pub landmarks: Option<landmarks::TrackerParams>,
    /// Image frames otherwise read for markers: when the neutral frame shows none at all, its
    /// face's landmarks are found instead, as with `landmarks`.
    pub landmarks_if_no_markers: Option<landmarks::TrackerParams>,
}

impl Default for ReadOptions {
    fn default() -> Self {
        Self {
            max_gap_frames: tracks::DEFAULT_MAX_GAP_FRAMES,
            min_openface_confidence: tracks::DEFAULT_MIN_OPENFACE_CONFIDENCE,
            image_size_px: None,
            skip_bad_frames: false,
            keep_images: false,
            marker_swaps: Vec::new(),
            flow_neutral_points: None,
            flow_mask_radius_cm: 0.0,
            landmarks: None,
            landmarks_if_no_markers: None,
        }
    }
}

/// The limits a tracks input of `model`'s face is read with under `read`.
fn read_limits(model: &Model, read: &ReadOptions) -> ReadLimits {
    ReadLimits {
        image_size_px: read.image_size_px,
        max_gap_frames: read.max_gap_frames,
        ..ReadLimits::new(model.face.tissue.surface_count())
    }
}

/// A reader of the shipped real landmark track (its image size known) and its name.
fn built_in_track(limits: ReadLimits) -> Result<(TracksReader, String)> {
    let track = crate::assets::Assets::from_env().read(crate::assets::REAL_TRACK)?;
    let limits = ReadLimits { image_size_px: Some(crate::assets::REAL_TRACK_SIZE_PX), ..limits };
    let reader = Box::new(std::io::Cursor::new(track.bytes));
    Ok((TracksReader::from_reader(&PathBuf::from(&track.name), reader, limits)?, track.name))
}

/// Why a sequence has no neutral frame `neutral`: `before` frames come before where it would
/// be, and the frame after it is `after` (none: the input ends first).
fn neutral_absent(neutral: usize, before: usize, after: Option<usize>) -> String {
    match after {
        Some(after) => format!(
            "the neutral frame {neutral} is absent (the {} frame is {after}); give the frame that shows the neutral face with --neutral",
            if before == 0 { "first" } else { "next" }
        ),
        None => format!("no frame {neutral} (the neutral frame) in the input"),
    }
}

/// What the landmark frames `frames` tell of their camera's focal length
/// ([`crate::fitting::estimate_focal_px`] on the model's stable vertices; `estimate --focal-px
/// auto`, the default for landmark tracks): `neutral_frame` is the frame number of the neutral
/// face, `principal_px` the principal point and `image_size_px` the image's width and height
/// (px). Without the image size, the search's scale is twice the neutral face's extent (the
/// diagonal of its points' bounding box) and, without a principal point either, the principal
/// point is the centre of that box: a face in the middle of the picture. On a real sequence
/// whose face sits 118 px right of and 37 px below the centre of its 640×360 frames, that guess
/// found 690 px where the true centre found 822 px, and the regenerated face came 2.39 px from
/// the landmarks against 2.43 (`WolfgangLanger_Pexels.mp4`, 472 frames).
pub fn estimate_focal(
    model: &Model,
    frames: &[FramePoints],
    neutral_frame: usize,
    principal_px: Option<[f32; 2]>,
    image_size_px: Option<[f32; 2]>,
) -> Result<FocalFinding> {
    let Some(neutral) = frames.iter().position(|f| f.frame == neutral_frame) else {
        let before = frames.iter().filter(|f| f.frame < neutral_frame).count();
        bail!("{}", neutral_absent(neutral_frame, before, frames.iter().map(|f| f.frame).find(|&f| f > neutral_frame)));
    };
    let by_vertex: Vec<BTreeMap<u32, glam::Vec2>> =
        frames.iter().map(|f| f.points_px.iter().map(|(&v, &p)| (v, glam::Vec2::from(p))).collect()).collect();
    let (centre_px, diagonal_px) = match image_size_px {
        Some([width, height]) => ([0.5 * width, 0.5 * height], width.hypot(height)),
        None => {
            let points = by_vertex[neutral].values();
            let (low, high) = points
                .fold((glam::Vec2::INFINITY, glam::Vec2::NEG_INFINITY), |(low, high), &p| (low.min(p), high.max(p)));
            (((low + high) * 0.5).to_array(), 2.0 * (high - low).length())
        }
    };
    let principal_from_face = principal_px.is_none() && image_size_px.is_none();
    let principal_px = principal_px.unwrap_or(centre_px);
    let estimate = crate::fitting::estimate_focal_px(
        &model.face.tissue.rest_positions_cm,
        &by_vertex,
        neutral,
        glam::Vec2::from(principal_px),
        diagonal_px,
        model.camera.pose.rotation(),
    );
    Ok(FocalFinding { estimate, principal_px, principal_from_face })
}

/// What a landmark input (tracks, OpenFace, the shipped track, points in memory, or frames
/// whose landmarks `read.landmarks` finds) tells of its camera ([`estimate_focal`], the whole
/// input read first, with the image size `read` gives, the frames' or the shipped track's);
/// `None` for frames with markers and images. Frames are read twice so: for their landmarks
/// here (at `fps` for the filter), and again when they are estimated. `estimate` takes this as
/// its head pose for landmark tracks unless told otherwise, and the Muscle Editor does for a
/// landmark file.
pub fn focal_from_landmarks(
    model: &Model,
    input: &Input,
    read: &ReadOptions,
    neutral_frame: usize,
    principal_px: Option<[f32; 2]>,
    fps: f32,
) -> Result<Option<FocalFinding>> {
    let limits = read_limits(model, read);
    // The search reads the stable vertices of every frame, and the neutral frame's extent.
    let thin = |frame: &mut FramePoints| {
        if frame.frame != neutral_frame {
            frame.points_px.retain(|v, _| crate::fitting::STABLE_VERTICES.contains(v));
        }
    };
    let read_all = |mut reader: TracksReader| -> Result<Vec<FramePoints>> {
        let mut frames = Vec::new();
        while let Some(mut frame) = reader.next_frame()? {
            thin(&mut frame);
            frames.push(frame);
        }
        Ok(frames)
    };
    let size = |size: Option<[u32; 2]>| size.map(|s| s.map(|s| s as f32));
    let (name, frames, image_size_px) = match input {
        Input::Tracks(path) => {
            (path.display().to_string(), read_all(TracksReader::open(path, limits)?)?, size(read.image_size_px))
        }
        Input::OpenFace(path) => {
            let mut frames = tracks::read_openface(path, limits, read.min_openface_confidence)?;
            frames.iter_mut().for_each(thin);
            (path.display().to_string(), frames, size(read.image_size_px))
        }
        Input::BuiltInTrack => {
            let (reader, name) = built_in_track(limits)?;
            (name, read_all(reader)?, size(Some(crate::assets::REAL_TRACK_SIZE_PX)))
        }
        Input::Points { name, frames } => {
            let mut frames = frames.clone();
            frames.iter_mut().for_each(thin);
            (name.clone(), frames, size(read.image_size_px))
        }
        Input::Frames(frames) if let Some(params) = read.landmarks => {
            let found = landmark_tracks(frames.clone(), params, read, fps, &thin, &mut Silent)?;
            (found.info.name, found.frames, found.image_size_px)
        }
        Input::Frames(_) | Input::Images { .. } => return Ok(None),
    };
    let found = estimate_focal(model, &frames, neutral_frame, principal_px, image_size_px)
        .map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
    Ok(Some(found))
}

/// What [`estimate_focal`] found, and the principal point it looked through.
#[derive(Clone, Debug, PartialEq)]
pub struct FocalFinding {
    /// The focal length, if the sequence tells it, and the search's curve.
    pub estimate: crate::fitting::FocalEstimate,
    /// The principal point searched with (px): given, the image's centre, or the neutral
    /// face's centre.
    pub principal_px: [f32; 2],
    /// Whether the principal point is the neutral face's centre (neither it nor the image
    /// size was given).
    pub principal_from_face: bool,
}

/// What an [`Estimation`] hands out, in frame order.
// Events are handed out one at a time and most are `Estimated`: boxing it would only add an
// allocation a frame.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
pub enum Event {
    /// A frame estimated.
    Estimated {
        /// The points it was estimated from.
        points: FramePoints,
        /// The estimate and the regenerated face.
        result: FrameResult,
        /// The frame at its working size, with [`ReadOptions::keep_images`] and marker input.
        image: Option<WorkingFrame>,
    },
    /// Frames `first..=last` not estimated.
    Missing {
        /// First frame.
        first: usize,
        /// Last frame.
        last: usize,
        /// Why.
        reason: String,
        /// The points the frame did have, when it was in the input (one frame).
        points: Option<FramePoints>,
    },
}

/// Follows a run and can stop it.
pub trait Progress {
    /// The run starts, with this many frames to go when that is known.
    fn start(&mut self, frames: Option<usize>);
    /// `frames` more frames are done.
    fn advance(&mut self, frames: usize);
    /// Whether the run should stop now (it then fails, writing nothing).
    fn should_stop(&self) -> bool {
        false
    }
    /// The run is over.
    fn finish(&mut self) {}
}

/// A [`Progress`] that shows nothing and never stops.
#[derive(Debug, Default)]
pub struct Silent;

impl Progress for Silent {
    fn start(&mut self, _frames: Option<usize>) {}
    fn advance(&mut self, _frames: usize) {}
}

/// A whole input estimated, in memory (what the editor shows).
#[derive(Debug, Default)]
pub struct Estimated {
    /// The frames estimated, in order.
    pub frames: Vec<EstimatedFrame>,
    /// Frames not estimated: (first, last, reason), in order.
    pub missing: Vec<(usize, usize, String)>,
}

/// One frame of [`Estimated`].
#[derive(Debug)]
pub struct EstimatedFrame {
    /// The points it was estimated from.
    pub points: FramePoints,
    /// The estimate and the regenerated face.
    pub result: FrameResult,
}

/// An estimated frame is unreliable when its tracking followed fewer than this share of the
/// neutral frame's points: a hand over part of the face, a frame too dark, blurred or far
/// moved for the flow to follow, markers lost. The frame is estimated from the rest.
/// Measured on textured frames of a face the model did not make (with 15 px windows at every
/// level): at a full smile the flow itself leaves 14 % of the points out, a hand over a
/// quarter of the face 34 %.
pub const RELIABLE_POINTS_SHARE: f32 = 0.75;

/// An estimated frame is unreliable, too, when its regenerated feature points miss the
/// measured ones by more than this many times the sequence's median miss (and by a pixel
/// more than it): points that were followed, but to the wrong place.
pub const UNRELIABLE_ERROR_TIMES_MEDIAN: f32 = 3.0;

/// The frames of a sequence not to be trusted, with why, in frame order, from each estimated
/// frame's `(frame, points followed, feature-point error px)` and the neutral frame's count of
/// points (see [`RELIABLE_POINTS_SHARE`] and [`UNRELIABLE_ERROR_TIMES_MEDIAN`]).
pub fn unreliable_frames(frames: &[(usize, usize, f32)], neutral_points: usize) -> Vec<(usize, String)> {
    let mut errors: Vec<f32> = frames.iter().map(|f| f.2).collect();
    errors.sort_by(f32::total_cmp);
    let median_px = errors.get(errors.len() / 2).copied().unwrap_or(0.0);
    let error_limit_px = (UNRELIABLE_ERROR_TIMES_MEDIAN * median_px).max(median_px + 1.0);
    frames
        .iter()
        .filter_map(|&(frame, followed, error_px)| {
            let reason = if (followed as f32) < RELIABLE_POINTS_SHARE * neutral_points as f32 {
                format!("{followed} of the neutral frame's {neutral_points} points followed")
            } else if error_px > error_limit_px {
                format!("regenerated feature points {error_px:.2} px from the measured, the sequence's median {median_px:.2} px")
            } else {
                return None;
            };
            Some((frame, reason))
        })
        .collect()
}

/// How the points of image frames are found.
#[derive(Debug)]
enum ImageTracking {
    /// Markers on the feature points.
    Markers(Box<MarkerTracking>),
    /// The neutral frame's points followed by optical flow.
    Flow(Box<frames::FlowTracking>),
    /// MediaPipe's face landmarks found in every frame.
    Landmarks(Box<frames::LandmarkTracking>),
}

/// Image frames, from disk or memory, their points tracked from the neutral frame on.
#[derive(Debug)]
struct MarkerSource {
    frames: MarkerFrames,
    /// Frames still to read, when known.
    left: Option<usize>,
    size: Option<(u32, u32)>,
    tracking: ImageTracking,
    skip_bad_frames: bool,
    skipped: Vec<String>,
    /// The last frame read at its working size.
    current: Option<WorkingFrame>,
    /// Find the landmarks instead (with these parameters, at this frame rate) when the neutral
    /// frame shows no markers ([`ReadOptions::landmarks_if_no_markers`]).
    landmarks_if_no_markers: Option<(landmarks::TrackerParams, f32)>,
}

#[derive(Debug)]
enum MarkerFrames {
    Files {
        paths: Vec<PathBuf>,
        next: usize,
    },
    Memory(VecDeque<(usize, image::RgbImage)>),
    /// A video file, decoded as it is read (its length is not known beforehand).
    Video(Box<crate::video::VideoFrames>),
}

impl MarkerSource {
    /// The last frame's size at the input's scale (px).
    fn image_size_px(&self) -> Option<[f32; 2]> {
        self.current.as_ref().map(|f| [f.image.width() as f32 / f.scale, f.image.height() as f32 / f.scale])
    }

    fn new(frames: MarkerFrames, tracking: ImageTracking, skip_bad_frames: bool) -> Self {
        let left = match &frames {
            MarkerFrames::Files { paths, .. } => Some(paths.len()),
            MarkerFrames::Memory(images) => Some(images.len()),
            MarkerFrames::Video(_) => None,
        };
        Self {
            frames,
            left,
            size: None,
            tracking,
            skip_bad_frames,
            skipped: Vec::new(),
            current: None,
            landmarks_if_no_markers: None,
        }
    }

    /// The next frame that can be read, its number and where it came from.
    fn read(&mut self) -> Result<Option<(usize, image::RgbImage, String)>> {
        loop {
            let (k, image, name) = match &mut self.frames {
                MarkerFrames::Memory(images) => match images.pop_front() {
                    Some((k, image)) => (k, Ok(image), format!("frame {k}")),
                    None => return Ok(None),
                },
                MarkerFrames::Files { paths, next } => {
                    let Some(path) = paths.get(*next) else { return Ok(None) };
                    let k = *next;
                    *next += 1;
                    (k, frames::read_frame(path, k), format!("frame {k} ({})", path.display()))
                }
                // A video that cannot be decoded further stops the run: its later frames are
                // not there to skip to.
                MarkerFrames::Video(video) => {
                    let k = video.frames_read();
                    match video.next_frame()? {
                        Some(image) => (k, Ok(image), format!("frame {k}")),
                        None => return Ok(None),
                    }
                }
            };
            if let Some(left) = &mut self.left {
                *left -= 1;
            }
            match image {
                Ok(image) => {
                    let size = (image.width(), image.height());
                    if let Some(first) = self.size
                        && first != size
                    {
                        bail!(
                            "{name}: {}×{} px, but the first frame is {}×{} px; all frames must have one size",
                            size.0,
                            size.1,
                            first.0,
                            first.1
                        );
                    }
                    self.size = Some(size);
                    return Ok(Some((k, image, name)));
                }
                Err(error) if self.skip_bad_frames => {
                    eprintln!("warning: skipping {error:#}");
                    self.skipped.push(format!("{error:#}"));
                }
                Err(error) => return Err(error.context("use --skip-bad-frames to go on without it")),
            }
        }
    }

    fn next_frame(&mut self) -> Result<Option<FramePoints>> {
        let Some((k, image, name)) = self.read()? else { return Ok(None) };
        let working = WorkingFrame::new(image);
        // The placement chart's size, when the neutral frame showed no marker and the frames
        // are taken by their landmarks from here on.
        let mut switched = None;
        let tracked = match &mut self.tracking {
            ImageTracking::Markers(tracking) => {
                let image = &working.image;
                let view = markers::RgbView::new(image.width() as usize, image.height() as usize, image.as_raw())?;
                let neutral = tracking.neutral_match.is_none();
                match tracking.track(view) {
                    Ok(tracked) => {
                        if neutral && let Some(matching) = &mut tracking.neutral_match {
                            matching.scale(1.0 / working.scale);
                        }
                        tracked
                    }
                    // Only a neutral frame that failed its matching is looked at again.
                    Err(error) => match self.landmarks_if_no_markers {
                        Some((params, fps)) if neutral && tracking.finds_no_markers(view)? => {
                            eprintln!(
                                "notice: {name} shows no markers: finding the face's landmarks in every frame instead"
                            );
                            switched = Some(tracking.expected_markers());
                            let mut landmarks = frames::LandmarkTracking::new(params, fps)?;
                            let tracked = landmarks.track(&working).with_context(|| name)?;
                            self.tracking = ImageTracking::Landmarks(Box::new(landmarks));
                            tracked
                        }
                        _ => return Err(error.context(name)),
                    },
                }
            }
            ImageTracking::Flow(tracking) => tracking.track(&working).with_context(|| name)?,
            ImageTracking::Landmarks(tracking) => tracking.track(&working).with_context(|| name)?,
        };
        let missing_reason =
            (tracked.is_empty() && matches!(self.tracking, ImageTracking::Landmarks(_))).then(|| match switched {
                Some(chart) => {
                    format!("no face found, and no markers (found 0 markers, the placement chart has {chart})")
                }
                None => "no face found".to_string(),
            });
        let points_px = tracked.into_iter().map(|(v, p)| (v, p.map(|c| c / working.scale))).collect();
        self.current = Some(working);
        Ok(Some(FramePoints { frame: k, points_px, missing_reason }))
    }
}

#[derive(Debug)]
enum Source {
    Tracks(TracksReader),
    Frames(std::vec::IntoIter<FramePoints>),
    Markers(Box<MarkerSource>),
}

impl Source {
    fn next(&mut self) -> Result<Option<FramePoints>> {
        match self {
            Source::Tracks(reader) => Ok(reader.next_frame()?),
            Source::Frames(frames) => Ok(frames.next()),
            Source::Markers(source) => source.next_frame(),
        }
    }

    fn image(&self) -> Option<&WorkingFrame> {
        match self {
            Source::Markers(source) => source.current.as_ref(),
            _ => None,
        }
    }

    /// The input images' size (px), when known: the marker frames', or the limit a tracks
    /// file was read with.
    fn image_size_px(&self) -> Option<[f32; 2]> {
        match self {
            Source::Markers(source) => source.image_size_px(),
            Source::Tracks(reader) => reader.image_size_px().map(|[w, h]| [w as f32, h as f32]),
            Source::Frames(_) => None,
        }
    }

    /// How many frames are left to read, when it is known (a tracks file is streamed).
    fn remaining(&self) -> Option<usize> {
        match self {
            Source::Tracks(_) => None,
            Source::Frames(frames) => Some(frames.len()),
            Source::Markers(source) => source.left,
        }
    }
}

/// A folder or glob of frames, or a video file, and what it is called.
fn image_frames(input: String) -> Result<(MarkerFrames, InputInfo)> {
    if crate::video::is_video(Path::new(&input)) {
        let path = PathBuf::from(&input);
        let video = crate::video::VideoFrames::open(&path)?;
        let info = InputInfo { name: input, default_out: stem_out(&path), paths: vec![path] };
        return Ok((MarkerFrames::Video(Box::new(video)), info));
    }
    let paths = frames::list_frames(&input)?;
    let name = Path::new(input.trim_end_matches('/'))
        .file_name()
        .map_or("frames".into(), |n| n.to_string_lossy().into_owned());
    // The folder itself, so that an output that is the folder is named as such.
    let mut inputs = paths.clone();
    if Path::new(&input).is_dir() {
        inputs.insert(0, PathBuf::from(&input));
    }
    let info = InputInfo { name: input, default_out: PathBuf::from("out").join(name), paths: inputs };
    Ok((MarkerFrames::Files { paths, next: 0 }, info))
}

/// MediaPipe's landmarks of every frame of `input` (a folder or glob of frames, or a video),
/// without estimating anything (`estimate --landmarks-only`): per frame its 468 points, none
/// on a frame without a face, each frame passed through `keep` as it is found (to drop the
/// points a caller does not need); `fps` times the frames for the filter. Frames that cannot
/// be read stop the run, or are skipped and named with `read.skip_bad_frames`.
pub fn landmark_tracks(
    input: String,
    params: landmarks::TrackerParams,
    read: &ReadOptions,
    fps: f32,
    keep: &dyn Fn(&mut FramePoints),
    progress: &mut dyn Progress,
) -> Result<LandmarkTracks> {
    let (frames, info) = image_frames(input)?;
    let tracking = ImageTracking::Landmarks(Box::new(frames::LandmarkTracking::new(params, fps)?));
    let mut source = MarkerSource::new(frames, tracking, read.skip_bad_frames);
    progress.start(source.left);
    let (mut found, mut image_size_px) = (Vec::new(), None);
    while let Some(mut points) = source.next_frame()? {
        if progress.should_stop() {
            bail!("stopped at frame {}", points.frame);
        }
        keep(&mut points);
        found.push(points);
        image_size_px = image_size_px.or_else(|| source.image_size_px());
        progress.advance(1);
    }
    progress.finish();
    Ok(LandmarkTracks { frames: found, info, skipped: source.skipped, image_size_px })
}

/// What [`landmark_tracks`] found.
#[derive(Debug)]
pub struct LandmarkTracks {
    /// Per frame read, its landmarks (none on a frame without a face).
    pub frames: Vec<FramePoints>,
    /// The input.
    pub info: InputInfo,
    /// The frames skipped as unreadable.
    pub skipped: Vec<String>,
    /// The frames' size (px), as the first one read gives it.
    pub image_size_px: Option<[f32; 2]>,
}

/// What the input is called and where it is.
#[derive(Clone, Debug)]
pub struct InputInfo {
    /// Its name in messages and the report.
    pub name: String,
    /// The output folder a run writes by default: `out/<input name>`.
    pub default_out: PathBuf,
    /// The files and folders it reads (an output must not be or hold one of them).
    pub paths: Vec<PathBuf>,
}

/// One input being estimated.
#[derive(Debug)]
pub struct Estimation {
    source: Source,
    sequence: Sequence,
    info: InputInfo,
    frames_before_neutral: usize,
    neutral_image: Option<WorkingFrame>,
    keep_images: bool,
    pending: Option<FramePoints>,
    previous_frame: Option<usize>,
    batch: Vec<(FramePoints, Option<WorkingFrame>)>,
    finished: bool,
}

impl Estimation {
    /// Opens `input`, reads up to its neutral frame ([`EstimateParams::neutral_frame`]) and fits
    /// the face to it.
    pub fn open(
        model: Model,
        input: Input,
        read: &ReadOptions,
        params: &EstimateParams,
        backend: gpu::Backend,
    ) -> Result<Self> {
        params.validate()?;
        if !(read.flow_mask_radius_cm >= 0.0 && read.flow_mask_radius_cm.is_finite()) {
            bail!("the flow's mask radius {} cm must be 0 or more", read.flow_mask_radius_cm);
        }
        let limits = read_limits(&model, read);
        let markers = |frames: MarkerFrames| -> Result<Source> {
            let tracking = match &read.flow_neutral_points {
                None if let Some(landmarks) = read.landmarks => {
                    ImageTracking::Landmarks(Box::new(frames::LandmarkTracking::new(landmarks, params.fps)?))
                }
                Some(points) => {
                    let mut tracking = frames::FlowTracking::new(points);
                    if read.flow_mask_radius_cm > 0.0 {
                        let features: Vec<u32> = model.features.points.iter().map(|p| p.vertex).collect();
                        let rest_cm = &model.face.tissue.rest_positions_cm[..model.face.tissue.surface_count()];
                        tracking =
                            tracking.with_masks(frames::FlowMasks::new(rest_cm, &features, read.flow_mask_radius_cm));
                    }
                    ImageTracking::Flow(Box::new(tracking))
                }
                None => ImageTracking::Markers(Box::new(
                    MarkerTracking::new(&model, params).with_swaps(read.marker_swaps.clone()),
                )),
            };
            let mut source = MarkerSource::new(frames, tracking, read.skip_bad_frames);
            if matches!(source.tracking, ImageTracking::Markers(_)) {
                source.landmarks_if_no_markers = read.landmarks_if_no_markers.map(|l| (l, params.fps));
            }
            Ok(Source::Markers(Box::new(source)))
        };
        let (mut source, info) = match input {
            Input::Tracks(path) => (
                Source::Tracks(TracksReader::open(&path, limits)?),
                InputInfo { name: path.display().to_string(), default_out: stem_out(&path), paths: vec![path] },
            ),
            Input::OpenFace(path) => {
                let frames = tracks::read_openface(&path, limits, read.min_openface_confidence)?;
                let info =
                    InputInfo { name: path.display().to_string(), default_out: stem_out(&path), paths: vec![path] };
                (Source::Frames(frames.into_iter()), info)
            }
            Input::Frames(input) => {
                let (frames, info) = image_frames(input)?;
                (markers(frames)?, info)
            }
            Input::Points { name, frames } => {
                if let Some(pair) = frames.windows(2).find(|w| w[1].frame <= w[0].frame) {
                    bail!("{name}: frame {} follows frame {}: frames must increase", pair[1].frame, pair[0].frame);
                }
                for frame in &frames {
                    if let Some((v, p)) = frame
                        .points_px
                        .iter()
                        .find(|(v, p)| **v as usize >= limits.vertex_count || !p.iter().all(|c| c.is_finite()))
                    {
                        bail!(
                            "{name}: frame {}: point {v} at ({}, {}) is not a finite point of a vertex of the face mesh ({} vertices)",
                            frame.frame,
                            p[0],
                            p[1],
                            limits.vertex_count
                        );
                    }
                }
                let info = InputInfo { default_out: PathBuf::from("out").join(&name), name, paths: Vec::new() };
                (Source::Frames(frames.into_iter()), info)
            }
            Input::Images { name, frames } => {
                let info = InputInfo { default_out: PathBuf::from("out").join(&name), name, paths: Vec::new() };
                (markers(MarkerFrames::Memory(frames.into()))?, info)
            }
            Input::BuiltInTrack => {
                let (reader, name) = built_in_track(limits)?;
                let info = InputInfo {
                    name,
                    default_out: PathBuf::from("out/real-smile"),
                    paths: crate::assets::Assets::from_env().path(crate::assets::REAL_TRACK).into_iter().collect(),
                };
                (Source::Tracks(reader), info)
            }
        };
        let input_name = &info.name;

        // Frames before the neutral one are read past; the neutral frame starts the sequence.
        let mut frames_before_neutral = 0;
        let neutral = loop {
            match source.next()? {
                Some(frame) if frame.frame == params.neutral_frame => break frame,
                Some(frame) if frame.frame < params.neutral_frame => frames_before_neutral += 1,
                after => bail!(
                    "{input_name}: {}",
                    neutral_absent(params.neutral_frame, frames_before_neutral, after.map(|f| f.frame))
                ),
            }
        };
        if let Some(reason) = &neutral.missing_reason {
            bail!("{input_name}: the neutral frame {} has no points: {reason}", neutral.frame);
        }
        let mut params = params.clone();
        if params.focal_px.is_some() && params.principal_px.is_none() {
            let size = source.image_size_px().or(limits.image_size_px.map(|[w, h]| [w as f32, h as f32]));
            let Some([width, height]) = size else {
                bail!(
                    "{input_name}: a focal length needs the principal point: give the image size (--image-size) or the principal point (--principal-px)"
                );
            };
            params.principal_px = Some([0.5 * width, 0.5 * height]);
        }
        let solver = tissue::Solver::new(model.face.tissue.clone(), backend);
        let sequence = Sequence::start(model, solver, neutral.frame, &neutral.points_px, &params)
            .with_context(|| format!("{input_name}: fitting the face to the neutral frame"))?;
        Ok(Self {
            neutral_image: source.image().cloned(),
            source,
            sequence,
            info,
            frames_before_neutral,
            keep_images: read.keep_images,
            pending: Some(neutral),
            previous_frame: None,
            batch: Vec::with_capacity(params.frames_per_batch),
            finished: false,
        })
    }

    /// What the input is called and where it is.
    pub fn input(&self) -> &InputInfo {
        &self.info
    }

    /// The sequence: the neutral fit, the model and the parameters.
    pub fn sequence(&self) -> &Sequence {
        &self.sequence
    }

    /// Frames before the neutral one, read past.
    pub fn frames_before_neutral(&self) -> usize {
        self.frames_before_neutral
    }

    /// The neutral frame at its working size, for marker input.
    pub fn neutral_image(&self) -> Option<&WorkingFrame> {
        self.neutral_image.as_ref()
    }

    /// Frames left to read (the neutral frame, until it is handed out, included), when known.
    pub fn remaining(&self) -> Option<usize> {
        Some(self.source.remaining()? + self.pending.is_some() as usize + self.batch.len())
    }

    /// Marker frames skipped as unreadable (see [`ReadOptions::skip_bad_frames`]).
    pub fn skipped_frames(&self) -> &[String] {
        match &self.source {
            Source::Markers(source) => &source.skipped,
            _ => &[],
        }
    }

    /// How the neutral frame's markers were matched to the feature points (marker input), in
    /// the input frame's pixels.
    pub fn neutral_match(&self) -> Option<&frames::NeutralMatch> {
        match &self.source {
            Source::Markers(source) => match &source.tracking {
                ImageTracking::Markers(tracking) => tracking.neutral_match.as_ref(),
                ImageTracking::Flow(_) | ImageTracking::Landmarks(_) => None,
            },
            _ => None,
        }
    }

    /// Whether the frames' points are MediaPipe's landmarks found by the project
    /// ([`ReadOptions::landmarks`], or [`ReadOptions::landmarks_if_no_markers`] once the
    /// neutral frame showed no marker).
    pub fn finds_landmarks(&self) -> bool {
        matches!(&self.source, Source::Markers(source) if matches!(source.tracking, ImageTracking::Landmarks(_)))
    }

    /// How often the markers were matched again after being lost.
    pub fn marker_reacquisitions(&self) -> usize {
        match &self.source {
            Source::Markers(source) => match &source.tracking {
                ImageTracking::Markers(tracking) => tracking.reacquisitions,
                ImageTracking::Flow(_) | ImageTracking::Landmarks(_) => 0,
            },
            _ => 0,
        }
    }

    /// The next events, in frame order: a batch of estimated frames and the frames after it
    /// that could not be estimated. `None` once the input is finished.
    pub fn next_events(&mut self) -> Result<Option<Vec<Event>>> {
        while !self.finished {
            let next = match self.pending.take() {
                Some(frame) => Some(frame),
                None => self.source.next()?,
            };
            self.finished = next.is_none();
            // A frame without enough points is not estimated: the batch before it is, then the
            // frame is handed out as missing, and estimation goes on from the last estimated
            // frame.
            let (mut gap, mut not_estimated, mut estimated) = (None, None, None);
            if let Some(frame) = next {
                if let Some(p) = self.previous_frame {
                    if frame.frame <= p {
                        bail!("{}: frame {} comes after frame {p}", self.info.name, frame.frame);
                    }
                    if frame.frame > p + 1 {
                        let reason = "absent from the input".to_string();
                        gap = Some(Event::Missing { first: p + 1, last: frame.frame - 1, reason, points: None });
                    }
                }
                self.previous_frame = Some(frame.frame);
                let coverage = self.sequence.coverage(&frame.points_px);
                let reason = frame.missing_reason.clone().or_else(|| {
                    (!coverage.is_enough()).then(|| {
                        format!(
                            "{} of the {} feature points measured or interpolated, at least {} needed",
                            coverage.covered,
                            coverage.needed,
                            coverage.least_enough()
                        )
                    })
                });
                match reason {
                    Some(reason) => {
                        let (first, last) = (frame.frame, frame.frame);
                        not_estimated = Some(Event::Missing { first, last, reason, points: Some(frame) });
                    }
                    None => estimated = Some(frame),
                }
            }
            let flush = self.batch.len() == self.sequence.params().frames_per_batch
                || gap.is_some()
                || not_estimated.is_some()
                || self.finished;
            let mut events = Vec::new();
            if flush {
                events = self.estimate_batch()?;
                events.extend(gap);
                events.extend(not_estimated);
            }
            if let Some(frame) = estimated {
                let image = if self.keep_images { self.source.image().cloned() } else { None };
                self.batch.push((frame, image));
            }
            if !events.is_empty() {
                return Ok(Some(events));
            }
        }
        Ok(None)
    }

    /// Runs to the end of the input, keeping every frame's result; stops with an error when
    /// `progress` says so.
    pub fn collect(mut self, progress: &mut dyn Progress) -> Result<Estimated> {
        progress.start(self.remaining());
        let mut estimated = Estimated::default();
        loop {
            if progress.should_stop() {
                bail!("{}: estimation stopped", self.info.name);
            }
            let Some(events) = self.next_events()? else { break };
            for event in events {
                match event {
                    Event::Estimated { points, result, .. } => {
                        estimated.frames.push(EstimatedFrame { points, result });
                        progress.advance(1);
                    }
                    Event::Missing { first, last, reason, points } => {
                        progress.advance(points.is_some() as usize);
                        estimated.missing.push((first, last, reason));
                    }
                }
            }
        }
        progress.finish();
        Ok(estimated)
    }

    /// Estimates the frames of the batch, emptying it.
    fn estimate_batch(&mut self) -> Result<Vec<Event>> {
        if self.batch.is_empty() {
            return Ok(Vec::new());
        }
        let fps = self.sequence.params().fps;
        let results = {
            let inputs: Vec<FrameInput> = self
                .batch
                .iter()
                .map(|(f, _)| FrameInput { frame: f.frame, points: &f.points_px, time_s: f.frame as f32 / fps })
                .collect();
            self.sequence.frames(&inputs).with_context(|| self.info.name.clone())?
        };
        Ok(self
            .batch
            .drain(..)
            .zip(results)
            .map(|((points, image), result)| Event::Estimated { points, result, image })
            .collect())
    }
}

fn stem_out(path: &Path) -> PathBuf {
    PathBuf::from("out").join(path.file_stem().map_or("estimate".into(), |s| s.to_string_lossy().into_owned()))
}
