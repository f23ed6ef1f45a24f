//! The photograph or frame the face is compared with: the image at the chosen opacity, the
//! face drawn where it lands in it, the measured points with a line to where the face puts
//! each (its error), and the pins to drag when the face is fitted by hand.

use crate::state::reference::{Fit, Reference, summarise};
use crate::state::timeline::MarkerMatching;
use crate::state::{Command, ViewOptions};
use crate::view::{FaceGeometry, Paint, image_face_mesh};
use egui::{Color32, Pos2, Rect, Shape, Stroke};
use glam::{Vec2, Vec3};

/// Measured points.
pub const MEASURED_COLOUR: Color32 = Color32::from_rgb(40, 220, 90);
/// Where the face puts them.
pub const FACE_POINT_COLOUR: Color32 = Color32::from_rgb(240, 70, 60);
/// The line between the two.
pub const ERROR_COLOUR: Color32 = Color32::from_rgb(250, 210, 60);
/// The face drawn over a photograph: a cool tint, so that it stands apart from the skin
/// beneath.
pub const OVERLAY_COLOUR: [u8; 3] = [150, 190, 240];
/// Pins.
pub const PIN_COLOUR: Color32 = Color32::from_rgb(90, 170, 255);
/// A marker whose match to its feature point is to be checked.
pub const AMBIGUOUS_COLOUR: Color32 = Color32::from_rgb(255, 150, 40);
/// A marker picked for a swap.
pub const PICKED_COLOUR: Color32 = Color32::from_rgb(90, 170, 255);

/// What the reference pane draws.
#[derive(Clone, Copy)]
pub struct ReferenceFrame<'a> {
    /// The photograph or frame.
    pub reference: &'a Reference,
    /// Its image on the GPU, when it has one and it is loaded.
    pub texture: Option<&'a egui::TextureHandle>,
    /// The skin on screen (cm).
    pub skin_cm: &'a [[f32; 3]],
    /// The view's options (opacities, overlays).
    pub options: &'a ViewOptions,
    /// The marker matching to label the neutral frame's markers with, when it is shown.
    pub matching: Option<&'a MarkerMatching>,
}

impl std::fmt::Debug for ReferenceFrame<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReferenceFrame").field("reference", &self.reference.label).finish_non_exhaustive()
    }
}

/// Image pixels to screen points and back, for a reference's extent fitted into a rect.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageToScreen {
    /// Screen points per image pixel.
    pub scale: f32,
    /// The extent's centre (px).
    pub centre_px: Vec2,
    /// The rect's centre.
    pub centre: Pos2,
}

impl ImageToScreen {
    /// The extent `[low, high]` (px) fitted into `rect`, its aspect kept.
    pub fn fit(extent_px: [Vec2; 2], rect: Rect) -> Self {
        let size = (extent_px[1] - extent_px[0]).max(Vec2::splat(1.0));
        let scale = (rect.width() / size.x).min(rect.height() / size.y);
        Self { scale, centre_px: 0.5 * (extent_px[0] + extent_px[1]), centre: rect.center() }
    }

    /// Where `p` (px) is on screen.
    pub fn to_screen(&self, p: Vec2) -> Pos2 {
        let d = (p - self.centre_px) * self.scale;
        self.centre + egui::vec2(d.x, d.y)
    }

    /// Where the screen point `p` is in the image (px).
    pub fn to_image(&self, p: Pos2) -> Vec2 {
        let d = p - self.centre;
        self.centre_px + Vec2::new(d.x, d.y) / self.scale
    }
}

/// The direction the face is seen along in `fit` (from the eye into the scene).
fn view_direction(fit: &Fit) -> Vec3 {
    match fit {
        Fit::Estimated(projection) | Fit::Pins { projection: Some(projection), .. } => {
            let [x, y] = projection.camera.rows_px_per_cm;
            x.cross(y)
        }
        _ => Vec3::NEG_Z,
    }
}

/// Every matched marker ringed, the matches to check in orange and the picked ones in blue,
/// those labelled with their vertex, and any other under the pointer; the markers no vertex
/// took as grey rings.
fn draw_matching(painter: &egui::Painter, map: &ImageToScreen, matching: &MarkerMatching, pointer: Option<Pos2>) {
    let result = &matching.result;
    for &(vertex, at) in &result.markers_px {
        let at = map.to_screen(Vec2::from(at));
        let (colour, labelled) = if matching.picked.contains(&Some(vertex)) {
            (PICKED_COLOUR, true)
        } else if result.ambiguous.contains(&vertex) {
            (AMBIGUOUS_COLOUR, true)
        } else {
            (Color32::WHITE, pointer.is_some_and(|p| p.distance(at) < 8.0))
        };
        painter.circle_stroke(at, 5.0, Stroke::new(1.5, colour));
        if labelled {
            let font = egui::FontId::proportional(12.0);
            painter.text(at + egui::vec2(6.0, -6.0), egui::Align2::LEFT_BOTTOM, vertex.to_string(), font, colour);
        }
    }
    for &at in &result.unmatched_px {
        painter.circle_stroke(map.to_screen(Vec2::from(at)), 6.0, Stroke::new(1.5, Color32::GRAY));
    }
}

