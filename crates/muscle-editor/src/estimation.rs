//! What the editor's long jobs do, without a window: estimating the photograph pair,
//! opening a sequence (estimating it, or reading an `estimate` result folder), and settling
//! a timeline's frames for the animation export. Each is the library's pipeline
//! ([`muscle_face::pipeline`]) under another shell; the results become plain state.

use crate::state::reference::{Fit, ImageProjection, Reference};
use crate::state::timeline::{MarkerMatching, Timeline, TimelineFrame};
use anyhow::{Context, Result, bail};
use face::MuscleVector;
use glam::Vec2;
use muscle_face::estimate::{EstimateParams, Model};
use muscle_face::pipeline::{Estimated, EstimatedFrame, Estimation, Input, Progress, ReadOptions};
use muscle_face::tracks::{self, FramePoints, ReadLimits, TracksReader};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A photograph's measured points and fit, as an estimate leaves them.
pub type FittedPoints = (BTreeMap<u32, Vec2>, Fit);

/// The photograph pair estimated.
#[derive(Clone, Debug)]
pub struct PhotoEstimate {
    /// The neutral photograph's points and fit.
    pub neutral: FittedPoints,
    /// The expression photograph's.
    pub expression: FittedPoints,
    /// The expression's muscles.
    pub muscles: MuscleVector,
    /// Mean distance of the expression's measured and regenerated feature points (px), as
    /// the estimator reports it.
    pub feature_error_px: f32,
}

/// The format of a landmark file, from its header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LandmarkFormat {
    /// `frame,index,x,y`.
    Tracks,
    /// OpenFace 2.0's CSV.
    OpenFace,
}

/// The format of the landmark file at `path`, from its first line.
pub fn landmark_format(path: &Path) -> Result<LandmarkFormat> {
    use std::io::{BufRead, Read};
    let file = std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let mut header = String::new();
    std::io::BufReader::new(file)
        .take(tracks::MAX_LINE_BYTES as u64)
        .read_line(&mut header)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let columns: Vec<&str> = header.trim().trim_start_matches('\u{feff}').split(',').map(str::trim).collect();
    if columns == ["frame", "index", "x", "y"] {
        return Ok(LandmarkFormat::Tracks);
    }
    if columns.contains(&"x_0") && columns.contains(&"y_0") {
        return Ok(LandmarkFormat::OpenFace);
    }
    bail!(
        "{}: not a landmark file (its header is neither 'frame,index,x,y' nor OpenFace's with x_0, y_0, …)",
        path.display()
    )
}

/// The number of the first frame with points in the landmark file at `path`.
fn first_frame(path: &Path, format: LandmarkFormat, model: &Model, read: &ReadOptions) -> Result<usize> {
    let limits =
        ReadLimits { max_gap_frames: read.max_gap_frames, ..ReadLimits::new(model.face.tissue.surface_count()) };
    let frames: Vec<FramePoints> = match format {
        LandmarkFormat::Tracks => {
            let mut reader = TracksReader::open(path, limits)?;
            let mut frames = Vec::new();
            while let Some(frame) = reader.next_frame()? {
                let has_points = frame.missing_reason.is_none() && !frame.points_px.is_empty();
                frames.push(frame);
                if has_points {
                    break;
                }
            }
            frames
        }
        LandmarkFormat::OpenFace => tracks::read_openface(path, limits, read.min_openface_confidence)?,
    };
    frames
        .iter()
        .find(|f| f.missing_reason.is_none() && !f.points_px.is_empty())
        .map(|f| f.frame)
        .with_context(|| format!("{}: no frame has points", path.display()))
}

/// The estimate's parameters for `input` from `neutral_frame`: for a landmark file, the head
/// pose rigid in perspective when its turning head tells the camera's focal length, as
/// `estimate --tracks` takes it (`pipeline::focal_from_landmarks`).
fn params_for(model: &Model, input: &Input, read: &ReadOptions, neutral_frame: usize) -> Result<EstimateParams> {
    let mut params = EstimateParams { neutral_frame, ..EstimateParams::default() };
    if let Some(found) =
        muscle_face::pipeline::focal_from_landmarks(model, input, read, neutral_frame, None, params.fps)?
        && let Some(focal_px) = found.estimate.focal_px
    {
        params.focal_px = Some(focal_px);
        params.principal_px = Some(found.principal_px);
    }
    Ok(params)
}

