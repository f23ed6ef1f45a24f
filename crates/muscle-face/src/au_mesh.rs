//! py-feat's map from FACS action units to the face mesh (`assets/pyfeat-au-mesh/`, MIT): a
//! linear model fitted on real faces (partial least squares) that takes 20 action-unit
//! intensities and the head's pitch, yaw and roll to the 478 vertices of the MediaPipe mesh in
//! 3D. Its first 468 vertices are the default face's.
//!
//! It is not this project's muscle model, so faces made with it test the estimator on
//! expressions the estimator's own simulator did not make (see [`crate::out_of_model`]). It is
//! a statistical fit, with co-occurring action units mixed, so it measures; it is not a target
//! to tune the muscle model toward.
//!
//! Its frame: x toward the person's left, y up, z toward the viewer, in units of about a
//! pixel of a face 200 units tall.

use anyhow::{Context, Result, bail};

/// The model's vertex count (MediaPipe's mesh with the iris points).
pub const VERTICES: usize = 478;

struct File {
    inputs: Vec<String>,
    coef: Vec<Vec<f32>>,
    intercept: Vec<f32>,
}

/// The map; see the module documentation.
#[derive(Clone, Debug, PartialEq)]
pub struct AuMesh {
    /// Its inputs in order: `AU01` … `AU43`, then `Pitch`, `Yaw`, `Roll`.
    pub inputs: Vec<String>,
    /// Per input, its 3 × 478 coefficients, axis-major (every x, then every y, then every z).
    coef: Vec<Vec<f32>>,
    /// The mesh with every input at 0, axis-major.
    intercept: Vec<f32>,
}

impl AuMesh {
    /// Reads the map from its JSON (`name` stands for the file in messages).
    pub fn from_json(text: &str, name: &str) -> Result<Self> {
        let json: serde_json::Value =
            serde_json::from_str(text).with_context(|| format!("{name}: not an AU-to-mesh file"))?;
        let numbers = |value: &serde_json::Value, what: &str| -> Result<Vec<f32>> {
            let list = value.as_array().with_context(|| format!("{name}: {what} is not a list"))?;
            list.iter()
                .map(|v| {
                    v.as_f64().map(|v| v as f32).with_context(|| format!("{name}: {what} holds {v}, not a number"))
                })
                .collect()
        };
        let inputs: Vec<String> = json["inputs"]
            .as_array()
            .with_context(|| format!("{name}: no list of inputs"))?
            .iter()
            .map(|v| v.as_str().map(String::from).with_context(|| format!("{name}: an input is {v}, not a name")))
            .collect::<Result<_>>()?;
        let coef: Vec<Vec<f32>> = json["coef"]
            .as_array()
            .with_context(|| format!("{name}: no coefficient rows"))?
            .iter()
            .enumerate()
            .map(|(i, row)| numbers(row, &format!("coefficient row {i}")))
            .collect::<Result<_>>()?;
        let file = File { inputs, coef, intercept: numbers(&json["intercept"], "the intercept")? };
        let width = 3 * VERTICES;
        if file.coef.len() != file.inputs.len() {
            bail!("{name}: {} coefficient rows for {} inputs", file.coef.len(), file.inputs.len());
        }
        if let Some(i) = file.coef.iter().position(|row| row.len() != width) {
            bail!("{name}: coefficient row {} ({}) has {} values, not {width}", i, file.inputs[i], file.coef[i].len());
        }
        if file.intercept.len() != width {
            bail!("{name}: the intercept has {} values, not {width}", file.intercept.len());
        }
        if file.coef.iter().flatten().chain(&file.intercept).any(|v| !v.is_finite()) {
            bail!("{name}: a value is not finite");
        }
        Ok(Self { inputs: file.inputs, coef: file.coef, intercept: file.intercept })
    }

    /// The shipped map (built in, or from `MUSCLE_FACE_ASSETS`).
    pub fn load_default() -> Result<Self> {
        let asset = crate::assets::Assets::from_env().read(crate::assets::AU_MESH)?;
        let text = std::str::from_utf8(&asset.bytes).with_context(|| format!("{}: not UTF-8", asset.name))?;
        Self::from_json(text, &asset.name)
    }

    /// The action units it takes, in order (`AU01`, …).
    pub fn action_units(&self) -> impl Iterator<Item = &str> {
        self.inputs.iter().map(String::as_str).filter(|name| name.starts_with("AU"))
    }

    /// The mesh (all 478 vertices) for `aus` (by name, intensities on the model's scale; the
    /// rest 0) with the head frontal. An unknown name is an error.
    pub fn mesh(&self, aus: &[(&str, f32)]) -> Result<Vec<[f32; 3]>> {
        let mut flat = self.intercept.clone();
        for &(name, intensity) in aus {
            let Some(row) = self.inputs.iter().position(|input| input == name) else {
                bail!("{name} is not an input of the AU-to-mesh map (it has {})", self.inputs.join(", "));
            };
            for (value, c) in flat.iter_mut().zip(&self.coef[row]) {
                *value += intensity * c;
            }
        }
        Ok((0..VERTICES).map(|v| [flat[v], flat[VERTICES + v], flat[2 * VERTICES + v]]).collect())
    }
}
