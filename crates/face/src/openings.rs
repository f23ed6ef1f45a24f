//! Cuts the eye and mouth openings into a surface mesh.
//!
//! The canonical MediaPipe mesh covers the eyes and the mouth with triangles (its Euler
//! characteristic is 1: a disc without holes). A lip that must part from the other, and an
//! eyelid that must close over an opening, need the opening to be a hole, so the layout file
//! lists each opening's contour (`[openings]`) and the triangles inside a contour are removed.
//! A triangle is inside when its three corners lie on the contour and its centroid lies inside
//! the contour's polygon in the front view. Vertex numbering is kept; a mesh that already has
//! the holes is returned unchanged.

use crate::spec::{LayoutError, LayoutProblem};
use std::collections::BTreeMap;
use tissue::SurfaceMesh;

/// Removes the triangles inside every opening of `openings`, the layout's `[openings]` table
/// ([`crate::LayoutSpec::openings`]: each opening's name and contour). `source_name` (usually
/// the layout file's name) is quoted in every error with the opening at fault.
pub fn cut_openings(
    source_name: &str,
    openings: &BTreeMap<String, Vec<u32>>,
    mut mesh: SurfaceMesh,
) -> Result<SurfaceMesh, LayoutError> {
    let error = |entry: &str, problem: LayoutProblem| LayoutError::new(source_name, entry, problem);
    let n = mesh.vertex_count();
    for (name, contour) in openings {
        if contour.len() < 3 {
            return Err(error(name, LayoutProblem::Invalid("an opening's contour needs at least 3 vertices".into())));
        }
        if let Some(&vertex) = contour.iter().find(|&&v| v as usize >= n) {
            return Err(error(name, LayoutProblem::UnknownVertex { field: "openings", vertex, vertex_count: n }));
        }
        let polygon: Vec<[f32; 2]> = contour
            .iter()
            .map(|&v| {
                let p = mesh.positions_cm[v as usize];
                [p[0], p[1]]
            })
            .collect();
        let positions = &mesh.positions_cm;
        mesh.triangles.retain(|t| {
            if !t.iter().all(|v| contour.contains(v)) {
                return true;
            }
            let centroid = t.iter().fold([0.0f32; 2], |c, &v| {
                [c[0] + positions[v as usize][0] / 3.0, c[1] + positions[v as usize][1] / 3.0]
            });
            !inside(&polygon, centroid)
        });
    }
    Ok(mesh)
}

/// Even-odd point-in-polygon test.
fn inside(polygon: &[[f32; 2]], p: [f32; 2]) -> bool {
    let mut result = false;
    for i in 0..polygon.len() {
        let a = polygon[i];
        let b = polygon[(i + 1) % polygon.len()];
        if (a[1] > p[1]) != (b[1] > p[1]) && p[0] < a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]) {
            result = !result;
        }
    }
    result
}
