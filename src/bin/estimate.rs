//! Estimates muscle contractions from a face sequence and regenerates the face from them.
//!
//! Inputs (one of):
//! * a folder (its PNG/JPEG files in natural name order), a glob of frames, or a video file
//!   (MP4, MOV, …, decoded by ffmpeg) with coloured markers stuck on the feature points
//!   (`cargo run --release --bin render -- --placement-chart` shows where), or without markers
//!   with `--flow` (the neutral frame's points followed) or `--landmarks` (MediaPipe's face
//!   landmarks found in every frame; `--landmarks-only` writes them and stops);
//! * `--tracks FILE`: 2D tracks, CSV `frame,index,x,y` (px, origin top-left, y down; index =
//!   mesh vertex = MediaPipe landmark for the default face), e.g. MediaPipe Face Mesh output;
//! * `--openface FILE`: OpenFace 2.0 CSV (`x_0..x_67`, `y_0..y_67`).
//!
//! With no input it runs on the shipped real landmark track.
//!
//! Outputs in `--out`: `muscles.csv`, `tracked.csv`, `regenerated.csv`, `report.json`, and for
//! image input `frames/` (regenerated face textured with the neutral frame, and side by side
//! with the input). Everything is written to a temporary folder first and renamed into place.

use anyhow::{Context, Result, bail};
use clap::Parser;
use muscle_face::estimate::{EstimateParams, OneEuroParams};
use muscle_face::fitting::{MIN_STABLE_POINTS, STABLE_VERTICES, Untold};
use muscle_face::pipeline::folder::{self, OutputOptions};
use muscle_face::pipeline::{Estimation, Input, Progress, ReadOptions};
use muscle_face::refine::RefineParams;
use muscle_face::tracks;
use refine_args::RefineArgs;
use std::path::PathBuf;
use std::time::Instant;

#[path = "../refine_args.rs"]
mod refine_args;

