//! Left/right symmetry, the presets' physical validity, and the shipped feature points.

mod common;
use common::{face, moved, presets, settled};
use face::{FeaturePoints, PresetGroup, Region};
use glam::Vec3;

/// Left and right muscles apply mirror-image forces: the right muscle's force on the fascia
/// node of v's mirror vertex is the left muscle's force on v with x negated (the canonical
/// mesh is exactly symmetric: measured asymmetry 0 cm, every triangle has a mirror).
#[test]
fn paired_muscles_apply_mirror_image_forces() {
    let layout = &face().layout;
    let tissue = &face().tissue;
    let n = tissue.surface_count();
    assert!(layout.mesh_asymmetry_cm < 1e-4, "mesh asymmetry {} cm", layout.mesh_asymmetry_cm);
    let mut pairs = 0;
    for (i, muscle) in layout.muscles.iter().enumerate() {
        let j = layout.mirror_muscle(i);
        if j == i || !muscle.name.ends_with("_left") {
            continue;
        }
        let right: std::collections::HashMap<u32, [f32; 3]> = layout.muscles[j].full_force_n.iter().copied().collect();
        assert_eq!(muscle.full_force_n.len(), right.len(), "{}: force node counts differ", muscle.name);
        for &(node, f) in &muscle.full_force_n {
            let mirror = n as u32 + layout.mirror_vertex[node as usize - n];
            let g = right.get(&mirror).unwrap_or_else(|| panic!("{}: no mirror force at node {mirror}", muscle.name));
            let e = (Vec3::new(-f[0], f[1], f[2]) - Vec3::from(*g)).length();
            assert!(e < 1e-6, "{}: node {node} force {f:?} vs mirror {g:?}", muscle.name);
        }
        pairs += 1;
    }
    assert_eq!(pairs, 18, "6 forehead and 12 mouth pairs");
}

/// Left and right muscles move the skin as mirror images: for every pair, the left muscle's
/// displacement of vertex v at full contraction, mirrored in x, equals the right muscle's
/// displacement of v's mirror vertex within 1e-3 cm. The tissue is built mirror-symmetric
/// (an element's volume does not depend on how its corners are numbered), so the two settles
/// take the same path; measured worst difference 0.0000 cm.
#[test]
fn paired_muscles_move_the_skin_as_mirror_images() {
    let layout = &face().layout;
    let pairs: Vec<(usize, usize)> = (0..layout.len())
        .filter(|&i| layout.muscles[i].name.ends_with("_left"))
        .map(|i| (i, layout.mirror_muscle(i)))
        .collect();
    assert_eq!(pairs.len(), 18);
    let vectors: Vec<face::MuscleVector> =
        pairs.iter().flat_map(|&(l, r)| [l, r]).map(|i| face::MuscleVector::single(layout, i, 1.0)).collect();
    let mut solver = tissue::Solver::new(std::sync::Arc::clone(&face().tissue), gpu::Backend::Cpu);
    let states = face().settle_from_rest(&mut solver, &vectors).expect("every muscle settles");
    for (k, &(l, _)) in pairs.iter().enumerate() {
        let (left, right) = (&states[2 * k], &states[2 * k + 1]);
        let (worst_cm, vertex) = (0..face().tissue.surface_count())
            .map(|v| {
                let d = moved(left, v);
                ((Vec3::new(-d.x, d.y, d.z) - moved(right, layout.mirror_vertex[v] as usize)).length(), v)
            })
            .fold((0.0f32, 0), |a, b| if b.0 > a.0 { b } else { a });
        assert!(
            worst_cm < 1e-3,
            "{}: vertex {vertex} differs by {worst_cm:.4} cm from its mirror",
            layout.muscles[l].name
        );
    }
}

#[test]
fn every_preset_settles_without_nan_and_keeps_the_fascia_outside_the_skull() {
    let face = face();
    let tissue = &face.tissue;
    let s = settled();
    let n = tissue.surface_count();
    let presets = presets();
    let count = |group| presets.group(group).count();
    assert_eq!(
        [count(PresetGroup::Expression), count(PresetGroup::Speech), count(PresetGroup::ActionUnit)],
        [6, 6, 22],
        "6 expressions, 6 speech shapes and 22 action units"
    );
    for (name, (vector, state)) in s.names.iter().zip(s.vectors.iter().zip(&s.states)) {
        if !name.starts_with("preset ") {
            continue;
        }
        assert!(state.positions_cm.iter().flatten().all(|c| c.is_finite()), "{name}: non-finite position");
        let drive = face.drive(vector);
        for v in 0..n {
            let fascia = Vec3::from(state.positions_cm[tissue.fascia(v)]);
            let skull = Vec3::from(drive.rest_target_cm[tissue.skull(v)]);
            let normal = Vec3::from(drive.skull_normal[tissue.fascia(v)]);
            let depth = (fascia - skull).dot(normal);
            assert!(depth >= -1e-4, "{name}: fascia node of vertex {v} is {depth:.2e} cm inside the skull");
        }
    }
}

#[test]
fn shipped_feature_points_are_distinct_and_counted_as_in_the_paper() {
    let points = FeaturePoints::from_toml_str(
        "assets/feature_points.toml",
        &common::read("assets/feature_points.toml"),
        face().tissue.surface_count(),
    )
    .expect("feature points");
    assert_eq!(points.region(Region::LeftForehead).count(), 8);
    assert_eq!(points.region(Region::RightForehead).count(), 8);
    assert_eq!(points.region(Region::Mouth).count(), 26);
    let mut vertices: Vec<u32> = points.points.iter().map(|p| p.vertex).collect();
    vertices.sort_unstable();
    vertices.dedup();
    assert_eq!(vertices.len(), 42, "every feature point on its own vertex");
    let r = points.reference;
    assert_eq!((r.forehead_a, r.forehead_b, r.forehead_e), (362, 133, 10), "inner eye corners and hairline");
    assert_eq!((r.mouth_a, r.mouth_b), (291, 61), "lip corners");
}
