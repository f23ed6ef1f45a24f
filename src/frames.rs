//! Image sequences: listing frames in natural name order, reading them with clear errors,
//! finding the markers of the neutral frame, and painting the regenerated face.

use anyhow::{Context, Result, bail};
use glam::Vec2;
use std::path::{Path, PathBuf};

/// Natural order: digit runs compare as numbers, so `frame_2` comes before `frame_10`.
pub fn natural_cmp(a: &str, b: &str) -> std::cmp::Ordering {
    let (mut a, mut b) = (a.as_bytes(), b.as_bytes());
    loop {
        match (a.first(), b.first()) {
            (None, None) => return std::cmp::Ordering::Equal,
            (None, _) => return std::cmp::Ordering::Less,
            (_, None) => return std::cmp::Ordering::Greater,
            (Some(x), Some(y)) if x.is_ascii_digit() && y.is_ascii_digit() => {
                let da = a.iter().take_while(|c| c.is_ascii_digit()).count();
                let db = b.iter().take_while(|c| c.is_ascii_digit()).count();
                let na = std::str::from_utf8(&a[..da]).unwrap_or("0").trim_start_matches('0');
                let nb = std::str::from_utf8(&b[..db]).unwrap_or("0").trim_start_matches('0');
                let order = na.len().cmp(&nb.len()).then(na.cmp(nb));
                if order != std::cmp::Ordering::Equal {
                    return order;
                }
                a = &a[da..];
                b = &b[db..];
            }
            (Some(x), Some(y)) => {
                if x != y {
                    return x.cmp(y);
                }
                a = &a[1..];
                b = &b[1..];
            }
        }
    }
}

fn is_image(path: &Path) -> bool {
    path.is_file()
        && path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
}

/// The frames named by `input`: a folder (its PNG/JPEG files; other files and subfolders are
/// ignored) or a glob whose file-name part may hold `*` and `?`. Natural name order.
pub fn list_frames(input: &str) -> Result<Vec<PathBuf>> {
    let path = Path::new(input);
    let mut frames: Vec<PathBuf> = if path.is_dir() {
        std::fs::read_dir(path)
            .with_context(|| format!("cannot list {input}"))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| is_image(p))
            .collect()
    } else if input.contains('*') || input.contains('?') {
        let folder = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let pattern = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        std::fs::read_dir(folder)
            .with_context(|| format!("cannot list {}", folder.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| is_image(p) && p.file_name().is_some_and(|n| glob_match(&pattern, &n.to_string_lossy())))
            .collect()
    } else if path.exists() {
        bail!("{input}: not a folder or a glob of frames");
    } else {
        bail!("{input}: no such folder or file");
    };
    frames.sort_by(|a, b| {
        natural_cmp(
            &a.file_name().unwrap_or_default().to_string_lossy(),
            &b.file_name().unwrap_or_default().to_string_lossy(),
        )
    });
    if frames.is_empty() {
        bail!("{input}: no PNG or JPEG frames found");
    }
    Ok(frames)
}

fn glob_match(pattern: &str, name: &str) -> bool {
    fn go(p: &[u8], n: &[u8]) -> bool {
        match (p.first(), n.first()) {
            (None, None) => true,
            (Some(b'*'), _) => go(&p[1..], n) || (!n.is_empty() && go(p, &n[1..])),
            (Some(b'?'), Some(_)) => go(&p[1..], &n[1..]),
            (Some(a), Some(b)) if a == b => go(&p[1..], &n[1..]),
            _ => false,
        }
    }
    go(pattern.as_bytes(), name.as_bytes())
}

/// Reads a frame as RGB, naming the file and the frame number in errors.
pub fn read_frame(path: &Path, frame: usize) -> Result<image::RgbImage> {
    let image = image::ImageReader::open(path)
        .with_context(|| format!("frame {frame} ({}): cannot open", path.display()))?
        .with_guessed_format()
        .with_context(|| format!("frame {frame} ({}): cannot read", path.display()))?
        .decode()
        .with_context(|| format!("frame {frame} ({}): unreadable or truncated image", path.display()))?;
    Ok(image.to_rgb8())
}

