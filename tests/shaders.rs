//! Every WGSL file in `shaders/` parses and validates with naga, without a GPU.

use std::path::Path;

#[test]
fn every_wgsl_shader_validates_with_naga() {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut checked = Vec::new();
    for entry in std::fs::read_dir(&folder).expect("shaders/ exists") {
        let path = entry.expect("readable entry").path();
        if path.extension().is_some_and(|e| e == "wgsl") {
            let source = std::fs::read_to_string(&path).expect("readable shader");
            let module = naga::front::wgsl::parse_str(&source)
                .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&source)));
            naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
                .validate(&module)
                .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&source)));
            checked.push(path.file_name().unwrap().to_string_lossy().into_owned());
        }
    }
    for kernel in ["settle.wgsl", "render_face.wgsl"] {
        assert!(checked.iter().any(|name| name == kernel), "{kernel} not among {checked:?}");
    }
}
