//! Every parameter of the tissue and its solver, in one documented struct.
//!
//! Units: lengths in cm, forces in N, masses in kg, time in s. Stiffnesses of springs in
//! N/cm; of volume preservation in N/cm² (energy k/2 (V-V0)²/|V0|, V in cm³).
//!
//! The layer structure and the forces follow Lee, Terzopoulos and Waters, "Realistic modeling
//! for facial animation" (SIGGRAPH 1995), which the muscle-constraint face model builds on:
//! a stiff epidermis, a soft dermal-fatty layer, a fascia sheet and a soft muscle layer over
//! the skull, with biphasic springs that stiffen beyond a strain threshold. The values are
//! chosen for the canonical face mesh (about 15 cm tall); the shipped defaults are in
//! `assets/tissue.toml`.

use crate::host::CM_PER_M;
use serde::{Deserialize, Serialize};

/// Parameters of the layered tissue and of its solver.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TissueParams {
    /// Thickness of the dermal-fatty layer: epidermis to fascia (cm). Default 0.3.
    pub dermal_fatty_thickness_cm: f32,
    /// Thickness of the muscle layer: fascia to skull (cm). Default 0.5.
    pub muscle_layer_thickness_cm: f32,

    /// Epidermal springs (along the skin surface), small-strain stiffness (N/cm). Default 0.7.
    pub epidermal_stiffness_n_per_cm: f32,
    /// Dermal-fatty springs (epidermis to fascia, with cross-bracing) (N/cm). Default 0.3.
    pub dermal_fatty_stiffness_n_per_cm: f32,
    /// Fascia springs (along the fascia sheet) (N/cm). Default 0.6.
    pub fascia_stiffness_n_per_cm: f32,
    /// Muscle-layer springs (fascia to skull, with cross-bracing) (N/cm). Default 0.05: soft,
    /// so the skin slides over the skull.
    pub muscle_layer_stiffness_n_per_cm: f32,
    /// Biphasic springs: stiffness beyond the threshold is this many times the small-strain
    /// stiffness. Default 3.
    pub biphasic_ratio: f32,
    /// Biphasic springs: the strain |l - L| / L at which springs stiffen. Default 0.3.
    pub biphasic_strain_threshold: f32,

    /// Volume preservation per prism element (N/cm²). Default 1.0.
    pub volume_stiffness_n_per_cm2: f32,
    /// Nodal restoration of epidermal nodes toward their rest position (N/cm). Default 0.01.
    pub epidermal_restoration_n_per_cm: f32,
    /// Nodal restoration of fascia nodes toward their rest position (N/cm). Default 0.02.
    pub fascia_restoration_n_per_cm: f32,

    /// Mass of an epidermal node (kg). Default 2e-4 (0.2 g).
    pub epidermal_node_mass_kg: f32,
    /// Mass of a fascia node (kg). Default 3e-4 (0.3 g).
    pub fascia_node_mass_kg: f32,
    /// Damping coefficient γ per node (N·s/cm). Default 2e-4.
    pub damping_n_s_per_cm: f32,
    /// Time step of the dynamics (s). Default 1e-4.
    pub time_step_s: f32,

    /// Fascia nodes are kept at least this far outside the skull surface (cm). Default 0.
    pub skull_gap_cm: f32,

    /// Settle: converged when the largest net force on any free node is below this (N).
    /// Default 1e-4, about 1 % of the force a fully contracted muscle applies to one node; the
    /// surface of every preset then lies within 3e-3 cm of its settle to 1e-5 N.
    pub force_tolerance_n: f32,
    /// Settle: the steps are reported on (residual, energy, largest step) every this many
    /// steps, and the swing, stall and energy rules read the reports. The tolerance is watched
    /// at every step. Default 25.
    pub check_interval_steps: u32,
    /// Settle: a solve that has not converged after this many steps is an error. Default 4000.
    pub max_steps: u32,
    /// Settle: relaxation ω of the Jacobi step, α_i = ω / D_i with D_i the sum of the
    /// stiffnesses acting on node i. Default 1.8.
    pub relaxation: f32,
    /// Settle: momentum β of the accelerated Jacobi step. Default 0.85.
    pub momentum: f32,
}

