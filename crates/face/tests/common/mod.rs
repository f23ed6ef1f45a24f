//! The default face, loaded once per test binary, and settles shared between tests.

#![allow(dead_code)]

use face::{Face, MuscleVector, Presets};
use glam::Vec3;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};
use tissue::{Solver, SurfaceMesh, TissueParams, TissueState};

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn read(relative: &str) -> String {
    std::fs::read_to_string(repo().join(relative)).unwrap_or_else(|e| panic!("{relative}: {e}"))
}

/// The default face with the shipped tissue parameters and layout.
pub fn face() -> &'static Face {
    static FACE: OnceLock<Face> = OnceLock::new();
    FACE.get_or_init(|| {
        let mesh = SurfaceMesh::load(&repo().join("assets/mediapipe-face/canonical_face_model.obj")).expect("mesh");
        let params = TissueParams::from_toml_str("assets/tissue.toml", &read("assets/tissue.toml")).expect("params");
        Face::build(mesh, params, "assets/muscles.toml", &read("assets/muscles.toml")).expect("layout")
    })
}

pub fn presets() -> &'static Presets {
    static PRESETS: OnceLock<Presets> = OnceLock::new();
    PRESETS.get_or_init(|| {
        Presets::from_toml_str("assets/presets.toml", &read("assets/presets.toml"), &face().layout).expect("presets")
    })
}

pub fn muscle(name: &str) -> usize {
    face().layout.index_of(name).unwrap_or_else(|| panic!("no muscle {name}"))
}

/// A vector with the named muscles at the given contractions.
pub fn vector(muscles: &[(&str, f32)], jaw: f32) -> MuscleVector {
    let mut v = MuscleVector::neutral(&face().layout);
    for &(name, c) in muscles {
        v.contractions[muscle(name)] = c;
    }
    v.jaw = jaw;
    v
}

/// Every vector the tests look at, settled once in one batch on the CPU backend.
pub fn cases() -> Vec<(String, MuscleVector)> {
    let mut cases: Vec<(String, MuscleVector)> = [
        "zygomaticus_major_left",
        "zygomaticus_major_right",
        "depressor_anguli_oris_left",
        "corrugator_left",
        "corrugator_right",
        "orbicularis_oculi_palpebral_left",
        "orbicularis_oculi_orbital_left",
        "orbicularis_oris",
        "orbicularis_oris_compressor",
    ]
    .iter()
    .map(|&name| (name.to_string(), vector(&[(name, 1.0)], 0.0)))
    .collect();
    cases.push(("frontalis_left".into(), vector(&[("frontalis_inner_left", 1.0), ("frontalis_outer_left", 1.0)], 0.0)));
    cases.push(("mentalis".into(), vector(&[("mentalis_left", 1.0), ("mentalis_right", 1.0)], 0.0)));
    cases.push(("jaw".into(), vector(&[], 1.0)));
    for p in &presets().presets {
        cases.push((format!("preset {}", p.name), p.muscles.clone()));
    }
    cases
}

pub struct Settled {
    pub names: Vec<String>,
    pub vectors: Vec<MuscleVector>,
    pub states: Vec<TissueState>,
}

pub fn settled() -> &'static Settled {
    static SETTLED: OnceLock<Settled> = OnceLock::new();
    static LOCK: Mutex<()> = Mutex::new(());
    SETTLED.get_or_init(|| {
        let _guard = LOCK.lock();
        let face = face();
        let (names, vectors): (Vec<String>, Vec<MuscleVector>) = cases().into_iter().unzip();
        let mut solver = Solver::new(Arc::clone(&face.tissue), gpu::Backend::Cpu);
        let states = face.settle_from_rest(&mut solver, &vectors).expect("every case settles");
        Settled { names, vectors, states }
    })
}

pub fn state(name: &str) -> &'static TissueState {
    let s = settled();
    let i = s.names.iter().position(|n| n == name).unwrap_or_else(|| panic!("no case {name}"));
    &s.states[i]
}

/// Displacement of surface vertex `v` from rest (cm).
pub fn moved(state: &TissueState, v: usize) -> Vec3 {
    Vec3::from(state.positions_cm[v]) - Vec3::from(face().tissue.rest_positions_cm[v])
}

pub fn position(state: &TissueState, v: usize) -> Vec3 {
    Vec3::from(state.positions_cm[v])
}

pub fn rest(v: usize) -> Vec3 {
    Vec3::from(face().tissue.rest_positions_cm[v])
}
