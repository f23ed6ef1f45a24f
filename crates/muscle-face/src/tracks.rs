//! The tracks format (`frame,index,x,y`; pixels, origin top-left, y down; one row per point
//! per frame; missing points are missing rows), read as a stream of frames, and OpenFace 2.0's
//! CSV (`x_0..x_67`, `y_0..y_67`) through a 68-point-to-vertex map.

use std::collections::BTreeMap;
use std::io::BufRead;
use std::path::{Path, PathBuf};

/// Coordinates beyond this magnitude (px) are errors: no camera image is that large.
pub const MAX_COORDINATE_PX: f32 = 1e6;

/// A gap of more frame numbers than this between two frames of a file is an error unless the
/// caller allows a larger one: a typo in a frame number would otherwise stand for billions of
/// missing frames. 300 frames is 10 s at 30 frames/s.
pub const DEFAULT_MAX_GAP_FRAMES: usize = 300;

/// Without the image's size, a point farther from its frame's median point than this many
/// times the frame's spread (the median distance of its points from that median point) is an
/// error, and so is a point beyond the image's top or left edge by more than twice the
/// spread. The spread is about a third of the face's height, so these are three face heights
/// and two thirds of one: a landmark tracker does not put a point there, a typo does.
pub const OUTLIER_SPREADS: f32 = 8.0;

/// With the image's size known, a point may lie this share of the image's width (height)
/// beyond its left or right (top or bottom) edge: a landmark tracker places a face's points
/// past the edge when the chin or a cheek leaves the frame (MediaPipe put the chin of py-feat's
/// `WolfgangLanger_Pexels.mp4` 2 px below its 360 px frame). A point further out is an error.
pub const IMAGE_MARGIN_SHARE: f32 = 0.25;

/// Fewer points than this in a frame and the outlier test of [`OUTLIER_SPREADS`] is not made
/// (such a frame is too sparse to be estimated anyway).
pub const OUTLIER_MIN_POINTS: usize = 8;

/// The longest line a CSV file may have (bytes); OpenFace's rows are about 10 KB.
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// The 2D points of one frame, by mesh vertex.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FramePoints {
    /// Frame number, from 0.
    pub frame: usize,
    /// Point per vertex (px).
    pub points_px: BTreeMap<u32, [f32; 2]>,
    /// Why the source gives no points for this frame, when it says so (OpenFace's `success`
    /// 0 or a confidence below the minimum, a frame without markers).
    pub missing_reason: Option<String>,
}

/// A bad tracks file: names the file, the line and what is wrong.
#[derive(Debug, thiserror::Error)]
#[error("{path}:{line}: {problem}")]
pub struct TracksError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line number (0: the file itself).
    pub line: usize,
    /// What is wrong.
    pub problem: String,
}

/// What a point or frame of a tracks or OpenFace file may be.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReadLimits {
    /// Indices must be below this (the face mesh's vertex count).
    pub vertex_count: usize,
    /// The source video's size (px), when known: points outside it by more than
    /// [`IMAGE_MARGIN_SHARE`] are errors. Unknown, the outlier test of [`OUTLIER_SPREADS`] is
    /// made instead.
    pub image_size_px: Option<[u32; 2]>,
    /// The largest gap of frame numbers allowed between two frames (see
    /// [`DEFAULT_MAX_GAP_FRAMES`]).
    pub max_gap_frames: usize,
}

impl ReadLimits {
    /// Limits for a face of `vertex_count` vertices, an unknown image size and the default gap.
    pub fn new(vertex_count: usize) -> Self {
        Self { vertex_count, image_size_px: None, max_gap_frames: DEFAULT_MAX_GAP_FRAMES }
    }

