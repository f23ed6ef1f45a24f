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

/// Reads a frame as RGB, upright (its EXIF orientation applied, as a photo viewer shows it),
/// naming the file and the frame number in errors. The decoder refuses images that would
/// take more than 512 MB (about 170 megapixels of RGB).
pub fn read_frame(path: &Path, frame: usize) -> Result<image::RgbImage> {
    use image::ImageDecoder;
    let mut decoder = image::ImageReader::open(path)
        .with_context(|| format!("frame {frame} ({}): cannot open", path.display()))?
        .with_guessed_format()
        .with_context(|| format!("frame {frame} ({}): cannot read", path.display()))?
        .into_decoder()
        .with_context(|| format!("frame {frame} ({}): not a PNG or JPEG image", path.display()))?;
    let orientation = decoder.orientation().unwrap_or(image::metadata::Orientation::NoTransforms);
    let mut image = image::DynamicImage::from_decoder(decoder)
        .with_context(|| format!("frame {frame} ({}): unreadable or truncated image", path.display()))?;
    image.apply_orientation(orientation);
    Ok(image.into_rgb8())
}

/// Frames longer than this on their long side are worked on downscaled to it: markers are
/// found and the regenerated face painted at that size, so a frame of any size holds about
/// 9 MB while a batch waits (an 8000×6000 frame is 144 MB as RGB). Points and CSV files stay
/// in the original frame's pixels; the regenerated frames are written at the working size.
pub const MAX_WORKING_SIDE_PX: u32 = 2048;

/// A frame at its working size (see [`MAX_WORKING_SIDE_PX`]).
#[derive(Clone, Debug)]
pub struct WorkingFrame {
    /// The frame, downscaled when it was larger.
    pub image: image::RgbImage,
    /// Working pixels per original pixel (1 for frames that fit).
    pub scale: f32,
}

impl WorkingFrame {
    /// `image` at its working size.
    pub fn new(image: image::RgbImage) -> Self {
        let long_side = image.width().max(image.height());
        if long_side <= MAX_WORKING_SIDE_PX {
            return Self { image, scale: 1.0 };
        }
        let scale = MAX_WORKING_SIDE_PX as f32 / long_side as f32;
        let size = |side: u32| ((side as f32 * scale).round() as u32).max(1);
        let image = image::imageops::thumbnail(&image, size(image.width()), size(image.height()));
        Self { image, scale }
    }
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

/// The frame size the marker detector's and tracker's defaults suit (px); frames of other
/// sizes scale them (see [`markers::TrackerParams::scaled`]).
pub const MARKER_REFERENCE_SIZE_PX: [u32; 2] = [640, 480];

/// Markers of an image sequence, from the neutral frame on: the first frame's markers are
/// matched to the feature points, then tracked frame to frame. When tracking keeps too few
/// of them (the face left the picture, or was covered, and came back elsewhere), the markers
/// are matched again as on the neutral frame, with the neutral frame's markers for the shape.
#[derive(Debug)]
pub struct MarkerTracking {
    tracking: Option<(markers::Tracker, markers::Detector)>,
    model_feature_px: Vec<(u32, Vec2)>,
    /// How many markers a frame may lack (as many as feature points estimation may lack).
    allowed_missing: usize,
    /// The markers of the neutral frame (px), by vertex.
    neutral_px: Vec<(u32, Vec2)>,
    /// The neutral frame's size over [`MARKER_REFERENCE_SIZE_PX`] (the square root of the
    /// ratio of their areas), which scales the detector and the gates.
    frame_scale: f32,
    /// How often the markers were matched again.
    pub reacquisitions: usize,
    /// How the neutral frame's markers were matched, once they are.
    pub neutral_match: Option<NeutralMatch>,
    /// Corrections of the neutral frame's matching.
    swaps: Vec<MarkerSwap>,
}

/// Two detections nearer than this to a point's guess, apart by less than this (px on frames
/// of [`MARKER_REFERENCE_SIZE_PX`]), make its match ambiguous.
pub const AMBIGUITY_MARGIN_PX: f32 = 3.0;

/// How sure the neutral frame's matching of markers to feature points is.
#[derive(Clone, Debug, PartialEq)]
pub struct NeutralMatch {
    /// Feature points matched to a marker.
    pub matched: usize,
    /// Feature points on the placement chart.
    pub expected: usize,
    /// Per matched vertex, how far its marker is from where the fitted face put it (px): small
    /// when the face fits the markers, large where it had to bend far.
    pub residuals_px: Vec<(u32, f32)>,
    /// Matched vertices for which another marker was nearly as near (within
    /// [`AMBIGUITY_MARGIN_PX`] of the one taken): the matches to check.
    pub ambiguous: Vec<u32>,
    /// Per matched vertex, its marker on the neutral frame (px, working size).
    pub markers_px: Vec<(u32, [f32; 2])>,
    /// Markers no vertex took (px, working size).
    pub unmatched_px: Vec<[f32; 2]>,
    /// The corrections applied after the matching ([`MarkerSwap`]), in order.
    pub swapped: Vec<MarkerSwap>,
}

/// A correction of the neutral frame's matching: the two feature points (vertices) exchange
/// their markers; when only one has a marker, the other takes it. Given by a user who saw the
/// matching go wrong (`estimate --swap-markers A:B`, the Muscle Editor's marker matching).
pub type MarkerSwap = (u32, u32);

impl NeutralMatch {
    /// Its positions and distances in pixels `factor` times as large (from the working size
    /// back to the input frame's).
    pub fn scale(&mut self, factor: f32) {
        for residual in &mut self.residuals_px {
            residual.1 *= factor;
        }
        for p in self.markers_px.iter_mut().map(|m| &mut m.1).chain(&mut self.unmatched_px) {
            *p = p.map(|c| c * factor);
        }
    }

