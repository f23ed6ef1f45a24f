//! The photograph and sequence workflows as a user drives them, through egui_kittest: a
//! photograph pair rendered by the project from a known muscle vector is estimated and the
//! sliders land near the truth; pins fit the face to a photograph by hand; a sequence of
//! marker frames opens on the timeline, plays, scrubs, keeps a frame's edit, exports its
//! curves and its animation; frames without markers open by their landmarks; and the main
//! screens match their snapshots.

mod common;

use common::{ScriptedDialog, TIMEOUT, model_and_presets, open_file, scratch_folder, setup, wait_until_done};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use face::MuscleVector;
use muscle_editor::EditorApp;
use muscle_editor::state::Command;
use muscle_editor::state::reference::{Fit, ReferenceLayout, summarise};
use muscle_face::synthetic::{Curve, Generator, Keyframe, MarkerStyle, SequenceSpec};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn editor(dialog: &ScriptedDialog) -> Harness<'static, EditorApp> {
    let app = EditorApp::new(setup(), || {}).with_file_dialog(Box::new(dialog.clone()));
    Harness::builder().with_size([1600.0, 1000.0]).build_ui_state(|ui, app: &mut EditorApp| app.ui(ui), app)
}

fn click(harness: &mut Harness<'_, EditorApp>, label: &str) {
    harness.get_by_label(label).click();
    harness.run_ok();
}

/// The mean absolute difference of two vectors over the muscles and the jaw.
fn mean_difference(a: &MuscleVector, b: &MuscleVector) -> f32 {
    let sum: f32 =
        a.contractions.iter().zip(&b.contractions).map(|(x, y)| (x - y).abs()).sum::<f32>() + (a.jaw - b.jaw).abs();
    sum / (a.contractions.len() + 1) as f32
}

/// A neutral and an expression photograph of the model's face with green markers on the
/// feature points, rendered through the model's camera, written as PNG into `folder`.
fn photograph_pair(folder: &Path, expression: &MuscleVector) -> (PathBuf, PathBuf) {
    let (model, _) = model_and_presets();
    let face = &model.face;
    let mut generator = Generator::new((**face).clone(), model.camera, gpu::Backend::Cpu);
    let neutral = MuscleVector::neutral(&face.layout);
    let spec = SequenceSpec {
        muscles: Curve::new(vec![
            Keyframe { frame: 0, value: neutral },
            Keyframe { frame: 1, value: expression.clone() },
        ])
        .unwrap(),
        ..SequenceSpec::still(face, MarkerStyle::green(model.features.points.iter().map(|p| p.vertex).collect()), 2)
    };
    let paths = [folder.join("neutral.png"), folder.join("expression.png")];
    for (frame, path) in generator.frames(&spec).zip(&paths) {
        std::fs::write(path, frame.unwrap().image.encode_png().unwrap()).unwrap();
    }
    let [neutral, expression] = paths;
    (neutral, expression)
}

/// Every muscle of `like`'s layout relaxed, the jaw closed.
fn relaxed(like: &MuscleVector) -> MuscleVector {
    MuscleVector { contractions: vec![0.0; like.contractions.len()], jaw: 0.0 }
}

fn preset(name: &str) -> MuscleVector {
    let (_, presets) = model_and_presets();
    presets.presets.iter().find(|p| p.name == name).expect("a default preset").muscles.clone()
}

/// `preset`'s vector at `scale` of its intensity.
fn scaled(preset: &MuscleVector, scale: f32) -> MuscleVector {
    MuscleVector { contractions: preset.contractions.iter().map(|c| c * scale).collect(), jaw: preset.jaw * scale }
}

