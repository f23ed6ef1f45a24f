//! The facial muscles of the muscle-constraint face model (Morishima et al., paper §2) on the
//! layered tissue: Waters-style linear muscles, the orbicularis oris sphincter, the
//! orbicularis oculi rings and jaw rotation; the expression and speech presets; and the
//! feature points that estimation measures (§3-1, §3-5).
//!
//! A [`MuscleVector`] (one contraction in [0, 1] per muscle of a [`MuscleLayout`], plus the
//! jaw opening in [0, 1]) becomes a [`tissue::Drive`] through [`Face::drive`]: the applied
//! force on fascia node i is `Σ_m c_m F_m,i` (each muscle's force field at full contraction,
//! built from the rest geometry when the layout is loaded), then the jaw region's rest
//! targets, skull normals and forces are turned about the jaw axis. The tissue solver does
//! the rest.
//!
//! Architecture invariant: this crate does no file I/O. Layouts, presets and feature points
//! are parsed from `&str` (the shipped ones are compiled in as [`DEFAULT_LAYOUT_TOML`],
//! [`DEFAULT_PRESETS_TOML`] and [`DEFAULT_FEATURE_POINTS_TOML`]); it knows nothing of networks,
//! images on disk, windows or command lines.

pub mod feature_points;
pub mod jaw;
pub mod layout;
pub mod openings;
pub mod presets;
pub mod response;
pub mod spec;
pub mod topology;
pub mod warm_start;

pub use feature_points::{FeaturePoint, FeaturePoints, FeaturePointsError, ReferencePoints, SelectionReport};
pub use jaw::Jaw;
pub use layout::{Muscle, MuscleKind, MuscleLayout, Region, Side};
pub use openings::cut_openings;
pub use presets::{Preset, PresetError, PresetGroup, Presets};
pub use response::LinearResponse;
pub use spec::{LayoutError, LayoutProblem, LayoutSpec};
pub use warm_start::WarmStart;

use glam::Vec3;
use std::sync::Arc;
use tissue::{Drive, SolveError, Solver, Tissue, TissueState};

/// The shipped muscle layout for the canonical face (`assets/muscles.toml`).
pub const DEFAULT_LAYOUT_TOML: &str = include_str!("../../../assets/muscles.toml");
/// The shipped presets (`assets/presets.toml`).
pub const DEFAULT_PRESETS_TOML: &str = include_str!("../../../assets/presets.toml");
/// The shipped feature points for the canonical face and default camera
/// (`assets/feature_points.toml`, written by the `feature_points` binary).
pub const DEFAULT_FEATURE_POINTS_TOML: &str = include_str!("../../../assets/feature_points.toml");

/// Muscle contractions and jaw opening: what estimation outputs and the face is driven by.
#[derive(Clone, Debug, PartialEq)]
pub struct MuscleVector {
    /// Contraction per muscle of the layout, in layout order, each in [0, 1].
    pub contractions: Vec<f32>,
    /// Jaw opening in [0, 1] (1 = the layout's largest angle).
    pub jaw: f32,
}

impl MuscleVector {
    /// Every muscle relaxed, the jaw closed.
    pub fn neutral(layout: &MuscleLayout) -> Self {
        Self { contractions: vec![0.0; layout.len()], jaw: 0.0 }
    }

    /// Its values in the order of the muscle curves' columns: each contraction in layout
    /// order, then the jaw.
    pub fn values(&self) -> impl Iterator<Item = f32> + '_ {
        self.contractions.iter().copied().chain([self.jaw])
    }

    /// One muscle alone at `contraction`.
    pub fn single(layout: &MuscleLayout, muscle: usize, contraction: f32) -> Self {
        let mut v = Self::neutral(layout);
        v.contractions[muscle] = contraction;
        v
    }

    /// This vector scaled toward neutral by `strength` in [0, 1] (the paper's 11 steps).
    pub fn scaled(&self, strength: f32) -> Self {
        Self { contractions: self.contractions.iter().map(|c| c * strength).collect(), jaw: self.jaw * strength }
    }

    /// The vector with left and right swapped (for symmetry checks).
    pub fn mirrored(&self, layout: &MuscleLayout) -> Self {
        let mut out = self.clone();
        for i in 0..layout.len() {
            out.contractions[layout.mirror_muscle(i)] = self.contractions[i];
        }
        out
    }
}

