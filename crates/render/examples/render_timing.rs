//! Times 640 × 480 renders of the canonical face with the default camera on each backend
//! and prints a table (median and fastest of 60 frames after 5 warm-up frames).
//!
//! `cargo run --release -p render --example render_timing`

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::{Duration, Instant};

use render::{Camera, Marker, RenderedImage, Renderer, Scene, SceneTexture, Wireframe};

const WARM_UP_FRAMES: usize = 5;
const TIMED_FRAMES: usize = 60;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let face = common::canonical_face();
    let camera = Camera::bundled_default();
    let markers: Vec<Marker> =
        (0..468).step_by(10).map(|vertex| Marker { vertex, colour: [0, 220, 60], radius_px: 3.0 }).collect();
    let photo = RenderedImage { width: 640, height: 480, rgba: vec![180; 640 * 480 * 4] };
    let texcoords: Vec<[f32; 2]> =
        camera.project_points(&face.positions_cm).into_iter().map(|p| p.unwrap_or([0.0; 2])).collect();
    let shaded = Scene::new(&face.positions_cm, &face.triangles);
    let overlays = Scene { wireframe: Some(Wireframe::default()), markers: &markers, ..shaded };
    let textured = Scene { texture: Some(SceneTexture { image: photo.as_view(), texcoords_px: &texcoords }), ..shaded };

    let mut backends = vec![("cpu".to_string(), gpu::Backend::Cpu)];
    match gpu::Backend::resolve(gpu::BackendRequest::Gpu, |_| {}) {
        Ok(backend) => backends.push((backend.describe(), backend)),
        Err(error) => eprintln!("no GPU timings: {error}"),
    }
    println!("{:<48} {:<32} {:>10} {:>10}", "backend", "scene (640 × 480)", "median ms", "min ms");
    for (name, backend) in backends {
        let mut renderer = Renderer::new(backend);
        let mut image = RenderedImage::default();
        for (scene_name, scene) in
            [("shaded", &shaded), ("wireframe + 47 markers", &overlays), ("textured (640 × 480 photo)", &textured)]
        {
            let mut times: Vec<Duration> = Vec::with_capacity(TIMED_FRAMES);
            for frame in 0..WARM_UP_FRAMES + TIMED_FRAMES {
                let start = Instant::now();
                renderer.render_into(&camera, scene, &mut image)?;
                if frame >= WARM_UP_FRAMES {
                    times.push(start.elapsed());
                }
            }
            times.sort();
            let ms = |d: Duration| d.as_secs_f64() * 1e3;
            println!("{name:<48} {scene_name:<32} {:>10.2} {:>10.2}", ms(times[times.len() / 2]), ms(times[0]));
        }
    }
    Ok(())
}
