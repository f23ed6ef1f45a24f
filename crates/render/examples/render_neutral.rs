//! Renders the neutral canonical face with the default camera to PNG files under /tmp:
//! shaded, shaded with the wireframe, with markers at a few landmarks, and a three-quarter
//! view; on the CPU and, when there is an adapter, on the GPU.
//!
//! `cargo run --release -p render --example render_neutral`

#[path = "../tests/common/mod.rs"]
mod common;

use std::path::Path;

use render::{Camera, Marker, Renderer, Scene, Wireframe};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let face = common::canonical_face();
    let camera = Camera::bundled_default();
    let three_quarter = Camera::look_at(camera.intrinsics, [-25.0, 8.0, 30.0], [0.0, -0.57, 2.0], [0.0, 1.0, 0.0])?;
    // Nose tip, eye corners (subject's right 33/133, left 362/263), mouth corners (right 61,
    // left 291), chin, hairline; the subject's right in red, left in blue, midline in green.
    let (red, green, blue) = ([230, 40, 40], [40, 200, 60], [40, 80, 230]);
    let markers: Vec<Marker> = [
        (1, green),
        (33, red),
        (133, red),
        (362, blue),
        (263, blue),
        (61, red),
        (291, blue),
        (152, green),
        (10, green),
    ]
    .map(|(vertex, colour)| Marker { vertex, colour, radius_px: 4.0 })
    .to_vec();

    let shaded = Scene::new(&face.positions_cm, &face.triangles);
    let wireframe = Scene { wireframe: Some(Wireframe::default()), ..shaded };
    let with_markers = Scene { markers: &markers, ..shaded };

    let mut backends = vec![("cpu", gpu::Backend::Cpu)];
    match gpu::Backend::resolve(gpu::BackendRequest::Gpu, |_| {}) {
        Ok(backend) => backends.push(("gpu", backend)),
        Err(error) => eprintln!("no GPU image: {error}"),
    }
    for (name, backend) in backends {
        let mut renderer = Renderer::new(backend);
        for (view, camera, scene) in [
            ("shaded", &camera, &shaded),
            ("wireframe", &camera, &wireframe),
            ("markers", &camera, &with_markers),
            ("three_quarter", &three_quarter, &wireframe),
        ] {
            let image = renderer.render(camera, scene)?;
            let path = common::save_png(&image, Path::new("/tmp"), &format!("render_neutral_{view}_{name}"));
            println!("{}", path.display());
        }
    }
    Ok(())
}