/// The input a landmark file is, by its format.
fn landmark_input(path: &Path) -> Result<(Input, LandmarkFormat)> {
    let format = landmark_format(path)?;
    let input = match format {
        LandmarkFormat::Tracks => Input::Tracks(path.to_path_buf()),
        LandmarkFormat::OpenFace => Input::OpenFace(path.to_path_buf()),
    };
    Ok((input, format))
}

/// The points of `frame` by vertex, as `Vec2`s.
fn measured(points: &FramePoints) -> BTreeMap<u32, Vec2> {
    points.points_px.iter().map(|(&v, &p)| (v, Vec2::from(p))).collect()
}

/// A frame's measured points and the projection its estimate gives.
fn fitted(frame: &EstimatedFrame) -> FittedPoints {
    let fit = ImageProjection::from_regenerated(&frame.result.surface_cm, &frame.result.regenerated_px)
        .map_or(Fit::None, Fit::Estimated);
    (measured(&frame.points), fit)
}

/// Estimates the expression of the photograph pair: from the markers in `neutral` and
/// `expression`, or from `landmarks` (its first frame with points is the neutral
/// photograph's, its last the expression's) when given.
pub fn estimate_photos(
    model: &Model,
    backend: gpu::Backend,
    neutral: &image::RgbImage,
    expression: &image::RgbImage,
    landmarks: Option<&Path>,
    progress: &mut dyn Progress,
) -> Result<PhotoEstimate> {
    let read = ReadOptions::default();
    let (input, neutral_frame) = match landmarks {
        Some(path) => {
            let (input, format) = landmark_input(path)?;
            (input, first_frame(path, format, model, &read)?)
        }
        None => {
            let frames = vec![(0, neutral.clone()), (1, expression.clone())];
            (Input::Images { name: "the photographs".into(), frames }, 0)
        }
    };
    let params = params_for(model, &input, &read, neutral_frame)?;
    let estimation = Estimation::open(model.clone(), input, &read, &params, backend)?;
    let Estimated { frames, missing } = estimation.collect(progress)?;
    let (Some(first), Some(last)) = (frames.first(), frames.last()) else {
        bail!("no photograph could be estimated");
    };
    if frames.len() < 2 || last.points.frame == neutral_frame {
        let why = missing.last().map_or(String::new(), |(_, _, reason)| format!(": {reason}"));
        bail!("the expression could not be estimated{why}");
    }
    Ok(PhotoEstimate {
        neutral: fitted(first),
        expression: fitted(last),
        muscles: last.result.muscles.clone(),
        feature_error_px: last.result.feature_error_px,
    })
}

/// The tracks file that makes a frames folder markerless: the neutral frame's landmarks
/// (e.g. `tools/landmarks.py --neutral-only`), inside the folder.
pub const NEUTRAL_POINTS_FILE: &str = "neutral.csv";

/// What a sequence path is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SequenceSource {
    /// A folder `estimate` wrote.
    ResultFolder(PathBuf),
    /// A folder of frames, or a video, with markers, or with neither markers nor a neutral
    /// points file: then MediaPipe's landmarks are found in every frame, as `estimate` does.
    Frames(PathBuf),
    /// A folder of frames, or a video, without markers: the neutral frame's points are in
    /// `neutral` (the folder's [`NEUTRAL_POINTS_FILE`], or `VIDEO_STEM.neutral.csv` beside a
    /// video), followed through the frames by optical flow.
    Markerless {
        /// The frames folder or the video.
        frames: PathBuf,
        /// The neutral frame's tracks file.
        neutral: PathBuf,
    },
    /// A landmark file.
    Landmarks(PathBuf),
}