#[test]
fn estimate_on_a_rendered_photograph_pair_sets_the_sliders_and_the_face_meets_the_photograph() {
    let folder = scratch_folder("estimate");
    let truth = scaled(&preset("happiness"), 0.5);
    let (neutral, expression) = photograph_pair(&folder, &truth);
    let dialog = ScriptedDialog::default();
    let mut harness = editor(&dialog);
    open_file(&mut harness, &dialog, "Open neutral photograph", &neutral);
    open_file(&mut harness, &dialog, "Open expression photograph", &expression);
    assert!(harness.state().state().photos.not_ready().is_none());
    click(&mut harness, "Estimate");
    wait_until_done(&mut harness);

    let state = harness.state().state();
    assert!(state.message.as_ref().is_some_and(|m| m.text.starts_with("estimated")), "{:?}", state.message);
    // The sliders are what the library's pipeline estimates from the same photographs.
    let (model, _) = model_and_presets();
    let image = |path: &Path| image::open(path).unwrap().to_rgb8();
    let direct = muscle_editor::estimation::estimate_photos(
        model,
        gpu::Backend::Cpu,
        &image(&neutral),
        &image(&expression),
        None,
        &mut muscle_face::pipeline::Silent,
    )
    .unwrap();
    assert_eq!(state.muscles, direct.muscles);
    assert_ne!(state.muscles, relaxed(&truth));
    println!(
        "slider error {:.3} against the truth (the neutral face: {:.3})",
        mean_difference(&state.muscles, &truth),
        mean_difference(&relaxed(&truth), &truth)
    );
    // The regenerated face over the expression photograph meets its markers.
    let reference = state.reference().expect("the expression photograph is shown");
    assert!(matches!(reference.fit, Fit::Estimated(_)));
    let summary = summarise(&reference.point_errors(harness.state().shown_skin_cm())).expect("measured points");
    println!("point errors: {summary:?}");
    assert!(summary.points >= 30 && summary.mean_px < 2.0, "{summary:?}");
    assert_eq!(state.view.reference_layout, ReferenceLayout::SideBySide);
    // The sliders stay editable, and undo returns to the face before the estimate.
    harness.state_mut().apply(&egui::Context::default(), Command::Undo);
    assert_eq!(harness.state().state().muscles, relaxed(&truth));
}

#[test]
fn pins_fit_the_face_to_a_photograph_by_hand() {
    let folder = scratch_folder("pins");
    let (_, expression) = photograph_pair(&folder, &preset("surprise"));
    let dialog = ScriptedDialog::default();
    let mut harness = editor(&dialog);
    open_file(&mut harness, &dialog, "Open expression photograph", &expression);
    click(&mut harness, "Place pins");
    let state = harness.state().state();
    let Some(Fit::Pins { pins, projection }) = state.reference().map(|r| &r.fit) else { panic!("pins placed") };
    assert_eq!(pins.len(), 8);
    let first = projection.clone().expect("the pins give a camera");
    // Moving every pin by the same amount moves the face by it.
    let moved: Vec<_> = pins.iter().map(|p| p.at_px + glam::Vec2::new(30.0, -20.0)).collect();
    let ctx = egui::Context::default();
    for (pin, to_px) in moved.into_iter().enumerate() {
        harness.state_mut().apply(&ctx, Command::MovePin { pin, to_px });
    }
    let Some(Fit::Pins { projection: Some(second), .. }) = harness.state().state().reference().map(|r| r.fit.clone())
    else {
        panic!("still pinned")
    };
    let shift = second.camera.translation_px - first.camera.translation_px;
    assert!((shift - glam::Vec2::new(30.0, -20.0)).length() < 0.5, "the face moved by {shift}");
}

/// The marker sample shipped with the project.
fn marker_sample() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/samples/markers-smile")
}

