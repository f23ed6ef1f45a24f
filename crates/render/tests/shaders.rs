//! Every shader of this crate is valid WGSL, checked with naga without a GPU.

use std::path::PathBuf;

#[test]
fn every_render_shader_passes_naga_validation() {
    let folder = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shaders");
    let mut checked = Vec::new();
    for entry in std::fs::read_dir(&folder).expect("shaders/ is readable") {
        let path = entry.expect("a directory entry").path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
        if !(name.starts_with("render_") && name.ends_with(".wgsl")) {
            continue;
        }
        let source = std::fs::read_to_string(&path).expect("the shader is readable");
        let module =
            naga::front::wgsl::parse_str(&source).unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&source)));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&source)));
        checked.push(name);
    }
    assert!(checked.contains(&"render_face.wgsl".to_string()), "checked {checked:?}");
}
