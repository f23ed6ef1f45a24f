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

/// The file name of `path` (the whole path if it has none).
pub fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned())
}

/// Reads the photograph or frame at `path` (PNG or JPEG) as RGB.
pub fn read_image(path: &Path) -> Result<image::RgbImage, String> {
    let cannot = |reason: String| format!("cannot open {}: {reason}", path.display());
    let reader = image::ImageReader::open(path).map_err(|e| cannot(e.to_string()))?;
    let reader = reader.with_guessed_format().map_err(|e| cannot(e.to_string()))?;
    match reader.format() {
        Some(image::ImageFormat::Png | image::ImageFormat::Jpeg) => {}
        Some(other) => return Err(cannot(format!("{other:?} images are not read; use PNG or JPEG"))),
        None => return Err(cannot("not a PNG or JPEG image".into())),
    }
    Ok(reader.decode().map_err(|e| cannot(e.to_string()))?.to_rgb8())
}

/// Writes the skin `positions_cm` with `triangles` to `path`: binary glTF (metres) when
/// `gltf`, else OBJ (cm).
pub fn export_face(path: &Path, gltf: bool, positions_cm: &[[f32; 3]], triangles: &[[u32; 3]]) -> Result<(), String> {
    let cannot = |reason: String| format!("cannot save {}: {reason}", path.display());
    let name = path.file_stem().map_or("face".into(), |s| s.to_string_lossy().into_owned());
    let bytes = if gltf {
        muscle_face::export::glb_face(&name, positions_cm, triangles).map_err(|e| cannot(e.to_string()))?
    } else {
        muscle_face::export::obj_text(&name, positions_cm, triangles).into_bytes()
    };
    muscle_face::output::write_file(path, &bytes).map_err(|e| cannot(format!("{e:#}")))
}

/// Settles every frame of `muscles` and writes them to `path` as a binary glTF animation at
/// `fps` (one morph target per frame), named `name`; returns the path written.
#[allow(clippy::too_many_arguments)]
pub fn export_animation(
    path: &Path,
    name: &str,
    face: &std::sync::Arc<face::Face>,
    backend: gpu::Backend,
    muscles: &[MuscleVector],
    triangles: &[[u32; 3]],
    fps: f32,
    progress: &mut dyn muscle_face::pipeline::Progress,
) -> anyhow::Result<std::path::PathBuf> {
    use anyhow::Context;
    let frames = crate::estimation::settle_frames(face, backend, muscles, progress)?;
    let bytes = muscle_face::export::glb_animation(name, &frames, triangles, fps)?;
    muscle_face::output::write_file(path, &bytes).with_context(|| format!("cannot save {}", path.display()))?;
    Ok(path.to_path_buf())
}
