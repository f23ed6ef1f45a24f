//! Where a run's results go: a folder written whole or not at all, that never replaces or
//! deletes what this tool did not make.
//!
//! A run writes into a hidden staging folder beside the output (`.NAME.partial-PID`, marked as
//! ours by [`RESULT_MARKER`]) and renames it into place when it succeeds. The output may
//! replace an existing folder only when that folder is empty or is an earlier result (it holds
//! the marker); `--force` lifts that check, never the others: an output that is, or holds, an
//! input is refused, and so is an output that is a file. A failed or interrupted run leaves
//! nothing: not its staging folder, not the parent folders it created. Staging folders of
//! processes that died without cleaning up (a `kill -9`, a power cut) are removed by the next
//! run into the same place.
//!
//! A single file ([`write_file`]) goes the same way: written beside its final name as
//! `.NAME.partial-PID`, then renamed over it, so a reader never sees half a file and the
//! earlier file survives a failure. [`png_bytes`] is the one PNG encoder of every command.

use anyhow::{Context, Result, bail};
use std::io::Write;
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// The file that marks a folder as a result of this tool; its first line is the schema of the
/// command that wrote it ([`ESTIMATE_SCHEMA`], [`SYNTH_SCHEMA`]).
pub const RESULT_MARKER: &str = ".muscle-face-result";

/// The schema of an `estimate` result, written in [`RESULT_MARKER`] and in `report.json`.
pub const ESTIMATE_SCHEMA: &str = "muscle-face/estimate/1";

/// The schema of a `synth` sequence, written in [`RESULT_MARKER`].
pub const SYNTH_SCHEMA: &str = "muscle-face/synth/1";

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Catches SIGINT and SIGTERM (Ctrl-C on Windows): the first sets [`interrupted`], which a run
/// checks before each frame it reads, so that it stops and cleans up; a second exits at once
/// (the staging folder it leaves is removed by the next run). Call once, early in `main`.
pub fn catch_interrupts() {
    let installed = ctrlc::set_handler(|| {
        if INTERRUPTED.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
    if let Err(error) = installed {
        eprintln!("warning: cannot catch interrupts ({error}); an interrupted run may leave a staging folder");
    }
}

/// Whether SIGINT or SIGTERM has arrived since [`catch_interrupts`].
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// Fails with a message naming `out` when an interrupt has arrived.
pub fn stop_if_interrupted(out: &Path) -> Result<()> {
    if interrupted() {
        bail!("interrupted: nothing was written to {}", out.display());
    }
    Ok(())
}

/// `path` made absolute and free of `.` and `..`, with symbolic links resolved in the part
/// of it that exists.
fn resolved(path: &Path) -> Result<PathBuf> {
    let absolute = std::path::absolute(path).with_context(|| format!("cannot resolve {}", path.display()))?;
    let mut lexical = PathBuf::new();
    for component in absolute.components() {
        match component {
            Component::ParentDir => {
                lexical.pop();
            }
            Component::CurDir => {}
            other => lexical.push(other),
        }
    }
    let mut existing = lexical.as_path();
    let mut rest = Vec::new();
    while !existing.exists() {
        let Some(parent) = existing.parent() else { break };
        rest.push(existing.file_name().unwrap_or_default().to_os_string());
        existing = parent;
    }
    let mut resolved = existing.canonicalize().unwrap_or_else(|_| existing.to_path_buf());
    resolved.extend(rest.iter().rev());
    Ok(resolved)
}

/// The name a file or folder `name` is staged under, beside its final place.
fn partial_name(name: &str) -> String {
    format!(".{name}.partial-{}", std::process::id())
}

/// Writes `bytes` to `path` through a staged file beside it and a rename (see the module
/// doc); a failure removes the staged file and leaves what was at `path`.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    let folder = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().with_context(|| format!("{} is not a file path", path.display()))?;
    let temporary = folder.join(partial_name(&name.to_string_lossy()));
    let written = std::fs::write(&temporary, bytes)
        .with_context(|| format!("cannot write {}", temporary.display()))
        .and_then(|()| {
            std::fs::rename(&temporary, path)
                .with_context(|| format!("cannot rename {} to {}", temporary.display(), path.display()))
        });
    if written.is_err() {
        std::fs::remove_file(&temporary).ok();
    }
    written
}

/// How hard [`png_bytes`] works at making the file small.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PngEffort {
    /// Quick: for the many frames a run writes, where time matters more than size.
    Fast,
    /// Small: for images that are kept and shipped (samples, charts, renders).
    Small,
}