    /// The mean and the largest residual (px).
    pub fn residual_summary_px(&self) -> (f32, f32) {
        let n = self.residuals_px.len().max(1) as f32;
        let mean = self.residuals_px.iter().map(|r| r.1).sum::<f32>() / n;
        (mean, self.residuals_px.iter().map(|r| r.1).fold(0.0, f32::max))
    }
}

impl MarkerTracking {
    /// Ready for the neutral frame of `face` seen through the model camera.
    pub fn new(model: &crate::estimate::Model, params: &crate::estimate::EstimateParams) -> Self {
        let model_px = crate::fitting::rest_face_px(&model.face, &model.camera);
        let model_feature_px: Vec<(u32, Vec2)> =
            model.features.points.iter().filter_map(|p| Some((p.vertex, model_px[p.vertex as usize]?))).collect();
        let allowed_missing = params.max_uncovered(model_feature_px.len());
        Self {
            tracking: None,
            model_feature_px,
            allowed_missing,
            neutral_px: Vec::new(),
            frame_scale: 1.0,
            reacquisitions: 0,
            neutral_match: None,
            swaps: Vec::new(),
        }
    }

    /// With `swaps` applied to the neutral frame's matching, in order (see [`MarkerSwap`]).
    pub fn with_swaps(mut self, swaps: Vec<MarkerSwap>) -> Self {
        self.swaps = swaps;
        self
    }

    /// The marker detector and tracking parameters for frames of `view`'s size, and their
    /// scale from the 640×480 defaults.
    fn detector_for(view: markers::RgbView<'_>) -> Result<(markers::Detector, markers::TrackerParams, f32)> {
        let [w, h] = MARKER_REFERENCE_SIZE_PX;
        let factor = ((view.width() * view.height()) as f32 / (w * h) as f32).sqrt();
        let params = markers::TrackerParams::default().scaled(factor);
        Ok((markers::Detector::new(params.detector)?, params, factor))
    }

    /// How many markers the placement chart has.
    pub fn expected_markers(&self) -> usize {
        self.model_feature_px.len()
    }

    /// Whether the neutral frame `view` shows no marker at all (frames without markers).
    pub fn finds_no_markers(&self, view: markers::RgbView<'_>) -> Result<bool> {
        Ok(Self::detector_for(view)?.0.detect(view).is_empty())
    }

