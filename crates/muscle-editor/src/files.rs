//! The editor's file work: reading and writing muscle vector files, writing screenshots.
//! Every failure comes back as a sentence naming the file, for the status bar.

use crate::state::EditorState;
use crate::state::muscle_file::MAX_FILE_BYTES;
use face::MuscleVector;
use std::path::Path;

/// Reads the muscle vector file at `path` for `state`'s layout.
pub fn read_muscle_file(path: &Path, state: &EditorState) -> Result<MuscleVector, String> {
    let cannot = |reason: String| format!("cannot open {}: {reason}", path.display());
    let size = std::fs::metadata(path).map_err(|e| cannot(e.to_string()))?.len();
    if size > MAX_FILE_BYTES {
        return Err(cannot(format!("{size} bytes is more than a muscle vector file holds ({MAX_FILE_BYTES})")));
    }
    let bytes = std::fs::read(path).map_err(|e| cannot(e.to_string()))?;
    let text = String::from_utf8(bytes).map_err(|_| cannot("not UTF-8 text".into()))?;
    state.read_muscle_file(&text).map_err(|e| cannot(e.to_string()))
}

/// Writes `state`'s muscle vector to `path` (through a staged file and a rename, so a
/// failure leaves what was there).
pub fn write_muscle_file(path: &Path, state: &EditorState) -> Result<(), String> {
    muscle_face::output::write_file(path, state.muscle_file_text().as_bytes())
        .map_err(|e| format!("cannot save {}: {e:#}", path.display()))
}

/// Writes `image` to `path` as PNG.
pub fn write_screenshot(path: &Path, image: &egui::ColorImage) -> Result<(), String> {
    let cannot = |reason: String| format!("cannot save {}: {reason}", path.display());
    let [width, height] = image.size;
    let rgba: Vec<u8> = image.pixels.iter().flat_map(|p| p.to_array()).collect();
    let bytes = muscle_face::output::png_bytes(
        &rgba,
        width as u32,
        height as u32,
        image::ExtendedColorType::Rgba8,
        muscle_face::output::PngEffort::Fast,
    )
    .map_err(|e| cannot(e.to_string()))?;
    muscle_face::output::write_file(path, &bytes).map_err(|e| cannot(format!("{e:#}")))
}