/// Encodes 8-bit pixels (`colour` is `Rgb8` or `Rgba8`, rows from the top, no padding) as PNG.
pub fn png_bytes(
    pixels: &[u8],
    width: u32,
    height: u32,
    colour: image::ExtendedColorType,
    effort: PngEffort,
) -> Result<Vec<u8>, image::ImageError> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let (compression, filter) = match effort {
        PngEffort::Fast => (CompressionType::Fast, FilterType::Sub),
        PngEffort::Small => (CompressionType::Best, FilterType::Adaptive),
    };
    let mut bytes = Vec::new();
    let encoder = PngEncoder::new_with_quality(&mut bytes, compression, filter);
    image::ImageEncoder::write_image(encoder, pixels, width, height, colour)?;
    Ok(bytes)
}

/// Whether `folder` holds an earlier result of the command whose schema is `schema`.
pub fn is_earlier_result(folder: &Path, schema: &str) -> bool {
    std::fs::read_to_string(folder.join(RESULT_MARKER)).is_ok_and(|text| text.lines().next() == Some(schema))
}

/// Whether `folder` carries [`RESULT_MARKER`] of any command.
fn is_marked(folder: &Path) -> bool {
    std::fs::read_to_string(folder.join(RESULT_MARKER)).is_ok_and(|text| text.starts_with("muscle-face/"))
}

/// A run's output folder, staged until [`Staging::commit`].
#[derive(Debug)]
pub struct Staging {
    final_dir: PathBuf,
    temporary: PathBuf,
    /// Folders above the output that this run created, deepest first; removed again (when
    /// empty) if the run fails.
    created_parents: Vec<PathBuf>,
    committed: bool,
}

impl Staging {
    /// Checks that `out` may take the results of a run of the command whose schema is
    /// `schema` (see the module doc) and creates its staging folder. `inputs` are the files
    /// and folders the run reads.
    pub fn new(out: &Path, inputs: &[&Path], force: bool, schema: &str) -> Result<Self> {
        let final_dir = resolved(out)?;
        for input in inputs {
            let input = resolved(input)?;
            if input.starts_with(&final_dir) {
                bail!(
                    "the output folder {} {} the input {}; choose another --out",
                    out.display(),
                    if input == final_dir { "is" } else { "holds" },
                    input.display()
                );
            }
        }
        if final_dir.exists() && !final_dir.is_dir() {
            bail!("the output {} is a file, not a folder; choose another --out", out.display());
        }
        if final_dir.is_dir() && !force && !is_earlier_result(&final_dir, schema) {
            let mut entries = std::fs::read_dir(&final_dir)
                .with_context(|| format!("cannot list the output folder {}", out.display()))?;
            if let Some(entry) = entries.next() {
                let example = entry.map(|e| e.file_name().to_string_lossy().into_owned()).unwrap_or_default();
                bail!(
                    "the output folder {} already holds files that are not an earlier result of this tool (such as '{example}'); \
                     choose another --out, or pass --force to replace that folder",
                    out.display()
                );
            }
        }
        let name = final_dir
            .file_name()
            .with_context(|| format!("the output {} needs a folder name", out.display()))?
            .to_string_lossy()
            .into_owned();
        let parent = final_dir.parent().context("the output folder needs a parent")?.to_path_buf();
        let mut created_parents = Vec::new();
        let mut missing = parent.as_path();
        while !missing.exists() {
            created_parents.push(missing.to_path_buf());
            let Some(up) = missing.parent() else { break };
            missing = up;
        }
        let staging =
            Self { temporary: parent.join(partial_name(&name)), final_dir, created_parents, committed: false };
        std::fs::create_dir_all(&parent)
            .with_context(|| format!("cannot create the output folder's parent {}", parent.display()))?;
        remove_stale_partials(&parent, &name);
        if staging.temporary.exists() && is_marked(&staging.temporary) {
            std::fs::remove_dir_all(&staging.temporary).ok();
        }
        std::fs::create_dir(&staging.temporary)
            .with_context(|| format!("cannot write to the output folder's parent {}", parent.display()))?;
        staging.write(RESULT_MARKER, format!("{schema}\n").as_bytes())?;
        Ok(staging)
    }