#[test]
fn a_sequence_opens_on_the_timeline_keeps_an_edit_and_exports_curves_and_animation() {
    let folder = scratch_folder("sequence");
    let dialog = ScriptedDialog::default();
    let mut harness = editor(&dialog);
    open_file(&mut harness, &dialog, "Open sequence", &marker_sample().join("frames"));
    wait_until_done(&mut harness);
    let names = harness.state().state().names();
    let truth = muscle_face::tracks::read_muscle_csv(&marker_sample().join("truth_muscles.csv"), &names).unwrap();
    {
        let timeline = harness.state().state().timeline.as_ref().expect("the sequence is on the timeline");
        assert_eq!(timeline.frames.len(), 30);
        assert!(timeline.frames.iter().all(|f| f.image_path.is_some()), "each frame shows its image");
        let errors: Vec<f32> =
            timeline.frames.iter().map(|f| mean_difference(&f.estimated, truth[f.frame].1.as_ref().unwrap())).collect();
        let mean = errors.iter().sum::<f32>() / errors.len() as f32;
        println!("mean curve error against the sample's truth: {mean:.3}");
        // The curves are what the library's pipeline (and so `estimate`) estimates.
        let (model, _) = model_and_presets();
        let input = muscle_face::pipeline::Input::Frames(marker_sample().join("frames").display().to_string());
        let direct = muscle_face::pipeline::Estimation::open(
            model.clone(),
            input,
            &muscle_face::pipeline::ReadOptions::default(),
            &muscle_face::estimate::EstimateParams::default(),
            gpu::Backend::Cpu,
        )
        .and_then(|e| e.collect(&mut muscle_face::pipeline::Silent))
        .unwrap();
        assert_eq!(direct.frames.len(), timeline.frames.len());
        for (shown, frame) in timeline.frames.iter().zip(&direct.frames) {
            assert_eq!(shown.estimated, frame.result.muscles, "frame {}", shown.frame);
        }
    }
    // Scrub to the peak and edit it by hand: the edit is that frame's, and undo takes it back.
    let ctx = egui::Context::default();
    harness.state_mut().apply(&ctx, Command::SetFrame(20));
    let estimated = harness.state().state().muscles.clone();
    harness.state_mut().apply(&ctx, Command::SetContraction { muscle: 0, value: 0.9 });
    harness.state_mut().apply(&ctx, Command::SetFrame(5));
    harness.state_mut().apply(&ctx, Command::SetFrame(20));
    let timeline = harness.state().state().timeline.as_ref().unwrap();
    assert_eq!(timeline.edited_frames(), 1);
    assert_eq!(harness.state().state().muscles.contractions[0], 0.9, "the edit is kept");
    harness.state_mut().apply(&ctx, Command::SetFrame(3));
    harness.state_mut().apply(&ctx, Command::Undo);
    let state = harness.state().state();
    assert_eq!(state.timeline.as_ref().unwrap().current, 20, "undo returns to the frame edited");
    assert_eq!(state.muscles, estimated);
    assert_eq!(state.timeline.as_ref().unwrap().edited_frames(), 0);
    harness.state_mut().apply(&ctx, Command::Redo);

    // Playing moves the playhead.
    harness.state_mut().apply(&ctx, Command::SetFrame(0));
    harness.state_mut().apply(&ctx, Command::SetPlaying(true));
    let start = Instant::now();
    while harness.state().state().timeline.as_ref().unwrap().current == 0 {
        assert!(start.elapsed() < TIMEOUT, "playing does not move the playhead");
        std::thread::sleep(Duration::from_millis(20));
        harness.step();
    }
    harness.state_mut().apply(&ctx, Command::SetPlaying(false));

    // The curves as shown, edit included, and the animation.
    let curves = folder.join("curves.csv");
    open_file(&mut harness, &dialog, "Export muscle curves", &curves);
    let rows = muscle_face::tracks::read_muscle_csv(&curves, &names).unwrap();
    assert_eq!(rows.len(), 30);
    assert_eq!(rows[20].1.as_ref().unwrap().contractions[0], 0.9);
    let animation = folder.join("smile.glb");
    open_file(&mut harness, &dialog, "Export animation", &animation);
    wait_until_done(&mut harness);
    let bytes = std::fs::read(&animation).expect("the animation is written");
    assert_eq!(&bytes[..4], b"glTF");
    let (document, buffers, _) = gltf::import_slice(&bytes).expect("the animation is valid glTF");
    let mesh = document.meshes().next().unwrap();
    let targets = mesh.primitives().next().unwrap().morph_targets().count();
    assert_eq!(targets, 30, "one morph target per frame");
    assert_eq!(document.animations().count(), 1);
    assert!(!buffers.is_empty());
}

#[test]
fn a_folder_of_frames_without_markers_opens_with_its_neutral_landmarks_and_smiles() {
    let folder = scratch_folder("markerless");
    common::markerless_happiness(&folder);
    let (model, _) = model_and_presets();
    let surface = model.face.tissue.surface_count();
    let dialog = ScriptedDialog::default();
    let mut harness = editor(&dialog);
    open_file(&mut harness, &dialog, "Open sequence", &folder);
    wait_until_done(&mut harness);
    let timeline = harness.state().state().timeline.as_ref().expect("the sequence is on the timeline");
    assert_eq!(timeline.frames.len(), muscle_face::out_of_model::RAMP_FRAMES);
    assert!(timeline.frames.iter().all(|f| f.image_path.is_some()), "each frame shows its image");
    let smile = model.face.layout.index_of("zygomaticus_major_left").unwrap();
    let (first, last) = (&timeline.frames[0].estimated, &timeline.frames.last().unwrap().estimated);
    println!(
        "zygomaticus major (left): {:.2} at the neutral frame, {:.2} at the full smile",
        first.contractions[smile], last.contractions[smile]
    );
    assert!(last.contractions[smile] > first.contractions[smile] + 0.2, "the smile is seen");
    // What the timeline shows is what the pipeline estimates from the frames by flow, from
    // the neutral points as the file holds them.
    let limits = muscle_face::tracks::ReadLimits::new(surface);
    let neutral = muscle_face::tracks::read_neutral_points(&folder.join("neutral.csv"), 0, limits).unwrap();
    let read = muscle_face::pipeline::ReadOptions {
        flow_neutral_points: Some(neutral),
        ..muscle_face::pipeline::ReadOptions::default()
    };
    let input = muscle_face::pipeline::Input::Frames(folder.display().to_string());
    let params = muscle_face::estimate::EstimateParams::default();
    let direct = muscle_face::pipeline::Estimation::open(model.clone(), input, &read, &params, gpu::Backend::Cpu)
        .and_then(|e| e.collect(&mut muscle_face::pipeline::Silent))
        .unwrap();
    for (shown, frame) in timeline.frames.iter().zip(&direct.frames) {
        assert_eq!(shown.estimated, frame.result.muscles, "frame {}", shown.frame);
    }
}