/// Draws `frame` into the space left, and sends pin moves.
pub fn reference_ui(
    ui: &mut egui::Ui,
    geometry: &FaceGeometry,
    frame: &ReferenceFrame<'_>,
    commands: &mut Vec<Command>,
) {
    let (rect, response) = ui.allocate_exact_size(ui.available_size(), egui::Sense::hover());
    let reference = frame.reference;
    let map = ImageToScreen::fit(reference.extent_px, rect);
    let painter = ui.painter_at(rect);
    let options = frame.options;
    let opacity = |share: f32| (share.clamp(0.0, 1.0) * 255.0).round() as u8;
    if let Some(texture) = frame.texture {
        // The texture is the image at its size in pixels.
        let size = texture.size_vec2();
        let image_rect = Rect::from_min_max(map.to_screen(Vec2::ZERO), map.to_screen(Vec2::new(size.x, size.y)));
        let uv = Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0));
        painter.image(texture.id(), image_rect, uv, Color32::from_white_alpha(opacity(options.photo_opacity)));
    } else {
        let extent = Rect::from_min_max(map.to_screen(reference.extent_px[0]), map.to_screen(reference.extent_px[1]));
        painter.rect_filled(extent, 0.0, Color32::from_gray(22));
    }
    let face_px = reference.face_px(frame.skin_cm);
    if reference.is_fitted() && options.face_opacity > 0.0 {
        let paint = Paint { rgb: OVERLAY_COLOUR, alpha: opacity(options.face_opacity), wireframe: options.wireframe };
        let mesh = image_face_mesh(
            geometry,
            frame.skin_cm,
            &face_px,
            |p| map.to_screen(p),
            view_direction(&reference.fit),
            paint,
        );
        painter.add(Shape::mesh(mesh));
    }
    let errors = reference.point_errors(frame.skin_cm);
    if options.point_errors {
        for (&vertex, &measured) in &reference.measured_px {
            let at = map.to_screen(measured);
            if let Some(error) = errors.iter().find(|e| e.vertex == vertex) {
                let face = map.to_screen(error.face_px);
                painter.line_segment([at, face], Stroke::new(1.5, ERROR_COLOUR));
                painter.circle_filled(face, 2.5, FACE_POINT_COLOUR);
            }
            painter.circle_filled(at, 2.5, MEASURED_COLOUR);
        }
    }
    if let Some(matching) = frame.matching {
        draw_matching(&painter, &map, matching, response.hover_pos());
    }
    if let Fit::Pins { pins, .. } = &reference.fit {
        for (i, pin) in pins.iter().enumerate() {
            let at = map.to_screen(pin.at_px);
            let id = ui.scope_id().with(("pin", i));
            let response = ui.interact(Rect::from_center_size(at, egui::vec2(16.0, 16.0)), id, egui::Sense::drag());
            if response.dragged()
                && let Some(pointer) = response.interact_pointer_pos()
            {
                commands.push(Command::MovePin { pin: i, to_px: map.to_image(pointer) });
            }
            let response = response.on_hover_text(pin.name).on_hover_cursor(egui::CursorIcon::Grab);
            let radius = if response.hovered() || response.dragged() { 7.0 } else { 5.0 };
            painter.circle(at, radius, PIN_COLOUR.gamma_multiply(0.6), Stroke::new(1.5, Color32::WHITE));
            if options.point_errors {
                painter.text(
                    at + egui::vec2(8.0, -8.0),
                    egui::Align2::LEFT_BOTTOM,
                    pin.name,
                    egui::FontId::proportional(11.0),
                    Color32::WHITE,
                );
            }
        }
    }
    let caption = match summarise(&errors) {
        Some(s) => format!("{}: error {:.2} px mean, {:.2} largest", reference.label, s.mean_px, s.max_px),
        None if matches!(reference.fit, Fit::Pins { .. }) => {
            format!("{}: drag the pins onto the photograph", reference.label)
        }
        None if !reference.is_fitted() => format!("{}: not fitted (estimate, or place pins)", reference.label),
        None => reference.label.clone(),
    };
    painter.text(
        rect.min + egui::vec2(8.0, 6.0),
        egui::Align2::LEFT_TOP,
        caption,
        egui::FontId::proportional(13.0),
        Color32::WHITE,
    );
}