    /// Why a point is not acceptable, if it is not.
    fn point_problem(&self, x: f32, y: f32) -> Option<String> {
        if !x.is_finite() || !y.is_finite() {
            return Some(format!("point ({x}, {y}): coordinates must be finite"));
        }
        if x.abs() > MAX_COORDINATE_PX || y.abs() > MAX_COORDINATE_PX {
            return Some(format!(
                "point ({x:e}, {y:e}) lies beyond ±{MAX_COORDINATE_PX:e} px, outside any camera image"
            ));
        }
        let within = |v: f32, size: u32| {
            let margin = IMAGE_MARGIN_SHARE * size as f32;
            (-margin..=size as f32 + margin).contains(&v)
        };
        if let Some([w, h]) = self.image_size_px
            && (!within(x, w) || !within(y, h))
        {
            return Some(format!(
                "point ({x}, {y}) lies outside the {w}×{h} image by more than {:.0} % of its size",
                100.0 * IMAGE_MARGIN_SHARE
            ));
        }
        None
    }

    /// Without an image size, the first point of `points` that no tracker would give (see
    /// [`OUTLIER_SPREADS`]), with what is wrong with it.
    fn outlier(&self, points: &BTreeMap<u32, [f32; 2]>) -> Option<(u32, String)> {
        if self.image_size_px.is_some() || points.len() < OUTLIER_MIN_POINTS {
            return None;
        }
        let median = |mut values: Vec<f32>| {
            values.sort_by(f32::total_cmp);
            values[values.len() / 2]
        };
        let centre = [median(points.values().map(|p| p[0]).collect()), median(points.values().map(|p| p[1]).collect())];
        let distance = |p: &[f32; 2]| (p[0] - centre[0]).hypot(p[1] - centre[1]);
        let spread = median(points.values().map(distance).collect());
        if spread <= 0.0 {
            return None;
        }
        points.iter().find_map(|(&v, p)| {
            let d = distance(p);
            if d > OUTLIER_SPREADS * spread {
                Some((v, format!(
                    "point ({}, {}) lies {:.0} px from the frame's other points (centre ({:.0}, {:.0}), spread {spread:.0} px): not a landmark of that face; fix it, or give --image-size",
                    p[0], p[1], d, centre[0], centre[1]
                )))
            } else if p[0] < -2.0 * spread || p[1] < -2.0 * spread {
                Some((v, format!(
                    "point ({}, {}) lies far beyond the image's top or left edge (the frame's spread is {spread:.0} px); fix it, or give --image-size",
                    p[0], p[1]
                )))
            } else {
                None
            }
        })
    }
}

/// `text` quoted for a message: at most 200 characters.
fn quoted(text: &str) -> String {
    const MAX: usize = 200;
    match text.char_indices().nth(MAX) {
        Some((cut, _)) => format!("'{}…' ({} characters)", &text[..cut], text.chars().count()),
        None => format!("'{text}'"),
    }
}

/// The lines of a text file, each at most [`MAX_LINE_BYTES`], numbered from 1.
struct Lines {
    reader: Box<dyn BufRead + Send>,
    path: PathBuf,
    number: usize,
    buffer: Vec<u8>,
}

impl Lines {
    fn open(path: &Path) -> Result<Self, TracksError> {
        let file = std::fs::File::open(path).map_err(|e| TracksError {
            path: path.to_path_buf(),
            line: 0,
            problem: format!("cannot open: {e}"),
        })?;
        Ok(Self::new(path, Box::new(std::io::BufReader::new(file))))
    }

    fn new(path: &Path, reader: Box<dyn BufRead + Send>) -> Self {
        Self { reader, path: path.to_path_buf(), number: 0, buffer: Vec::new() }
    }

    fn error(&self, line: usize, problem: String) -> TracksError {
        TracksError { path: self.path.clone(), line, problem }
    }

