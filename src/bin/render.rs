//! Renders the default face for a muscle vector, a preset, contact sheets of every preset and
//! every muscle alone, or the feature-point placement chart.
//!
//! ```text
//! cargo run --release --bin render -- --preset happiness --output happiness.png
//! cargo run --release --bin render -- --muscle zygomaticus_major_left=1 --jaw 0.3 --output smirk.png
//! cargo run --release --bin render -- --contact-sheet docs     # docs/presets.png, action-units.png, muscles.png
//! cargo run --release --bin render -- --placement-chart docs   # docs/placement-chart.png + .txt
//! ```

use anyhow::{Context, Result, bail};
use clap::Parser;
use face::{Face, MuscleVector, PresetGroup, Presets, Region};
use muscle_face::output::{PngEffort, png_bytes, write_file};
use render::{Camera, Marker, RenderedImage, Renderer, Scene};
use std::path::{Path, PathBuf};
use tissue::Solver;

#[derive(Parser, Debug)]
#[command(about = "Render the muscle face model to PNG")]
struct Args {
    /// A muscle contraction NAME=VALUE (VALUE in [0, 1]); repeat for more muscles. A name
    /// without _left/_right sets both sides.
    #[arg(long = "muscle", value_name = "NAME=VALUE")]
    muscles: Vec<String>,
    /// Jaw opening in [0, 1].
    #[arg(long)]
    jaw: Option<f32>,
    /// Start from a preset of assets/presets.toml (muscles and jaw given as well override it).
    #[arg(long)]
    preset: Option<String>,
    /// Output PNG of a single render.
    #[arg(long, default_value = "face.png")]
    output: PathBuf,
    /// Write presets.png (the expressions and mouth shapes), action-units.png (the FACS
    /// action units' presets) and muscles.png (every muscle alone at full strength, and the
    /// jaw) into this folder.
    #[arg(long, value_name = "FOLDER")]
    contact_sheet: Option<PathBuf>,
    /// Write placement-chart.png and placement-chart.txt (the feature points) into this folder.
    #[arg(long, value_name = "FOLDER")]
    placement_chart: Option<PathBuf>,
}

struct Session {
    face: Face,
    solver: Solver,
    renderer: Renderer,
    camera: Camera,
    presets: Presets,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let backend = gpu::Backend::resolve(gpu::BackendRequest::from_env()?, |notice| eprintln!("{notice}"))?;
    let face = muscle_face::default_face()?;
    let presets = muscle_face::default_presets(&face)?;
    let solver = Solver::new(face.tissue.clone(), backend);
    let camera = muscle_face::default_camera()?;
    let mut context = Session { face, solver, renderer: Renderer::new(backend), camera, presets };

    if let Some(folder) = &args.contact_sheet {
        contact_sheets(&mut context, folder)?;
    }
    if let Some(folder) = &args.placement_chart {
        placement_chart(&mut context, folder)?;
    }
    if args.contact_sheet.is_none() && args.placement_chart.is_none() {
        let vector = muscle_vector(&context, &args)?;
        let image = render_vectors(&mut context, &[vector])?.remove(0);
        write_png(&args.output, image.width, image.height, &image.rgba)?;
        eprintln!("wrote {}", args.output.display());
    }
    Ok(())
}

fn muscle_vector(context: &Session, args: &Args) -> Result<MuscleVector> {
    let layout = &context.face.layout;
    let mut vector = match &args.preset {
        Some(name) => context
            .presets
            .get(name)
            .with_context(|| {
                let names: Vec<&str> = context.presets.presets.iter().map(|p| p.name.as_str()).collect();
                format!("no preset {name:?}; presets: {}", names.join(", "))
            })?
            .muscles
            .clone(),
        None => MuscleVector::neutral(layout),
    };
    for entry in &args.muscles {
        let (name, value) =
            entry.split_once('=').with_context(|| format!("--muscle {entry:?}: expected NAME=VALUE"))?;
        let value: f32 =
            value.trim().parse().with_context(|| format!("--muscle {entry:?}: {value:?} is not a number"))?;
        if !(0.0..=1.0).contains(&value) {
            bail!("--muscle {entry:?}: the contraction must be in [0, 1]");
        }
        let targets: Vec<usize> = match layout.index_of(name) {
            Some(i) => vec![i],
            None => {
                [format!("{name}_left"), format!("{name}_right")].iter().filter_map(|n| layout.index_of(n)).collect()
            }
        };
        if targets.is_empty() {
            let names: Vec<&str> = layout.muscles.iter().map(|m| m.name.as_str()).collect();
            bail!("--muscle {entry:?}: no muscle {name:?}; muscles: {}", names.join(", "));
        }
        for i in targets {
            vector.contractions[i] = value;
        }
    }
    if let Some(jaw) = args.jaw {
        if !(0.0..=1.0).contains(&jaw) {
            bail!("--jaw {jaw}: the opening must be in [0, 1]");
        }
        vector.jaw = jaw;
    }
    Ok(vector)
}

