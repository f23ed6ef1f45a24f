//! Named muscle vectors: the six basic expressions, the mouth shapes of speech and the FACS
//! action units (`assets/presets.toml`), validated against a layout.
//!
//! File format: tables `[expressions.NAME]`, `[speech.NAME]` and `[action_units.NAME]`, each a set of
//! `muscle = contraction` lines and optionally `jaw = opening`, all in [0, 1]. A name without
//! a side (`zygomaticus_major`) sets both `_left` and `_right`; muscles not named stay at 0.

use crate::{MuscleLayout, MuscleVector};

/// Which set a preset belongs to (training uses the expressions and the mouth shapes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PresetGroup {
    /// One of the six basic expressions.
    Expression,
    /// A vowel or consonant mouth shape.
    Speech,
    /// One FACS action unit made by its muscles alone (named `AU01`, `AU02`, …).
    ActionUnit,
}

/// One preset.
#[derive(Clone, Debug, PartialEq)]
pub struct Preset {
    /// Its name, e.g. `happiness` or `a`.
    pub name: String,
    /// Its group.
    pub group: PresetGroup,
    /// Its muscle vector.
    pub muscles: MuscleVector,
}

/// All presets of a file, expressions first, then speech, then action units, each group in
/// alphabetical order.
#[derive(Clone, Debug, PartialEq)]
pub struct Presets {
    /// The presets.
    pub presets: Vec<Preset>,
}

/// A preset file that cannot be used: names the source, the preset and the muscle.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PresetError {
    /// Not valid TOML or not the presets' schema.
    #[error("{source_name}: cannot parse: {reason}")]
    Parse {
        /// File or source name.
        source_name: String,
        /// What is wrong.
        reason: String,
    },
    /// A name that is no muscle of the layout.
    #[error("{source_name}: preset {preset}: unknown muscle {muscle:?}")]
    UnknownMuscle {
        /// File or source name.
        source_name: String,
        /// The preset.
        preset: String,
        /// The name given.
        muscle: String,
    },
    /// A contraction that is not a number in [0, 1].
    #[error("{source_name}: preset {preset}: {muscle} = {value} is outside [0, 1]")]
    OutOfRange {
        /// File or source name.
        source_name: String,
        /// The preset.
        preset: String,
        /// The muscle (or `jaw`).
        muscle: String,
        /// The value given (NaN when it is not a number).
        value: f64,
    },
}

impl Presets {
    /// Parses and validates presets against `layout`.
    pub fn from_toml_str(source_name: &str, text: &str, layout: &MuscleLayout) -> Result<Self, PresetError> {
        let parse_error = |reason: String| PresetError::Parse { source_name: source_name.to_string(), reason };
        let table: toml::Table = toml::from_str(text).map_err(|e| parse_error(e.message().to_string()))?;
        let mut presets = Vec::new();
        for (key, value) in &table {
            let group = match key.as_str() {
                "expressions" => PresetGroup::Expression,
                "speech" => PresetGroup::Speech,
                "action_units" => PresetGroup::ActionUnit,
                other => {
                    return Err(parse_error(format!(
                        "unknown table [{other}] (expected [expressions.NAME], [speech.NAME] or [action_units.NAME])"
                    )));
                }
            };
            let toml::Value::Table(entries) = value else {
                return Err(parse_error(format!("{key} must be a table of presets")));
            };
            for (name, body) in entries {
                let toml::Value::Table(body) = body else {
                    return Err(parse_error(format!("{key}.{name} must be a table of muscle = contraction")));
                };
                presets.push(Preset {
                    name: name.clone(),
                    group,
                    muscles: parse_vector(source_name, name, body, layout)?,
                });
            }
        }
        presets.sort_by_key(|p| p.group as u8);
        Ok(Self { presets })
    }

    /// The preset called `name`.
    pub fn get(&self, name: &str) -> Option<&Preset> {
        self.presets.iter().find(|p| p.name == name)
    }

    /// The presets of `group`, in alphabetical order.
    pub fn group(&self, group: PresetGroup) -> impl Iterator<Item = &Preset> {
        self.presets.iter().filter(move |p| p.group == group)
    }
}

fn parse_vector(
    source_name: &str,
    preset: &str,
    body: &toml::Table,
    layout: &MuscleLayout,
) -> Result<MuscleVector, PresetError> {
    let mut vector = MuscleVector::neutral(layout);
    for (muscle, value) in body {
        let number = match value {
            toml::Value::Float(f) => *f,
            toml::Value::Integer(i) => *i as f64,
            _ => f64::NAN,
        };
        if !(0.0..=1.0).contains(&number) {
            return Err(PresetError::OutOfRange {
                source_name: source_name.to_string(),
                preset: preset.to_string(),
                muscle: muscle.clone(),
                value: number,
            });
        }
        let targets: Vec<usize> = if muscle == "jaw" {
            vector.jaw = number as f32;
            continue;
        } else if let Some(i) = layout.index_of(muscle) {
            vec![i]
        } else {
            [format!("{muscle}_left"), format!("{muscle}_right")].iter().filter_map(|n| layout.index_of(n)).collect()
        };
        if targets.is_empty() {
            return Err(PresetError::UnknownMuscle {
                source_name: source_name.to_string(),
                preset: preset.to_string(),
                muscle: muscle.clone(),
            });
        }
        for i in targets {
            vector.contractions[i] = number as f32;
        }
    }
    Ok(vector)
}
