//! Refinement of the networks' estimate against what was measured (beyond the paper, whose
//! regeneration takes the networks' output as it is).
//!
//! The networks are a learned inverse, and an inverse of a many-to-one map averages: on
//! vectors they were not trained on, the face they regenerate misses the measured points by
//! one to two pixels (the open test: 1.6 px). The face's [`LinearResponse`] projected into
//! the neutral image gives, per feature point, its image displacement per unit of each
//! contraction (the columns of J).
//! From the last settled state (displacements d₀ at the feature points, vector a), the
//! displacements of a vector m are predicted as d₀ + J (m − a), and the refined vector is
//!
//!   m* = argmin over 0 ≤ m ≤ 1 of |d − d₀ − J (m − a)|² + λ |m − m_net|²,
//!
//! with d the measured displacements and m_net the networks' estimate: a damped Gauss–Newton
//! step from the settled state, bounded to the contraction range, whose prior keeps
//! contractions that the points cannot tell apart where the networks put them. The settle of
//! m* then corrects what the linear prediction misses, the next batch is refined from that
//! settled state, and each settle corrects J along the step it took ([`Refinement::learn`]).
//! Solved by projected coordinate descent (the box-constrained quadratic is strictly convex,
//! so the sweeps converge).

use face::{Face, LinearResponse, MuscleVector};
use glam::{Mat2, Vec2, Vec3};
use render::Camera;

/// How the refinement fits, with the values it was measured with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefineParams {
    /// The prior weight λ relative to the mean diagonal of JᵀJ. Smaller fits the points
    /// closer and trusts the networks less where the points are ambiguous.
    pub prior_weight: f32,
    /// Coordinate-descent sweeps per frame.
    pub sweeps: usize,
    /// The shortest change of the muscle vector (Euclidean, in contraction units) that
    /// [`Refinement::learn`] learns from.
    pub min_secant_step: f32,
    /// The share of what [`Refinement::learn`] has learned that each further update keeps: J
    /// is pulled back toward the measured response by 1 % per update, so it follows the last
    /// hundred or so settles and cannot drift over a long sequence (on a 2,000-frame track,
    /// with no forgetting the error crept up by 0.1 px; with it, it stays level).
    pub secant_retention: f32,
    /// The weight of each point the neutral frame measures beyond the feature points the
    /// networks read (MediaPipe's 468, OpenFace's 68), relative to a feature point's; 0 fits
    /// the feature points alone. A point a later frame misses keeps its prediction from the
    /// last settled state, so it pulls toward no change.
    pub other_points_weight: f32,
    /// Refine-and-settle rounds per frame: each round after the first refines again from the
    /// state the last one settled to (nearer than the batch's anchor, so J's first-order
    /// prediction misses less) and settles from there. Measured (`out_of_model`, all 468
    /// points frontal; the shipped real track, `tools/score_tracks.py`; steps a frame on the
    /// latter): 1 round 1.57 px, 1.761 px, 123.9 steps; 2 rounds 1.49, 1.715, 235.0; 3 rounds
    /// 1.48, 1.702, 363.9.
    pub passes: usize,
}

impl Default for RefineParams {
    fn default() -> Self {
        Self {
            prior_weight: 0.05,
            sweeps: 40,
            min_secant_step: 0.02,
            secant_retention: 0.99,
            other_points_weight: 1.0,
            passes: 1,
        }
    }
}

/// A muscle vector and its settled feature displacements (px, in the refinement's vertex
/// order): one end of a step [`Refinement::learn`] learns from.
pub type Settled<'a> = (&'a MuscleVector, &'a [Vec2]);

/// A muscle vector as the refinement's variables: contractions, then the jaw, clamped.
fn pack(m: &MuscleVector) -> Vec<f32> {
    m.values().map(|c| c.clamp(0.0, 1.0)).collect()
}

/// The change of the variables from `from` to `to`.
fn step(from: &MuscleVector, to: &MuscleVector) -> Vec<f32> {
    pack(to).iter().zip(pack(from)).map(|(b, a)| b - a).collect()
}

/// One vertex's row of J times a vector of the variables: its displacement (px).
fn row_times(row: &[Vec2], x: &[f32]) -> Vec2 {
    row.iter().zip(x).fold(Vec2::ZERO, |sum, (j, &xi)| sum + xi * *j)
}

