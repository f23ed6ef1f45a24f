//! Estimates muscle contractions from a face sequence and regenerates the face from them.
//!
//! Inputs (one of):
//! * a folder (its PNG/JPEG files in natural name order) or a glob of frames with coloured
//!   markers stuck on the feature points (`cargo run --release --bin render -- --placement-chart`
//!   shows where);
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
use muscle_face::estimate::{FrameInput, Model, OneEuroParams, Sequence};
use muscle_face::tracks::{FramePoints, TracksReader, read_openface};
use muscle_face::{frames, tracks};
use rayon::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Frames estimated together: their tissue settles run as one batch over the threads.
const FRAMES_PER_BATCH: usize = 16;

#[derive(Parser, Debug)]
#[command(
    about = "Estimate facial muscle contractions from a face sequence and regenerate the face",
    long_about = "Estimate facial muscle contractions from a face sequence and regenerate the face.\n\n\
    Input formats:\n  FRAMES      a folder of PNG/JPEG frames (natural name order; other files ignored) or a glob, with green markers on the feature points\n  \
    --tracks    CSV with header frame,index,x,y (px, origin top-left, y down; index = mesh vertex = MediaPipe landmark)\n  \
    --openface  OpenFace 2.0 CSV (x_0..x_67, y_0..y_67)\n\n\
    Frame 0 (or --neutral N) must show the neutral face. Without any input, the shipped real landmark track is used."
)]
struct Args {
    /// A folder or glob of PNG/JPEG frames with markers.
    frames: Option<String>,
    /// 2D tracks CSV (`frame,index,x,y`) instead of images.
    #[arg(long, conflicts_with_all = ["frames", "openface"])]
    tracks: Option<PathBuf>,
    /// OpenFace 2.0 CSV instead of images.
    #[arg(long, conflicts_with_all = ["frames", "tracks"])]
    openface: Option<PathBuf>,
    /// Output folder (replaced atomically when the run succeeds).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The frame that shows the neutral face.
    #[arg(long, default_value_t = 0)]
    neutral: usize,
    /// Smooth the muscle curves with a One-Euro filter.
    #[arg(long)]
    smooth: bool,
    /// Take the region networks' estimate as it is, as the paper does, instead of refining it
    /// against the measured points (faster, about twice the feature-point error).
    #[arg(long)]
    network_only: bool,
    /// Frames per second of the input (for the filter's time constants and the report).
    #[arg(long, default_value_t = 30.0)]
    fps: f32,
    /// Image size WIDTHxHEIGHT of the tracks' source video: points outside it are errors.
    #[arg(long, value_parser = parse_size)]
    image_size: Option<[u32; 2]>,
    /// Solver backend: auto, cpu or gpu (overrides MUSCLE_FACE_BACKEND).
    #[arg(long)]
    backend: Option<String>,
    /// Print every frame's row in the table (default: at most 40 rows and the mean).
    #[arg(long)]
    all_rows: bool,
    /// Skip frames that cannot be read instead of stopping (they are listed in the report).
    #[arg(long)]
    skip_bad_frames: bool,
    /// Do not write the regenerated frames (image input only).
    #[arg(long)]
    no_frames: bool,
}

fn parse_size(text: &str) -> Result<[u32; 2], String> {
    let (w, h) = text.split_once('x').ok_or("expected WIDTHxHEIGHT, e.g. 640x360")?;
    Ok([w.parse().map_err(|_| "bad width")?, h.parse().map_err(|_| "bad height")?])
}

fn main() {
    if let Err(error) = run() {
        eprintln!("error: {error:#}");
        std::process::exit(1);
    }
}

/// One frame's output, made before it is written: its CSV rows, and its regenerated and
/// side-by-side frames as PNG files when images came in.
struct FrameOutput {
    muscles_row: String,
    tracked_rows: String,
    regenerated_rows: String,
    images: Option<(Vec<u8>, Vec<u8>)>,
}

/// Where a run's files go until it succeeds.
struct Staging {
    final_dir: PathBuf,
    temporary: PathBuf,
}

impl Staging {
    fn new(final_dir: &Path) -> Result<Self> {
        let parent = final_dir.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        std::fs::create_dir_all(parent)
            .with_context(|| format!("cannot create the output folder's parent {}", parent.display()))?;
        let name = final_dir.file_name().context("the output folder needs a name")?.to_string_lossy().into_owned();
        let temporary = parent.join(format!(".{name}.partial-{}", std::process::id()));
        if temporary.exists() {
            std::fs::remove_dir_all(&temporary).ok();
        }
        std::fs::create_dir_all(&temporary)
            .with_context(|| format!("cannot write to the output folder {}", parent.display()))?;
        Ok(Self { final_dir: final_dir.to_path_buf(), temporary })
    }

