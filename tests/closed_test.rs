//! The shipped networks on the current face and solver (`train --shipped`): the closed test of
//! the paper's §4-1 stays within its Table 1, so a change to the tissue, the layout or the
//! solver that the networks were not trained for shows here.

use std::process::Command;

/// The paper's Table 1 (closed test, px).
const PAPER_TABLE_1: [(&str, f32); 6] =
    [("anger", 0.05), ("disgust", 0.12), ("fear", 0.03), ("happiness", 0.07), ("sadness", 0.07), ("surprise", 0.04)];

#[test]
fn the_shipped_networks_regenerate_the_six_expressions_within_the_papers_table_1() {
    let output = Command::new(env!("CARGO_BIN_EXE_train"))
        .arg("--shipped")
        .env("MUSCLE_FACE_BACKEND", "cpu")
        .env_remove("MUSCLE_FACE_ASSETS")
        .output()
        .expect("train runs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{stdout}{}", String::from_utf8_lossy(&output.stderr));
    for (expression, paper_px) in PAPER_TABLE_1 {
        let row = stdout
            .lines()
            .find(|line| line.starts_with(&format!("| {expression} |")))
            .unwrap_or_else(|| panic!("no closed-test row for {expression} in:\n{stdout}"));
        let error_px: f32 = row.split('|').nth(2).and_then(|cell| cell.trim().parse().ok()).expect("an error in px");
        assert!(error_px <= paper_px, "{expression}: {error_px} px, the paper's {paper_px} px");
    }
    assert!(stdout.contains("Unseen random muscle vectors (40): mean feature-point error"), "{stdout}");
    assert!(!stdout.contains("networks written"), "--shipped writes nothing:\n{stdout}");
}