/// J: per vertex of `vertices`, per variable of `response` (muscles in layout order, then the
/// jaw), its image displacement per unit of contraction (px) at rest, seen through `camera`
/// with model image displacements carried into the image by `model_to_image`.
pub fn jacobian_px(
    face: &Face,
    response: &LinearResponse,
    camera: &Camera,
    model_to_image: Mat2,
    vertices: &[u32],
) -> Vec<Vec<Vec2>> {
    let rest = &face.tissue.surface.positions_cm;
    // The projection's derivative along each field, by central differences (cm).
    let h = 0.01;
    vertices
        .iter()
        .map(|&v| {
            let at = Vec3::from(rest[v as usize]);
            (0..response.variables())
                .map(|i| {
                    let d = response.field(i)[v as usize];
                    let plus = camera.project((at + h * d).to_array());
                    let minus = camera.project((at - h * d).to_array());
                    match (plus, minus) {
                        (Some(p), Some(m)) => model_to_image * ((Vec2::from(p) - Vec2::from(m)) / (2.0 * h)),
                        _ => Vec2::ZERO,
                    }
                })
                .collect()
        })
        .collect()
}

/// JᵀWJ of the variables `columns` of J ([`jacobian_px`]), row-major `columns × columns`
/// (px² per unit of contraction squared), each row of J weighted by `row_weights` (all 1
/// without).
pub fn gram(jacobian_px: &[Vec<Vec2>], columns: &[usize], row_weights: Option<&[f32]>) -> Vec<f32> {
    let m = columns.len();
    let mut product = vec![0.0f32; m * m];
    for (r, row) in jacobian_px.iter().enumerate() {
        let w = row_weights.map_or(1.0, |weights| weights[r]);
        for (a, &i) in columns.iter().enumerate() {
            for (b, &j) in columns.iter().enumerate() {
                product[a * m + b] += w * row[i].dot(row[j]);
            }
        }
    }
    product
}

/// The projected response of the feature points and the normal matrix of the refinement.
#[derive(Clone, Debug)]
pub struct Refinement {
    /// The fitted vertices, in order.
    vertices: Vec<u32>,
    /// Each fitted vertex's weight in the fit.
    weights: Vec<f32>,
    /// Per feature vertex, per variable (muscles in layout order, then the jaw), its
    /// neutral-image displacement per unit of contraction (px).
    jacobian_px: Vec<Vec<Vec2>>,
    /// J as measured from the linear response, before any learning.
    measured_jacobian_px: Vec<Vec<Vec2>>,
    /// JᵀJ + λI, row-major, variables × variables.
    normal: Vec<f32>,
    /// λ (px²).
    lambda: f32,
    params: RefineParams,
}

impl Refinement {
    /// The refinement for feature vertices `vertices` seen through `camera`, with model image
    /// displacements carried into the neutral image by `model_to_image`.
    pub fn new(
        face: &Face,
        response: &LinearResponse,
        camera: &Camera,
        model_to_image: Mat2,
        vertices: &[u32],
        feature_vertices: &[u32],
        params: RefineParams,
    ) -> Self {
        let weights: Vec<f32> = vertices
            .iter()
            .map(|v| if feature_vertices.contains(v) { 1.0 } else { params.other_points_weight })
            .collect();
        Self::with_jacobian(vertices, weights, jacobian_px(face, response, camera, model_to_image, vertices), params)
    }

    /// The refinement of a given J (per vertex, per variable, px per unit of contraction),
    /// each vertex weighted by `weights`.
    fn with_jacobian(vertices: &[u32], weights: Vec<f32>, jacobian_px: Vec<Vec<Vec2>>, params: RefineParams) -> Self {
        let variables = jacobian_px.first().map_or(0, Vec::len);
        // The mean diagonal of JᵀWJ: the mean over variables of the weighted squared column
        // lengths.
        let mean_diagonal = jacobian_px
            .iter()
            .zip(&weights)
            .map(|(row, w)| w * row.iter().map(|j| j.length_squared()).sum::<f32>())
            .sum::<f32>()
            / variables.max(1) as f32;
        let mut refinement = Self {
            vertices: vertices.to_vec(),
            weights,
            measured_jacobian_px: jacobian_px.clone(),
            jacobian_px,
            normal: Vec::new(),
            lambda: params.prior_weight * mean_diagonal.max(1e-6),
            params,
        };
        refinement.form_normal();
        refinement
    }

