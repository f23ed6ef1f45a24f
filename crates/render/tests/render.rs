//! The renderer on the real face mesh: where things land, what colour they get, and that the
//! GPU and its CPU twin agree.

mod common;

use std::path::Path;

use render::{
    Camera, Lighting, Marker, RenderError, RenderedImage, Renderer, RgbaView, Scene, SceneTexture, Wireframe,
};

fn scratch() -> &'static Path {
    Path::new(env!("CARGO_TARGET_TMPDIR"))
}

/// Vertices spread over the face, visible from the front and far enough apart for 3 px discs
/// not to touch: nose tip, eye corners, mouth corners, chin, hairline, cheeks.
const SPREAD_VERTICES: [u32; 11] = [1, 33, 133, 362, 263, 61, 291, 152, 10, 50, 280];

/// The alpha a marker of colour `marker` had over `under` to give `over`, from the channel
/// where marker and face differ most.
fn coverage(under: [u8; 4], over: [u8; 4], marker: [u8; 3]) -> f64 {
    let c = (0..3).max_by_key(|&c| marker[c].abs_diff(under[c])).unwrap();
    (over[c] as f64 - under[c] as f64) / (marker[c] as f64 - under[c] as f64)
}

#[test]
fn a_marker_disc_is_centred_on_the_projection_of_its_vertex() {
    let face = common::canonical_face();
    let camera = Camera::bundled_default();
    let colour = [0, 255, 0];
    let markers: Vec<Marker> =
        SPREAD_VERTICES.iter().map(|&vertex| Marker { vertex, colour, radius_px: 3.0 }).collect();
    let plain = Scene::new(&face.positions_cm, &face.triangles);
    let marked = Scene { markers: &markers, ..plain };
    for (name, backend) in common::backends() {
        let under = common::render(backend, &camera, &plain);
        let over = common::render(backend, &camera, &marked);
        let mut worst_px = 0.0f64;
        for marker in &markers {
            let [u, v] = camera.project(face.positions_cm[marker.vertex as usize]).unwrap();
            // Coverage-weighted centroid of the pixel centres within 5 px.
            let (mut sum, mut sum_u, mut sum_v) = (0.0, 0.0, 0.0);
            for j in (v as i64 - 5)..=(v as i64 + 5) {
                for i in (u as i64 - 5)..=(u as i64 + 5) {
                    let a = coverage(under.pixel(i as u32, j as u32), over.pixel(i as u32, j as u32), colour);
                    sum += a;
                    sum_u += a * (i as f64 + 0.5);
                    sum_v += a * (j as f64 + 0.5);
                }
            }
            let error = ((sum_u / sum - u as f64).powi(2) + (sum_v / sum - v as f64).powi(2)).sqrt();
            // The disc's area π r² = 28.3 px² says the whole disc was drawn.
            assert!((sum - 28.27).abs() < 0.3, "{name}: vertex {}: coverage sums to {sum:.2} px²", marker.vertex);
            worst_px = worst_px.max(error);
        }
        println!("{name}: largest marker centroid error {worst_px:.4} px");
        // Exact coverage leaves only 8-bit rounding of the blend: about 0.01 px.
        assert!(worst_px < 0.05, "{name}: a marker centroid is {worst_px} px from its projection");
    }
}

