//! The tracks format (`frame,index,x,y`; pixels, origin top-left, y down; one row per point
//! per frame; missing points are missing rows), read as a stream of frames, and OpenFace 2.0's
//! CSV (`x_0..x_67`, `y_0..y_67`) through a 68-point-to-vertex map.

use std::collections::BTreeMap;
use std::io::BufRead;
use std::path::{Path, PathBuf};

/// The 2D points of one frame, by mesh vertex.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FramePoints {
    /// Frame number, from 0.
    pub frame: usize,
    /// Point per vertex (px).
    pub points_px: BTreeMap<u32, [f32; 2]>,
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

/// Reads a tracks CSV frame by frame. Frames must appear in increasing order with their rows
/// together; a frame with no rows is an empty frame.
#[derive(Debug)]
pub struct TracksReader {
    path: PathBuf,
    lines: std::iter::Enumerate<std::io::Lines<std::io::BufReader<std::fs::File>>>,
    pending: Option<(usize, u32, [f32; 2])>,
    next_frame: usize,
    vertex_count: usize,
    image_size_px: Option<[u32; 2]>,
    finished: bool,
}

impl TracksReader {
    /// Opens `path`; `vertex_count` bounds the `index` column; `image_size_px`, when known,
    /// bounds the coordinates.
    pub fn open(path: &Path, vertex_count: usize, image_size_px: Option<[u32; 2]>) -> Result<Self, TracksError> {
        let error = |line, problem: String| TracksError { path: path.to_path_buf(), line, problem };
        let file = std::fs::File::open(path).map_err(|e| error(0, format!("cannot open: {e}")))?;
        let mut lines = std::io::BufReader::new(file).lines().enumerate();
        let header = match lines.next() {
            Some((_, Ok(h))) => h,
            Some((_, Err(e))) => return Err(error(1, format!("cannot read: {e}"))),
            None => return Err(error(0, "the file is empty".into())),
        };
        let columns: Vec<&str> = header.trim().trim_start_matches('\u{feff}').split(',').map(str::trim).collect();
        if columns != ["frame", "index", "x", "y"] {
            return Err(error(1, format!("the header is '{}', expected 'frame,index,x,y'", header.trim())));
        }
        Ok(Self {
            path: path.to_path_buf(),
            lines,
            pending: None,
            next_frame: 0,
            vertex_count,
            image_size_px,
            finished: false,
        })
    }

