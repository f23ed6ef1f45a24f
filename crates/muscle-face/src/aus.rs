//! FACS action-unit intensities from a muscle vector, in OpenFace 2.0's columns (`AU01_r` …,
//! 0 to 5), so that the output slots into tools that read OpenFace.
//!
//! Each action unit is the action of the muscles the FACS manual names as its basis (Ekman,
//! Friesen & Hager, 2002); its intensity is 5 × the mean contraction of those muscles of the
//! layout (both sides of a paired muscle; 1 is the layout's full contraction), the jaw's
//! opening for AU26. So the intensities are only as good as the muscle vector: where the
//! estimator takes one muscle for another (zygomaticus minor for major, say), the action
//! units follow it.
//!
//! OpenFace's AU45 (blink) has no column here: it is the relaxation of the lid's levator with
//! orbicularis oculi's palpebral part, which this layout cannot tell from AU7 (the palpebral
//! part alone).

use face::{MuscleLayout, MuscleVector};

/// The highest intensity, as OpenFace's `_r` columns.
pub const MAX_INTENSITY: f32 = 5.0;

/// An action unit and the muscles that make it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ActionUnit {
    /// Its OpenFace column, e.g. `AU12_r`.
    pub column: &'static str,
    /// Its FACS name.
    pub name: &'static str,
    /// The layout's muscles that make it, by name without the `_left`/`_right` side (both
    /// sides count); empty for the jaw.
    pub muscles: &'static [&'static str],
}

/// OpenFace's intensity columns but AU45, with their FACS muscular basis.
pub const ACTION_UNITS: [ActionUnit; 16] = [
    ActionUnit { column: "AU01_r", name: "inner brow raiser", muscles: &["frontalis_inner"] },
    ActionUnit { column: "AU02_r", name: "outer brow raiser", muscles: &["frontalis_outer"] },
    ActionUnit { column: "AU04_r", name: "brow lowerer", muscles: &["corrugator"] },
    ActionUnit { column: "AU05_r", name: "upper lid raiser", muscles: &["levator_palpebrae"] },
    ActionUnit { column: "AU06_r", name: "cheek raiser", muscles: &["orbicularis_oculi_orbital"] },
    ActionUnit { column: "AU07_r", name: "lid tightener", muscles: &["orbicularis_oculi_palpebral"] },
    ActionUnit { column: "AU09_r", name: "nose wrinkler", muscles: &["levator_labii_superioris_alaeque_nasi"] },
    ActionUnit { column: "AU10_r", name: "upper lip raiser", muscles: &["levator_labii_superioris"] },
    ActionUnit { column: "AU12_r", name: "lip corner puller", muscles: &["zygomaticus_major"] },
    ActionUnit { column: "AU14_r", name: "dimpler", muscles: &["buccinator"] },
    ActionUnit { column: "AU15_r", name: "lip corner depressor", muscles: &["depressor_anguli_oris"] },
    ActionUnit { column: "AU17_r", name: "chin raiser", muscles: &["mentalis"] },
    ActionUnit { column: "AU20_r", name: "lip stretcher", muscles: &["risorius"] },
    ActionUnit { column: "AU23_r", name: "lip tightener", muscles: &["orbicularis_oris_tightener"] },
    ActionUnit { column: "AU25_r", name: "lips part", muscles: &["depressor_labii_inferioris"] },
    ActionUnit { column: "AU26_r", name: "jaw drop", muscles: &[] },
];

/// The main action units OpenFace has no intensity column for, with their FACS names (their
/// presets are in `assets/presets.toml`).
pub const OTHER_ACTION_UNITS: [(&str, &str); 6] = [
    ("AU16", "lower lip depressor"),
    ("AU18", "lip pucker"),
    ("AU22", "lip funneler"),
    ("AU24", "lip presser"),
    ("AU27", "mouth stretch"),
    ("AU43", "eyes closed"),
];

/// The FACS name of action unit `au` (`AU06`, or OpenFace's `AU06_r`), if it is one of
/// [`ACTION_UNITS`] or [`OTHER_ACTION_UNITS`].
pub fn facs_name(au: &str) -> Option<&'static str> {
    let au = au.trim_end_matches("_r");
    ACTION_UNITS
        .iter()
        .map(|unit| (unit.column.trim_end_matches("_r"), unit.name))
        .chain(OTHER_ACTION_UNITS)
        .find(|(code, _)| *code == au)
        .map(|(_, name)| name)
}

/// The action units a layout can make: each with its muscles' indices.
#[derive(Clone, Debug, PartialEq)]
pub struct AuMap {
    /// (action unit, its muscles in the layout); the jaw's has none.
    pub units: Vec<(ActionUnit, Vec<usize>)>,
    /// Action units left out because the layout has none of their muscles.
    pub missing: Vec<ActionUnit>,
}

impl AuMap {
    /// The map for `layout`: an action unit whose muscles the layout lacks is left out (and
    /// listed in `missing`).
    pub fn new(layout: &MuscleLayout) -> Self {
        let (mut units, mut missing) = (Vec::new(), Vec::new());
        for unit in ACTION_UNITS {
            let muscles: Vec<usize> = (0..layout.muscles.len())
                .filter(|&m| {
                    let name = &layout.muscles[m].name;
                    let base = name.strip_suffix("_left").or_else(|| name.strip_suffix("_right")).unwrap_or(name);
                    unit.muscles.contains(&base)
                })
                .collect();
            if unit.muscles.is_empty() || !muscles.is_empty() {
                units.push((unit, muscles));
            } else {
                missing.push(unit);
            }
        }
        Self { units, missing }
    }

    /// Each action unit's intensity (0 to [`MAX_INTENSITY`]) for `muscles`, in the order of
    /// [`AuMap::units`].
    pub fn intensities(&self, muscles: &MuscleVector) -> Vec<f32> {
        self.units
            .iter()
            .map(|(_, indices)| {
                let contraction = if indices.is_empty() {
                    muscles.jaw
                } else {
                    indices.iter().map(|&m| muscles.contractions[m]).sum::<f32>() / indices.len() as f32
                };
                (MAX_INTENSITY * contraction).clamp(0.0, MAX_INTENSITY)
            })
            .collect()
    }

    /// The header of `aus.csv`: `frame,timestamp,success,AU01_r,…`.
    pub fn csv_header(&self) -> String {
        let mut header = String::from("frame,timestamp,success");
        for (unit, _) in &self.units {
            header.push(',');
            header.push_str(unit.column);
        }
        header.push('\n');
        header
    }

    /// One row of `aus.csv`: frame `frame` at `timestamp_s`, its intensities for `muscles`,
    /// or (without a vector: a frame not estimated) `success` 0 and zeros, as OpenFace writes
    /// a frame without a face.
    pub fn csv_row(&self, frame: usize, timestamp_s: f64, muscles: Option<&MuscleVector>) -> String {
        let mut row = format!("{frame},{timestamp_s:.3},{}", u8::from(muscles.is_some()));
        let values = muscles.map_or_else(|| vec![0.0; self.units.len()], |m| self.intensities(m));
        for value in values {
            row.push(',');
            crate::tracks::push_fixed(&mut row, value, 2);
        }
        row.push('\n');
        row
    }
}