    /// The markers of the next frame, by vertex (the first call takes the neutral frame).
    pub fn track(&mut self, view: markers::RgbView<'_>) -> Result<std::collections::BTreeMap<u32, [f32; 2]>> {
        let (tracker, detector) = match &mut self.tracking {
            Some(tracking) => tracking,
            None => {
                let (mut detector, params, factor) = Self::detector_for(view)?;
                let detections = detector.detect(view);
                let (expected, quality) =
                    associate_neutral(&self.model_feature_px, &detections, factor, self.allowed_missing, &self.swaps)
                        .context("the neutral frame")?;
                self.neutral_match = Some(quality);
                self.frame_scale = factor;
                self.neutral_px = expected.iter().map(|m| (m.id, Vec2::from(m.position_px))).collect();
                self.tracking.insert((markers::Tracker::new(params, &expected)?, detector))
            }
        };
        let detections = detector.detect(view);
        let mut tracked = tracker.update(&detections);
        let found = tracked.positions_px.iter().flatten().count();
        if found + self.allowed_missing < self.model_feature_px.len()
            && detections.len() > found
            && let Some((association, guess)) = association_rounds(&self.neutral_px, &detections, self.frame_scale)
            && association.positions_px.iter().flatten().count() > found
        {
            let expected: Vec<markers::ExpectedMarker> = self
                .neutral_px
                .iter()
                .zip(association.positions_px.iter().zip(&guess))
                .map(|(m, (p, g))| markers::ExpectedMarker { id: m.0, position_px: p.unwrap_or(g.to_array()) })
                .collect();
            *tracker = markers::Tracker::new(*tracker.params(), &expected)?;
            tracked = tracker.update(&detections);
            self.reacquisitions += 1;
        }
        Ok(tracker.ids().iter().zip(&tracked.positions_px).filter_map(|(&id, p)| Some((id, (*p)?))).collect())
    }
}

/// Matches `detections` to the points of `model` (a face's feature points, by vertex, in any
/// image): a first guess that maps the model onto the detections' centre, spread and roll
/// (the turn between their principal axes), an assignment with a wide gate, an affine fit on
/// the matches, an assignment with a 12 px gate, and then a guess that bends with the face
/// (see [`local_guess`]) before each of three more assignments, one more at 12 px and two with
/// a tight gate (6 px on frames of [`MARKER_REFERENCE_SIZE_PX`]; the gates times `gate_scale`),
/// where in the last one a point that the one before left unmatched may take a marker as far
/// as the first round's gate.
/// The bending rounds are what match a face whose proportions are not the model's (a longer
/// chin, a wider mouth): one affine map leaves such points farther than the tight gate from
/// their markers, their matched neighbours do not. Returns the last assignment and the last
/// guess of every model point; `None` when the matches do not determine a fit.
fn association_rounds(
    model: &[(u32, Vec2)],
    detections: &[markers::Detection],
    gate_scale: f32,
) -> Option<(markers::Association, Vec<Vec2>)> {
    if model.is_empty() || detections.is_empty() {
        return None;
    }
    let seen: Vec<Vec2> = detections.iter().map(|d| Vec2::from(d.centre_px)).collect();
    let centre = |p: &[Vec2]| p.iter().copied().sum::<Vec2>() / p.len() as f32;
    let spread = |p: &[Vec2], c: Vec2| (p.iter().map(|q| q.distance_squared(c)).sum::<f32>() / p.len() as f32).sqrt();
    let model_points: Vec<Vec2> = model.iter().map(|m| m.1).collect();
    let (cm, cs) = (centre(&model_points), centre(&seen));
    let model_spread = spread(&model_points, cm).max(1e-6);
    let scale = spread(&seen, cs) / model_spread;
    // The face's roll: the turn between the two point sets' principal axes (a face is taller
    // than wide), taken within ±45° since an axis has no direction.
    let axis_angle = |p: &[Vec2], c: Vec2| {
        let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
        for q in p {
            let d = *q - c;
            (sxx, sxy, syy) = (sxx + d.x * d.x, sxy + d.x * d.y, syy + d.y * d.y);
        }
        0.5 * (2.0 * sxy).atan2(sxx - syy)
    };
    let quarter = std::f32::consts::FRAC_PI_2;
    let mut roll = axis_angle(&seen, cs) - axis_angle(&model_points, cm);
    roll -= quarter * 2.0 * (roll / (quarter * 2.0)).round();
    let turn = glam::Mat2::from_angle(roll.clamp(-quarter / 2.0, quarter / 2.0));
    let mut guess: Vec<Vec2> = model_points.iter().map(|p| cs + scale * (turn * (*p - cm))).collect();
    let gates = [0.25 * spread(&seen, cs), 12.0 * gate_scale, 12.0 * gate_scale, 6.0 * gate_scale, 6.0 * gate_scale];
    let wide_px = 0.25 * spread(&seen, cs);
    let mut matched_before: Vec<bool> = vec![true; model.len()];
    for (round, gate_px) in gates.iter().enumerate() {
        let expected: Vec<markers::ExpectedMarker> = model
            .iter()
            .zip(&guess)
            .map(|(m, g)| markers::ExpectedMarker { id: m.0, position_px: g.to_array() })
            .collect();
        let last = round == gates.len() - 1;
        // In the last round a point still unmatched looks as far as the first round did: its
        // guess is the least sure, and the detections left are few.
        let gates_px: Vec<f32> = matched_before.iter().map(|&m| if last && !m { wide_px } else { *gate_px }).collect();
        let association = markers::associate_gated(&expected, detections, &gates_px);
        if last {
            return Some((association, guess));
        }
        matched_before = association.positions_px.iter().map(Option::is_some).collect();
        let (from, to): (Vec<Vec2>, Vec<Vec2>) = model_points
            .iter()
            .zip(&association.positions_px)
            .filter_map(|(m, p)| Some((*m, Vec2::from((*p)?))))
            .unzip();
        let affine = crate::fitting::Affine2::fit(&from, &to)?;
        guess = if round == 0 {
            model_points.iter().map(|p| affine.apply(*p)).collect()
        } else {
            local_guess(&model_points, &association.positions_px, &affine, model_spread)
        };
    }
    None
}

/// Matched neighbours a point's [`local_guess`] is fitted to.
const LOCAL_NEIGHBOURS: usize = 8;

/// Where each of `model_points` lands by a moving least-squares affine map: fitted to its
/// [`LOCAL_NEIGHBOURS`] nearest matched model points (by distance in the model), each weighted
/// by 1 / (d² + (0.1 · `model_spread`)²), so a point follows how the face around it is
/// stretched or shifted; `global` where fewer than four neighbours are matched or they do not
/// determine a map.
fn local_guess(
    model_points: &[Vec2],
    matches: &[Option<[f32; 2]>],
    global: &crate::fitting::Affine2,
    model_spread: f32,
) -> Vec<Vec2> {
    let matched: Vec<(Vec2, Vec2)> =
        model_points.iter().zip(matches).filter_map(|(m, p)| Some((*m, Vec2::from((*p)?)))).collect();
    let smooth2 = (0.1 * model_spread).powi(2);
    model_points
        .iter()
        .map(|&point| {
            let mut near: Vec<(f32, Vec2, Vec2)> =
                matched.iter().map(|&(m, p)| (m.distance_squared(point), m, p)).collect();
            near.sort_by(|a, b| a.0.total_cmp(&b.0));
            near.truncate(LOCAL_NEIGHBOURS);
            if near.len() < 4 {
                return global.apply(point);
            }
            let from: Vec<Vec2> = near.iter().map(|n| n.1).collect();
            let to: Vec<Vec2> = near.iter().map(|n| n.2).collect();
            let weights: Vec<f32> = near.iter().map(|n| 1.0 / (n.0 + smooth2)).collect();
            crate::fitting::Affine2::fit_weighted(&from, &to, Some(&weights))
                .map_or(global.apply(point), |a| a.apply(point))
        })
        .collect()
}

/// Matches the neutral frame's markers to the feature points (see [`association_rounds`]),
/// then applies `swaps` in order; fails, saying how many were found, when more than
/// `allowed_missing` of them lack a marker, and naming the vertex when a swap names one that
/// is not a feature point or two that both lack a marker.
pub fn associate_neutral(
    model: &[(u32, Vec2)],
    detections: &[markers::Detection],
    gate_scale: f32,
    allowed_missing: usize,
    swaps: &[MarkerSwap],
) -> Result<(Vec<markers::ExpectedMarker>, NeutralMatch)> {
    let expected_count = model.len();
    if detections.len() + allowed_missing < expected_count {
        bail!(
            "too few markers: found {} markers, the placement chart has {expected_count} (see `cargo run --release --bin render -- --placement-chart`)",
            detections.len()
        );
    }
    let (association, guess) =
        association_rounds(model, detections, gate_scale).context("the markers do not form a face")?;
    let mut taken = association.detection_index;
    for &(a, b) in swaps {
        let index = |v: u32| {
            model.iter().position(|m| m.0 == v).with_context(|| {
                format!("the marker swap {a}:{b}: vertex {v} is not a feature point (the placement chart's vertices)")
            })
        };
        let (i, j) = (index(a)?, index(b)?);
        if taken[i].is_none() && taken[j].is_none() {
            bail!("the marker swap {a}:{b}: neither vertex has a marker to exchange");
        }
        taken.swap(i, j);
    }
    let missing: Vec<u32> = model.iter().zip(&taken).filter(|(_, t)| t.is_none()).map(|(m, _)| m.0).collect();
    if missing.len() > allowed_missing {
        bail!(
            "too few markers where the placement chart puts them: {} of {expected_count} matched ({} markers found); missing at vertices {:?}",
            expected_count - missing.len(),
            detections.len(),
            missing
        );
    }
    if !missing.is_empty() {
        eprintln!("warning: no marker found for the feature points at vertices {missing:?}; they count as not moving");
    }
    let seen: Vec<Vec2> = detections.iter().map(|d| Vec2::from(d.centre_px)).collect();
    let mut quality = NeutralMatch {
        matched: expected_count - missing.len(),
        expected: expected_count,
        residuals_px: Vec::new(),
        ambiguous: Vec::new(),
        markers_px: Vec::new(),
        unmatched_px: (0..seen.len()).filter(|k| !taken.contains(&Some(*k))).map(|k| seen[k].to_array()).collect(),
        swapped: swaps.to_vec(),
    };
    for ((m, g), j) in model.iter().zip(&guess).zip(&taken) {
        let Some(j) = *j else { continue };
        let distance = g.distance(seen[j]);
        quality.residuals_px.push((m.0, distance));
        quality.markers_px.push((m.0, seen[j].to_array()));
        let other =
            seen.iter().enumerate().filter(|&(k, _)| k != j).map(|(_, p)| g.distance(*p)).fold(f32::INFINITY, f32::min);
        if other - distance < AMBIGUITY_MARGIN_PX * gate_scale {
            quality.ambiguous.push(m.0);
        }
    }
    let markers =
        quality.markers_px.iter().map(|&(id, position_px)| markers::ExpectedMarker { id, position_px }).collect();
    Ok((markers, quality))
}

/// Frames without markers, their points followed by optical flow from the neutral frame's
/// points (given, e.g. one frame of a landmark track), through a [`flow::AnchoredTracker`]: each
/// frame's points registered to the neutral frame's own windows, so they do not drift; a point
/// the flow cannot follow (covered, turned away, a window that no longer matches) is left out
/// of its frame.
#[derive(Debug)]
pub struct FlowTracking {
    /// The neutral frame's points (px of the input frame), by vertex.
    neutral_px: Vec<(u32, Vec2)>,
    tracker: Option<flow::AnchoredTracker>,
    masks: Option<FlowMasks>,
}

/// The paper's §5 masks: per feature point, the vertices around it on the model's rest face
/// (within a radius, in cm) with Gaussian weights, whose followed motions averaged give the
/// feature point's motion. The average trades the motion's detail inside the mask for the
/// flow's noise, which one point's window carries alone.
#[derive(Clone, Debug)]
pub struct FlowMasks {
    /// Per feature vertex, its mask's vertices and weights.
    masks: Vec<(u32, Vec<(u32, f32)>)>,
}

/// A mask gives its feature point a motion when at least this share of its weight is followed.
pub const MASK_MIN_FOLLOWED_SHARE: f32 = 0.5;

impl FlowMasks {
    /// Masks of `radius_cm` around each of `feature_vertices` on the rest face `rest_cm`; the
    /// weights fall as a Gaussian of half the radius.
    pub fn new(rest_cm: &[[f32; 3]], feature_vertices: &[u32], radius_cm: f32) -> Self {
        let sigma = 0.5 * radius_cm;
        let masks = feature_vertices
            .iter()
            .map(|&f| {
                let centre = glam::Vec3::from(rest_cm[f as usize]);
                let members = rest_cm
                    .iter()
                    .enumerate()
                    .filter_map(|(v, &p)| {
                        let d = centre.distance(glam::Vec3::from(p));
                        (d <= radius_cm).then(|| (v as u32, (-0.5 * (d / sigma).powi(2)).exp()))
                    })
                    .collect();
                (f, members)
            })
            .collect();
        Self { masks }
    }