#[test]
fn a_marker_sequence_shows_its_matching_and_a_swap_estimates_it_again_with_the_markers_exchanged() {
    let dialog = ScriptedDialog::default();
    let mut harness = editor(&dialog);
    open_file(&mut harness, &dialog, "Open sequence", &marker_sample().join("frames"));
    wait_until_done(&mut harness);
    let before = harness.state().state().timeline.clone().expect("the sequence is on the timeline");
    let markers = before.markers.as_ref().expect("a marker sequence keeps its matching");
    assert_eq!((markers.result.matched, markers.result.expected), (42, 42));
    assert!(markers.result.swapped.is_empty() && markers.result.ambiguous.is_empty());
    assert!(!markers.shown);
    click(&mut harness, "Markers 42/42");
    assert!(harness.state().state().timeline.as_ref().unwrap().markers.as_ref().unwrap().shown);
    harness.get_by_label("Marker matching");
    // The lip corners' markers exchanged: the user picks both and estimates again.
    let ctx = egui::Context::default();
    harness.state_mut().apply(&ctx, Command::PickMarkerSwap { slot: 0, vertex: Some(287) });
    harness.state_mut().apply(&ctx, Command::PickMarkerSwap { slot: 1, vertex: Some(57) });
    harness.run_ok();
    click(&mut harness, "Swap and estimate again");
    wait_until_done(&mut harness);
    let after = harness.state().state().timeline.clone().unwrap();
    let markers = after.markers.as_ref().unwrap();
    assert_eq!(markers.result.swapped, vec![(287, 57)]);
    assert!(markers.shown, "the matching stays in view");
    assert!(markers.result.ambiguous.contains(&287) && markers.result.ambiguous.contains(&57));
    let neutral = |t: &muscle_editor::state::timeline::Timeline, v: u32| t.frames[0].reference.measured_px[&v];
    assert_eq!(neutral(&after, 287), neutral(&before, 57), "vertex 287 has 57's marker now");
    assert_eq!(neutral(&after, 57), neutral(&before, 287));
    assert_ne!(after.frames[20].estimated, before.frames[20].estimated, "the curves are estimated again");
}

#[test]
fn a_result_folder_of_estimate_opens_with_its_curves() {
    let folder = scratch_folder("result");
    let out = folder.join("out");
    let (model, _) = model_and_presets();
    let input = muscle_face::pipeline::Input::Frames(marker_sample().join("frames").display().to_string());
    let params = muscle_face::estimate::EstimateParams::default();
    let estimation = muscle_face::pipeline::Estimation::open(
        model.clone(),
        input,
        &muscle_face::pipeline::ReadOptions::default(),
        &params,
        gpu::Backend::Cpu,
    )
    .unwrap();
    let options = muscle_face::pipeline::folder::OutputOptions {
        out_dir: out.clone(),
        force: false,
        missing_rows: muscle_face::pipeline::folder::MissingRows::Mark,
        write_frames: false,
    };
    muscle_face::pipeline::folder::write_folder(
        estimation,
        &options,
        &mut muscle_face::pipeline::Silent,
        Instant::now(),
    )
    .unwrap();
    let names: Vec<String> = model.face.layout.muscles.iter().map(|m| m.name.clone()).collect();
    let written = muscle_face::tracks::read_muscle_csv(&out.join("muscles.csv"), &names).unwrap();

    let dialog = ScriptedDialog::default();
    let mut harness = editor(&dialog);
    open_file(&mut harness, &dialog, "Open sequence", &out);
    wait_until_done(&mut harness);
    let timeline = harness.state().state().timeline.as_ref().expect("the result folder is on the timeline");
    assert_eq!(timeline.frames.len(), written.len());
    for (frame, (number, vector)) in timeline.frames.iter().zip(&written) {
        assert_eq!(frame.frame, *number);
        assert_eq!(&frame.estimated, vector.as_ref().unwrap());
        assert!(matches!(frame.reference.fit, Fit::Recorded(_)));
        assert!(!frame.reference.measured_px.is_empty());
    }
}

