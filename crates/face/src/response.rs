//! The face's linear response: per muscle and for the jaw, how far each node moves per unit
//! of contraction, as the secant from rest to a settle at [`RESPONSE_CONTRACTION`]. It is
//! the first-order model of the face that estimation refines its muscle vectors with; what
//! it misses (springs past their knee, the skull contact, muscles acting together) the
//! settles then show.

use crate::{Face, MuscleVector};
use glam::Vec3;
use tissue::{SolveError, Solver};

/// The contraction (and jaw opening) each response is measured at. The tissue's springs are
/// soft below their knee and stiffen past it, so a secant taken further out under-predicts
/// small movements: from rest to a blend at 0.15 of its strength, the secant at 0.5 made the
/// refined face miss the points by 0.27 px where the networks alone missed by 0.13; at 0.25
/// by 0.14, with stronger frames, the real track and the open test unchanged.
pub const RESPONSE_CONTRACTION: f32 = 0.25;

/// Per muscle and the jaw, the displacement of every node per unit of contraction (cm).
#[derive(Clone, Debug)]
pub struct LinearResponse {
    /// One field per muscle of the layout, in layout order, then one for the jaw.
    per_unit_cm: Vec<Vec<Vec3>>,
}

impl LinearResponse {
    /// Settles each muscle alone, and the jaw alone, at [`RESPONSE_CONTRACTION`] from rest
    /// (one batch) and keeps the secant displacements.
    pub fn measure(face: &Face, solver: &mut Solver) -> Result<Self, SolveError> {
        let layout = &face.layout;
        let mut vectors: Vec<MuscleVector> =
            (0..layout.len()).map(|m| MuscleVector::single(layout, m, RESPONSE_CONTRACTION)).collect();
        vectors.push(MuscleVector { jaw: RESPONSE_CONTRACTION, ..MuscleVector::neutral(layout) });
        let states = face.settle_from_rest(solver, &vectors)?;
        let rest = &face.tissue.rest_positions_cm;
        let per_unit_cm = states
            .iter()
            .map(|s| {
                s.positions_cm
                    .iter()
                    .zip(rest)
                    .map(|(&p, &r)| (Vec3::from(p) - Vec3::from(r)) / RESPONSE_CONTRACTION)
                    .collect()
            })
            .collect();
        Ok(Self { per_unit_cm })
    }

    /// The number of fields: the layout's muscles, then the jaw.
    pub fn variables(&self) -> usize {
        self.per_unit_cm.len()
    }

    /// Field `i` (see [`LinearResponse::variables`]): per node, cm per unit of contraction.
    pub fn field(&self, i: usize) -> &[Vec3] {
        &self.per_unit_cm[i]
    }
}