/// Settles the vectors in one batch and renders each.
fn render_vectors(context: &mut Session, vectors: &[MuscleVector]) -> Result<Vec<RenderedImage>> {
    let states = context.face.settle_from_rest(&mut context.solver, vectors)?;
    let tissue = &context.face.tissue;
    let mut images = Vec::new();
    for state in &states {
        let scene = Scene::new(state.surface_cm(tissue), &tissue.surface.triangles);
        images.push(context.renderer.render(&context.camera, &scene)?);
    }
    Ok(images)
}

/// The part of the camera image the face fills, px: x, y, width, height.
const CELL: [u32; 4] = [170, 84, 300, 320];
/// Height of the label strip under each cell, px.
const LABEL_PX: u32 = 22;

fn contact_sheets(context: &mut Session, folder: &Path) -> Result<()> {
    std::fs::create_dir_all(folder).with_context(|| format!("cannot create {}", folder.display()))?;
    let layout = &context.face.layout;
    let neutral: (String, MuscleVector) = ("neutral".into(), MuscleVector::neutral(layout));
    let group = |group: PresetGroup| {
        let presets = context.presets.group(group).map(|p| (p.name.clone(), p.muscles.clone()));
        std::iter::once(neutral.clone()).chain(presets).collect::<Vec<_>>()
    };
    let (expressions, action_units) = (
        [group(PresetGroup::Expression), group(PresetGroup::Speech).split_off(1)].concat(),
        group(PresetGroup::ActionUnit),
    );
    sheet(context, &expressions, 7, 2, &folder.join("presets.png"))?;
    sheet(context, &action_units, 8, 2, &folder.join("action-units.png"))?;
    let layout = &context.face.layout;
    let mut cells: Vec<(String, MuscleVector)> =
        (0..layout.len()).map(|i| (layout.muscles[i].name.clone(), MuscleVector::single(layout, i, 1.0))).collect();
    cells.push(("jaw".into(), MuscleVector { jaw: 1.0, ..MuscleVector::neutral(layout) }));
    sheet(context, &cells, 8, 1, &folder.join("muscles.png"))
}

