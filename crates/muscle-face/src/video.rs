//! Video files as frames, decoded by ffmpeg when it is installed.
//!
//! ffmpeg (the program, `MUSCLE_FACE_FFMPEG` or `ffmpeg` on the `PATH`) decodes the video to
//! a stream of binary PPM images on its standard output, each of which names its own size, so
//! frames are read one at a time as they are decoded and nothing is written to disk. The
//! video's rotation tag is applied (ffmpeg's default), so frames are upright as a player
//! shows them.

use anyhow::{Context, Result, bail};
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};

/// The file name endings taken for videos.
pub const VIDEO_EXTENSIONS: [&str; 8] = ["mp4", "mov", "m4v", "avi", "mkv", "webm", "mpg", "mpeg"];

/// The environment variable naming the ffmpeg program to run instead of `ffmpeg`.
pub const FFMPEG_VARIABLE: &str = "MUSCLE_FACE_FFMPEG";

/// Whether `path` names a video file (by its ending; it need not exist).
pub fn is_video(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| VIDEO_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

/// A video's frames, decoded in order; see the module documentation.
#[derive(Debug)]
pub struct VideoFrames {
    path: PathBuf,
    child: Child,
    stdout: BufReader<ChildStdout>,
    /// What ffmpeg printed on its standard error (its last 4 kB), read by a thread so that it
    /// cannot block the decoder.
    stderr: Option<std::thread::JoinHandle<String>>,
    /// Frames read so far.
    read: usize,
    done: bool,
}

impl VideoFrames {
    /// Starts decoding `path`; fails naming the file when it does not exist or ffmpeg cannot
    /// be run.
    pub fn open(path: &Path) -> Result<Self> {
        if !path.is_file() {
            bail!("{}: no such video file", path.display());
        }
        let program = std::env::var_os(FFMPEG_VARIABLE).unwrap_or_else(|| "ffmpeg".into());
        let mut child = Command::new(&program)
            .args(["-nostdin", "-hide_banner", "-loglevel", "error", "-i"])
            .arg(path)
            .args(["-f", "image2pipe", "-c:v", "ppm", "-pix_fmt", "rgb24", "-"])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|error| match error.kind() {
                std::io::ErrorKind::NotFound => anyhow::anyhow!(
                    "{}: a video is decoded by ffmpeg, and `{}` was not found; install ffmpeg (Debian and Ubuntu: \
                     apt-get install ffmpeg; macOS: brew install ffmpeg), name it with {FFMPEG_VARIABLE}, or give a \
                     folder of the video's frames (ffmpeg -i VIDEO frames/%05d.png)",
                    path.display(),
                    program.to_string_lossy()
                ),
                _ => anyhow::anyhow!(
                    "{}: cannot run `{}` to decode it: {error}",
                    path.display(),
                    program.to_string_lossy()
                ),
            })?;
        let stdout = BufReader::with_capacity(1 << 20, child.stdout.take().context("ffmpeg's output")?);
        let mut stderr = child.stderr.take().context("ffmpeg's messages")?;
        let stderr = std::thread::spawn(move || {
            let mut kept = Vec::new();
            let mut chunk = [0u8; 4096];
            while let Ok(n) = stderr.read(&mut chunk) {
                if n == 0 {
                    break;
                }
                kept.extend_from_slice(&chunk[..n]);
                let excess = kept.len().saturating_sub(4096);
                kept.drain(..excess);
            }
            String::from_utf8_lossy(&kept).trim().to_string()
        });
        Ok(Self { path: path.to_path_buf(), child, stdout, stderr: Some(stderr), read: 0, done: false })
    }

    /// The next frame, or `None` after the last; a failure names the video and the frame.
    pub fn next_frame(&mut self) -> Result<Option<image::RgbImage>> {
        if self.done {
            return Ok(None);
        }
        let frame = self.read;
        match read_ppm(&mut self.stdout) {
            Ok(Some(image)) => {
                self.read += 1;
                Ok(Some(image))
            }
            Ok(None) => {
                self.done = true;
                let status =
                    self.child.wait().with_context(|| format!("{}: waiting for ffmpeg", self.path.display()))?;
                let messages = self.stderr.take().and_then(|t| t.join().ok()).unwrap_or_default();
                if !status.success() {
                    bail!("{}: ffmpeg could not decode it ({status}): {messages}", self.path.display());
                }
                if frame == 0 {
                    bail!("{}: ffmpeg found no video frames in it", self.path.display());
                }
                Ok(None)
            }
            Err(error) => {
                self.done = true;
                let _ = self.child.kill();
                let _ = self.child.wait();
                Err(error.context(format!("{}: frame {frame} as decoded by ffmpeg", self.path.display())))
            }
        }
    }

    /// Frames read so far.
    pub fn frames_read(&self) -> usize {
        self.read
    }
}