impl Default for TissueParams {
    fn default() -> Self {
        Self {
            dermal_fatty_thickness_cm: 0.3,
            muscle_layer_thickness_cm: 0.5,
            epidermal_stiffness_n_per_cm: 0.7,
            dermal_fatty_stiffness_n_per_cm: 0.3,
            fascia_stiffness_n_per_cm: 0.6,
            muscle_layer_stiffness_n_per_cm: 0.05,
            biphasic_ratio: 3.0,
            biphasic_strain_threshold: 0.3,
            volume_stiffness_n_per_cm2: 1.0,
            epidermal_restoration_n_per_cm: 0.01,
            fascia_restoration_n_per_cm: 0.02,
            epidermal_node_mass_kg: 2e-4,
            fascia_node_mass_kg: 3e-4,
            damping_n_s_per_cm: 2e-4,
            time_step_s: 1e-4,
            skull_gap_cm: 0.0,
            force_tolerance_n: 1e-4,
            check_interval_steps: 25,
            max_steps: 4000,
            relaxation: 1.8,
            momentum: 0.85,
        }
    }
}

/// A parameter file that cannot be used; names the source and the field.
#[derive(Debug, thiserror::Error)]
pub enum ParamsError {
    /// Not valid TOML, or an unknown field.
    #[error("{source_name}: {reason}")]
    Parse {
        /// File or source name.
        source_name: String,
        /// The parser's message.
        reason: String,
    },
    /// A value outside its allowed range.
    #[error("{source_name}: {field} = {value} is out of range: {rule}")]
    OutOfRange {
        /// File or source name.
        source_name: String,
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The rule it breaks.
        rule: &'static str,
    },
}

impl TissueParams {
    /// Parses and validates TOML; missing fields take their defaults.
    pub fn from_toml_str(source_name: &str, text: &str) -> Result<Self, ParamsError> {
        let params: Self = toml::from_str(text)
            .map_err(|e| ParamsError::Parse { source_name: source_name.to_string(), reason: e.to_string() })?;
        params.validate(source_name)?;
        Ok(params)
    }

    /// Checks every value against its range.
    pub fn validate(&self, source_name: &str) -> Result<(), ParamsError> {
        let check = |field: &'static str, value: f64, ok: bool, rule: &'static str| {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(ParamsError::OutOfRange { source_name: source_name.to_string(), field, value, rule })
            }
        };
        let positive: [(&'static str, f32); 12] = [
            ("dermal_fatty_thickness_cm", self.dermal_fatty_thickness_cm),
            ("muscle_layer_thickness_cm", self.muscle_layer_thickness_cm),
            ("epidermal_stiffness_n_per_cm", self.epidermal_stiffness_n_per_cm),
            ("dermal_fatty_stiffness_n_per_cm", self.dermal_fatty_stiffness_n_per_cm),
            ("fascia_stiffness_n_per_cm", self.fascia_stiffness_n_per_cm),
            ("muscle_layer_stiffness_n_per_cm", self.muscle_layer_stiffness_n_per_cm),
            ("biphasic_strain_threshold", self.biphasic_strain_threshold),
            ("epidermal_node_mass_kg", self.epidermal_node_mass_kg),
            ("fascia_node_mass_kg", self.fascia_node_mass_kg),
            ("time_step_s", self.time_step_s),
            ("force_tolerance_n", self.force_tolerance_n),
            ("relaxation", self.relaxation),
        ];
        for (field, value) in positive {
            check(field, value as f64, value > 0.0, "must be positive")?;
        }
        let non_negative = [
            ("volume_stiffness_n_per_cm2", self.volume_stiffness_n_per_cm2),
            ("damping_n_s_per_cm", self.damping_n_s_per_cm),
            ("skull_gap_cm", self.skull_gap_cm),
            ("epidermal_restoration_n_per_cm", self.epidermal_restoration_n_per_cm),
            ("fascia_restoration_n_per_cm", self.fascia_restoration_n_per_cm),
        ];
        for (field, value) in non_negative {
            check(field, value as f64, value >= 0.0, "must not be negative")?;
        }
        check("biphasic_ratio", self.biphasic_ratio as f64, self.biphasic_ratio >= 1.0, "must be at least 1")?;
        check(
            "relaxation",
            self.relaxation as f64,
            self.relaxation < 1.0 + self.momentum,
            "must be below 1 + momentum",
        )?;
        check("momentum", self.momentum as f64, (0.0..1.0).contains(&self.momentum), "must be in [0, 1)")?;
        check(
            "check_interval_steps",
            self.check_interval_steps as f64,
            self.check_interval_steps >= 1,
            "must be at least 1",
        )?;
        check(
            "max_steps",
            self.max_steps as f64,
            self.max_steps >= self.check_interval_steps,
            "must be at least check_interval_steps",
        )?;
        // Semi-implicit Euler is stable while the damping factor 1 - γ dt / m stays positive.
        let min_mass = self.epidermal_node_mass_kg.min(self.fascia_node_mass_kg);
        let damping_factor = CM_PER_M * self.damping_n_s_per_cm * self.time_step_s / min_mass;
        check("damping_n_s_per_cm", damping_factor as f64, damping_factor < 1.0, "γ·dt/m must stay below 1")?;
        Ok(())
    }
}