#[derive(Parser, Debug)]
#[command(
    about = "Estimate facial muscle contractions from a face sequence and regenerate the face",
    long_about = "Estimate facial muscle contractions from a face sequence and regenerate the face.\n\n\
    Input formats:\n  FRAMES      a folder of PNG/JPEG frames (natural name order; other files ignored), a glob, or a video file (MP4, MOV, M4V, AVI, MKV, WebM, MPEG; decoded by ffmpeg, which must be installed), with green markers on the feature points\n  \
    --tracks    CSV with header frame,index,x,y (px, origin top-left, y down; index = mesh vertex = MediaPipe landmark)\n  \
    --openface  OpenFace 2.0 CSV (x_0..x_67, y_0..y_67)\n  \
    FRAMES --flow --tracks FILE   frames without markers, the neutral frame's points from the tracks file's rows of that frame\n  \
    FRAMES --landmarks   frames without markers, MediaPipe's 468 landmarks found in every frame (its models built in; taken so without --landmarks when the neutral frame shows no marker)\n\n\
    Frame 0 (or --neutral N) must show the neutral face. Without any input, the shipped real landmark track is used."
)]
struct Args {
    /// A folder or glob of PNG/JPEG frames, or a video file (decoded by ffmpeg), with markers
    /// (without, with --flow).
    frames: Option<String>,
    /// 2D tracks CSV (`frame,index,x,y`) instead of images (with --flow: the neutral frame's
    /// points for FRAMES).
    #[arg(long, conflicts_with = "openface")]
    tracks: Option<PathBuf>,
    /// FRAMES have no markers: follow the neutral frame's points through them by optical flow
    /// (pyramidal Lucas–Kanade, each frame registered to the neutral frame). The neutral
    /// frame's points are --tracks' rows of that frame (e.g. one frame of MediaPipe's
    /// landmarks); its other frames are ignored. A point the flow cannot follow is left out
    /// of its frame.
    #[arg(long, requires_all = ["frames", "tracks"])]
    flow: bool,
    /// With --flow: each feature point moves as the weighted mean of the points followed
    /// within this radius of it on the model's face (cm), the paper's §5 masks; 0 takes its
    /// own point. On the rendered real expressions (`out_of_model`, the flow's windows then
    /// weighting every pixel alike) 0.5–2.5 cm left the regenerated face as it was (2.33 px)
    /// with all 468 neutral points given; with the 42 feature points alone 0.5 cm left it
    /// (3.35 px) and 1–2.5 cm made it 0.03–0.14 px worse.
    #[arg(long, value_name = "CM", default_value_t = 0.0, requires = "flow")]
    flow_mask_cm: f32,
    /// FRAMES have no markers: find the face and its 468 landmarks in every frame with
    /// MediaPipe's face detector and landmark model (built in, run in this process), and
    /// estimate from those. Written also as `landmarks.csv`. A frame without a face is
    /// reported as missing. Frames whose neutral frame shows no marker at all are taken this
    /// way without it.
    #[arg(long, requires = "frames", conflicts_with_all = ["tracks", "flow", "openface"])]
    landmarks: bool,
    /// Find the landmarks (as --landmarks does), write them to OUT/landmarks.csv (the tracks
    /// CSV that --tracks reads), and stop.
    #[arg(long, requires = "frames", conflicts_with_all = ["tracks", "flow", "openface"])]
    landmarks_only: bool,
    /// Frames without markers: run the face detector on every frame (MediaPipe's static mode)
    /// instead of following the face from the last frame's landmarks (its video mode).
    #[arg(long)]
    detect_every_frame: bool,
    /// Frames without markers: leave the landmarks as the model gives them, without the One-Euro
    /// filter over time.
    #[arg(long)]
    no_landmark_filter: bool,
    /// OpenFace 2.0 CSV instead of images.
    #[arg(long, conflicts_with_all = ["frames", "tracks"])]
    openface: Option<PathBuf>,
    /// Output folder, default out/<input name>. Written whole when the run succeeds; an
    /// existing folder is replaced only if it is empty or an earlier result.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the output folder even if it holds files that are not an earlier result (never
    /// an output that is or holds the input).
    #[arg(long)]
    force: bool,
    /// The largest gap of frame numbers allowed in a tracks file; a larger one is taken for a
    /// typo and stops the run.
    #[arg(long, default_value_t = tracks::DEFAULT_MAX_GAP_FRAMES, allow_negative_numbers = true)]
    max_gap: usize,
    /// How frames without enough points (absent from the input, too few landmarks or markers,
    /// OpenFace's failures) appear in muscles.csv: `omit` leaves their rows out, `mark` writes
    /// the frame number with empty values. Either way report.json lists them.
    #[arg(long, value_enum, default_value_t = MissingRows::Omit)]
    missing: MissingRows,
    /// OpenFace rows with a lower `confidence` are frames without points.
    #[arg(
        long,
        default_value_t = tracks::DEFAULT_MIN_OPENFACE_CONFIDENCE,
        value_parser = parse_fraction,
        allow_negative_numbers = true
    )]
    min_confidence: f32,
    /// The frame that shows the neutral face.
    #[arg(long, default_value_t = 0)]
    neutral: usize,
    /// Smooth the muscle curves with a One-Euro filter.
    #[arg(long)]
    smooth: bool,
    #[command(flatten)]
    refine: RefineArgs,
    /// Refine against the feature points alone, not every point the input gives (with
    /// MediaPipe's 468 landmarks the refinement fits all of them by default).
    #[arg(long, conflicts_with = "network_only")]
    feature_points_only: bool,
    /// Frames per second of the input (for the filter's time constants and the report).
    #[arg(long, default_value_t = 30.0, value_parser = parse_fps, allow_negative_numbers = true)]
    fps: f32,
    /// Image size WIDTHxHEIGHT of the tracks' source video: points outside it are errors.
    #[arg(long, value_parser = parse_size)]
    image_size: Option<[u32; 2]>,
    /// The camera's focal length in pixels: the head pose is a rigid 3D rotation and translation
    /// seen in perspective, so a turning head is not taken for expression. E.g. the image width
    /// ÷ (2 tan(horizontal field of view ÷ 2)). `auto` (the default for landmark tracks:
    /// --tracks, --openface, the shipped track) estimates it from the tracks as the focal length
    /// under which the stable points move most like one rigid head; a sequence whose head
    /// hardly turns does not tell it and is estimated with the affine camera, as frames and
    /// videos are by default (with --landmarks, `auto` finds every frame's landmarks first and
    /// reads the frames twice). The principal point is the image's centre (--image-size, or the
    /// frames'), or the neutral face's centre without it. `affine` always takes the affine camera.
    #[arg(long, value_parser = parse_focal, allow_negative_numbers = true)]
    focal_px: Option<Focal>,
    /// The camera's principal point X,Y in pixels (with --focal-px; default: the image's
    /// centre, known from the frames or --image-size).
    #[arg(long, value_parser = parse_point, requires = "focal_px")]
    principal_px: Option<[f32; 2]>,
    /// Solver backend: auto, cpu or gpu (overrides MUSCLE_FACE_BACKEND).
    #[arg(long)]
    backend: Option<String>,
    /// Print every frame's row in the table (default: at most 40 rows and the mean).
    #[arg(long)]
    all_rows: bool,
    /// Skip frames that cannot be read instead of stopping (they are listed in the report).
    #[arg(long)]
    skip_bad_frames: bool,
    /// Correct the neutral frame's marker matching: the feature points at vertices A and B
    /// exchange their markers (repeatable, applied in order; report.json's neutral_markers
    /// lists the ambiguous matches to check).
    #[arg(long = "swap-markers", value_name = "A:B", value_parser = parse_swap)]
    swap_markers: Vec<(u32, u32)>,
    /// Do not write the regenerated frames (image input only).
    #[arg(long)]
    no_frames: bool,
}

