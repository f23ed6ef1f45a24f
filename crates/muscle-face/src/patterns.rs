//! Training patterns from the simulator (§3-4): muscle vectors → batched tissue solves →
//! feature-point motion through the camera → normalised network inputs.

use crate::networks::{RegionNetwork, region_input};
use crate::normalise::FaceAxes;
use face::{Face, MuscleVector, PresetGroup, Presets, Region};
use glam::Vec2;
use render::Camera;
use tissue::{SolveError, Solver};

/// The paper's 11 strength steps: k / 10 for k = 0..=10.
pub const STEPS: usize = 11;

/// One simulated action at one strength.
#[derive(Clone, Debug)]
pub struct Action {
    /// What it is: a muscle name, a preset name or `jaw`.
    pub name: String,
    /// Its strength in [0, 1].
    pub strength: f32,
    /// The muscle vector.
    pub muscles: MuscleVector,
}

fn stepped(name: &str, full: &MuscleVector) -> Vec<Action> {
    (0..STEPS)
        .map(|k| {
            let strength = k as f32 / (STEPS - 1) as f32;
            Action { name: name.to_string(), strength, muscles: full.scaled(strength) }
        })
        .collect()
}

/// The paper's actions for a region, each at 11 steps.
pub fn paper_actions(face: &Face, presets: &Presets, region: Region) -> Vec<Action> {
    let mut actions = Vec::new();
    match region {
        Region::Mouth => {
            for preset in presets.group(PresetGroup::Speech) {
                actions.extend(stepped(&preset.name, &preset.muscles));
            }
            let mut jaw = MuscleVector::neutral(&face.layout);
            jaw.jaw = 1.0;
            actions.extend(stepped("jaw", &jaw));
        }
        _ => {
            for m in face.layout.region_muscles(region) {
                actions.extend(stepped(&face.layout.muscles[m].name, &MuscleVector::single(&face.layout, m, 1.0)));
            }
        }
    }
    for preset in presets.group(PresetGroup::Expression) {
        actions.extend(stepped(&preset.name, &preset.muscles));
    }
    actions
}

/// Random muscle vectors over the whole face: each muscle active with probability
/// `active_fraction` at a uniform contraction, on top of a random blend of two presets at a
/// random strength; the jaw random. Both sides move independently.
pub fn random_vectors(face: &Face, presets: &Presets, count: usize, seed: u64) -> Vec<Action> {
    let mut rng = mlp::SplitMix64::new(seed);
    let all: Vec<_> = presets.presets.iter().collect();
    (0..count)
        .map(|k| {
            let first = all[(rng.unit_f32() * all.len() as f32) as usize % all.len()];
            let second = all[(rng.unit_f32() * all.len() as f32) as usize % all.len()];
            let (a, b) = (rng.unit_f32(), rng.unit_f32() * 0.6);
            let mut muscles = MuscleVector::neutral(&face.layout);
            for (i, c) in muscles.contractions.iter_mut().enumerate() {
                let blend = a * first.muscles.contractions[i] + b * second.muscles.contractions[i];
                let extra = if rng.unit_f32() < 0.15 { rng.unit_f32() * 0.6 } else { 0.0 };
                *c = (blend + extra).clamp(0.0, 1.0);
            }
            muscles.jaw = (a * first.muscles.jaw + b * second.muscles.jaw + 0.3 * rng.unit_f32() * rng.unit_f32())
                .clamp(0.0, 1.0);
            Action {
                name: format!("random_{k}"),
                strength: muscles.contractions.iter().copied().fold(muscles.jaw, f32::max),
                muscles,
            }
        })
        .collect()
}

/// Settles every action from rest in one batch and projects its skin through the camera: per
/// action, every vertex's image position (px); vertices behind the camera are `None`.
pub fn simulate(
    face: &Face,
    solver: &mut Solver,
    camera: &Camera,
    actions: &[Action],
) -> Result<Vec<Vec<Option<Vec2>>>, SolveError> {
    let vectors: Vec<MuscleVector> = actions.iter().map(|a| a.muscles.clone()).collect();
    let states = face.settle_from_rest(solver, &vectors)?;
    Ok(states
        .iter()
        .map(|state| state.surface_cm(&face.tissue).iter().map(|&p| camera.project(p).map(Vec2::from)).collect())
        .collect())
}

/// One region's training patterns from simulated actions.
pub fn region_patterns(
    network: &RegionNetwork,
    axes: &FaceAxes,
    neutral_px: &[Option<Vec2>],
    actions: &[Action],
    projected: &[Vec<Option<Vec2>>],
) -> Vec<mlp::Pattern> {
    actions
        .iter()
        .zip(projected)
        .map(|(action, points)| {
            let input = region_input(network, axes, |v| {
                let v = v as usize;
                match (points[v], neutral_px[v]) {
                    (Some(p), Some(q)) => p - q,
                    _ => Vec2::ZERO,
                }
            });
            let mut target: Vec<f32> = network.muscles.iter().map(|&m| action.muscles.contractions[m]).collect();
            if network.outputs_jaw {
                target.push(action.muscles.jaw);
            }
            mlp::Pattern::new(input, target, action.strength)
        })
        .collect()
}

/// The loss metric of a region's network (see `mlp::TrainConfig::output_metric`): JᵀJ of the
/// feature points' response to the network's outputs, so that an output error costs the
/// squared pixels it moves the points by, plus `ridge` times its mean diagonal on the diagonal,
/// so that combinations the points cannot see still cost a little. `jacobian_px` is
/// [`crate::refine::jacobian_px`] of every feature point (px per unit of contraction; the jaw
/// is its last variable).
pub fn output_metric(network: &RegionNetwork, jacobian_px: &[Vec<Vec2>], ridge: f32) -> Vec<f32> {
    let jaw = jacobian_px.first().map_or(0, |row| row.len().saturating_sub(1));
    let columns: Vec<usize> = network.muscles.iter().copied().chain(network.outputs_jaw.then_some(jaw)).collect();
    let m = columns.len();
    let mut metric = crate::refine::gram(jacobian_px, &columns, None);
    let mean_diagonal = (0..m).map(|a| metric[a * m + a]).sum::<f32>() / m.max(1) as f32;
    for a in 0..m {
        metric[a * m + a] += ridge * mean_diagonal;
    }
    metric
}
