//! A pinhole camera looking from `eye` at `target`, with a vertical field of view.

use glam::DVec3;
use volume_core::WorldRay;

/// A pinhole look-at camera (world space).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    eye: DVec3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    tan_half: f64,
    aspect: f64,
}

impl Camera {
    /// A camera at `eye` looking at `target`, `up` roughly up, `fov_deg` the vertical field of
    /// view, for an image of `width × height` pixels. `None` when the frame is degenerate.
    pub fn look_at(
        eye: DVec3,
        target: DVec3,
        up: DVec3,
        fov_deg: f64,
        width: u32,
        height: u32,
    ) -> Option<Camera> {
        let forward = (target - eye).try_normalize()?;
        let right = forward.cross(up).try_normalize()?;
        let up = right.cross(forward);
        if !(fov_deg > 0.0 && fov_deg < 180.0) || width == 0 || height == 0 {
            return None;
        }
        Some(Camera {
            eye,
            forward,
            right,
            up,
            tan_half: (0.5 * fov_deg).to_radians().tan(),
            aspect: f64::from(width) / f64::from(height),
        })
    }

    /// OpenEXR's `worldToCamera`: row-major, for row vectors (`[p, 1] · M`), into the
    /// standard attribute's camera space (left-handed: origin at the eye, x right, y up, z
    /// the viewing direction).
    pub fn world_to_camera(&self) -> [f64; 16] {
        let (r, u, f, e) = (self.right, self.up, self.forward, self.eye);
        [
            r.x,
            u.x,
            f.x,
            0.0, //
            r.y,
            u.y,
            f.y,
            0.0, //
            r.z,
            u.z,
            f.z,
            0.0, //
            -e.dot(r),
            -e.dot(u),
            -e.dot(f),
            1.0,
        ]
    }

    /// OpenEXR's `worldToNDC`: `[p, 1] · M`, divided by its fourth component, has x and y
    /// in the display window's NDC ((0, 0) its top-left corner, (1, 1) its bottom right;
    /// z is the camera-space depth over itself, 1, and is discarded).
    pub fn world_to_ndc(&self) -> [f64; 16] {
        let (a, b) = (0.5 / (self.tan_half * self.aspect), 0.5 / self.tan_half);
        // Camera space to NDC: X = a x + z/2, Y = −b y + z/2, Z = W = z.
        let p = [
            a, 0.0, 0.0, 0.0, //
            0.0, -b, 0.0, 0.0, //
            0.5, 0.5, 1.0, 1.0, //
            0.0, 0.0, 0.0, 0.0,
        ];
        let c = self.world_to_camera();
        std::array::from_fn(|k| {
            let (i, j) = (k / 4, k % 4);
            (0..4).map(|m| c[i * 4 + m] * p[m * 4 + j]).sum()
        })
    }

    /// The ray through film point `(x, y)` in [0, 1]² (y down), unit direction.
    pub fn ray(&self, x: f64, y: f64) -> WorldRay {
        let sx = (2.0 * x - 1.0) * self.tan_half * self.aspect;
        let sy = (1.0 - 2.0 * y) * self.tan_half;
        WorldRay {
            origin: self.eye,
            dir: (self.forward + sx * self.right + sy * self.up).normalize(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn apply(m: &[f64; 16], p: DVec3) -> [f64; 4] {
        let v = [p.x, p.y, p.z, 1.0];
        std::array::from_fn(|j| (0..4).map(|i| v[i] * m[i * 4 + j]).sum())
    }

    #[test]
    fn the_exr_matrices_put_every_ray_back_on_its_film_point() {
        let eye = DVec3::new(1.5, -5.0, 2.5);
        let c = Camera::look_at(eye, DVec3::new(1.5, 1.5, 2.2), DVec3::Z, 40.0, 320, 200)
            .expect("camera");
        let (to_cam, to_ndc) = (c.world_to_camera(), c.world_to_ndc());
        // The eye is the camera-space origin.
        let o = apply(&to_cam, eye);
        assert!(o[..3].iter().all(|v| v.abs() < 1e-12), "{o:?}");
        for (x, y) in [(0.5, 0.5), (0.0, 0.0), (1.0, 1.0), (0.25, 0.9), (0.8, 0.1)] {
            let r = c.ray(x, y);
            let p = r.origin + 7.0 * r.dir;
            // In front of the camera (z > 0), at its distance along the view direction.
            let q = apply(&to_cam, p);
            assert!((q[2] - 7.0 * r.dir.dot(c.forward)).abs() < 1e-9, "{q:?}");
            // Right of centre is +x, above centre +y.
            assert_eq!(q[0] > 1e-9, x > 0.5, "{x}: {q:?}");
            assert_eq!(q[1] > 1e-9, y < 0.5, "{y}: {q:?}");
            let n = apply(&to_ndc, p);
            let (nx, ny) = (n[0] / n[3], n[1] / n[3]);
            assert!(
                (nx - x).abs() < 1e-9 && (ny - y).abs() < 1e-9,
                "({x}, {y}) → ({nx}, {ny})"
            );
        }
    }
}