    fn parse(&self, number: usize, line: &str) -> Result<Option<(usize, u32, [f32; 2])>, TracksError> {
        let error = |problem: String| TracksError { path: self.path.clone(), line: number, problem };
        if line.trim().is_empty() {
            return Ok(None);
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != 4 {
            return Err(error(format!("expected 4 fields (frame,index,x,y), found {}", fields.len())));
        }
        let frame: usize =
            fields[0].parse().map_err(|_| error(format!("frame '{}' is not a non-negative integer", fields[0])))?;
        let index: u32 =
            fields[1].parse().map_err(|_| error(format!("index '{}' is not a non-negative integer", fields[1])))?;
        if index as usize >= self.vertex_count {
            return Err(error(format!(
                "index {index} is not a vertex of the face mesh (it has {} vertices)",
                self.vertex_count
            )));
        }
        let coordinate = |name: &str, text: &str| -> Result<f32, TracksError> {
            let value: f32 = text.parse().map_err(|_| error(format!("{name} '{text}' is not a number")))?;
            if !value.is_finite() {
                return Err(error(format!("{name} is {value}: coordinates must be finite")));
            }
            Ok(value)
        };
        let x = coordinate("x", fields[2])?;
        let y = coordinate("y", fields[3])?;
        if let Some([w, h]) = self.image_size_px
            && !(0.0..=w as f32).contains(&x) | !(0.0..=h as f32).contains(&y)
        {
            return Err(error(format!("point ({x}, {y}) lies outside the {w}×{h} image")));
        }
        Ok(Some((frame, index, [x, y])))
    }

    /// The next frame, or `None` at the end of the file.
    pub fn next_frame(&mut self) -> Result<Option<FramePoints>, TracksError> {
        if self.finished && self.pending.is_none() {
            return Ok(None);
        }
        let mut current = FramePoints { frame: self.next_frame, points_px: BTreeMap::new() };
        loop {
            let row = match self.pending.take() {
                Some(row) => Some(row),
                None => match self.lines.next() {
                    None => {
                        self.finished = true;
                        None
                    }
                    Some((n, line)) => {
                        let line = line.map_err(|e| TracksError {
                            path: self.path.clone(),
                            line: n + 1,
                            problem: format!("cannot read: {e}"),
                        })?;
                        match self.parse(n + 1, &line)? {
                            Some(row) => Some(row),
                            None => continue,
                        }
                    }
                },
            };
            let Some((frame, index, point)) = row else { break };
            if frame < current.frame {
                return Err(TracksError {
                    path: self.path.clone(),
                    line: 0,
                    problem: format!(
                        "frame {frame} appears after frame {}: rows must be grouped by frame in increasing order",
                        current.frame
                    ),
                });
            }
            if frame > current.frame {
                self.pending = Some((frame, index, point));
                break;
            }
            if current.points_px.insert(index, point).is_some() {
                return Err(TracksError {
                    path: self.path.clone(),
                    line: 0,
                    problem: format!("frame {frame} has two rows for index {index}"),
                });
            }
        }
        if self.finished && self.pending.is_none() && current.points_px.is_empty() {
            return Ok(None);
        }
        self.next_frame = current.frame + 1;
        Ok(Some(current))
    }
}

/// The muscle curves CSV header: `frame,<muscle name>,...,jaw`.
pub fn muscle_csv_header(face: &face::Face) -> String {
    let mut header = String::from("frame");
    for muscle in &face.layout.muscles {
        header.push(',');
        header.push_str(&muscle.name);
    }
    header.push_str(",jaw\n");
    header
}

/// One row of the muscle curves CSV.
pub fn muscle_csv_row(frame: usize, muscles: &face::MuscleVector) -> String {
    let mut row = frame.to_string();
    for &c in muscles.contractions.iter().chain([&muscles.jaw]) {
        row.push(',');
        push_fixed(&mut row, c, 6);
    }
    row.push('\n');
    row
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

/// Reads OpenFace 2.0's CSV: one row per frame with `x_0..x_67`, `y_0..y_67` (px); rows with
/// `success` 0 are frames without points. Returns all frames (OpenFace files are small).
pub fn read_openface(path: &Path) -> Result<Vec<FramePoints>, TracksError> {
    let error = |line, problem: String| TracksError { path: path.to_path_buf(), line, problem };
    let text = std::fs::read_to_string(path).map_err(|e| error(0, format!("cannot read: {e}")))?;
    let mut lines = text.lines();
    let header: Vec<&str> =
        lines.next().ok_or_else(|| error(0, "the file is empty".into()))?.split(',').map(str::trim).collect();
    let column = |name: &str| header.iter().position(|h| *h == name);
    let xs: Vec<usize> = (0..68)
        .map(|k| column(&format!("x_{k}")).ok_or_else(|| error(1, format!("no column x_{k}"))))
        .collect::<Result<_, _>>()?;
    let ys: Vec<usize> = (0..68)
        .map(|k| column(&format!("y_{k}")).ok_or_else(|| error(1, format!("no column y_{k}"))))
        .collect::<Result<_, _>>()?;
    let success = column("success");
    let mut frames = Vec::new();
    for (n, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != header.len() {
            return Err(error(n + 2, format!("expected {} fields, found {}", header.len(), fields.len())));
        }
        let mut points_px = BTreeMap::new();
        if success.is_none_or(|c| fields[c] != "0") {
            for k in 0..68 {
                let parse = |c: usize| -> Result<f32, TracksError> {
                    let v: f32 = fields[c]
                        .parse()
                        .map_err(|_| error(n + 2, format!("{} '{}' is not a number", header[c], fields[c])))?;
                    if v.is_finite() { Ok(v) } else { Err(error(n + 2, format!("{} is not finite", header[c]))) }
                };
                points_px.insert(IBUG68_TO_MEDIAPIPE[k], [parse(xs[k])?, parse(ys[k])?]);
            }
        }
        frames.push(FramePoints { frame: frames.len(), points_px });
    }
    if frames.is_empty() {
        return Err(error(0, "no frames".into()));
    }
    Ok(frames)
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