fn sheet(
    context: &mut Session,
    cells: &[(String, MuscleVector)],
    columns: u32,
    text_scale: u32,
    path: &Path,
) -> Result<()> {
    let vectors: Vec<MuscleVector> = cells.iter().map(|(_, v)| v.clone()).collect();
    let images = render_vectors(context, &vectors)?;
    let rows = (cells.len() as u32).div_ceil(columns);
    let [cx, cy, cw, ch] = CELL;
    let (width, height) = (columns * cw, rows * (ch + LABEL_PX));
    let mut canvas = Canvas::new(width, height, render::DEFAULT_BACKGROUND);
    for (k, ((name, _), image)) in cells.iter().zip(&images).enumerate() {
        let (x0, y0) = ((k as u32 % columns) * cw, (k as u32 / columns) * (ch + LABEL_PX));
        for y in 0..ch {
            for x in 0..cw {
                let p = image.pixel(cx + x, cy + y);
                canvas.set(x0 + x, y0 + y, [p[0], p[1], p[2]]);
            }
        }
        let text_width = name.len() as u32 * 6 * text_scale;
        let tx = x0 + cw.saturating_sub(text_width) / 2;
        canvas.text(tx, y0 + ch + (LABEL_PX - 7 * text_scale) / 2, name, text_scale, [235, 235, 235]);
    }
    write_png(path, width, height, &canvas.rgba)?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

fn placement_chart(context: &mut Session, folder: &Path) -> Result<()> {
    std::fs::create_dir_all(folder).with_context(|| format!("cannot create {}", folder.display()))?;
    let points = muscle_face::default_feature_points(&context.face)?;
    let tissue = &context.face.tissue;
    let colour = |region: Region| match region {
        Region::LeftForehead => [60, 140, 255],
        Region::RightForehead => [60, 220, 120],
        Region::Mouth => [240, 70, 60],
    };
    let references = points.reference.labelled();
    let mut markers: Vec<Marker> =
        points.points.iter().map(|p| Marker { vertex: p.vertex, colour: colour(p.region), radius_px: 3.5 }).collect();
    markers.extend(references.iter().map(|&(_, v)| Marker { vertex: v, colour: [250, 220, 40], radius_px: 2.5 }));
    let rest = &tissue.surface.positions_cm;
    let mut scene = Scene::new(rest, &tissue.surface.triangles);
    scene.markers = &markers;
    scene.wireframe = Some(render::Wireframe { colour: [150, 120, 105], width_px: 0.6 });
    // Twice the default camera's resolution, so the labels have room.
    let base = context.camera;
    let mut intrinsics = base.intrinsics;
    intrinsics.width_px *= 2;
    intrinsics.height_px *= 2;
    intrinsics.focal_px = intrinsics.focal_px.map(|f| 2.0 * f);
    intrinsics.principal_px = intrinsics.principal_px.map(|c| 2.0 * c);
    let camera = Camera::new(intrinsics, base.pose)?;
    let image = context.renderer.render(&camera, &scene)?;
    let mut canvas = Canvas { width: image.width, height: image.height, rgba: image.rgba.clone() };
    let mut legend = String::from(
        "# Feature point placement chart (docs/placement-chart.png): one marker per point.\n\
         # Colours: blue left forehead, green right forehead, red mouth; yellow: normalisation\n\
         # reference points (paper §3-5). Left = the subject's left (image right).\n\
         # name  vertex  region  chosen_for\n",
    );
    for p in &points.points {
        let Some([x, y]) = camera.project(rest[p.vertex as usize]) else { continue };
        let label = p.name.trim_start_matches(['L', 'R', 'F', 'M']);
        canvas.text_outlined(x as u32 + 5, (y as u32).saturating_sub(3), label, 1, [255, 255, 255]);
        legend.push_str(&format!("{:<5} {:>4}  {:<15} {}\n", p.name, p.vertex, p.region.name(), p.chosen_for));
    }
    legend.push_str("# reference points: forehead A, B (inner eye corners), E (hairline); mouth A, B (lip corners), E (nose tip), C, D (face edge at mouth height)\n");
    for (i, &(name, v)) in references.iter().enumerate() {
        let Some([x, y]) = camera.project(rest[v as usize]) else { continue };
        canvas.text_outlined((x as u32).saturating_sub(12), y as u32 + 4, name, 1, [250, 220, 40]);
        let area = if i < 3 { "forehead" } else { "mouth" };
        legend.push_str(&format!("{area}_{}  {v}\n", name.to_lowercase()));
    }
    canvas.text(8, 8, "LF1-8 BLUE  RF1-8 GREEN  M1-26 RED  REFERENCE YELLOW", 2, [235, 235, 235]);
    write_png(&folder.join("placement-chart.png"), canvas.width, canvas.height, &canvas.rgba)?;
    write_file(&folder.join("placement-chart.txt"), legend.as_bytes())?;
    eprintln!("wrote {}", folder.join("placement-chart.png").display());
    Ok(())
}

fn write_png(path: &Path, width: u32, height: u32, rgba: &[u8]) -> Result<()> {
    let bytes = png_bytes(rgba, width, height, image::ExtendedColorType::Rgba8, PngEffort::Small)?;
    write_file(path, &bytes)
}

/// An RGBA canvas with 5×7 bitmap text.
struct Canvas {
    width: u32,
    height: u32,
    rgba: Vec<u8>,
}

impl Canvas {
    fn new(width: u32, height: u32, background: [u8; 3]) -> Self {
        let mut rgba = Vec::with_capacity((width * height * 4) as usize);
        for _ in 0..width * height {
            rgba.extend([background[0], background[1], background[2], 255]);
        }
        Self { width, height, rgba }
    }

    fn set(&mut self, x: u32, y: u32, colour: [u8; 3]) {
        if x < self.width && y < self.height {
            let i = ((y * self.width + x) * 4) as usize;
            self.rgba[i..i + 3].copy_from_slice(&colour);
        }
    }

    fn text(&mut self, x: u32, y: u32, text: &str, scale: u32, colour: [u8; 3]) {
        for (k, c) in text.chars().enumerate() {
            let rows = glyph(c);
            for (row, bits) in rows.iter().enumerate() {
                for col in 0..5u32 {
                    if bits & (0b10000 >> col) != 0 {
                        for dy in 0..scale {
                            for dx in 0..scale {
                                self.set(x + (k as u32 * 6 + col) * scale + dx, y + row as u32 * scale + dy, colour);
                            }
                        }
                    }
                }
            }
        }
    }

    fn text_outlined(&mut self, x: u32, y: u32, text: &str, scale: u32, colour: [u8; 3]) {
        for (dx, dy) in [(0, 0), (2, 0), (0, 2), (2, 2), (1, 0), (0, 1), (2, 1), (1, 2)] {
            self.text((x + dx).saturating_sub(1), (y + dy).saturating_sub(1), text, scale, [0, 0, 0]);
        }
        self.text(x, y, text, scale, colour);
    }
}

/// Rows of a 5×7 glyph, the high bit of the low five on the left; lower case is drawn as
/// upper case, unknown characters as blanks.
fn glyph(c: char) -> [u8; 7] {
    match c.to_ascii_uppercase() {
        'A' => [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'B' => [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E],
        'C' => [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E],
        'D' => [0x1E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1E],
        'E' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'F' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10],
        'G' => [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F],
        'H' => [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'I' => [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'J' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
        'M' => [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11],
        'N' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'O' => [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'P' => [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
        'Q' => [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D],
        'R' => [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
        'S' => [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E],
        'T' => [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A],
        'X' => [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04],
        'Z' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F],
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        '_' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1F],
        '.' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C],
        '=' => [0x00, 0x00, 0x1F, 0x00, 0x1F, 0x00, 0x00],
        '-' => [0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00],
        _ => [0; 7],
    }
}