/// Paints the regenerated face onto `canvas`: every triangle whose corners are all known is
/// filled with the neutral frame's pixels (a piecewise-affine warp from each vertex's neutral
/// image position to its regenerated one), back to front by `depth` (larger = nearer).
pub fn paint_face(
    canvas: &mut image::RgbImage,
    texture: &image::RgbImage,
    triangles: &[[u32; 3]],
    depth: &[f32],
    texture_px: &[Option<Vec2>],
    regenerated_px: &[Option<Vec2>],
) {
    let mut order: Vec<&[u32; 3]> = triangles.iter().collect();
    let key = |t: &[u32; 3]| t.iter().map(|&v| depth[v as usize]).sum::<f32>();
    order.sort_by(|a, b| key(a).total_cmp(&key(b)));
    let (w, h) = (canvas.width() as i32, canvas.height() as i32);
    for t in order {
        let corners = t.map(|v| (regenerated_px[v as usize], texture_px[v as usize]));
        let Some(p) = corners.iter().map(|c| c.0).collect::<Option<Vec<_>>>() else { continue };
        let Some(uv) = corners.iter().map(|c| c.1).collect::<Option<Vec<_>>>() else { continue };
        let area = (p[1] - p[0]).perp_dot(p[2] - p[0]);
        if area.abs() < 1e-6 {
            continue;
        }
        let min = p.iter().fold(Vec2::splat(f32::MAX), |a, q| a.min(*q));
        let max = p.iter().fold(Vec2::splat(f32::MIN), |a, q| a.max(*q));
        for y in (min.y.floor() as i32).max(0)..=(max.y.ceil() as i32).min(h - 1) {
            for x in (min.x.floor() as i32).max(0)..=(max.x.ceil() as i32).min(w - 1) {
                let c = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let l1 = (p[2] - p[1]).perp_dot(c - p[1]) / area;
                let l2 = (p[0] - p[2]).perp_dot(c - p[2]) / area;
                let l3 = 1.0 - l1 - l2;
                if l1 < 0.0 || l2 < 0.0 || l3 < 0.0 {
                    continue;
                }
                let s = l1 * uv[0] + l2 * uv[1] + l3 * uv[2];
                canvas.put_pixel(x as u32, y as u32, sample(texture, s));
            }
        }
    }
}

fn sample(image: &image::RgbImage, at: Vec2) -> image::Rgb<u8> {
    let x = (at.x - 0.5).clamp(0.0, image.width() as f32 - 1.001);
    let y = (at.y - 0.5).clamp(0.0, image.height() as f32 - 1.001);
    let (x0, y0) = (x.floor() as u32, y.floor() as u32);
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let mut out = [0u8; 3];
    for (k, value) in out.iter_mut().enumerate() {
        let p = |i, j| image.get_pixel(i, j)[k] as f32;
        let top = p(x0, y0) * (1.0 - fx) + p(x0 + 1, y0) * fx;
        let bottom = p(x0, y0 + 1) * (1.0 - fx) + p(x0 + 1, y0 + 1) * fx;
        *value = (top * (1.0 - fy) + bottom * fy).round() as u8;
    }
    image::Rgb(out)
}

/// Encodes a PNG quickly (frames are many; size matters less than time).
pub fn png_bytes(image: &image::RgbImage) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new_with_quality(
        &mut bytes,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Sub,
    )
    .write_image(image.as_raw(), image.width(), image.height(), image::ExtendedColorType::Rgb8)?;
    Ok(bytes)
}

/// Markers of an image sequence, from the neutral frame on: the first frame's markers are
/// matched to the feature points, then tracked frame to frame.
#[derive(Debug)]
pub struct MarkerTracking {
    tracker: Option<markers::Tracker>,
    model_feature_px: Vec<(u32, Vec2)>,
}

impl MarkerTracking {
    /// Ready for the neutral frame of `face` seen through the model camera.
    pub fn new(face: &face::Face, features: &face::FeaturePoints, camera: &render::Camera) -> Self {
        let model_px = crate::patterns::neutral_projection(face, camera);
        let model_feature_px =
            features.points.iter().filter_map(|p| Some((p.vertex, model_px[p.vertex as usize]?))).collect();
        Self { tracker: None, model_feature_px }
    }

