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

/// Settles every action from rest in one batch: per action, every skin vertex (cm).
pub fn simulate_surfaces(
    face: &Face,
    solver: &mut Solver,
    actions: &[Action],
) -> Result<Vec<Vec<[f32; 3]>>, SolveError> {
    let vectors: Vec<MuscleVector> = actions.iter().map(|a| a.muscles.clone()).collect();
    let states = face.settle_from_rest(solver, &vectors)?;
    Ok(states.iter().map(|state| state.surface_cm(&face.tissue).to_vec()).collect())
}

/// Settles every action from rest in one batch and projects its skin through the camera: per
/// action, every vertex's image position (px); vertices behind the camera are `None`.
pub fn simulate(
    face: &Face,
    solver: &mut Solver,
    camera: &Camera,
    actions: &[Action],
) -> Result<Vec<Vec<Option<Vec2>>>, SolveError> {
    Ok(simulate_surfaces(face, solver, actions)?
        .iter()
        .map(|surface| crate::fitting::projected_px(camera, surface))
        .collect())
}

/// The seed of the skin texture that flow patterns are rendered with
/// ([`crate::out_of_model::skin_texture_seeded`]): not the out-of-model test's (0), so that
/// networks trained on flow are not tested on the texture they learnt.
pub const FLOW_TEXTURE_SEED: u64 = 7;

/// How [`followed_by_flow`] makes a feature point's motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlowInputs {
    /// A feature point the flow left out moves as the inverse-square-distance mean of its
    /// nearest `interpolation_neighbours` followed vertices within this distance on the rest
    /// face (cm), as estimation moves a feature point a frame does not measure
    /// ([`crate::estimate::EstimateParams::interpolation_radius_cm`]).
    pub interpolation_radius_cm: f32,
    /// See `interpolation_radius_cm`.
    pub interpolation_neighbours: usize,
    /// Above 0: each feature point moves as its §5 mask's weighted mean motion
    /// ([`crate::frames::FlowMasks`] of this radius, cm), as with `estimate --flow-mask-cm`.
    pub mask_radius_cm: f32,
}

impl Default for FlowInputs {
    /// Estimation's interpolation, no masks.
    fn default() -> Self {
        let estimation = crate::estimate::EstimateParams::default();
        Self {
            interpolation_radius_cm: estimation.interpolation_radius_cm,
            interpolation_neighbours: estimation.interpolation_neighbours,
            mask_radius_cm: 0.0,
        }
    }
}

/// The settled faces `surfaces_cm` as optical flow sees them (paper §5): the rest face and
/// each face rendered with a skin texture stuck to the skin at rest ([`FLOW_TEXTURE_SEED`]),
/// and the rest face's projected vertices followed from the rest frame into each face's frame
/// by [`crate::frames::FlowTracking`], as `estimate --flow` follows a neutral frame's points.
/// Per face, every vertex's followed position (px); a vertex the flow left out is `None`,
/// except a feature point (`feature_vertices`), which moves with its followed neighbours (see
/// [`FlowInputs`]; `None` with none in reach).
pub fn followed_by_flow(
    face: &Face,
    camera: &Camera,
    renderer: &mut render::Renderer,
    surfaces_cm: &[Vec<[f32; 3]>],
    feature_vertices: &[u32],
    inputs: FlowInputs,
) -> anyhow::Result<Vec<Vec<Option<Vec2>>>> {
    let rest_cm = &face.tissue.surface.positions_cm;
    let rest_px = crate::fitting::rest_face_px(face, camera);
    let texcoords_px: Vec<[f32; 2]> = rest_px.iter().map(|p| p.map_or([0.0, 0.0], |p| p.to_array())).collect();
    let texture = crate::out_of_model::skin_texture_seeded(camera.width_px(), camera.height_px(), FLOW_TEXTURE_SEED);
    let view = render::RgbaView { width: texture.width(), height: texture.height(), rgba: texture.as_raw() };
    let triangles = &face.tissue.surface.triangles;
    let mut frame = |surface_cm: &[[f32; 3]]| -> anyhow::Result<crate::frames::WorkingFrame> {
        let mut scene = render::Scene::new(surface_cm, triangles);
        scene.texture = Some(render::SceneTexture { image: view, texcoords_px: &texcoords_px });
        let image = crate::out_of_model::rgb_image(&renderer.render(camera, &scene)?)?;
        Ok(crate::frames::WorkingFrame::new(image))
    };
    let neutral_points: std::collections::BTreeMap<u32, [f32; 2]> =
        (0u32..).zip(&rest_px).filter_map(|(v, p)| Some((v, p.as_ref()?.to_array()))).collect();
    let rest_frame = frame(rest_cm)?;
    let near = crate::estimate::feature_neighbours(face, feature_vertices, inputs.interpolation_radius_cm);
    let masks = (inputs.mask_radius_cm > 0.0)
        .then(|| crate::frames::FlowMasks::new(rest_cm, feature_vertices, inputs.mask_radius_cm));
    surfaces_cm
        .iter()
        .map(|surface_cm| {
            // A tracker of its own per face: each is followed from rest, as a pattern is settled.
            let mut tracking = crate::frames::FlowTracking::new(&neutral_points);
            if let Some(masks) = &masks {
                tracking = tracking.with_masks(masks.clone());
            }
            tracking.track(&rest_frame)?;
            let followed = tracking.track(&frame(surface_cm)?)?;
            let moved = |v: u32| Some(Vec2::from(*followed.get(&v)?) - rest_px[v as usize]?);
            let mut points: Vec<Option<Vec2>> =
                (0u32..rest_px.len() as u32).map(|v| followed.get(&v).map(|&p| Vec2::from(p))).collect();
            for (&f, around) in &near {
                if points[f as usize].is_none() {
                    let motions = around.iter().filter_map(|&(u, d_cm)| Some((moved(u)?, d_cm)));
                    let mean = crate::estimate::inverse_square_mean(motions.take(inputs.interpolation_neighbours));
                    points[f as usize] = mean.zip(rest_px[f as usize]).map(|(m, p)| p + m);
                }
            }
            Ok(points)
        })
        .collect()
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