    /// Replaces each feature point of `tracked` by its neutral point moved by the weighted
    /// mean motion of its mask's followed points (px, by vertex; `neutral` in the same px).
    /// A feature point whose mask is less than [`MASK_MIN_FOLLOWED_SHARE`] followed keeps what
    /// the flow gave it, or stays out.
    pub fn apply(
        &self,
        neutral: &std::collections::BTreeMap<u32, Vec2>,
        tracked: &mut std::collections::BTreeMap<u32, [f32; 2]>,
    ) {
        let averaged: Vec<(u32, [f32; 2])> = self
            .masks
            .iter()
            .filter_map(|(f, members)| {
                let (mut sum, mut followed, mut total) = (Vec2::ZERO, 0.0, 0.0);
                for &(v, w) in members {
                    let Some(start) = neutral.get(&v) else { continue };
                    total += w;
                    if let Some(&p) = tracked.get(&v) {
                        sum += w * (Vec2::from(p) - *start);
                        followed += w;
                    }
                }
                let centre = neutral.get(f)?;
                (followed > 0.0 && followed >= MASK_MIN_FOLLOWED_SHARE * total)
                    .then(|| (*f, (*centre + sum / followed).to_array()))
            })
            .collect();
        tracked.extend(averaged);
    }
}

impl FlowTracking {
    /// Follows `neutral_px` (px of the input frame, by vertex) from the neutral frame on.
    pub fn new(neutral_px: &std::collections::BTreeMap<u32, [f32; 2]>) -> Self {
        Self { neutral_px: neutral_px.iter().map(|(&v, &p)| (v, Vec2::from(p))).collect(), tracker: None, masks: None }
    }