    fn path(&self, name: &str) -> PathBuf {
        self.temporary.join(name)
    }

    /// Moves the finished folder into place; an earlier result is replaced only now.
    fn commit(self) -> Result<()> {
        let old = self.final_dir.with_extension(format!("old-{}", std::process::id()));
        if self.final_dir.exists() {
            std::fs::rename(&self.final_dir, &old)
                .with_context(|| format!("cannot replace {}", self.final_dir.display()))?;
        }
        std::fs::rename(&self.temporary, &self.final_dir)
            .with_context(|| format!("cannot create {}", self.final_dir.display()))?;
        if old.exists() {
            std::fs::remove_dir_all(&old).ok();
        }
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if self.temporary.exists() {
            std::fs::remove_dir_all(&self.temporary).ok();
        }
    }
}

/// Frames of coloured markers, tracked from the neutral frame on.
struct MarkerSource {
    paths: Vec<PathBuf>,
    next: usize,
    size: Option<(u32, u32)>,
    tracking: frames::MarkerTracking,
    skip_bad_frames: bool,
    skipped: Vec<String>,
    /// The last frame read, for painting.
    current: Option<image::RgbImage>,
}

impl MarkerSource {
    fn read(&mut self) -> Result<Option<(usize, image::RgbImage)>> {
        while self.next < self.paths.len() {
            let k = self.next;
            self.next += 1;
            match frames::read_frame(&self.paths[k], k) {
                Ok(image) => {
                    let size = (image.width(), image.height());
                    if let Some(first) = self.size
                        && first != size
                    {
                        bail!(
                            "frame {k} ({}): {}×{} px, but the first frame is {}×{} px; all frames must have one size",
                            self.paths[k].display(),
                            size.0,
                            size.1,
                            first.0,
                            first.1
                        );
                    }
                    self.size = Some(size);
                    return Ok(Some((k, image)));
                }
                Err(error) if self.skip_bad_frames => {
                    eprintln!("warning: skipping {error:#}");
                    self.skipped.push(format!("{error:#}"));
                }
                Err(error) => return Err(error.context("use --skip-bad-frames to go on without it")),
            }
        }
        Ok(None)
    }