    /// JᵀWJ + λI from the current J.
    fn form_normal(&mut self) {
        let variables = self.jacobian_px.first().map_or(0, Vec::len);
        let mut normal = gram(&self.jacobian_px, &(0..variables).collect::<Vec<_>>(), Some(&self.weights));
        for i in 0..variables {
            normal[i * variables + i] += self.lambda;
        }
        self.normal = normal;
    }

    /// Corrects J with a batch's settles (Broyden's update, one settle after the other): each
    /// pair goes from a vector with its settled feature displacements (px) to the vector
    /// settled from there and its displacements, so J is changed, least in the Frobenius
    /// norm, to take that step to the other. The response of the face stiffens as springs
    /// pass their knee, and muscles acting together move it less than the sum of their single
    /// responses; the update keeps J true near where the face is. Steps shorter than
    /// [`RefineParams::min_secant_step`] carry more solver tolerance than response and are
    /// skipped; older corrections fade (see [`RefineParams::secant_retention`]). The normal
    /// matrix is formed once, after the batch.
    pub fn learn(&mut self, settles: &[(Settled<'_>, Settled<'_>)]) {
        for &((from, from_px), (to, to_px)) in settles {
            let step = step(from, to);
            let length2: f32 = step.iter().map(|s| s * s).sum();
            if length2 < self.params.min_secant_step * self.params.min_secant_step {
                continue;
            }
            for (((row, measured), &a), &b) in
                self.jacobian_px.iter_mut().zip(&self.measured_jacobian_px).zip(from_px).zip(to_px)
            {
                let predicted = row_times(row, &step);
                let miss = (b - a - predicted) / length2;
                for ((j, &s), m) in row.iter_mut().zip(&step).zip(measured) {
                    *j = *m + self.params.secant_retention * (*j + s * miss - *m);
                }
            }
        }
        self.form_normal();
    }

    /// The feature vertices, in the order of the displacement slices the other methods take.
    pub fn vertices(&self) -> &[u32] {
        &self.vertices
    }

    /// The first-order prediction of the feature displacements of vector `to`, from the
    /// settled displacements `from_px` of vector `from`: d₀ + J (to − from), px.
    pub fn predict_px(&self, from: &MuscleVector, from_px: &[Vec2], to: &MuscleVector) -> Vec<Vec2> {
        let step = step(from, to);
        self.jacobian_px.iter().zip(from_px).map(|(row, &d0)| d0 + row_times(row, &step)).collect()
    }

    /// The refined vector: `estimate` (the networks') moved so that the predicted feature
    /// displacements meet `measured_px`, from the settled `anchor_px` of `anchor`.
    pub fn refine(
        &self,
        estimate: &MuscleVector,
        anchor: &MuscleVector,
        anchor_px: &[Vec2],
        measured_px: &[Vec2],
    ) -> MuscleVector {
        let n = self.normal.len().isqrt();
        let (a, prior) = (pack(anchor), pack(estimate));
        // g = Jᵀ (d − d₀ + J a) + λ m_net.
        let mut g: Vec<f32> = prior.iter().map(|p| self.lambda * p).collect();
        for (((row, &d), &d0), &w) in self.jacobian_px.iter().zip(measured_px).zip(anchor_px).zip(&self.weights) {
            let target = w * (d - d0 + row_times(row, &a));
            for (gi, j) in g.iter_mut().zip(row) {
                *gi += j.dot(target);
            }
        }
        let mut m = prior;
        for _ in 0..self.params.sweeps {
            for i in 0..n {
                let row = &self.normal[i * n..(i + 1) * n];
                let off_diagonal: f32 = row.iter().zip(&m).map(|(h, x)| h * x).sum::<f32>() - row[i] * m[i];
                m[i] = ((g[i] - off_diagonal) / row[i]).clamp(0.0, 1.0);
            }
        }
        let jaw = m.pop().expect("the jaw is the last variable");
        MuscleVector { contractions: m, jaw }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A made-up J: 12 vertices, 5 variables (4 muscles and the jaw), seeded.
    fn refinement() -> Refinement {
        let mut seed = 7u32;
        let mut next = move || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0
        };
        let jacobian = (0..12).map(|_| (0..5).map(|_| Vec2::new(next(), next()) * 6.0).collect()).collect();
        Refinement::with_jacobian(&(0..12).collect::<Vec<u32>>(), vec![1.0; 12], jacobian, RefineParams::default())
    }

    fn vector(values: [f32; 5]) -> MuscleVector {
        MuscleVector { contractions: values[..4].to_vec(), jaw: values[4] }
    }