/// How frames without enough points appear in muscles.csv.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum MissingRows {
    /// Their rows are left out.
    Omit,
    /// Their rows hold the frame number and empty values.
    Mark,
}

impl From<MissingRows> for folder::MissingRows {
    fn from(rows: MissingRows) -> Self {
        match rows {
            MissingRows::Omit => Self::Omit,
            MissingRows::Mark => Self::Mark,
        }
    }
}

/// The largest image side `--image-size` takes (px).
const MAX_IMAGE_SIDE_PX: u32 = 100_000;

fn parse_size(text: &str) -> Result<[u32; 2], String> {
    let (w, h) = text.split_once('x').ok_or("expected WIDTHxHEIGHT, e.g. 640x360")?;
    let side = |t: &str, name: &str| -> Result<u32, String> {
        match t.trim().parse::<u32>() {
            Ok(v) if (1..=MAX_IMAGE_SIDE_PX).contains(&v) => Ok(v),
            _ => Err(format!("the {name} '{t}' is not a whole number of pixels from 1 to {MAX_IMAGE_SIDE_PX}")),
        }
    };
    Ok([side(w, "width")?, side(h, "height")?])
}

fn parse_fps(text: &str) -> Result<f32, String> {
    match text.trim().parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 100_000.0 => Ok(v),
        _ => Err(format!("'{text}' is not a frame rate: give frames per second above 0, e.g. 30")),
    }
}

/// `--focal-px`: pixels, estimated from the sequence, or none (the affine camera).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Focal {
    Px(f32),
    Auto,
    Affine,
}

fn parse_focal(text: &str) -> Result<Focal, String> {
    match text.trim() {
        "auto" => return Ok(Focal::Auto),
        "affine" => return Ok(Focal::Affine),
        _ => {}
    }
    match text.trim().parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 1e6 => Ok(Focal::Px(v)),
        _ => Err(format!("'{text}' is not a focal length: give pixels above 0, e.g. 600, auto or affine")),
    }
}

/// The focal length and principal point `--focal-px auto` estimates from `input`'s landmark
/// frames, or `None` (with a notice) when the sequence does not tell them.
fn auto_focal(
    args: &Args,
    model: &muscle_face::estimate::Model,
    input: &Input,
    read: &ReadOptions,
) -> Result<Option<(f32, [f32; 2])>> {
    if matches!(input, Input::Frames(_)) && read.landmarks.is_some() {
        eprintln!("looking for the focal length in every frame's landmarks first (the frames are read twice)");
    }
    let found =
        muscle_face::pipeline::focal_from_landmarks(model, input, read, args.neutral, args.principal_px, args.fps)?;
    let Some(found) = found else {
        bail!(
            "--focal-px auto estimates the focal length from landmarks: give --tracks, --openface or --landmarks (or a number of pixels)"
        );
    };
    let [x, y] = found.principal_px;
    let whose = if found.principal_from_face { ": the neutral face's centre, without --image-size" } else { "" };
    match found.estimate.focal_px {
        Some(focal) => {
            eprintln!("focal length from the sequence: {focal:.0} px (principal point {x:.1}, {y:.1} px{whose})")
        }
        None => {
            let best_px = found.estimate.best_px;
            let why = match found.estimate.untold {
                Some(Untold::TooFewStablePoints { found }) => format!(
                    "its neutral frame shows {found} of the nose's and the face edge's {} stable points, fewer than {MIN_STABLE_POINTS}",
                    STABLE_VERTICES.len()
                ),
                Some(Untold::LeastAtShortest) => format!(
                    "its stable points fit ever better down to the shortest focal length tried, {best_px:.0} px: they move unlike one rigid head"
                ),
                Some(Untold::NoGain) | None => format!(
                    "its head hardly turns: the best, {best_px:.0} px, explains the points no better than a long lens"
                ),
            };
            eprintln!("notice: the sequence does not tell the focal length ({why}); the affine head pose is used")
        }
    }
    Ok(found.estimate.focal_px.map(|focal| (focal, found.principal_px)))
}

