//! The regenerated face for other tools: OBJ and binary glTF that read back as written.

use muscle_face::export::{ExportError, glb_animation, glb_face, obj_text};

/// The settled default face at rest and two made-up frames that move every vertex.
fn frames() -> (Vec<Vec<[f32; 3]>>, Vec<[u32; 3]>) {
    let mesh = muscle_face::default_mesh().unwrap();
    let rest = mesh.positions_cm.clone();
    let moved = |k: f32| rest.iter().map(|p| [p[0] + 0.1 * k, p[1] - 0.05 * k, p[2] + 0.02 * k * p[0]]).collect();
    (vec![rest.clone(), moved(1.0), moved(2.0)], mesh.triangles.clone())
}

#[test]
fn an_obj_face_reads_back_with_its_vertex_order_and_triangles() {
    let (frames, triangles) = frames();
    let text = obj_text("smile", &frames[1], &triangles);
    let mesh = tissue::SurfaceMesh::from_obj_str("smile.obj", &text).unwrap();
    assert_eq!(mesh.triangles, triangles);
    for (a, b) in mesh.positions_cm.iter().zip(&frames[1]) {
        assert_eq!(a, b, "OBJ keeps the positions in cm, to the last bit");
    }
}

#[test]
fn a_glb_animation_is_valid_gltf_with_one_morph_target_per_frame_played_in_order() {
    let (frames, triangles) = frames();
    let bytes = glb_animation("smile", &frames, &triangles, 30.0).unwrap();
    let (document, buffers, _) = gltf::import_slice(&bytes).expect("valid glTF 2.0");
    let mesh = document.meshes().next().unwrap();
    let primitive = mesh.primitives().next().unwrap();
    let reader = primitive.reader(|b| Some(&buffers[b.index()]));
    let base: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    assert_eq!(base.len(), frames[0].len());
    for (m, cm) in base.iter().zip(&frames[0]) {
        for axis in 0..3 {
            assert!((m[axis] - 0.01 * cm[axis]).abs() < 1e-6, "glTF positions are in metres");
        }
    }
    let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
    assert_eq!(indices, triangles.iter().flatten().copied().collect::<Vec<_>>());
    let targets: Vec<Vec<[f32; 3]>> =
        reader.read_morph_targets().map(|(positions, _, _)| positions.unwrap().collect()).collect();
    assert_eq!(targets.len(), 3, "one target per frame");
    for (k, target) in targets.iter().enumerate() {
        for ((d, p), b) in target.iter().zip(&frames[k]).zip(&base) {
            for axis in 0..3 {
                assert!((b[axis] + d[axis] - 0.01 * p[axis]).abs() < 1e-6, "frame {k}: base + target is the frame");
            }
        }
    }
    let animation = document.animations().next().expect("an animation");
    let channel = animation.channels().next().unwrap();
    assert_eq!(channel.target().property(), gltf::animation::Property::MorphTargetWeights);
    let reader = channel.reader(|b| Some(&buffers[b.index()]));
    let times: Vec<f32> = reader.read_inputs().unwrap().collect();
    assert_eq!(times, vec![0.0, 1.0 / 30.0, 2.0 / 30.0]);
    let weights: Vec<f32> = match reader.read_outputs().unwrap() {
        gltf::animation::util::ReadOutputs::MorphTargetWeights(w) => w.into_f32().collect(),
        _ => panic!("weights"),
    };
    assert_eq!(weights, vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], "frame k shows target k alone");
}

#[test]
fn one_face_as_glb_has_no_targets_and_no_animation() {
    let (frames, triangles) = frames();
    let bytes = glb_face("neutral", &frames[0], &triangles).unwrap();
    let (document, _, _) = gltf::import_slice(&bytes).expect("valid glTF 2.0");
    assert_eq!(document.animations().count(), 0);
    assert_eq!(document.meshes().next().unwrap().primitives().next().unwrap().morph_targets().count(), 0);
}

#[test]
fn frames_that_cannot_make_an_animation_are_refused_naming_the_frame() {
    let (mut frames, triangles) = frames();
    assert!(matches!(glb_animation("x", &[], &triangles, 30.0), Err(ExportError::NoFrames)));
    assert!(matches!(glb_animation("x", &frames, &triangles, 0.0), Err(ExportError::FrameRate(_))));
    frames[2][7][1] = f32::NAN;
    let error = glb_animation("x", &frames, &triangles, 30.0).unwrap_err();
    assert_eq!(error.to_string(), "frame 2, vertex 7: the position is not finite");
    frames[2].pop();
    let error = glb_animation("x", &frames, &triangles, 30.0).unwrap_err();
    assert_eq!(
        error.to_string(),
        format!("frame 2 has {} vertices, the first frame {}", frames[2].len(), frames[0].len())
    );
}