    /// The objective's gradient at `m` (see the module comment), per variable.
    fn gradient(r: &Refinement, m: &MuscleVector, estimate: &MuscleVector, measured: &[Vec2]) -> Vec<f32> {
        let zero = vector([0.0; 5]);
        let predicted = r.predict_px(&zero, &vec![Vec2::ZERO; measured.len()], m);
        let (m, prior) = (pack(m), pack(estimate));
        (0..m.len())
            .map(|i| {
                let fit: f32 =
                    r.jacobian_px.iter().zip(&predicted).zip(measured).map(|((row, p), d)| row[i].dot(*p - *d)).sum();
                2.0 * (fit + r.lambda * (m[i] - prior[i]))
            })
            .collect()
    }

    #[test]
    fn the_refined_vector_is_the_minimum_of_the_bounded_least_squares() {
        let r = refinement();
        let zero = vector([0.0; 5]);
        // Measured points that a vector partly outside the range explains.
        let truth = [0.3, 1.8, -0.6, 0.6, 0.5];
        let measured: Vec<Vec2> = r.jacobian_px.iter().map(|row| row_times(row, &truth)).collect();
        let estimate = vector([0.5, 0.5, 0.5, 0.5, 0.5]);
        let refined = r.refine(&estimate, &zero, &[Vec2::ZERO; 12], &measured);
        let g = gradient(&r, &refined, &estimate, &measured);
        let scale = r.normal[0];
        for (i, (&m, &gi)) in pack(&refined).iter().zip(&g).enumerate() {
            // Karush–Kuhn–Tucker: no descent direction stays inside the box.
            if m <= 0.0 {
                assert!(gi >= -1e-4 * scale, "variable {i} at 0 with gradient {gi}");
            } else if m >= 1.0 {
                assert!(gi <= 1e-4 * scale, "variable {i} at 1 with gradient {gi}");
            } else {
                assert!(gi.abs() <= 1e-4 * scale, "variable {i} at {m} with gradient {gi}");
            }
        }
        let at_bounds = pack(&refined).iter().filter(|&&m| m == 0.0 || m == 1.0).count();
        assert!(at_bounds > 0, "the bounds are active: {refined:?}");
    }

    #[test]
    fn learning_a_settle_makes_the_response_reproduce_it_and_leaves_other_directions_alone() {
        let mut r = refinement();
        let (from, to) = (vector([0.1, 0.2, 0.4, 0.0, 0.1]), vector([0.4, 0.2, 0.7, 0.0, 0.1]));
        let from_px = vec![Vec2::new(1.0, -2.0); 12];
        // The face moved 20 % less than the linear response says, and sideways a little.
        let to_px: Vec<Vec2> = r
            .predict_px(&from, &from_px, &to)
            .iter()
            .zip(&from_px)
            .map(|(&p, &f)| f + 0.8 * (p - f) + Vec2::new(0.3, 0.0))
            .collect();
        let miss = |r: &Refinement| -> f32 {
            r.predict_px(&from, &from_px, &to).iter().zip(&to_px).map(|(p, t)| p.distance(*t)).sum()
        };
        let before = miss(&r);
        // A direction orthogonal to the step (which is +0.3 on variables 0 and 2).
        let side = vector([0.4, 0.2, 0.1, 0.5, 0.1]);
        let side_before = r.predict_px(&from, &from_px, &side);
        r.learn(&[((&from, &from_px), (&to, &to_px))]);
        let after = miss(&r);
        assert!(after <= (1.0 - r.params.secant_retention) * before * 1.001 + 1e-4, "miss {before} -> {after}");
        for (a, b) in r.predict_px(&from, &from_px, &side).iter().zip(&side_before) {
            assert!(a.distance(*b) < 1e-4, "an orthogonal direction's prediction changed: {a} vs {b}");
        }
    }

    #[test]
    fn steps_too_short_to_tell_response_from_solver_tolerance_are_not_learned() {
        let mut r = refinement();
        let from = vector([0.2; 5]);
        let to = vector([0.2 + 0.5 * r.params.min_secant_step, 0.2, 0.2, 0.2, 0.2]);
        let before = r.jacobian_px.clone();
        r.learn(&[((&from, &[Vec2::ZERO; 12]), (&to, &[Vec2::ONE; 12]))]);
        assert_eq!(r.jacobian_px, before);
    }
}