impl SequenceSource {
    /// What `path` is.
    pub fn of(path: &Path) -> Result<Self> {
        let markerless = |neutral: PathBuf| {
            if neutral.is_file() {
                Self::Markerless { frames: path.to_path_buf(), neutral }
            } else {
                Self::Frames(path.to_path_buf())
            }
        };
        if path.is_dir() {
            if muscle_face::output::is_earlier_result(path, muscle_face::output::ESTIMATE_SCHEMA) {
                return Ok(Self::ResultFolder(path.to_path_buf()));
            }
            return Ok(markerless(path.join(NEUTRAL_POINTS_FILE)));
        }
        if !path.exists() {
            bail!("{}: no such file or folder", path.display());
        }
        if muscle_face::video::is_video(path) {
            let stem = path.file_stem().unwrap_or_default().to_string_lossy();
            return Ok(markerless(path.with_file_name(format!("{stem}.neutral.csv"))));
        }
        Ok(Self::Landmarks(path.to_path_buf()))
    }
}

/// The sequence at `path` on a timeline: estimated from its frames or landmarks, or read from
/// the result folder `estimate` wrote. Marker frames are matched on the neutral frame with
/// `marker_swaps` applied (see [`muscle_face::frames::MarkerSwap`]), and the timeline keeps
/// the matching.
pub fn open_sequence(
    model: &Model,
    backend: gpu::Backend,
    path: &Path,
    marker_swaps: &[muscle_face::frames::MarkerSwap],
    progress: &mut dyn Progress,
) -> Result<Timeline> {
    let name = path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned());
    let mut read = ReadOptions { marker_swaps: marker_swaps.to_vec(), ..ReadOptions::default() };
    let frames_input = |frames: &Path| -> Result<(Input, usize, Vec<PathBuf>)> {
        let input = frames.display().to_string();
        let paths =
            if muscle_face::video::is_video(frames) { Vec::new() } else { muscle_face::frames::list_frames(&input)? };
        Ok((Input::Frames(input), 0, paths))
    };
    let (input, neutral_frame, image_paths) = match SequenceSource::of(path)? {
        SequenceSource::ResultFolder(folder) => return read_result_folder(model, &folder, name),
        SequenceSource::Frames(frames) => {
            // Frames whose neutral frame shows no markers: the face's landmarks.
            read.landmarks_if_no_markers = Some(landmarks::TrackerParams::default());
            frames_input(&frames)?
        }
        SequenceSource::Markerless { frames, neutral } => {
            let limits = ReadLimits::new(model.face.tissue.surface_count());
            read.flow_neutral_points = Some(tracks::read_neutral_points(&neutral, 0, limits)?);
            frames_input(&frames)?
        }
        SequenceSource::Landmarks(file) => {
            let (input, format) = landmark_input(&file)?;
            (input, first_frame(&file, format, model, &read)?, Vec::new())
        }
    };
    let params = params_for(model, &input, &read, neutral_frame)?;
    let fps = params.fps;
    let estimation = Estimation::open(model.clone(), input, &read, &params, backend)?;
    let markers = estimation.neutral_match().map(|result| MarkerMatching {
        source: path.to_path_buf(),
        result: result.clone(),
        picked: [None, None],
        shown: false,
    });
    let Estimated { frames, missing } = estimation.collect(progress)?;
    if frames.is_empty() {
        bail!("{}: no frame could be estimated", path.display());
    }
    let extent = sequence_extent(&image_paths, frames.iter().flat_map(|f| f.points.points_px.values()));
    let frames = frames
        .iter()
        .map(|f| {
            let (measured_px, fit) = fitted(f);
            let image_path = image_paths.get(f.points.frame).cloned();
            TimelineFrame {
                frame: f.points.frame,
                estimated: f.result.muscles.clone(),
                edit: None,
                reference: Reference {
                    label: format!("frame {}", f.points.frame),
                    image: None,
                    extent_px: extent,
                    measured_px,
                    fit,
                },
                image_path,
            }
        })
        .collect();
    let mut timeline = Timeline::new(name, fps, frames, missing);
    timeline.markers = markers;
    timeline.focal_px = params.focal_px;
    Ok(timeline)
}

/// The region shown for a sequence: its first frame's image, else its points.
fn sequence_extent<'a>(image_paths: &[PathBuf], points: impl Iterator<Item = &'a [f32; 2]>) -> [Vec2; 2] {
    if let Some(Ok((width, height))) = image_paths.first().map(image::image_dimensions) {
        return [Vec2::ZERO, Vec2::new(width as f32, height as f32)];
    }
    Reference::points_extent(points.map(|p| Vec2::from(*p)))
}