    /// The same, each feature point's motion the average over its mask.
    pub fn with_masks(mut self, masks: FlowMasks) -> Self {
        self.masks = Some(masks);
        self
    }

    /// The points of the next frame at its working size (px of `frame`), by vertex; the
    /// first call takes the neutral frame and gives its points back, refusing one outside it.
    pub fn track(&mut self, frame: &WorkingFrame) -> Result<std::collections::BTreeMap<u32, [f32; 2]>> {
        let (w, h) = (frame.image.width() as usize, frame.image.height() as usize);
        let grey = flow::GreyImage::from_rgb(w, h, frame.image.as_raw())?;
        // The flow's pixel centres are at whole coordinates, the points' at half ones.
        let half = Vec2::splat(0.5);
        let Some(tracker) = &mut self.tracker else {
            let points: Vec<Vec2> = self.neutral_px.iter().map(|(_, p)| *p * frame.scale - half).collect();
            if let Some(((v, p), _)) = self.neutral_px.iter().zip(&points).find(|(_, q)| !grey.contains(**q, 0.0)) {
                bail!(
                    "the neutral frame's point of vertex {v} at ({:.1}, {:.1}) px is outside the frame ({}×{} px)",
                    p.x,
                    p.y,
                    (w as f32 / frame.scale).round(),
                    (h as f32 / frame.scale).round()
                );
            }
            self.tracker = Some(flow::AnchoredTracker::new(flow::LucasKanade::default(), grey, points.clone()));
            return Ok(self.neutral_px.iter().zip(points).map(|((v, _), p)| (*v, (p + half).to_array())).collect());
        };
        let tracks = tracker.track(grey);
        let mut tracked = self
            .neutral_px
            .iter()
            .zip(tracks)
            .filter(|(_, t)| t.is_tracked())
            .map(|((v, _), t)| (*v, (t.position_px + half).to_array()))
            .collect();
        if let Some(masks) = &self.masks {
            let neutral = self.neutral_px.iter().map(|(v, p)| (*v, *p * frame.scale)).collect();
            masks.apply(&neutral, &mut tracked);
        }
        Ok(tracked)
    }
}

/// Frames without markers whose face MediaPipe's detector and landmark model find
/// ([`landmarks::Tracker`]): every frame's 468 landmarks are its points; a frame without a
/// face has none.
#[derive(Debug)]
pub struct LandmarkTracking {
    tracker: landmarks::Tracker,
    fps: f32,
    frames: usize,
}

impl LandmarkTracking {
    /// Loads the two networks ([`crate::assets::FACE_DETECTOR`],
    /// [`crate::assets::FACE_LANDMARKER`]) and follows a face through frames shown at `fps`.
    pub fn new(params: landmarks::TrackerParams, fps: f32) -> Result<Self> {
        let assets = crate::assets::Assets::from_env();
        let (detector, landmarker) =
            (assets.read(crate::assets::FACE_DETECTOR)?, assets.read(crate::assets::FACE_LANDMARKER)?);
        let networks = landmarks::Networks::from_tflite(&detector.bytes, &landmarker.bytes)
            .with_context(|| format!("loading {} and {}", detector.name, landmarker.name))?;
        Ok(Self { tracker: landmarks::Tracker::new(std::sync::Arc::new(networks), params), fps, frames: 0 })
    }

