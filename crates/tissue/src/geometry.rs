//! Geometry both the tissue's builder and the CPU twin compute with: the signed volume of a
//! prism element and its gradient, one prism or one per SIMD lane.

use glam::{Mat4, Vec3, Vec4};

/// Lanes of a [`Lanes3`]: the twin computes this many springs or prisms side by side.
pub const LANES: usize = 4;

/// A 3-vector per lane: x, y and z each across the lanes of a group.
#[derive(Clone, Copy, Debug)]
pub struct Lanes3 {
    /// The lanes' x.
    pub x: Vec4,
    /// The lanes' y.
    pub y: Vec4,
    /// The lanes' z.
    pub z: Vec4,
}

impl Lanes3 {
    const ZERO: Self = Self { x: Vec4::ZERO, y: Vec4::ZERO, z: Vec4::ZERO };

    /// Lane l from column l's x, y and z.
    #[inline]
    pub fn from_columns(columns: [Vec4; LANES]) -> Self {
        let rows = Mat4::from_cols(columns[0], columns[1], columns[2], columns[3]).transpose();
        Self { x: rows.x_axis, y: rows.y_axis, z: rows.z_axis }
    }

    /// Every lane holds `v`.
    #[inline]
    fn splat(v: Vec3) -> Self {
        Self { x: Vec4::splat(v.x), y: Vec4::splat(v.y), z: Vec4::splat(v.z) }
    }

    /// The vector of each lane, with lane l of `w` as its w.
    #[inline]
    pub fn columns(self, w: Vec4) -> [Vec4; LANES] {
        let columns = Mat4::from_cols(self.x, self.y, self.z, w).transpose();
        [columns.x_axis, columns.y_axis, columns.z_axis, columns.w_axis]
    }

    /// Each lane times lane l of `s`.
    #[inline]
    pub fn scale(self, s: Vec4) -> Self {
        Self { x: s * self.x, y: s * self.y, z: s * self.z }
    }

    #[inline]
    fn divide(self, s: Vec4) -> Self {
        Self { x: self.x / s, y: self.y / s, z: self.z / s }
    }

    /// Each lane's dot product.
    #[inline]
    pub fn dot(self, o: Self) -> Vec4 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    #[inline]
    fn cross(self, o: Self) -> Self {
        Self { x: self.y * o.z - self.z * o.y, y: self.z * o.x - self.x * o.z, z: self.x * o.y - self.y * o.x }
    }
}

impl std::ops::Add for Lanes3 {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Self { x: self.x + o.x, y: self.y + o.y, z: self.z + o.z }
    }
}

impl std::ops::Sub for Lanes3 {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Self { x: self.x - o.x, y: self.y - o.y, z: self.z - o.z }
    }
}

/// Signed volume of a prism and its gradient with respect to each corner. The side faces are
/// the bilinear patches between outer triangle a (corners 0..2) and inner triangle b (3..5),
/// so the volume does not depend on how the corners are numbered (a split into tetrahedra
/// would, and mirror-image prisms would then differ). With P_i = 2a_i + b_i,
/// Q_i = a_i + 2b_i, S = sum over i of P_i x a_(i+1) + Q_i x b_(i+1) and D = sum of (b_i - a_i):
///   V = D . S / 36,  dV/da_k = ((P_(k+1) - P_(k-1)) x D - S) / 36,
///   dV/db_k = ((Q_(k+1) - Q_(k-1)) x D + S) / 36.
/// Corners are taken relative to corner 0 to keep f32 precision.
pub fn prism_volume(corners: [Vec3; 6]) -> (f32, [Vec3; 6]) {
    let (volume, gradient) = prism_volumes(corners.map(Lanes3::splat));
    (volume.x, gradient.map(|g| g.columns(Vec4::ZERO)[0].truncate()))
}

/// [`prism_volume`] of one prism per lane.
#[inline(always)]
pub fn prism_volumes(c: [Lanes3; 6]) -> (Vec4, [Lanes3; 6]) {
    let two = Vec4::splat(2.0);
    let a = [Lanes3::ZERO, c[1] - c[0], c[2] - c[0]];
    let b = [c[3] - c[0], c[4] - c[0], c[5] - c[0]];
    let p = [0, 1, 2].map(|i| a[i].scale(two) + b[i]);
    let q = [0, 1, 2].map(|i| a[i] + b[i].scale(two));
    let mut s = Lanes3::ZERO;
    for i in 0..3 {
        s = s + (p[i].cross(a[(i + 1) % 3]) + q[i].cross(b[(i + 1) % 3]));
    }
    let d = (b[0] + b[1] + b[2]) - (a[0] + a[1] + a[2]);
    let thirty_six = Vec4::splat(36.0);
    let mut gradient = [Lanes3::ZERO; 6];
    for k in 0..3 {
        let (next, previous) = ((k + 1) % 3, (k + 2) % 3);
        gradient[k] = ((p[next] - p[previous]).cross(d) - s).divide(thirty_six);
        gradient[k + 3] = ((q[next] - q[previous]).cross(d) + s).divide(thirty_six);
    }
    (d.dot(s) / thirty_six, gradient)
}

#[cfg(test)]
mod tests {
    use super::prism_volume;
    use glam::Vec3;

    fn sheared_prism() -> [Vec3; 6] {
        [
            Vec3::new(0.1, 0.0, 0.3),
            Vec3::new(1.2, 0.1, 0.2),
            Vec3::new(0.2, 0.9, 0.5),
            Vec3::new(0.3, -0.1, -0.4),
            Vec3::new(1.0, 0.3, -0.6),
            Vec3::new(0.1, 1.1, -0.2),
        ]
    }

    #[test]
    fn a_right_prism_has_area_times_height() {
        let h = 0.7;
        let top = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let corners = [top[0], top[1], top[2], top[0] - h * Vec3::Z, top[1] - h * Vec3::Z, top[2] - h * Vec3::Z];
        assert!((prism_volume(corners).0 + 0.5 * h).abs() < 1e-6, "inner triangle below a +z winding: V = -A h");
    }

    #[test]
    fn the_volume_does_not_depend_on_which_corner_comes_first_and_flips_sign_with_the_winding() {
        let c = sheared_prism();
        let v = prism_volume(c).0;
        let rotated = [c[1], c[2], c[0], c[4], c[5], c[3]];
        let mirrored_winding = [c[0], c[2], c[1], c[3], c[5], c[4]];
        assert!((prism_volume(rotated).0 - v).abs() < 1e-6);
        assert!((prism_volume(mirrored_winding).0 + v).abs() < 1e-6);
    }

    #[test]
    fn the_gradient_matches_finite_differences() {
        let c = sheared_prism();
        let (_, gradient) = prism_volume(c);
        let h = 1e-3;
        for k in 0..6 {
            for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
                let (mut plus, mut minus) = (c, c);
                plus[k] += h * axis;
                minus[k] -= h * axis;
                let numeric = (prism_volume(plus).0 - prism_volume(minus).0) / (2.0 * h);
                assert!((numeric - gradient[k].dot(axis)).abs() < 1e-3, "corner {k}: {numeric} vs {}", gradient[k]);
            }
        }
    }
}