/// Every frame's points in the tracks file at `path`, by frame number.
fn read_tracks_by_frame(path: &Path, vertex_count: usize) -> Result<BTreeMap<usize, BTreeMap<u32, Vec2>>> {
    let mut reader =
        TracksReader::open(path, ReadLimits { max_gap_frames: usize::MAX, ..ReadLimits::new(vertex_count) })?;
    let mut frames = BTreeMap::new();
    while let Some(frame) = reader.next_frame()? {
        frames.insert(frame.frame, measured(&frame));
    }
    Ok(frames)
}

/// A result folder of `estimate`: its muscle curves, the points it tracked and the points it
/// regenerated (which stay as recorded when a frame is edited), and the input's frames when
/// its report names a folder that is still there.
fn read_result_folder(model: &Model, folder: &Path, name: String) -> Result<Timeline> {
    let names: Vec<String> = model.face.layout.muscles.iter().map(|m| m.name.clone()).collect();
    let rows = tracks::read_muscle_csv(&folder.join("muscles.csv"), &names)?;
    let vertices = model.face.tissue.surface_count();
    let tracked = read_tracks_by_frame(&folder.join("tracked.csv"), vertices)?;
    let regenerated = read_tracks_by_frame(&folder.join("regenerated.csv"), vertices)?;
    let report_path = folder.join("report.json");
    let report: serde_json::Value = std::fs::read_to_string(&report_path)
        .ok()
        .and_then(|text| serde_json::from_str(&text).ok())
        .unwrap_or(serde_json::Value::Null);
    let image_paths = report["input"]
        .as_str()
        .map(PathBuf::from)
        .filter(|input| input.is_dir())
        .and_then(|input| muscle_face::frames::list_frames(&input.display().to_string()).ok())
        .unwrap_or_default();
    let mut missing = Vec::new();
    let mut frames = Vec::new();
    for (frame, muscles) in rows {
        let Some(estimated) = muscles else {
            missing.push((frame, frame, "not estimated (marked in muscles.csv)".to_string()));
            continue;
        };
        let recorded = regenerated.get(&frame).cloned().unwrap_or_default();
        frames.push(TimelineFrame {
            frame,
            estimated,
            edit: None,
            reference: Reference {
                label: format!("frame {frame}"),
                image: None,
                extent_px: [Vec2::ZERO; 2],
                measured_px: tracked.get(&frame).cloned().unwrap_or_default(),
                fit: if recorded.is_empty() { Fit::None } else { Fit::Recorded(recorded) },
            },
            image_path: image_paths.get(frame).cloned(),
        });
    }
    if frames.is_empty() {
        bail!("{}: no estimated frame in muscles.csv", folder.display());
    }
    let extent = sequence_extent(&image_paths, tracked.values().flat_map(|f| f.values()).map(|p| p.as_ref()));
    for frame in &mut frames {
        frame.reference.extent_px = extent;
    }
    Ok(Timeline::new(name, EstimateParams::default().fps, frames, missing))
}

/// The skin of every frame of `muscles` settled in order, each from the last ([`face::WarmStart`];
/// cm, one position per surface vertex). Fails naming the frame that cannot be settled.
pub fn settle_frames(
    face: &Arc<face::Face>,
    backend: gpu::Backend,
    muscles: &[MuscleVector],
    progress: &mut dyn Progress,
) -> Result<Vec<Vec<[f32; 3]>>> {
    progress.start(Some(muscles.len()));
    let mut solver = tissue::Solver::new(face.tissue.clone(), backend);
    let mut warm = face::WarmStart::at_rest(face);
    let n = face.tissue.surface_count();
    let mut frames = Vec::with_capacity(muscles.len());
    for (i, vector) in muscles.iter().enumerate() {
        if progress.should_stop() {
            bail!("stopped");
        }
        let drive = face.drive(vector);
        let mut next = warm.start(face, vector, &drive);
        solver.settle(&mut next, &drive).with_context(|| format!("frame {i} could not be settled"))?;
        frames.push(next.positions_cm[..n].to_vec());
        warm.settled(vector.clone(), &drive, next);
        progress.advance(1);
    }
    progress.finish();
    Ok(frames)
}
