//! The muscle vector file: JSON keyed by the layout's muscle names, so that a file written
//! for another layout is refused by name instead of being read into the wrong muscles.
//!
//! ```json
//! {
//!   "format": "muscle-face muscle vector",
//!   "version": 1,
//!   "contractions": { "frontalis_inner_left": 0.0, "zygomaticus_major_left": 0.8, ... },
//!   "jaw": 0.25
//! }
//! ```
//!
//! Every muscle of the layout must be named once and nothing else; every value is a number
//! in [0, 1]. What is wrong is said with the names: the unknown and the missing muscles, or
//! the muscle whose value is out of range.

use face::MuscleVector;
use serde_json::{Map, Value};

/// The `format` field's value.
pub const FORMAT: &str = "muscle-face muscle vector";
/// The `version` this editor writes and reads.
pub const VERSION: u64 = 1;
/// Largest file read (bytes): a layout of a thousand muscles fits many times over.
pub const MAX_FILE_BYTES: u64 = 1 << 20;

/// Why a muscle vector file cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MuscleFileError {
    /// Not JSON, or not an object with the expected fields.
    #[error("not a muscle vector file: {0}")]
    Format(String),
    /// A version this editor does not read.
    #[error("version {found} is not one this editor reads (it reads version {VERSION})")]
    Version {
        /// The version in the file.
        found: String,
    },
    /// Written for another layout.
    #[error("{}", names_message(unknown, missing))]
    OtherLayout {
        /// Names in the file that are no muscle of this layout.
        unknown: Vec<String>,
        /// Muscles of this layout the file does not name.
        missing: Vec<String>,
    },
    /// A value that is not a number in [0, 1].
    #[error("{name} = {value} is not a number in [0, 1]")]
    OutOfRange {
        /// The muscle, or `jaw`.
        name: String,
        /// The value as written.
        value: String,
    },
}

fn names_message(unknown: &[String], missing: &[String]) -> String {
    let mut parts = Vec::new();
    if !unknown.is_empty() {
        parts.push(format!("unknown muscles {}", unknown.join(", ")));
    }
    if !missing.is_empty() {
        parts.push(format!("missing muscles {}", missing.join(", ")));
    }
    format!("written for another muscle layout: {}", parts.join("; "))
}

/// The file's text for `vector`, whose contractions are those of the muscles `names`, in order.
pub fn to_json_string(names: &[String], vector: &MuscleVector) -> String {
    assert_eq!(names.len(), vector.contractions.len(), "one name per contraction");
    let contractions: Map<String, Value> =
        names.iter().zip(&vector.contractions).map(|(name, &c)| (name.clone(), Value::from(f64::from(c)))).collect();
    let file = serde_json::json!({
        "format": FORMAT,
        "version": VERSION,
        "contractions": contractions,
        "jaw": f64::from(vector.jaw),
    });
    let mut text = serde_json::to_string_pretty(&file).expect("a JSON value serialises");
    text.push('\n');
    text
}

/// Reads a file's `text` for the layout whose muscles are `names`, in order.
pub fn from_json_str(names: &[String], text: &str) -> Result<MuscleVector, MuscleFileError> {
    let format_error = |reason: &str| MuscleFileError::Format(reason.to_string());
    let value: Value = serde_json::from_str(text).map_err(|e| MuscleFileError::Format(e.to_string()))?;
    let Value::Object(file) = value else {
        return Err(format_error("the top level must be an object"));
    };
    if file.get("format").and_then(Value::as_str) != Some(FORMAT) {
        return Err(MuscleFileError::Format(format!("the \"format\" field must be \"{FORMAT}\"")));
    }
    match file.get("version") {
        Some(v) if v.as_u64() == Some(VERSION) => {}
        Some(v) => return Err(MuscleFileError::Version { found: v.to_string() }),
        None => return Err(format_error("the \"version\" field is missing")),
    }
    let Some(Value::Object(contractions)) = file.get("contractions") else {
        return Err(format_error("\"contractions\" must be an object of muscle name to contraction"));
    };
    let unknown: Vec<String> = contractions.keys().filter(|k| !names.contains(k)).cloned().collect();
    let missing: Vec<String> = names.iter().filter(|n| !contractions.contains_key(*n)).cloned().collect();
    if !unknown.is_empty() || !missing.is_empty() {
        return Err(MuscleFileError::OtherLayout { unknown, missing });
    }
    let unit = |name: &str, value: &Value| match value.as_f64() {
        Some(x) if (0.0..=1.0).contains(&x) => Ok(x as f32),
        _ => Err(MuscleFileError::OutOfRange { name: name.to_string(), value: value.to_string() }),
    };
    let contractions = names.iter().map(|name| unit(name, &contractions[name])).collect::<Result<_, _>>()?;
    let jaw = unit("jaw", file.get("jaw").ok_or_else(|| format_error("the \"jaw\" field is missing"))?)?;
    Ok(MuscleVector { contractions, jaw })
}