    /// The next line without its line ending, and its number; `None` at the end.
    fn next(&mut self) -> Result<Option<(usize, String)>, TracksError> {
        use std::io::Read;
        self.buffer.clear();
        self.number += 1;
        let read = (&mut self.reader)
            .take(MAX_LINE_BYTES as u64 + 1)
            .read_until(b'\n', &mut self.buffer)
            .map_err(|e| self.error(self.number, format!("cannot read: {e}")))?;
        if read == 0 {
            return Ok(None);
        }
        if self.buffer.len() > MAX_LINE_BYTES {
            return Err(self.error(self.number, format!("the line is longer than {MAX_LINE_BYTES} bytes")));
        }
        let text =
            std::str::from_utf8(&self.buffer).map_err(|e| self.error(self.number, format!("not UTF-8 text ({e})")))?;
        let text = text.strip_suffix('\n').unwrap_or(text);
        let text = text.strip_suffix('\r').unwrap_or(text);
        if text.contains('\r') {
            return Err(self.error(
                self.number,
                "the lines end in a lone CR (carriage return); save the file with LF or CRLF line endings".into(),
            ));
        }
        Ok(Some((self.number, text.to_owned())))
    }
}

/// One row of a tracks file, with its line.
#[derive(Clone, Copy, Debug)]
struct Row {
    line: usize,
    frame: usize,
    index: u32,
    point: [f32; 2],
}

/// Reads a tracks CSV frame by frame. Frames must appear in increasing order with their rows
/// together; frame numbers missing from the file are frames without points, which the caller
/// sees as the gap between two frame numbers.
pub struct TracksReader {
    lines: Lines,
    pending: Option<Row>,
    last_frame: Option<usize>,
    limits: ReadLimits,
}

impl std::fmt::Debug for TracksReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TracksReader").field("path", &self.lines.path).field("line", &self.lines.number).finish()
    }
}

impl TracksReader {
    /// The image size the points are checked against, if one was given.
    pub fn image_size_px(&self) -> Option<[u32; 2]> {
        self.limits.image_size_px
    }

    /// Opens `path` and reads its header.
    pub fn open(path: &Path, limits: ReadLimits) -> Result<Self, TracksError> {
        Self::new(Lines::open(path)?, limits)
    }

    /// Reads a tracks CSV from `reader`; `name` stands for the file in messages.
    pub fn from_reader(name: &Path, reader: Box<dyn BufRead + Send>, limits: ReadLimits) -> Result<Self, TracksError> {
        Self::new(Lines::new(name, reader), limits)
    }

    fn new(mut lines: Lines, limits: ReadLimits) -> Result<Self, TracksError> {
        let Some((_, header)) = lines.next()? else { return Err(lines.error(0, "the file is empty".into())) };
        let columns: Vec<&str> = header.trim().trim_start_matches('\u{feff}').split(',').map(str::trim).collect();
        if columns != ["frame", "index", "x", "y"] {
            return Err(lines.error(1, format!("the header is {}, expected 'frame,index,x,y'", quoted(header.trim()))));
        }
        Ok(Self { lines, pending: None, last_frame: None, limits })
    }