fn parse_point(text: &str) -> Result<[f32; 2], String> {
    let (x, y) = text.split_once(',').ok_or("expected X,Y in pixels, e.g. 320,240")?;
    let coordinate = |t: &str| match t.trim().parse::<f32>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("'{t}' is not a coordinate in pixels")),
    };
    Ok([coordinate(x)?, coordinate(y)?])
}

fn parse_swap(text: &str) -> Result<(u32, u32), String> {
    let (a, b) = text.split_once(':').ok_or("expected two vertices A:B, e.g. 61:291")?;
    let vertex = |t: &str| t.trim().parse::<u32>().map_err(|_| format!("'{t}' is not a vertex number"));
    Ok((vertex(a)?, vertex(b)?))
}

fn parse_fraction(text: &str) -> Result<f32, String> {
    match text.trim().parse::<f32>() {
        Ok(v) if (0.0..=1.0).contains(&v) => Ok(v),
        _ => Err(format!("'{text}' is not a confidence from 0 to 1")),
    }
}

fn main() {
    muscle_face::output::catch_interrupts();
    if let Err(error) = run() {
        eprintln!("error: {error:#}");
        std::process::exit(if muscle_face::output::interrupted() { 130 } else { 1 });
    }
}

/// A bar with the time left when the frame count is known, a spinner for a streamed tracks
/// file; stops the run on an interrupt.
struct Bar(indicatif::ProgressBar);

impl Progress for Bar {
    fn start(&mut self, frames: Option<usize>) {
        self.0 = match frames {
            Some(frames) => indicatif::ProgressBar::new(frames as u64).with_style(
                indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames {per_sec} {eta} left {msg}")
                    .expect("valid template"),
            ),
            None => indicatif::ProgressBar::new_spinner().with_style(
                indicatif::ProgressStyle::with_template("{spinner} {pos} frames {per_sec} {msg}")
                    .expect("valid template"),
            ),
        };
    }

    fn advance(&mut self, frames: usize) {
        self.0.inc(frames as u64);
    }

    fn should_stop(&self) -> bool {
        muscle_face::output::interrupted()
    }

    fn finish(&mut self) {
        self.0.finish_and_clear();
    }
}

/// `--landmarks-only`: the landmarks of every frame into OUT/landmarks.csv.
fn landmarks_only(args: &Args, input: String, params: landmarks::TrackerParams, started: Instant) -> Result<()> {
    let read = ReadOptions { skip_bad_frames: args.skip_bad_frames, ..ReadOptions::default() };
    let mut bar = Bar(indicatif::ProgressBar::hidden());
    let muscle_face::pipeline::LandmarkTracks { frames, info, skipped, .. } =
        muscle_face::pipeline::landmark_tracks(input, params, &read, args.fps, &|_| {}, &mut bar)?;
    let out_dir = args.out.clone().unwrap_or_else(|| info.default_out.clone());
    let inputs: Vec<&std::path::Path> = info.paths.iter().map(PathBuf::as_path).collect();
    let staging =
        muscle_face::output::Staging::new(&out_dir, &inputs, args.force, muscle_face::output::ESTIMATE_SCHEMA)?;
    let mut csv = tracks::TRACKS_CSV_HEADER.to_string();
    for frame in &frames {
        csv += &tracks::tracks_csv_rows(frame.frame, frame.points_px.iter().map(|(&v, &p)| (v, Some(p))));
    }
    staging.write(folder::LANDMARKS_CSV, csv.as_bytes())?;
    staging.commit()?;
    let faceless: Vec<usize> = frames.iter().filter(|f| f.points_px.is_empty()).map(|f| f.frame).collect();
    let seconds = started.elapsed().as_secs_f64();
    println!(
        "input: {} ({} frames, {} with a face, {} skipped as unreadable)",
        info.name,
        frames.len(),
        frames.len() - faceless.len(),
        skipped.len()
    );
    if !faceless.is_empty() {
        let listed: Vec<String> = faceless.iter().take(20).map(|k| k.to_string()).collect();
        let more = if faceless.len() > 20 { format!(" … and {} more", faceless.len() - 20) } else { String::new() };
        eprintln!("warning: no face found in frames {}{more}; they have no rows", listed.join(", "));
    }
    println!(
        "{} frames in {seconds:.2} s ({:.0} frames/s, the models' loading included); landmarks in {}",
        frames.len(),
        frames.len() as f64 / seconds.max(1e-9),
        out_dir.join(folder::LANDMARKS_CSV).display()
    );
    Ok(())
}