    /// The final output folder.
    pub fn final_dir(&self) -> &Path {
        &self.final_dir
    }

    /// Where `name` (a path relative to the output folder) is staged.
    pub fn path(&self, name: &str) -> PathBuf {
        self.temporary.join(name)
    }

    /// Creates the folder `name` inside the output folder.
    pub fn create_dir(&self, name: &str) -> Result<()> {
        let path = self.path(name);
        std::fs::create_dir_all(&path).with_context(|| format!("cannot create {}", path.display()))
    }

    /// Writes the whole file `name`, naming it in any error (a full disk included).
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<()> {
        let path = self.path(name);
        std::fs::write(&path, bytes).with_context(|| format!("cannot write {}", path.display()))
    }

    /// A file written piece by piece, naming it in any error.
    pub fn create(&self, name: &str) -> Result<OutputFile> {
        let path = self.path(name);
        let file = std::fs::File::create(&path).with_context(|| format!("cannot create {}", path.display()))?;
        Ok(OutputFile { writer: std::io::BufWriter::new(file), path })
    }

    /// Moves the finished folder into place; what it replaces goes only now.
    pub fn commit(mut self) -> Result<()> {
        let name = self.final_dir.file_name().unwrap_or_default().to_string_lossy().into_owned();
        let old = self.final_dir.with_file_name(format!(".{name}.old-{}", std::process::id()));
        let replacing = self.final_dir.exists();
        if replacing {
            std::fs::rename(&self.final_dir, &old)
                .with_context(|| format!("cannot move the earlier {} aside", self.final_dir.display()))?;
        }
        if let Err(error) = std::fs::rename(&self.temporary, &self.final_dir) {
            if replacing {
                std::fs::rename(&old, &self.final_dir).ok();
            }
            return Err(error).with_context(|| format!("cannot create {}", self.final_dir.display()));
        }
        self.committed = true;
        if replacing {
            std::fs::remove_dir_all(&old)
                .with_context(|| format!("the result is in place, but the earlier one is left at {}", old.display()))?;
        }
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if self.committed {
            return;
        }
        if self.temporary.exists() {
            std::fs::remove_dir_all(&self.temporary).ok();
        }
        for parent in &self.created_parents {
            // Only an empty folder goes: one that something else wrote into meanwhile stays.
            if std::fs::remove_dir(parent).is_err() {
                break;
            }
        }
    }
}

/// Removes `.NAME.partial-PID` folders in `parent` that carry [`RESULT_MARKER`] and whose
/// process is gone. Liveness is read from `/proc`, so elsewhere than Linux nothing is removed.
fn remove_stale_partials(parent: &Path, name: &str) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let prefix = format!(".{name}.partial-");
    let Ok(entries) = std::fs::read_dir(parent) else { return };
    for entry in entries.filter_map(Result::ok) {
        let file_name = entry.file_name().to_string_lossy().into_owned();
        let Some(pid) = file_name.strip_prefix(&prefix).and_then(|p| p.parse::<u32>().ok()) else { continue };
        let path = entry.path();
        if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() && is_marked(&path) {
            std::fs::remove_dir_all(&path).ok();
        }
    }
}

/// A staged file written piece by piece; errors name it.
#[derive(Debug)]
pub struct OutputFile {
    writer: std::io::BufWriter<std::fs::File>,
    path: PathBuf,
}

impl OutputFile {
    /// Appends `bytes`.
    pub fn write_all(&mut self, bytes: &[u8]) -> Result<()> {
        self.writer.write_all(bytes).with_context(|| format!("cannot write {}", self.path.display()))
    }

    /// Flushes what is buffered, so that a full disk is reported here, with the file's name.
    pub fn finish(mut self) -> Result<()> {
        self.writer.flush().with_context(|| format!("cannot write {}", self.path.display()))?;
        self.writer.get_ref().sync_data().with_context(|| format!("cannot write {}", self.path.display()))
    }
}