#[test]
fn the_gpu_and_the_cpu_twin_render_the_same_image() {
    let Some(context) = gpu::GpuContext::for_tests() else {
        return;
    };
    let face = common::canonical_face();
    let front = Camera::bundled_default();
    let three_quarter =
        Camera::look_at(front.intrinsics, [-25.0, 8.0, 30.0], [0.0, -0.57, 2.0], [0.0, 1.0, 0.0]).unwrap();
    let markers: Vec<Marker> = SPREAD_VERTICES
        .iter()
        .enumerate()
        .map(|(k, &vertex)| Marker { vertex, colour: [255, 25 * k as u8, 0], radius_px: 4.5 })
        .collect();
    let photo = gradient_photo(640, 480);
    let texcoords: Vec<[f32; 2]> = face.uv.iter().map(|[s, t]| [s * 640.0, (1.0 - t) * 480.0]).collect();
    let shaded = Scene::new(&face.positions_cm, &face.triangles);
    let everything = Scene { wireframe: Some(Wireframe::default()), markers: &markers, ..shaded };
    let textured =
        Scene { texture: Some(SceneTexture { image: photo.as_view(), texcoords_px: &texcoords }), ..everything };
    let mut cpu = Renderer::new(gpu::Backend::Cpu);
    let mut gpu = Renderer::new(gpu::Backend::Gpu(context));
    for (name, camera, scene) in [
        ("shaded", &front, &shaded),
        ("wireframe_markers", &front, &everything),
        ("textured", &front, &textured),
        ("three_quarter", &three_quarter, &everything),
    ] {
        let on_cpu = cpu.render(camera, scene).unwrap();
        let on_gpu = gpu.render(camera, scene).unwrap();
        let d = common::difference(&on_cpu, &on_gpu, 8);
        let within_1 = common::difference(&on_cpu, &on_gpu, 1).fraction_within;
        println!(
            "{name}: mean |cpu − gpu| {:.4} levels, max {}, {:.4} % of pixels within 1 level, {:.4} % within 8",
            d.mean_levels,
            d.max_levels,
            100.0 * within_1,
            100.0 * d.fraction_within
        );
        if d.mean_levels > 0.25 || within_1 < 0.995 || d.fraction_within < 0.999 {
            common::save_png(&on_cpu, scratch(), &format!("twin_{name}_cpu"));
            common::save_png(&on_gpu, scratch(), &format!("twin_{name}_gpu"));
        }
        // Both run the same formulas on corners snapped to 1/256 px, so on lavapipe interiors
        // agree to a rounding level (measured: mean 0.0003–0.0007 levels, every pixel but one
        // or two within 1 level). A pixel differs by more only where a centre lies within
        // rounding of a triangle edge and the two rasterisers give it to different triangles:
        // a handful per frame on silhouettes. The bounds leave room for GPUs with coarser
        // sub-pixel grids or approximate transcendentals: mean ≤ 0.25 levels, ≥ 99.5 % of
        // pixels within 1 level and ≥ 99.9 % within 8.
        assert!(d.mean_levels <= 0.25, "{name}: mean difference {} levels", d.mean_levels);
        assert!(within_1 >= 0.995, "{name}: only {within_1} of pixels within 1 level");
        assert!(d.fraction_within >= 0.999, "{name}: only {} of pixels within 8 levels", d.fraction_within);
    }
}

/// A smooth RGBA image: red grows to the right, green downwards, blue constant.
fn gradient_photo(width: u32, height: u32) -> RenderedImage {
    let mut rgba = Vec::with_capacity((width * height * 4) as usize);
    for j in 0..height {
        for i in 0..width {
            let r = ((i as f32 + 0.5) / width as f32 * 255.0).round() as u8;
            let g = ((j as f32 + 0.5) / height as f32 * 255.0).round() as u8;
            rgba.extend_from_slice(&[r, g, 128, 255]);
        }
    }
    RenderedImage { width, height, rgba }
}

#[test]
fn a_constant_colour_texture_renders_as_that_colour_times_the_shading() {
    let face = common::canonical_face();
    let camera = Camera::bundled_default();
    let colour = [180, 120, 90];
    let texture: Vec<u8> = (0..64 * 64).flat_map(|_| [colour[0], colour[1], colour[2], 255]).collect();
    let texcoords: Vec<[f32; 2]> = face.uv.iter().map(|[s, t]| [s * 64.0, (1.0 - t) * 64.0]).collect();
    let untextured = Scene { base_colour: colour, ..Scene::new(&face.positions_cm, &face.triangles) };
    let textured = Scene {
        texture: Some(SceneTexture {
            image: RgbaView { width: 64, height: 64, rgba: &texture },
            texcoords_px: &texcoords,
        }),
        ..untextured
    };
    let unlit = Lighting { ambient: 1.0, diffuse: 0.0, ..Lighting::default() };
    for (name, backend) in common::backends() {
        let shaded_texture = common::render(backend, &camera, &textured);
        let shaded_colour = common::render(backend, &camera, &untextured);
        let d = common::difference(&shaded_texture, &shaded_colour, 1);
        println!("{name}: textured vs base colour: max difference {} levels", d.max_levels);
        assert!(d.max_levels <= 1, "{name}: {d:?}");
        // Without diffuse light every face pixel is the texture's colour exactly.
        let flat = common::render(backend, &camera, &Scene { lighting: unlit, ..textured });
        let nose_tip = camera.project(face.positions_cm[1]).unwrap();
        assert_eq!(
            flat.pixel(nose_tip[0] as u32, nose_tip[1] as u32),
            [colour[0], colour[1], colour[2], 255],
            "{name}"
        );
        let face_pixels =
            flat.rgba.chunks_exact(4).filter(|p| p[..3] != render::DEFAULT_BACKGROUND).collect::<Vec<_>>();
        assert!(face_pixels.len() > 40_000, "{name}: {} face pixels", face_pixels.len());
        assert!(face_pixels.iter().all(|p| p[..3] == colour), "{name}");
    }
}