    fn next_frame(&mut self) -> Result<Option<FramePoints>> {
        let Some((k, image)) = self.read()? else { return Ok(None) };
        let view = markers::RgbView::new(image.width() as usize, image.height() as usize, image.as_raw())?;
        let points_px =
            self.tracking.track(view).with_context(|| format!("frame {k} ({})", self.paths[k].display()))?;
        self.current = Some(image);
        Ok(Some(FramePoints { frame: k, points_px }))
    }
}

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

    fn image(&self) -> Option<&image::RgbImage> {
        match self {
            Source::Markers(source) => source.current.as_ref(),
            _ => None,
        }
    }

    /// How many frames are left to read, when it is known (a tracks file is streamed).
    fn remaining(&self) -> Option<usize> {
        match self {
            Source::Tracks(_) => None,
            Source::Frames(frames) => Some(frames.len()),
            Source::Markers(source) => Some(source.paths.len() - source.next),
        }
    }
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
    let face = muscle_face::default_face()?;
    let features = muscle_face::default_feature_points(&face)?;
    let estimator = muscle_face::load_estimator(&face, &features)?;
    let camera = muscle_face::default_camera()?;
    let backend = gpu::Backend::resolve(request, |notice| eprintln!("notice: {notice}"))?;
    let solver = tissue::Solver::new(face.tissue.clone(), backend);
    let vertex_count = face.tissue.surface_count();

    let (mut source, input_name, default_out) = if let Some(path) = &args.tracks {
        (
            Source::Tracks(TracksReader::open(path, vertex_count, args.image_size)?),
            path.display().to_string(),
            stem_out(path),
        )
    } else if let Some(path) = &args.openface {
        (Source::Frames(read_openface(path)?.into_iter()), path.display().to_string(), stem_out(path))
    } else if let Some(input) = &args.frames {
        let paths = frames::list_frames(input)?;
        let source = MarkerSource {
            paths,
            next: 0,
            size: None,
            tracking: frames::MarkerTracking::new(&face, &features, &camera),
            skip_bad_frames: args.skip_bad_frames,
            skipped: Vec::new(),
            current: None,
        };
        let name = Path::new(input.trim_end_matches('/'))
            .file_name()
            .map_or("frames".into(), |n| n.to_string_lossy().into_owned());
        (Source::Markers(Box::new(source)), input.clone(), PathBuf::from("out").join(name))
    } else {
        let path = muscle_face::assets_dir().join("samples/real-smile-mediapipe-landmarks.csv");
        eprintln!("no input given: using the shipped real landmark track {}", path.display());
        (
            Source::Tracks(TracksReader::open(&path, vertex_count, Some([640, 360]))?),
            path.display().to_string(),
            PathBuf::from("out/real-smile"),
        )
    };
    let out_dir = args.out.clone().unwrap_or(default_out);
    let staging = Staging::new(&out_dir)?;

    // Frames before the neutral one are read past; the neutral frame starts the sequence.
    let mut skipped = Vec::new();
    let neutral = loop {
        match source.next()? {
            Some(frame) if frame.frame == args.neutral => break frame,
            Some(frame) if frame.frame < args.neutral => skipped.push(frame),
            Some(frame) => {
                bail!("{input_name}: the neutral frame {} is missing (next frame is {})", args.neutral, frame.frame)
            }
            None => bail!("{input_name}: no frame {} (the neutral frame) in the input", args.neutral),
        }
    };
    let smoothing = args.smooth.then(OneEuroParams::default);
    let model = Model { face: &face, features: &features, estimator: &estimator, camera: &camera };
    let mut sequence = Sequence::start(model, solver, neutral.frame, &neutral.points_px, smoothing)
        .with_context(|| format!("{input_name}: fitting the face to the neutral frame"))?;
    if args.network_only {
        sequence = sequence.network_only();
    }

    let mut muscles_csv = std::io::BufWriter::new(std::fs::File::create(staging.path("muscles.csv"))?);
    muscles_csv.write_all(tracks::muscle_csv_header(&face).as_bytes())?;
    let mut tracked_csv = std::io::BufWriter::new(std::fs::File::create(staging.path("tracked.csv"))?);
    tracked_csv.write_all(tracks::TRACKS_CSV_HEADER.as_bytes())?;
    let mut regenerated_csv = std::io::BufWriter::new(std::fs::File::create(staging.path("regenerated.csv"))?);
    regenerated_csv.write_all(tracks::TRACKS_CSV_HEADER.as_bytes())?;

    // A bar with the time left when the frame count is known (the neutral frame is in hand),
    // a spinner for a streamed tracks file.
    let progress = match source.remaining() {
        Some(left) => indicatif::ProgressBar::new(left as u64 + 1).with_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames {per_sec} {eta} left {msg}")
                .expect("valid template"),
        ),
        None => indicatif::ProgressBar::new_spinner().with_style(
            indicatif::ProgressStyle::with_template("{spinner} {pos} frames {per_sec} {msg}").expect("valid template"),
        ),
    };
    let mut rows: Vec<(usize, f32, usize, u32)> = Vec::new();
    let solve_started = Instant::now();
    let neutral_image = source.image().cloned();
    let write_frames = neutral_image.is_some() && !args.no_frames;
    if write_frames {
        std::fs::create_dir_all(staging.path("frames"))?;
    }
    let depth: Vec<f32> = face.tissue.surface.positions_cm.iter().map(|p| p[2]).collect();
    let texture_px = sequence.neutral_image_px();
    let mut pending = Some(neutral);
    let mut previous_frame = None;
    // Frames are estimated FRAMES_PER_BATCH at a time, so their settles share the threads.
    let mut batch: Vec<(FramePoints, Option<image::RgbImage>)> = Vec::with_capacity(FRAMES_PER_BATCH);
    loop {
        let next = match pending.take() {
            Some(f) => Some(f),
            None => source.next()?,
        };
        let finished = next.is_none();
        if let Some(frame) = next {
            if previous_frame.is_some_and(|p| frame.frame <= p) {
                bail!("{input_name}: frame {} comes after frame {}", frame.frame, previous_frame.unwrap_or(0));
            }
            previous_frame = Some(frame.frame);
            let image = if write_frames { source.image().cloned() } else { None };
            batch.push((frame, image));
        }
        if batch.len() == FRAMES_PER_BATCH || (finished && !batch.is_empty()) {
            let results = {
                let inputs: Vec<FrameInput> = batch
                    .iter()
                    .map(|(f, _)| FrameInput {
                        frame: f.frame,
                        points: &f.points_px,
                        time_s: f.frame as f32 / args.fps,
                    })
                    .collect();
                sequence.frames(&inputs).with_context(|| input_name.clone())?
            };
            // Each frame's rows and images are made in parallel, then written in order.
            let outputs = batch
                .par_drain(..)
                .zip(results.par_iter())
                .map(|((frame, input_image), result)| -> Result<FrameOutput> {
                    let tracked = frame.points_px.iter().map(|(&v, &p)| (v, Some(p)));
                    let regenerated = (0u32..).zip(result.regenerated_px.iter().map(|p| p.map(|p| p.to_array())));
                    let images = match (&neutral_image, &input_image) {
                        (Some(texture), Some(input)) => {
                            // Painted over the input frame, so what the regenerated face does not
                            // cover is the scene as it is now rather than the neutral face.
                            let mut canvas = input.clone();
                            frames::paint_face(
                                &mut canvas,
                                texture,
                                &face.tissue.surface.triangles,
                                &depth,
                                &texture_px,
                                &result.regenerated_px,
                            );
                            let mut side = image::RgbImage::new(2 * input.width(), input.height());
                            image::imageops::replace(&mut side, input, 0, 0);
                            image::imageops::replace(&mut side, &canvas, input.width() as i64, 0);
                            Some((frames::png_bytes(&canvas)?, frames::png_bytes(&side)?))
                        }
                        _ => None,
                    };
                    Ok(FrameOutput {
                        muscles_row: tracks::muscle_csv_row(frame.frame, &result.muscles),
                        tracked_rows: tracks::tracks_csv_rows(frame.frame, tracked),
                        regenerated_rows: tracks::tracks_csv_rows(frame.frame, regenerated),
                        images,
                    })
                })
                .collect::<Result<Vec<_>>>()?;
            for (output, result) in outputs.into_iter().zip(&results) {
                muscles_csv.write_all(output.muscles_row.as_bytes())?;
                tracked_csv.write_all(output.tracked_rows.as_bytes())?;
                regenerated_csv.write_all(output.regenerated_rows.as_bytes())?;
                if let Some((regenerated_png, side_by_side_png)) = output.images {
                    std::fs::write(
                        staging.path(&format!("frames/regenerated_{:04}.png", result.frame)),
                        regenerated_png,
                    )?;
                    std::fs::write(
                        staging.path(&format!("frames/side_by_side_{:04}.png", result.frame)),
                        side_by_side_png,
                    )?;
                }
                rows.push((result.frame, result.feature_error_px, result.feature_points_seen, result.solver_steps));
                progress.inc(1);
            }
        }
        if finished {
            break;
        }
    }
    progress.finish_and_clear();
    let solve_s = solve_started.elapsed().as_secs_f64();
    muscles_csv.flush()?;
    tracked_csv.flush()?;
    regenerated_csv.flush()?;

    let mean_error = rows.iter().map(|r| r.1).sum::<f32>() / rows.len().max(1) as f32;
    let fit = sequence.fit();
    let report = serde_json::json!({
        "input": input_name,
        "frames": rows.len(),
        "neutral_frame": args.neutral,
        "frames_before_neutral_ignored": skipped.len(),
        "backend": sequence.backend_name(),
        "neutral_fit": {
            "points": fit.points,
            "missing_feature_points": fit.missing_feature_points,
            "interpolated_feature_points": fit.interpolated_feature_points,
            "similarity_residual_px": fit.similarity_residual_px,
            "affine_residual_px": fit.affine_residual_px,
        },
        "mean_feature_point_error_px": mean_error,
        "per_frame": rows.iter().map(|r| serde_json::json!({"frame": r.0, "feature_point_error_px": r.1, "feature_points_seen": r.2, "solver_steps": r.3})).collect::<Vec<_>>(),
        "seconds": {"total": started.elapsed().as_secs_f64(), "frames": solve_s},
        "frames_per_second": rows.len() as f64 / solve_s.max(1e-9),
        "smoothing": args.smooth,
        "refined": !args.network_only,
        "skipped_frames": match &source { Source::Markers(m) => m.skipped.clone(), _ => Vec::new() },
    });
    std::fs::write(staging.path("report.json"), serde_json::to_string_pretty(&report)?)?;
    staging.commit()?;

    println!("input: {input_name} ({} frames, neutral frame {})", rows.len(), args.neutral);
    println!(
        "neutral fit on {} points: residual {:.2} px after pose and scale, {:.2} px after the face's proportions",
        fit.points, fit.similarity_residual_px, fit.affine_residual_px
    );
    println!();
    println!("| frame | feature-point error (px) | points | solver steps |");
    println!("|---|---|---|---|");
    let stride = if args.all_rows { 1 } else { rows.len().div_ceil(40).max(1) };
    for row in rows.iter().step_by(stride) {
        println!("| {} | {:.2} | {} | {} |", row.0, row.1, row.2, row.3);
    }
    println!("| mean | {mean_error:.2} | | |");
    println!();
    println!(
        "{} frames in {:.2} s ({:.0} frames/s, backend {})",
        rows.len(),
        solve_s,
        rows.len() as f64 / solve_s.max(1e-9),
        sequence.backend_name()
    );
    let frames_note = if write_frames { ", frames/" } else { "" };
    println!("results in {}/ (muscles.csv, tracked.csv, regenerated.csv, report.json{frames_note})", out_dir.display());
    Ok(())
}

fn stem_out(path: &Path) -> PathBuf {
    PathBuf::from("out").join(path.file_stem().map_or("estimate".into(), |s| s.to_string_lossy().into_owned()))
}