fn run() -> Result<()> {
    let args = Args::parse();
    let request = match &args.backend {
        Some(backend) => gpu::BackendRequest::parse(backend)?,
        None => gpu::BackendRequest::from_env()?,
    };
    run_with(args, request)
}

fn run_with(args: Args, request: gpu::BackendRequest) -> Result<()> {
    let started = Instant::now();
    let model = muscle_face::default_model()?;
    if args.frames.is_some() && args.tracks.is_some() && !args.flow {
        bail!(
            "give one input: FRAMES or --tracks (both together with --flow: frames without markers, the neutral frame's points from the tracks)"
        );
    }
    let finds_landmarks = args.landmarks || args.landmarks_only;
    if (args.detect_every_frame || args.no_landmark_filter) && (args.tracks.is_some() || args.openface.is_some()) {
        bail!(
            "--detect-every-frame and --no-landmark-filter go with frames or a video, not with --tracks or --openface"
        );
    }
    let tracker_params = landmarks::TrackerParams {
        detect_every_frame: args.detect_every_frame,
        filter: (!args.no_landmark_filter).then(landmarks::LandmarkFilter::default),
        ..landmarks::TrackerParams::default()
    };
    if let (true, Some(frames)) = (args.landmarks_only, &args.frames) {
        return landmarks_only(&args, frames.clone(), tracker_params, started);
    }
    let flow_neutral_points = match (&args.tracks, args.flow) {
        (Some(path), true) => {
            let limits = tracks::ReadLimits {
                max_gap_frames: args.max_gap,
                ..tracks::ReadLimits::new(model.face.tissue.surface_count())
            };
            Some(
                tracks::read_neutral_points(path, args.neutral, limits)
                    .context("the neutral frame for --flow is --neutral's (0 unless given)")?,
            )
        }
        _ => None,
    };
    let input = if let (Some(frames), true) = (&args.frames, args.flow) {
        Input::Frames(frames.clone())
    } else if let Some(path) = &args.tracks {
        Input::Tracks(path.clone())
    } else if let Some(path) = &args.openface {
        Input::OpenFace(path.clone())
    } else if let Some(frames) = &args.frames {
        Input::Frames(frames.clone())
    } else {
        let name = muscle_face::assets::Assets::from_env().read(muscle_face::assets::REAL_TRACK)?.name;
        eprintln!("no input given: using the shipped real landmark track {name}");
        Input::BuiltInTrack
    };
    let read = ReadOptions {
        max_gap_frames: args.max_gap,
        min_openface_confidence: args.min_confidence,
        image_size_px: args.image_size,
        skip_bad_frames: args.skip_bad_frames,
        keep_images: !args.no_frames,
        marker_swaps: args.swap_markers.clone(),
        flow_neutral_points,
        flow_mask_radius_cm: args.flow_mask_cm,
        landmarks: finds_landmarks.then_some(tracker_params),
        // Frames read for markers whose neutral frame shows none: the face's landmarks.
        landmarks_if_no_markers: (!args.flow).then_some(tracker_params),
    };
    let landmark_tracks = matches!(input, Input::Tracks(_) | Input::OpenFace(_) | Input::BuiltInTrack);
    // The search reads a tracks file before the estimate does: a pipe can be read once.
    let once = match &input {
        Input::Tracks(path) | Input::OpenFace(path) => (path.exists() && !path.is_file()).then_some(path),
        _ => None,
    };
    let auto = match (args.focal_px, once) {
        (Some(Focal::Auto), Some(path)) => {
            bail!(
                "--focal-px auto reads the tracks twice, and {} is not a file that can be: give --focal-px affine or a number of pixels",
                path.display()
            )
        }
        (Some(Focal::Auto), None) => true,
        (None, Some(path)) => {
            eprintln!(
                "notice: {} is not a file that can be read twice (a pipe?): the focal length is not looked for, and the affine head pose is used",
                path.display()
            );
            false
        }
        (None, None) => landmark_tracks,
        (Some(Focal::Px(_) | Focal::Affine), _) => false,
    };
    let camera = match args.focal_px {
        Some(Focal::Px(focal)) => Some((focal, args.principal_px)),
        _ if auto => auto_focal(&args, &model, &input, &read)?.map(|(focal, principal)| (focal, Some(principal))),
        _ => None,
    };
    let params = EstimateParams {
        neutral_frame: args.neutral,
        fps: args.fps,
        smoothing: args.smooth.then(OneEuroParams::default),
        refinement: args.refine.params(RefineParams {
            other_points_weight: if args.feature_points_only {
                0.0
            } else {
                RefineParams::default().other_points_weight
            },
            ..RefineParams::default()
        }),
        focal_px: camera.map(|(focal, _)| focal),
        principal_px: camera.and_then(|(_, principal)| principal),
        ..EstimateParams::default()
    };
    let backend = gpu::Backend::resolve(request, |notice| eprintln!("notice: {notice}"))?;
    let estimation = Estimation::open(model, input, &read, &params, backend)?;
    let input_name = estimation.input().name.clone();
    let backend_name = estimation.sequence().backend_name();
    let fit = estimation.sequence().fit().clone();
    let options = OutputOptions {
        out_dir: args.out.clone().unwrap_or_else(|| estimation.input().default_out.clone()),
        force: args.force,
        missing_rows: args.missing.into(),
        write_frames: !args.no_frames,
    };
    let summary = folder::write_folder(estimation, &options, &mut Bar(indicatif::ProgressBar::hidden()), started)?;
    let rows = &summary.rows;

    println!("input: {input_name} ({} frames estimated, neutral frame {})", rows.len(), args.neutral);
    println!(
        "neutral fit on {} points: residual {:.2} px after pose and scale, {:.2} px after the face's proportions",
        fit.points, fit.similarity_residual_px, fit.affine_residual_px
    );
    println!();
    println!("| frame | feature-point error (px) | points | solver steps |");
    println!("|---|---|---|---|");
    let stride = if args.all_rows { 1 } else { rows.len().div_ceil(40).max(1) };
    for row in rows.iter().step_by(stride) {
        println!(
            "| {} | {:.2} | {} | {} |",
            row.frame, row.feature_error_px, row.feature_points_seen, row.solver_steps
        );
    }
    println!("| mean | {:.2} | | |", summary.mean_feature_error_px);
    println!();
    let missing = &summary.missing;
    if missing.count > 0 {
        eprintln!(
            "warning: {} frames were not estimated ({} in muscles.csv; report.json lists them under missing_frames):",
            missing.count,
            match args.missing {
                MissingRows::Omit => "their rows are left out",
                MissingRows::Mark => "their rows are marked with empty values",
            }
        );
        for (first, last, reason) in missing.runs.iter().take(5) {
            let frames = if first == last { format!("frame {first}") } else { format!("frames {first}–{last}") };
            eprintln!("  {frames}: {reason}");
        }
        if missing.runs.len() > 5 {
            eprintln!("  … and {} more runs", missing.runs.len() - 5);
        }
    }
    if !summary.unreliable.is_empty() {
        eprintln!(
            "warning: {} frames are estimated but unreliable (report.json lists them under unreliable_frames):",
            summary.unreliable.len()
        );
        for (frame, reason) in summary.unreliable.iter().take(5) {
            eprintln!("  frame {frame}: {reason}");
        }
        if summary.unreliable.len() > 5 {
            eprintln!("  … and {} more", summary.unreliable.len() - 5);
        }
    }
    if !summary.at_full_contraction.is_empty() {
        let listed: Vec<String> =
            summary.at_full_contraction.iter().take(6).map(|(name, frames)| format!("{name} {frames}")).collect();
        let more = summary.at_full_contraction.len().saturating_sub(6);
        eprintln!(
            "notice: muscles at full contraction, where the face may move further than the model reaches (frames of {}; report.json's frames_at_full_contraction): {}{}",
            rows.len(),
            listed.join(", "),
            if more > 0 { format!(" and {more} more") } else { String::new() }
        );
    }
    println!(
        "{} frames in {:.2} s ({:.0} frames/s, backend {backend_name})",
        rows.len(),
        summary.frames_s,
        rows.len() as f64 / summary.frames_s.max(1e-9),
    );
    let frames_note = if summary.wrote_frames { ", frames/" } else { "" };
    let landmarks_note = if summary.wrote_landmarks { ", landmarks.csv" } else { "" };
    println!(
        "results in {}/ (muscles.csv, aus.csv, tracked.csv{landmarks_note}, regenerated.csv, report.json{frames_note})",
        summary.out_dir.display()
    );
    Ok(())
}