    /// The markers of the next frame, by vertex (the first call takes the neutral frame).
    pub fn track(&mut self, view: markers::RgbView<'_>) -> Result<std::collections::BTreeMap<u32, [f32; 2]>> {
        let tracker = match &mut self.tracker {
            Some(tracker) => tracker,
            None => {
                let mut detector = markers::Detector::new(markers::DetectorParams::default())?;
                let detections = detector.detect(view);
                let expected = associate_neutral(&self.model_feature_px, &detections).context("the neutral frame")?;
                self.tracker.insert(markers::Tracker::new(markers::TrackerParams::default(), &expected)?)
            }
        };
        let tracked = tracker.track(view);
        Ok(tracker.ids().iter().zip(&tracked.positions_px).filter_map(|(&id, p)| Some((id, (*p)?))).collect())
    }
}

/// Matches the neutral frame's markers to the feature points: a first guess that maps the
/// model's feature points onto the markers' centre and spread, an assignment with a wide gate,
/// an affine fit on the matches, and a final assignment with a tight gate.
pub fn associate_neutral(
    model: &[(u32, Vec2)],
    detections: &[markers::Detection],
) -> Result<Vec<markers::ExpectedMarker>> {
    let expected_count = model.len();
    let allowed_missing = (crate::estimate::MAX_MISSING_FEATURE_FRACTION * expected_count as f32).floor() as usize;
    if detections.len() + allowed_missing < expected_count {
        bail!(
            "too few markers: found {} markers, the placement chart has {expected_count} (see `cargo run --release --bin render -- --placement-chart`)",
            detections.len()
        );
    }
    let seen: Vec<Vec2> = detections.iter().map(|d| Vec2::from(d.centre_px)).collect();
    let centre = |p: &[Vec2]| p.iter().copied().sum::<Vec2>() / p.len() as f32;
    let spread = |p: &[Vec2], c: Vec2| (p.iter().map(|q| q.distance_squared(c)).sum::<f32>() / p.len() as f32).sqrt();
    let model_points: Vec<Vec2> = model.iter().map(|m| m.1).collect();
    let (cm, cs) = (centre(&model_points), centre(&seen));
    let scale = spread(&seen, cs) / spread(&model_points, cm).max(1e-6);
    let mut guess: Vec<Vec2> = model_points.iter().map(|p| cs + scale * (*p - cm)).collect();
    let gates = [0.25 * spread(&seen, cs), 12.0, 6.0];
    for (round, gate_px) in gates.iter().enumerate() {
        let expected: Vec<markers::ExpectedMarker> = model
            .iter()
            .zip(&guess)
            .map(|(m, g)| markers::ExpectedMarker { id: m.0, position_px: g.to_array() })
            .collect();
        let association = markers::associate(&expected, detections, *gate_px);
        if round == gates.len() - 1 {
            if association.missing_ids.len() > allowed_missing {
                bail!(
                    "too few markers where the placement chart puts them: {} of {expected_count} matched ({} markers found); missing at vertices {:?}",
                    expected_count - association.missing_ids.len(),
                    detections.len(),
                    association.missing_ids
                );
            }
            if !association.missing_ids.is_empty() {
                eprintln!(
                    "warning: no marker found for the feature points at vertices {:?}; they count as not moving",
                    association.missing_ids
                );
            }
            return Ok(model
                .iter()
                .zip(&association.positions_px)
                .filter_map(|(m, p)| Some(markers::ExpectedMarker { id: m.0, position_px: (*p)? }))
                .collect());
        }
        let (from, to): (Vec<Vec2>, Vec<Vec2>) = model_points
            .iter()
            .zip(&association.positions_px)
            .filter_map(|(m, p)| Some((*m, Vec2::from((*p)?))))
            .unzip();
        let affine = crate::fitting::Affine2::fit(&from, &to).context("the markers do not form a face")?;
        guess = model_points.iter().map(|p| affine.apply(*p)).collect();
    }
    unreachable!("the last round returns")
}