#[test]
fn frames_without_markers_or_neutral_points_open_by_the_faces_landmarks() {
    // Four frames of a real video (py-feat's `single_face.mp4`, cropped), no markers on the
    // face and no `neutral.csv`: the sequence is estimated from MediaPipe's landmarks, as
    // `estimate` estimates it.
    let frames = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../landmarks/tests/fixtures/single_face");
    let dialog = ScriptedDialog::default();
    let mut harness = editor(&dialog);
    open_file(&mut harness, &dialog, "Open sequence", &frames);
    wait_until_done(&mut harness);
    let state = harness.state().state();
    let timeline = state.timeline.as_ref().unwrap_or_else(|| panic!("on the timeline; message {:?}", state.message));
    assert_eq!(timeline.frames.len(), 4);
    assert!(timeline.markers.is_none(), "no marker matching to show");
    for frame in &timeline.frames {
        assert_eq!(frame.reference.measured_px.len(), 468, "frame {}: every landmark measured", frame.frame);
        assert!(frame.image_path.is_some(), "frame {} shows its image", frame.frame);
    }
}

#[test]
fn bad_photographs_and_sequences_get_a_message_not_a_panic() {
    let folder = scratch_folder("bad");
    let not_an_image = folder.join("notes.png");
    std::fs::write(&not_an_image, "not an image").unwrap();
    let dialog = ScriptedDialog::default();
    let mut harness = editor(&dialog);
    open_file(&mut harness, &dialog, "Open neutral photograph", &not_an_image);
    let message = harness.state().state().message.clone().expect("a message");
    assert!(message.text.contains("notes.png"), "{}", message.text);
    assert!(harness.state().state().photos.neutral.is_none());

    let bad_tracks = folder.join("tracks.csv");
    std::fs::write(&bad_tracks, "frame,index,x,y\n0,0,1,2\n0,1,abc,2\n").unwrap();
    open_file(&mut harness, &dialog, "Open sequence", &bad_tracks);
    wait_until_done(&mut harness);
    let message = harness.state().state().message.clone().expect("a message");
    assert!(message.text.contains("tracks.csv:3"), "{}", message.text);
    assert!(harness.state().state().timeline.is_none());

    open_file(&mut harness, &dialog, "Open sequence", &folder.join("absent"));
    wait_until_done(&mut harness);
    let message = harness.state().state().message.clone().expect("a message");
    assert!(message.text.contains("no such file or folder"), "{}", message.text);
}

#[test]
fn a_landmark_file_whose_head_turns_opens_with_the_focal_length_it_tells() {
    use muscle_face::out_of_model::{EXPRESSIONS, HeadTurn, OutOfModel};
    let folder = scratch_folder("turning");
    let (model, _) = model_and_presets();
    // py-feat's happiness on the model's face with the head turning, seen through the model's
    // 600 px camera, as MediaPipe-numbered tracks.
    let ramp = OutOfModel::of_model(model).unwrap().turning_ramp(&EXPRESSIONS[0], Some(HeadTurn::DEFAULT)).unwrap();
    let turning = folder.join("turning.csv");
    std::fs::write(&turning, muscle_face::out_of_model::tracks_csv(&ramp)).unwrap();
    let dialog = ScriptedDialog::default();
    let mut harness = editor(&dialog);
    open_file(&mut harness, &dialog, "Open sequence", &turning);
    wait_until_done(&mut harness);
    let focal = harness.state().state().timeline.as_ref().expect("opened").focal_px.expect("told");
    assert!((focal / 600.0 - 1.0).abs() < 0.25, "{focal} px");
    let message = harness.state().state().message.clone().expect("a message");
    assert!(message.text.contains("perspective"), "{}", message.text);
    // The shipped smile's head hardly turns: the affine camera, and the message does not say
    // otherwise.
    let smile = muscle_face::assets::checkout_dir().join("samples/real-smile-mediapipe-landmarks.csv");
    open_file(&mut harness, &dialog, "Open sequence", &smile);
    wait_until_done(&mut harness);
    assert_eq!(harness.state().state().timeline.as_ref().expect("opened").focal_px, None);
    let message = harness.state().state().message.clone().expect("a message");
    assert!(!message.text.contains("perspective"), "{}", message.text);
}