    fn parse(&self, number: usize, line: &str) -> Result<Option<Row>, TracksError> {
        let error = |problem: String| self.lines.error(number, problem);
        if line.trim().is_empty() {
            return Ok(None);
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != 4 {
            return Err(error(format!("expected 4 fields (frame,index,x,y), found {}", fields.len())));
        }
        let frame: usize = fields[0]
            .parse()
            .map_err(|_| error(format!("frame {} is not a non-negative integer", quoted(fields[0]))))?;
        let index: u32 = fields[1]
            .parse()
            .map_err(|_| error(format!("index {} is not a non-negative integer", quoted(fields[1]))))?;
        if index as usize >= self.limits.vertex_count {
            return Err(error(format!(
                "index {index} is not a vertex of the face mesh (it has {} vertices)",
                self.limits.vertex_count
            )));
        }
        let coordinate = |name: &str, text: &str| -> Result<f32, TracksError> {
            text.parse().map_err(|_| error(format!("{name} {} is not a number", quoted(text))))
        };
        let point = [coordinate("x", fields[2])?, coordinate("y", fields[3])?];
        if let Some(problem) = self.limits.point_problem(point[0], point[1]) {
            return Err(error(problem));
        }
        Ok(Some(Row { line: number, frame, index, point }))
    }

    fn next_row(&mut self) -> Result<Option<Row>, TracksError> {
        if let Some(row) = self.pending.take() {
            return Ok(Some(row));
        }
        while let Some((number, line)) = self.lines.next()? {
            if let Some(row) = self.parse(number, &line)? {
                return Ok(Some(row));
            }
        }
        Ok(None)
    }

    /// The next frame in the file, or `None` at its end.
    pub fn next_frame(&mut self) -> Result<Option<FramePoints>, TracksError> {
        let Some(first) = self.next_row()? else { return Ok(None) };
        if let Some(last) = self.last_frame {
            if first.frame <= last {
                return Err(self.lines.error(
                    first.line,
                    format!(
                        "frame {} appears after frame {last}: rows must be grouped by frame in increasing order",
                        first.frame
                    ),
                ));
            }
            let gap = first.frame - last - 1;
            if gap > self.limits.max_gap_frames {
                return Err(self.lines.error(
                    first.line,
                    format!(
                        "frame {} follows frame {last}: a gap of {gap} frames, more than the {} allowed; fix the frame number, or allow the gap with --max-gap",
                        first.frame, self.limits.max_gap_frames
                    ),
                ));
            }
        }
        let mut frame = FramePoints { frame: first.frame, ..FramePoints::default() };
        let mut lines = BTreeMap::new();
        let mut row = Some(first);
        while let Some(r) = row {
            if r.frame != frame.frame {
                self.pending = Some(r);
                break;
            }
            if frame.points_px.insert(r.index, r.point).is_some() {
                return Err(self.lines.error(r.line, format!("frame {} has two rows for index {}", r.frame, r.index)));
            }
            lines.insert(r.index, r.line);
            row = self.next_row()?;
        }
        if let Some((vertex, problem)) = self.limits.outlier(&frame.points_px) {
            return Err(self.lines.error(lines[&vertex], problem));
        }
        self.last_frame = Some(frame.frame);
        Ok(Some(frame))
    }
}

/// The muscle curves CSV's value columns: each muscle's name in layout order, then `jaw`.
pub fn muscle_columns(face: &face::Face) -> impl Iterator<Item = &str> {
    face.layout.muscles.iter().map(|m| m.name.as_str()).chain(["jaw"])
}

/// The muscle curves CSV header: `frame,<muscle name>,...,jaw`.
pub fn muscle_csv_header(face: &face::Face) -> String {
    let mut header = String::from("frame");
    for column in muscle_columns(face) {
        header.push(',');
        header.push_str(column);
    }
    header.push('\n');
    header
}

/// One row of the muscle curves CSV.
pub fn muscle_csv_row(frame: usize, muscles: &face::MuscleVector) -> String {
    let mut row = frame.to_string();
    for c in muscles.values() {
        row.push(',');
        push_fixed(&mut row, c, 6);
    }
    row.push('\n');
    row
}

/// One row of a muscle curves CSV: the frame and its vector, or `None` for a frame marked
/// as not estimated (its values empty).
pub type MuscleCsvRow = (usize, Option<face::MuscleVector>);

/// Reads a muscle curves CSV (what [`muscle_csv_header`] and [`muscle_csv_row`] write, e.g.
/// `estimate`'s muscles.csv) for a face whose muscles are `names`, in layout order. The
/// header must name exactly those muscles and the jaw, in that order, so a file of another
/// layout is refused; frames must increase; values lie in [0, 1].
pub fn read_muscle_csv(path: &Path, names: &[String]) -> Result<Vec<MuscleCsvRow>, TracksError> {
    read_muscle_csv_from(Lines::open(path)?, names)
}

/// [`read_muscle_csv`] from `reader`; `name` stands for the file in messages.
pub fn read_muscle_csv_from_reader(
    name: &Path,
    reader: Box<dyn BufRead + Send>,
    names: &[String],
) -> Result<Vec<MuscleCsvRow>, TracksError> {
    read_muscle_csv_from(Lines::new(name, reader), names)
}

fn read_muscle_csv_from(mut lines: Lines, names: &[String]) -> Result<Vec<MuscleCsvRow>, TracksError> {
    let Some((_, header)) = lines.next()? else { return Err(lines.error(0, "the file is empty".into())) };
    let columns: Vec<&str> = header.trim().trim_start_matches('\u{feff}').split(',').map(str::trim).collect();
    let expected: Vec<&str> = std::iter::once("frame").chain(names.iter().map(String::as_str)).chain(["jaw"]).collect();
    if columns != expected {
        let problem = match columns.iter().zip(&expected).position(|(a, b)| a != b) {
            Some(i) => format!(
                "column {} is {}, where this face's layout has {}: the file is not of this layout",
                i + 1,
                quoted(columns[i]),
                quoted(expected[i])
            ),
            None => format!(
                "the header has {} columns, this face's layout {} (frame, {} muscles, jaw): the file is not of this layout",
                columns.len(),
                expected.len(),
                names.len()
            ),
        };
        return Err(lines.error(1, problem));
    }
    let mut rows: Vec<MuscleCsvRow> = Vec::new();
    while let Some((number, line)) = lines.next()? {
        if line.trim().is_empty() {
            continue;
        }
        let error = |problem: String| lines.error(number, problem);
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != expected.len() {
            return Err(error(format!("expected {} fields, found {}", expected.len(), fields.len())));
        }
        let frame: usize = fields[0]
            .parse()
            .map_err(|_| error(format!("frame {} is not a non-negative integer", quoted(fields[0]))))?;
        if let Some(&(last, _)) = rows.last()
            && frame <= last
        {
            return Err(error(format!("frame {frame} follows frame {last}: frames must increase")));
        }
        let values = &fields[1..];
        if values.iter().all(|v| v.is_empty()) {
            rows.push((frame, None));
            continue;
        }
        let mut parsed = Vec::with_capacity(values.len());
        for (column, text) in expected[1..].iter().zip(values) {
            let value: f32 = text.parse().map_err(|_| error(format!("{column}: {} is not a number", quoted(text))))?;
            if !(0.0..=1.0).contains(&value) {
                return Err(error(format!("{column}: {value} is outside [0, 1]")));
            }
            parsed.push(value);
        }
        let jaw = parsed.pop().unwrap_or(0.0);
        rows.push((frame, Some(face::MuscleVector { contractions: parsed, jaw })));
    }
    Ok(rows)
}

/// Appends `value` with `decimals` decimals (at most 6), the text `format!("{value:.6}")`
/// writes, in a tenth of its time (the output files hold a number per vertex per frame). An
/// f32 times 10^6 or less is exact in f64 (24 + 20 bits), so rounding that product half to
/// even is the decimal rounding of the exact value that `format!` does.
pub fn push_fixed(out: &mut String, value: f32, decimals: u32) {
    use std::fmt::Write;
    assert!(decimals <= 6, "push_fixed writes at most 6 decimals");
    let scaled = (value as f64 * 10f64.powi(decimals as i32)).round_ties_even();
    if !scaled.is_finite() || scaled.abs() >= 1e15 {
        let _ = write!(out, "{value:.prec$}", prec = decimals as usize);
        return;
    }
    let magnitude = scaled.abs() as u64;
    let unit = 10u64.pow(decimals);
    if value.is_sign_negative() {
        out.push('-');
    }
    let _ = write!(out, "{}", magnitude / unit);
    if decimals > 0 {
        let _ = write!(out, ".{:0width$}", magnitude % unit, width = decimals as usize);
    }
}

/// The tracks CSV header: `frame,index,x,y`.
pub const TRACKS_CSV_HEADER: &str = "frame,index,x,y\n";

/// The tracks CSV rows of one frame, one per (vertex, point); a point that is `None` (not
/// seen, or behind the camera) is a missing row. x, y in px with 4 decimals.
pub fn tracks_csv_rows(frame: usize, points_px: impl IntoIterator<Item = (u32, Option<[f32; 2]>)>) -> String {
    use std::fmt::Write;
    let mut rows = String::new();
    for (index, point) in points_px {
        if let Some([x, y]) = point {
            let _ = write!(rows, "{frame},{index},");
            push_fixed(&mut rows, x, 4);
            rows.push(',');
            push_fixed(&mut rows, y, 4);
            rows.push('\n');
        }
    }
    rows
}

/// The iBUG 68-point scheme (OpenFace, dlib) to MediaPipe landmarks = vertices of the
/// canonical mesh: the nearest MediaPipe landmark to each of the 68 points' definitions
/// (jaw line, brows, nose, eyes, outer and inner lips). An approximation: the 68-point jaw and
/// brow points are defined on contours that the mesh samples differently.
pub const IBUG68_TO_MEDIAPIPE: [u32; 68] = [
    127, 234, 132, 58, 172, 150, 149, 148, 152, 377, 378, 379, 397, 288, 361, 454, 356, // jaw
    70, 63, 105, 66, 107, 336, 296, 334, 293, 300, // brows
    168, 197, 5, 4, 75, 97, 2, 326, 305, // nose
    33, 160, 158, 133, 153, 144, 362, 385, 387, 263, 373, 380, // eyes
    61, 39, 37, 0, 267, 269, 291, 405, 314, 17, 84, 181, // outer lips
    78, 82, 13, 312, 308, 317, 14, 87, // inner lips
];

/// The smallest OpenFace `confidence` taken by default: frames below it are frames without
/// points. OpenFace users commonly drop frames under 0.8.
pub const DEFAULT_MIN_OPENFACE_CONFIDENCE: f32 = 0.8;

/// Reads OpenFace 2.0's CSV: one row per frame with `x_0..x_67`, `y_0..y_67` (px), read from
/// `path`. Frames are numbered by row from 0. A row whose `success` is 0, or whose
/// `confidence` is below `min_confidence`, is a frame without points, with the reason. Only
/// the points are kept, so a long file costs little memory.
pub fn read_openface(path: &Path, limits: ReadLimits, min_confidence: f32) -> Result<Vec<FramePoints>, TracksError> {
    read_openface_lines(Lines::open(path)?, limits, min_confidence)
}

/// [`read_openface`] from `reader`; `name` stands for the file in messages.
pub fn read_openface_from(
    name: &Path,
    reader: Box<dyn BufRead + Send>,
    limits: ReadLimits,
    min_confidence: f32,
) -> Result<Vec<FramePoints>, TracksError> {
    read_openface_lines(Lines::new(name, reader), limits, min_confidence)
}

fn read_openface_lines(
    mut lines: Lines,
    limits: ReadLimits,
    min_confidence: f32,
) -> Result<Vec<FramePoints>, TracksError> {
    let Some((_, header)) = lines.next()? else { return Err(lines.error(0, "the file is empty".into())) };
    let header: Vec<String> = header.trim_start_matches('\u{feff}').split(',').map(|h| h.trim().to_owned()).collect();
    let column = |name: &str| header.iter().position(|h| h == name);
    let columns = |axis: &str| -> Result<Vec<usize>, TracksError> {
        (0..68)
            .map(|k| {
                column(&format!("{axis}_{k}")).ok_or_else(|| {
                    lines.error(1, format!("no column {axis}_{k}: not an OpenFace 2.0 CSV with 2D landmarks"))
                })
            })
            .collect()
    };
    let (xs, ys) = (columns("x")?, columns("y")?);
    let (success, confidence) = (column("success"), column("confidence"));
    let mut frames = Vec::new();
    while let Some((number, line)) = lines.next()? {
        if line.trim().is_empty() {
            continue;
        }
        let error = |problem: String| lines.error(number, problem);
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != header.len() {
            return Err(error(format!("expected {} fields, found {}", header.len(), fields.len())));
        }
        let number_in = |c: usize| -> Result<f32, TracksError> {
            fields[c].parse().map_err(|_| error(format!("{} {} is not a number", header[c], quoted(fields[c]))))
        };
        let mut frame = FramePoints { frame: frames.len(), ..FramePoints::default() };
        let succeeded = match success {
            Some(c) => match fields[c] {
                "1" => true,
                "0" => false,
                other => return Err(error(format!("success {} is neither 0 nor 1", quoted(other)))),
            },
            None => true,
        };
        let confidence = confidence.map(number_in).transpose()?;
        if !succeeded {
            frame.missing_reason = Some("OpenFace's success is 0".into());
        } else if let Some(c) = confidence.filter(|&c| c.is_nan() || c < min_confidence) {
            frame.missing_reason = Some(format!("OpenFace's confidence {c} is below {min_confidence}"));
        } else {
            for k in 0..68 {
                let (x, y) = (number_in(xs[k])?, number_in(ys[k])?);
                if let Some(problem) = limits.point_problem(x, y) {
                    return Err(error(format!("landmark {k} (x_{k}, y_{k}): {problem}")));
                }
                frame.points_px.insert(IBUG68_TO_MEDIAPIPE[k], [x, y]);
            }
            if let Some((vertex, problem)) = limits.outlier(&frame.points_px) {
                let k = IBUG68_TO_MEDIAPIPE.iter().position(|&v| v == vertex).unwrap_or(0);
                return Err(error(format!("landmark {k} (x_{k}, y_{k}): {problem}")));
            }
        }
        frames.push(frame);
    }
    if frames.is_empty() {
        return Err(lines.error(0, "no frames".into()));
    }
    Ok(frames)
}

/// The points of frame `neutral` of the tracks file at `path` (the neutral frame's points for
/// frames followed by optical flow; the file's other frames are not read past it). Fails
/// naming the file when the frame has no rows or no points.
pub fn read_neutral_points(path: &Path, neutral: usize, limits: ReadLimits) -> anyhow::Result<BTreeMap<u32, [f32; 2]>> {
    let mut reader = TracksReader::open(path, limits)?;
    while let Some(frame) = reader.next_frame()? {
        if frame.frame == neutral {
            if frame.points_px.is_empty() {
                anyhow::bail!("{}: the neutral frame {neutral} has no points", path.display());
            }
            return Ok(frame.points_px);
        }
        if frame.frame > neutral {
            break;
        }
    }
    anyhow::bail!("{}: no rows of the neutral frame {neutral}", path.display())
}

#[cfg(test)]
mod tests {
    use super::push_fixed;

    fn fixed(value: f32, decimals: u32) -> String {
        let mut out = String::new();
        push_fixed(&mut out, value, decimals);
        out
    }

    #[test]
    fn fixed_decimals_are_the_text_format_writes() {
        // Ties (multiples of 1/64 and 1/2^k), values that round up a digit, negative values
        // that round to zero, the zeros, large and small values, and a spread of bit patterns.
        let mut values: Vec<f32> =
            vec![0.0, -0.0, 0.5, 1.5, 2.5, -2.5, 0.99995, 9.99995, -0.00001, 1e-7, 123456.78, -98765.43];
        values.extend((0..4096).map(|k| k as f32 / 64.0 - 32.0));
        values.extend((0..20).map(|k| 0.5f32.powi(k)));
        let mut bits = 0x3f80_0000u32;
        for _ in 0..20_000 {
            bits = bits.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let v = f32::from_bits(bits);
            if v.is_finite() && v.abs() < 1e8 {
                values.push(v);
            }
        }
        for &v in &values {
            for decimals in 0..=6 {
                assert_eq!(
                    fixed(v, decimals),
                    format!("{v:.prec$}", prec = decimals as usize),
                    "{v:e} with {decimals}"
                );
            }
        }
    }
}