/// Why a face could not be built.
#[derive(Debug, thiserror::Error)]
pub enum FaceError {
    /// The layout is invalid.
    #[error(transparent)]
    Layout(#[from] LayoutError),
    /// The tissue would be unstable.
    #[error(transparent)]
    Stability(#[from] tissue::StabilityError),
}

/// The face: a tissue with a muscle layout on it.
#[derive(Clone, Debug)]
pub struct Face {
    /// The tissue.
    pub tissue: Arc<Tissue>,
    /// The muscles and jaw.
    pub layout: MuscleLayout,
}

impl Face {
    /// Parses the layout file `layout_toml` (named `source_name` in errors), then
    /// [`Face::build_from_spec`].
    pub fn build(
        mesh: tissue::SurfaceMesh,
        params: tissue::TissueParams,
        source_name: &str,
        layout_toml: &str,
    ) -> Result<Self, FaceError> {
        Self::build_from_spec(mesh, params, source_name, &LayoutSpec::from_toml_str(source_name, layout_toml)?)
    }

    /// Cuts the openings `spec` lists into `mesh`, builds the tissue and builds the layout.
    pub fn build_from_spec(
        mesh: tissue::SurfaceMesh,
        params: tissue::TissueParams,
        source_name: &str,
        spec: &LayoutSpec,
    ) -> Result<Self, FaceError> {
        let mesh = cut_openings(source_name, &spec.openings, mesh)?;
        let tissue = Arc::new(Tissue::build(mesh, params)?);
        let layout = MuscleLayout::from_spec(source_name, spec, &tissue)?;
        Ok(Self { tissue, layout })
    }

    /// Loads `layout_toml` (named `source_name` in errors) onto `tissue`.
    pub fn new(tissue: Arc<Tissue>, source_name: &str, layout_toml: &str) -> Result<Self, LayoutError> {
        let layout = MuscleLayout::from_toml_str(source_name, layout_toml, &tissue)?;
        Ok(Self { tissue, layout })
    }

    /// The drive for `muscles`: muscle forces added to a rest drive, then the jaw turned.
    /// Contractions are clamped to [0, 1].
    pub fn drive(&self, muscles: &MuscleVector) -> Drive {
        let mut drive = Drive::at_rest(&self.tissue);
        self.add_to_drive(muscles, &mut drive);
        drive
    }

    /// Adds `muscles`' forces and jaw rotation to `drive`.
    pub fn add_to_drive(&self, muscles: &MuscleVector, drive: &mut Drive) {
        assert_eq!(muscles.contractions.len(), self.layout.len(), "one contraction per muscle");
        for (muscle, &c) in self.layout.muscles.iter().zip(&muscles.contractions) {
            let c = c.clamp(0.0, 1.0);
            if c == 0.0 {
                continue;
            }
            for &(node, force) in &muscle.full_force_n {
                let total = Vec3::from(drive.applied_force_n[node as usize]) + c * Vec3::from(force);
                drive.applied_force_n[node as usize] = total.to_array();
            }
        }
        self.layout.jaw.apply(&self.tissue, muscles.jaw.clamp(0.0, 1.0), drive);
    }

    /// The state to settle `drive` from: every node at its rest target, so the skin starts
    /// where the jaw has carried it. Starting from the closed rest face instead, a wide jaw
    /// opening moves the skull nodes by centimetres in one step and the solve diverges.
    pub fn start_state(&self, drive: &Drive) -> TissueState {
        TissueState { positions_cm: drive.rest_target_cm.clone(), steps_cm: vec![[0.0; 3]; self.tissue.node_count()] }
    }

    /// The state to settle `to` from, warm-started at `settled` (a state settled under
    /// `from`): every node moved by how far `to` moves its rest target, so the skin goes where
    /// the jaw carries it, as [`Face::start_state`] does from rest. Muscles alone leave the
    /// rest targets, and so the state, where they are.
    pub fn carried_state(&self, settled: &TissueState, from: &Drive, to: &Drive) -> TissueState {
        let positions_cm = settled
            .positions_cm
            .iter()
            .zip(&from.rest_target_cm)
            .zip(&to.rest_target_cm)
            .map(|((&p, &a), &b)| (Vec3::from(p) + (Vec3::from(b) - Vec3::from(a))).to_array())
            .collect();
        TissueState { positions_cm, steps_cm: settled.steps_cm.clone() }
    }

    /// Settles each muscle vector from its [start state](Face::start_state), all in one
    /// batch, and returns the states.
    pub fn settle_from_rest(
        &self,
        solver: &mut Solver,
        vectors: &[MuscleVector],
    ) -> Result<Vec<TissueState>, SolveError> {
        let drives: Vec<Drive> = vectors.iter().map(|v| self.drive(v)).collect();
        let mut states: Vec<TissueState> = drives.iter().map(|d| self.start_state(d)).collect();
        solver.settle_batch(&mut states, &drives)?;
        Ok(states)
    }
}
