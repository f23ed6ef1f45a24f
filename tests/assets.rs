//! The default assets are built into the binaries, so a binary copied out of the checkout
//! runs; `MUSCLE_FACE_ASSETS` points them at a folder instead.

use muscle_face::assets::{ASSETS_ENV, built_in_files, checkout_dir};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("muscle-face-assets-{}-{name}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `binary` run without arguments in `cwd`, with `MUSCLE_FACE_ASSETS` set to `assets` or unset.
fn run(binary: &Path, cwd: &Path, assets: Option<&Path>) -> Output {
    let mut command = Command::new(binary);
    command.current_dir(cwd).env("MUSCLE_FACE_BACKEND", "cpu").env_remove(ASSETS_ENV);
    if let Some(folder) = assets {
        command.env(ASSETS_ENV, folder);
    }
    command.output().expect("the binary runs")
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

#[test]
fn a_copied_binary_runs_in_another_folder_on_its_built_in_assets_as_on_the_files() {
    let dir = scratch("copied");
    let binary = dir.join("bin/estimate");
    std::fs::create_dir_all(binary.parent().unwrap()).unwrap();
    std::fs::copy(env!("CARGO_BIN_EXE_estimate"), &binary).unwrap();
    let (built_in, from_files) = (dir.join("built-in"), dir.join("files"));
    std::fs::create_dir_all(&built_in).unwrap();
    std::fs::create_dir_all(&from_files).unwrap();

    let output = run(&binary, &built_in, None);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(stderr(&output).contains("(built in)"), "{}", stderr(&output));
    let output = run(&binary, &from_files, Some(&checkout_dir()));
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(!stderr(&output).contains("(built in)"), "{}", stderr(&output));

    for file in ["muscles.csv", "regenerated.csv"] {
        let a = std::fs::read(built_in.join("out/real-smile").join(file)).unwrap();
        let b = std::fs::read(from_files.join("out/real-smile").join(file)).unwrap();
        assert!(a == b, "{file} differs between the built-in assets and the checkout's files");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_assets_folder_is_read_instead_and_its_files_are_named_in_errors() {
    let dir = scratch("folder");
    let assets = dir.join("assets");
    for relative in built_in_files() {
        let to = assets.join(relative);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(checkout_dir().join(relative), &to).unwrap();
    }
    let muscles = assets.join("muscles.toml");
    let text = std::fs::read_to_string(&muscles).unwrap();
    std::fs::write(&muscles, text.replacen("[[linear]]", "[[linear]\n", 1)).unwrap();

    let output = run(Path::new(env!("CARGO_BIN_EXE_estimate")), &dir, Some(&assets));
    assert!(!output.status.success());
    assert!(stderr(&output).contains(&muscles.display().to_string()), "{}", stderr(&output));

    std::fs::write(&muscles, text).unwrap();
    let presets = assets.join("presets.toml");
    std::fs::remove_file(&presets).unwrap();
    let output = run(Path::new(env!("CARGO_BIN_EXE_render")), &dir, Some(&assets));
    assert!(!output.status.success());
    assert!(stderr(&output).contains(&format!("cannot read {}", presets.display())), "{}", stderr(&output));
    assert!(!dir.join("face.png").exists());
    std::fs::remove_dir_all(&dir).ok();
}