    /// The next frame's landmarks (px of `frame`), by vertex; none when it shows no face.
    pub fn track(&mut self, frame: &WorkingFrame) -> Result<std::collections::BTreeMap<u32, [f32; 2]>> {
        let image = &frame.image;
        let view =
            landmarks::RgbFrame { width: image.width() as usize, height: image.height() as usize, rgb: image.as_raw() };
        let time_s = self.frames as f32 / self.fps;
        self.frames += 1;
        let found = self.tracker.track(view, time_s)?;
        Ok(found.face.map_or_else(Default::default, |face| {
            (0u32..).zip(&face.points_px).map(|(v, p)| (v, [p[0], p[1]])).collect()
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::FlowMasks;
    use glam::Vec2;
    use std::collections::BTreeMap;

    #[test]
    fn a_mask_moves_its_feature_point_by_the_weighted_mean_motion_of_its_followed_points() {
        // Vertex 0 is the feature point; 1 and 2 lie within the mask, 3 outside it.
        let rest_cm = [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [3.0, 0.0, 0.0]];
        let masks = FlowMasks::new(&rest_cm, &[0], 1.0);
        let neutral: BTreeMap<u32, Vec2> = (0..4).map(|v| (v, Vec2::new(10.0 * v as f32, 0.0))).collect();
        let moved = |v: u32, by: [f32; 2]| (v, (neutral[&v] + Vec2::from(by)).to_array());
        let mut tracked: BTreeMap<u32, [f32; 2]> =
            [moved(0, [1.0, 0.0]), moved(1, [0.0, 1.0]), moved(2, [0.0, 1.0]), moved(3, [9.0, 9.0])].into();
        masks.apply(&neutral, &mut tracked);
        // Weights exp(-d²/2σ²), σ = 0.5 cm: 1 at the centre, e^-0.5 at 0.5 cm; vertex 3 is out.
        let w = (-0.5f32).exp();
        let expected = Vec2::new(1.0, 2.0 * w) / (1.0 + 2.0 * w);
        let got = Vec2::from(tracked[&0]) - neutral[&0];
        assert!(got.distance(expected) < 1e-5, "{got} vs {expected}");
        assert_eq!(tracked[&3], moved(3, [9.0, 9.0]).1, "a point that is no feature point is left as followed");
    }

    #[test]
    fn a_mask_mostly_lost_leaves_its_feature_point_as_the_flow_gave_it() {
        let rest_cm = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]];
        let masks = FlowMasks::new(&rest_cm, &[0], 1.0);
        let neutral: BTreeMap<u32, Vec2> = (0..3).map(|v| (v, Vec2::new(v as f32, 0.0))).collect();
        // Only vertex 1 of three is followed: under half the mask's weight.
        let mut tracked: BTreeMap<u32, [f32; 2]> = [(1, [1.0, 5.0])].into();
        masks.apply(&neutral, &mut tracked);
        assert!(!tracked.contains_key(&0), "the feature point stays out: {tracked:?}");
    }
}