#[test]
fn a_photograph_projected_through_the_render_camera_maps_back_onto_itself() {
    // The pipeline paints the neutral frame onto the fitted face with texture coordinates
    // that are the vertices' projections; rendered through the same camera, each face pixel
    // must show the photograph's own pixel.
    let face = common::canonical_face();
    let camera = Camera::bundled_default();
    let photo = gradient_photo(640, 480);
    let texcoords: Vec<[f32; 2]> = camera.project_points(&face.positions_cm).into_iter().map(|p| p.unwrap()).collect();
    let scene = Scene {
        texture: Some(SceneTexture { image: photo.as_view(), texcoords_px: &texcoords }),
        lighting: Lighting { ambient: 1.0, diffuse: 0.0, ..Lighting::default() },
        background: [0, 0, 0],
        ..Scene::new(&face.positions_cm, &face.triangles)
    };
    for (name, backend) in common::backends() {
        let image = common::render(backend, &camera, &scene);
        let (mut face_pixels, mut worst) = (0usize, 0u8);
        for (p, q) in image.rgba.chunks_exact(4).zip(photo.rgba.chunks_exact(4)) {
            if p[..3] != [0, 0, 0] {
                face_pixels += 1;
                worst = worst.max(p[0].abs_diff(q[0])).max(p[1].abs_diff(q[1])).max(p[2].abs_diff(q[2]));
            }
        }
        println!("{name}: {face_pixels} face pixels, largest difference from the photograph {worst} levels");
        // Texture coordinates are interpolated perspective-correctly across each triangle while
        // the image position is affine in screen space; across the face's small triangles the
        // two differ by well under a pixel, under a level of this gradient (0.4–0.53 levels/px).
        assert!(face_pixels > 40_000);
        assert!(worst <= 1, "{name}: {worst} levels");
    }
}

