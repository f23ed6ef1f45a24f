//! The central panel: a toolbar (front and side views, the layer, the overlays) over the 3D
//! view of the settled face. Dragging orbits, scrolling zooms, a drag with Shift or the
//! right or middle button pans; a double click returns to the front view.

use crate::state::reference::ReferenceLayout;
use crate::state::{TissueLayer, ViewOptions, orbit::Orbit};
use crate::view::{FaceGeometry, ViewFrame, face_shapes, projector};

/// Orbit per point dragged (rad).
pub const ORBIT_RAD_PER_PX: f32 = 0.008;
/// Zoom per point scrolled: the distance shrinks by this share per point up.
pub const ZOOM_PER_PX: f32 = 0.002;

/// The view's toolbar: front and side, the layer and the overlays; with a photograph or
/// frame to compare with (`has_reference`), where it is shown and the opacities.
pub fn view_toolbar_ui(ui: &mut egui::Ui, view: &mut ViewOptions, orbit: &mut Orbit, has_reference: bool) {
    ui.horizontal(|ui| {
        if ui.button("Front").on_hover_text("Look at the face from the front").clicked() {
            *orbit = Orbit::front();
        }
        if ui.button("Side").on_hover_text("Look at the face from its left").clicked() {
            *orbit = Orbit::side();
        }
        ui.separator();
        egui::ComboBox::from_label("Layer").selected_text(view.layer.label()).show_ui(ui, |ui| {
            for layer in TissueLayer::ALL {
                ui.selectable_value(&mut view.layer, layer, layer.label());
            }
        });
        ui.checkbox(&mut view.wireframe, "Wireframe");
        ui.checkbox(&mut view.feature_points, "Feature points");
        ui.checkbox(&mut view.muscle_lines, "Muscle lines");
        ui.checkbox(&mut view.jaw_pivot, "Jaw pivot");
    });
    ui.horizontal(|ui| {
        ui.add_enabled_ui(has_reference, |ui| {
            egui::ComboBox::from_label("shown").selected_text(view.reference_layout.label()).show_ui(ui, |ui| {
                for layout in ReferenceLayout::ALL {
                    ui.selectable_value(&mut view.reference_layout, layout, layout.label());
                }
            });
        })
        .response
        .on_disabled_hover_text("Open a photograph or a sequence to compare the face with");
        if has_reference && view.reference_layout != ReferenceLayout::Face {
            ui.separator();
            ui.add(egui::Slider::new(&mut view.photo_opacity, 0.0..=1.0).text("photo opacity"));
            ui.add(egui::Slider::new(&mut view.face_opacity, 0.0..=1.0).text("face opacity"));
            ui.checkbox(&mut view.point_errors, "Point errors");
        }
    });
}

/// The 3D view, filling the space left: handles orbit, zoom and pan on `orbit`, then paints
/// `frame`.
pub fn view_ui(ui: &mut egui::Ui, geometry: &FaceGeometry, frame: &ViewFrame<'_>, orbit: &mut Orbit) {
    let (rect, response) = ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
    let panning = response.dragged_by(egui::PointerButton::Secondary)
        || response.dragged_by(egui::PointerButton::Middle)
        || (response.dragged_by(egui::PointerButton::Primary) && ui.input(|i| i.modifiers.shift));
    let delta = response.drag_delta();
    if panning {
        orbit.pan(delta.x, delta.y, rect.width(), rect.height());
    } else if response.dragged_by(egui::PointerButton::Primary) {
        orbit.rotate(-delta.x * ORBIT_RAD_PER_PX, delta.y * ORBIT_RAD_PER_PX);
    }
    if response.double_clicked() {
        *orbit = Orbit::front();
    }
    if response.hovered() {
        let (scroll, zoom) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
        if scroll != 0.0 {
            orbit.zoom((-scroll * ZOOM_PER_PX).exp());
        }
        if zoom != 1.0 {
            orbit.zoom(1.0 / zoom);
        }
    }
    // The background is the window's clear colour (see `EditorApp`'s `clear_color`).
    ui.painter_at(rect).extend(face_shapes(geometry, frame, &projector(orbit, rect)));
}