impl Drop for VideoFrames {
    fn drop(&mut self) {
        if !self.done {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Reads one binary PPM image (`P6`, 8-bit) from `input`; `None` at the end of the stream.
fn read_ppm(input: &mut impl BufRead) -> Result<Option<image::RgbImage>> {
    if input.fill_buf()?.is_empty() {
        return Ok(None);
    }
    let mut fields = Vec::with_capacity(4);
    while fields.len() < 4 {
        let mut byte = [0u8];
        let mut field = String::new();
        loop {
            if input.read(&mut byte)? == 0 {
                bail!("the stream ends inside a PPM header");
            }
            match byte[0] {
                b'#' if field.is_empty() => {
                    let mut comment = Vec::new();
                    input.read_until(b'\n', &mut comment)?;
                }
                c if c.is_ascii_whitespace() => {
                    if !field.is_empty() {
                        break;
                    }
                }
                c if field.len() < 16 => field.push(c as char),
                _ => bail!("not a PPM header (a field longer than 16 characters)"),
            }
        }
        fields.push(field);
    }
    if fields[0] != "P6" {
        bail!("not a binary PPM image (it starts {:?})", fields[0]);
    }
    let number = |k: usize, what: &str| -> Result<u32> {
        fields[k].parse().with_context(|| format!("the PPM header's {what} {:?} is not a number", fields[k]))
    };
    let (width, height, max) = (number(1, "width")?, number(2, "height")?, number(3, "largest value")?);
    if max != 255 {
        bail!("a PPM image of largest value {max}; only 8-bit (255) frames are read");
    }
    if width == 0 || height == 0 || u64::from(width) * u64::from(height) > 170_000_000 {
        bail!("a PPM image of {width}×{height} px (at most 170 megapixels are read)");
    }
    let mut rgb = vec![0u8; width as usize * height as usize * 3];
    input.read_exact(&mut rgb).context("the stream ends inside a frame")?;
    Ok(image::RgbImage::from_raw(width, height, rgb))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ppm(width: u32, height: u32, value: u8) -> Vec<u8> {
        let mut bytes = format!("P6\n# a comment\n{width} {height}\n255\n").into_bytes();
        bytes.extend(std::iter::repeat_n(value, (width * height * 3) as usize));
        bytes
    }

    #[test]
    fn a_ppm_stream_gives_its_frames_in_order_and_then_none() {
        let mut stream = ppm(3, 2, 7);
        stream.extend(ppm(3, 2, 9));
        let mut input = std::io::Cursor::new(stream);
        let first = read_ppm(&mut input).unwrap().unwrap();
        assert_eq!((first.width(), first.height(), first.get_pixel(2, 1).0), (3, 2, [7, 7, 7]));
        assert_eq!(read_ppm(&mut input).unwrap().unwrap().get_pixel(0, 0).0, [9, 9, 9]);
        assert!(read_ppm(&mut input).unwrap().is_none());
    }

    #[test]
    fn a_cut_or_foreign_stream_is_refused_saying_what_is_wrong() {
        let mut cut = ppm(4, 4, 1);
        cut.truncate(cut.len() - 5);
        let error = read_ppm(&mut std::io::Cursor::new(cut)).unwrap_err();
        assert!(format!("{error:#}").contains("ends inside a frame"), "{error:#}");
        let error = read_ppm(&mut std::io::Cursor::new(b"P3\n1 1\n255\n0 0 0\n".to_vec())).unwrap_err();
        assert!(format!("{error:#}").contains("not a binary PPM"), "{error:#}");
        let error = read_ppm(&mut std::io::Cursor::new(b"P6\n1 1\n65535\n".to_vec())).unwrap_err();
        assert!(format!("{error:#}").contains("only 8-bit"), "{error:#}");
    }

    #[test]
    fn video_files_are_told_by_their_ending() {
        assert!(is_video(Path::new("take 3.MP4")) && is_video(Path::new("a/b.mov")));
        assert!(!is_video(Path::new("frames")) && !is_video(Path::new("f.png")));
    }
}