/// Whether the segment from `eye` to vertex `v` passes through a triangle not touching `v`
/// more than `margin_cm` before reaching it (Möller–Trumbore).
fn occluded(face: &common::FaceMesh, eye: [f32; 3], v: u32, margin_cm: f32) -> bool {
    let sub = |a: [f32; 3], b: [f32; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f32; 3], b: [f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross =
        |a: [f32; 3], b: [f32; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let target = face.positions_cm[v as usize];
    let ray = sub(target, eye);
    let length = dot(ray, ray).sqrt();
    let dir = ray.map(|c| c / length);
    face.triangles.iter().filter(|t| !t.contains(&v)).any(|t| {
        let [a, b, c] = t.map(|i| face.positions_cm[i as usize]);
        let (e1, e2) = (sub(b, a), sub(c, a));
        let p = cross(dir, e2);
        let det = dot(e1, p);
        if det.abs() < 1e-9 {
            return false;
        }
        let s = sub(eye, a);
        let u = dot(s, p) / det;
        let q = cross(s, e1);
        let w = dot(dir, q) / det;
        let distance = dot(e2, q) / det;
        (0.0..=1.0).contains(&u) && w >= 0.0 && u + w <= 1.0 && distance > 0.0 && distance < length - margin_cm
    })
}

#[test]
fn markers_on_vertices_hidden_behind_the_nose_are_not_drawn() {
    let face = common::canonical_face();
    // From the subject's left, 70° off the front: the nose hides the right side of the face
    // next to it.
    let (yaw, distance): (f32, f32) = (70f32.to_radians(), 40.0);
    let eye = [distance * yaw.sin(), -0.57, distance * yaw.cos()];
    let camera =
        Camera::look_at(Camera::bundled_default().intrinsics, eye, [0.0, -0.57, 0.0], [0.0, 1.0, 0.0]).unwrap();
    let vertices = 0..face.positions_cm.len() as u32;
    // Hidden by at least 1 cm of face; visible with a 0.3 cm clearance to spare.
    let hidden: Vec<u32> = vertices.clone().filter(|&v| occluded(&face, eye, v, 1.0)).collect();
    let visible: Vec<u32> =
        vertices.filter(|&v| !occluded(&face, eye, v, -0.3) && face.positions_cm[v as usize][0] > 1.0).collect();
    println!("{} vertices hidden, {} clearly visible", hidden.len(), visible.len());
    assert!(hidden.len() >= 10 && visible.len() >= 10);
    let marker = |vertex| Marker { vertex, colour: [255, 0, 255], radius_px: 2.5 };
    let hidden_markers: Vec<Marker> = hidden.iter().map(|&v| marker(v)).collect();
    let plain = Scene::new(&face.positions_cm, &face.triangles);
    for (name, backend) in common::backends() {
        let mut renderer = Renderer::new(backend);
        let reference = renderer.render(&camera, &plain).unwrap();
        let with_hidden = renderer.render(&camera, &Scene { markers: &hidden_markers, ..plain }).unwrap();
        assert_eq!(common::difference(&reference, &with_hidden, 0).max_levels, 0, "{name}: a hidden marker was drawn");
        // Every visible marker changes the pixel under its centre.
        for &v in &visible {
            let with_one = renderer.render(&camera, &Scene { markers: &[marker(v)], ..plain }).unwrap();
            let [u, w] = camera.project(face.positions_cm[v as usize]).unwrap();
            assert_eq!(
                with_one.pixel(u as u32, w as u32)[..3],
                [255, 0, 255],
                "{name}: visible vertex {v} has no marker"
            );
        }
    }
}

#[test]
fn shading_at_a_vertex_is_ambient_plus_lambert_of_its_normal() {
    let face = common::canonical_face();
    let camera = Camera::bundled_default();
    let scene = Scene::new(&face.positions_cm, &face.triangles);
    let normals = render::vertex_normals(&face.positions_cm, &face.triangles);
    let light = scene.lighting.direction_to_light;
    let light_length = light.iter().map(|c| c * c).sum::<f32>().sqrt();
    for (name, backend) in common::backends() {
        let image = common::render(backend, &camera, &scene);
        // Forehead, nose bridge, nose tip, under the nose, cheeks, chin.
        for v in [151usize, 6, 1, 2, 50, 280, 199] {
            let n = normals[v];
            let lambert = (n[0] * light[0] + n[1] * light[1] + n[2] * light[2]) / light_length;
            let shade = scene.lighting.ambient + scene.lighting.diffuse * lambert.max(0.0);
            let [u, w] = camera.project(face.positions_cm[v]).unwrap();
            let pixel = image.pixel(u as u32, w as u32);
            for (c, (&base, &got)) in scene.base_colour.iter().zip(&pixel).enumerate() {
                let expected = (base as f32 * shade).min(255.0);
                // The pixel centre is up to 0.7 px from the vertex, where the interpolated
                // normal has turned a little: a few levels on curved skin.
                assert!((got as f32 - expected).abs() <= 6.0, "{name}: vertex {v} channel {c}: {got} vs {expected}");
            }
        }
    }
}

#[test]
fn the_face_is_lit_from_the_front_and_above() {
    let face = common::canonical_face();
    let camera = Camera::bundled_default();
    let scene = Scene::new(&face.positions_cm, &face.triangles);
    let image = common::render(gpu::Backend::Cpu, &camera, &scene);
    let brightness = |v: usize| {
        let [u, w] = camera.project(face.positions_cm[v]).unwrap();
        image.pixel(u as u32, w as u32)[..3].iter().map(|&c| c as u32).sum::<u32>()
    };
    // The forehead (151) faces the light; the skin under the nose (2) faces down, away from it.
    assert!(brightness(151) > brightness(2) + 60, "{} vs {}", brightness(151), brightness(2));
}

#[test]
fn pixels_the_face_does_not_cover_show_the_background() {
    let face = common::canonical_face();
    let camera = Camera::bundled_default();
    let scene = Scene { background: [10, 200, 30], ..Scene::new(&face.positions_cm, &face.triangles) };
    for (name, backend) in common::backends() {
        let image = common::render(backend, &camera, &scene);
        assert_eq!((image.width, image.height, image.rgba.len()), (640, 480, 640 * 480 * 4));
        for (x, y) in [(0, 0), (639, 0), (0, 479), (639, 479), (320, 10), (320, 470)] {
            assert_eq!(image.pixel(x, y), [10, 200, 30, 255], "{name}: pixel ({x}, {y})");
        }
        assert!(image.rgba.chunks_exact(4).all(|p| p[3] == 255), "{name}: the image is opaque");
    }
}

#[test]
fn the_wireframe_draws_lines_along_the_projected_edges() {
    let face = common::canonical_face();
    let camera = Camera::bundled_default();
    let black = [0, 0, 0];
    let plain = Scene::new(&face.positions_cm, &face.triangles);
    let wired = Scene { wireframe: Some(Wireframe { colour: black, width_px: 1.5 }), ..plain };
    for (name, backend) in common::backends() {
        let image = common::render(backend, &camera, &wired);
        // The pixel nearest the midpoint of each edge between two front-facing triangles is
        // at most 0.71 px from the line, so a 1.5 px line covers at least 54 % of it.
        let projected: Vec<[f32; 2]> =
            camera.project_points(&face.positions_cm).into_iter().map(|p| p.unwrap()).collect();
        let (mut edges, mut darkened) = (0, 0);
        for tri in face.triangles.iter().take(300) {
            for k in 0..3 {
                let (a, b) = (projected[tri[k] as usize], projected[tri[(k + 1) % 3] as usize]);
                let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
                let pixel = image.pixel(mid[0] as u32, mid[1] as u32);
                edges += 1;
                darkened += usize::from(pixel[0] < 130);
            }
        }
        println!("{name}: {darkened} of {edges} edge midpoints drawn dark");
        assert!(darkened as f64 >= 0.97 * edges as f64, "{name}");
    }
}

#[test]
fn a_renderer_reused_across_sizes_and_scenes_repeats_its_images() {
    let face = common::canonical_face();
    let camera = Camera::bundled_default();
    let small = Camera::look_at(
        render::Intrinsics { width_px: 321, height_px: 199, focal_px: [300.0, 300.0], principal_px: [160.5, 99.5] },
        [10.0, 0.0, 40.0],
        [0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
    )
    .unwrap();
    let markers = [Marker { vertex: 1, colour: [0, 0, 255], radius_px: 5.0 }];
    let first = Scene {
        wireframe: Some(Wireframe::default()),
        markers: &markers,
        ..Scene::new(&face.positions_cm, &face.triangles)
    };
    let texture = [200u8, 100, 50, 255];
    let texcoords = vec![[0.5f32, 0.5]; face.positions_cm.len()];
    let second = Scene {
        texture: Some(SceneTexture {
            image: RgbaView { width: 1, height: 1, rgba: &texture },
            texcoords_px: &texcoords,
        }),
        ..first
    };
    for (name, backend) in common::backends() {
        let mut renderer = Renderer::new(backend);
        let a = renderer.render(&camera, &first).unwrap();
        let b = renderer.render(&small, &second).unwrap();
        assert_eq!((b.width, b.height), (321, 199));
        let mut c = RenderedImage::default();
        renderer.render_into(&camera, &first, &mut c).unwrap();
        assert_eq!(a, c, "{name}: the same scene renders the same image after another one");
        assert_eq!(b, Renderer::new(backend).render(&small, &second).unwrap(), "{name}: a fresh renderer agrees");
    }
}

#[test]
fn inconsistent_scenes_are_rejected() {
    let face = common::canonical_face();
    let camera = Camera::bundled_default();
    let mut renderer = Renderer::new(gpu::Backend::Cpu);
    let plain = Scene::new(&face.positions_cm, &face.triangles);
    let bad_triangles = [[0, 1, 468]];
    let bad_marker = [Marker { vertex: 500, colour: [0; 3], radius_px: 1.0 }];
    let short_texcoords = [[0.0f32; 2]; 10];
    let pixel = [0u8; 4];
    let cases = [
        Scene { triangles: &bad_triangles, ..plain },
        Scene { markers: &bad_marker, ..plain },
        Scene {
            texture: Some(SceneTexture {
                image: RgbaView { width: 1, height: 1, rgba: &pixel },
                texcoords_px: &short_texcoords,
            }),
            ..plain
        },
        Scene {
            texture: Some(SceneTexture {
                image: RgbaView { width: 2, height: 1, rgba: &pixel },
                texcoords_px: &short_texcoords,
            }),
            ..plain
        },
    ];
    for scene in &cases {
        let error = renderer.render(&camera, scene).unwrap_err();
        println!("{error}");
        assert!(matches!(error, RenderError::Scene(_)));
    }
}
