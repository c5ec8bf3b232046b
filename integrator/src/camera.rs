//! A look-at camera from `eye` towards `target` with a vertical field of view: a pinhole, or
//! a thin lens of some radius focused on a plane (depth of field), its aperture a disk or a
//! polygon of straight blades (the bokeh's shape), with its film shifted in its plane or not
//! (a lens shift, as Blender's `shift_x` and `shift_y`).

use glam::DVec3;
use volume_core::WorldRay;

/// A look-at camera (world space): a pinhole unless [`Camera::with_lens`] gives it a lens.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    eye: DVec3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    tan_half: f64,
    aspect: f64,
    /// The thin lens's radius (world units; 0: a pinhole) and the distance along the view
    /// direction of the plane it focuses on.
    lens_radius: f64,
    focus_distance: f64,
    /// The aperture: a disk (0 blades), or a regular polygon of this many blades inscribed
    /// in the lens's circle, its first vertex this many radians counter-clockwise from the
    /// camera's right (as seen looking along the view).
    blades: u32,
    blade_rotation: f64,
    /// The film's shift in its plane, right and up, in units of the image's longer side
    /// (Blender's `shift_x`, `shift_y` with the sensor fitted automatically).
    shift: (f64, f64),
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
            lens_radius: 0.0,
            focus_distance: (target - eye).length(),
            blades: 0,
            blade_rotation: 0.0,
            shift: (0.0, 0.0),
        })
    }

    /// The camera with its film shifted by `(x, y)` in its plane, right and up, in units of
    /// the image's longer side: an off-axis view that keeps the camera's orientation (what
    /// Blender's lens shift does, with its sensor fitted automatically). `None` unless both
    /// are finite.
    pub fn with_shift(self, x: f64, y: f64) -> Option<Camera> {
        (x.is_finite() && y.is_finite()).then_some(Camera {
            shift: (x, y),
            ..self
        })
    }

    /// The shift in view-plane units at unit distance along the view: the longer side spans
    /// `2 tan(fov/2) · max(aspect, 1)`.
    fn shift_on_plane(&self) -> (f64, f64) {
        let side = 2.0 * self.tan_half * self.aspect.max(1.0);
        (self.shift.0 * side, self.shift.1 * side)
    }

    /// The camera as a thin lens of `radius` (world units) centred on the eye, in the plane
    /// normal to the view, focused on the plane `focus_distance` along the view, by default
    /// the one through the target (pbrt's thin-lens model, Pharr, Jakob & Humphreys,
    /// *Physically Based Rendering*, 4th ed., §5.2.3). A radius of 0 keeps the pinhole;
    /// `None` when either is negative, not finite, or the focus distance is 0.
    pub fn with_lens(self, radius: f64, focus_distance: Option<f64>) -> Option<Camera> {
        let focus_distance = focus_distance.unwrap_or(self.focus_distance);
        let ok = radius.is_finite() && radius >= 0.0 && focus_distance.is_finite();
        (ok && focus_distance > 0.0).then_some(Camera {
            lens_radius: radius,
            focus_distance,
            ..self
        })
    }

    /// The camera with an aperture of `blades` straight blades (3 or more; 0 keeps the
    /// disk): a regular polygon inscribed in the lens's circle, its first vertex
    /// `rotation_deg` degrees counter-clockwise from the image's right as seen looking along
    /// the view, which out-of-focus highlights take the shape of (as Blender's Cycles
    /// shapes its bokeh from `aperture_blades` and `aperture_rotation`). `None` for 1 or 2
    /// blades or a rotation that is not finite.
    pub fn with_aperture(self, blades: u32, rotation_deg: f64) -> Option<Camera> {
        (blades != 1 && blades != 2 && rotation_deg.is_finite()).then_some(Camera {
            blades,
            blade_rotation: rotation_deg.to_radians(),
            ..self
        })
    }

    /// The point of the aperture that lens sample `u` in [0, 1)² maps to, uniformly over
    /// its area, as a scale s and an offset (right, up) in units of the lens radius: the
    /// point is s times the offset. A disk by polar coordinates: s = √u₀, the offset (cos
    /// φ, sin φ) with φ = 2π u₁. A polygon of n blades as n equal triangles from its
    /// centre: u₁ picks triangle k = ⌊n u₁⌋, between vertices V_k and V_k+1, and within it
    /// the point √u₀ ((1 − t) V_k + t V_k+1), t = n u₁ − k, is uniform (the square root
    /// makes the density along the triangle's height grow as its width does). Both keep u₀
    /// radial and u₁ around, so stratified samples stay stratified over the aperture.
    fn lens_point(&self, u: (f64, f64)) -> (f64, (f64, f64)) {
        let r = u.0.sqrt();
        if self.blades == 0 {
            let phi = std::f64::consts::TAU * u.1;
            return (r, (phi.cos(), phi.sin()));
        }
        let n = f64::from(self.blades);
        let k = (u.1 * n).floor().min(n - 1.0);
        let t = u.1 * n - k;
        let vertex = |i: f64| {
            let a = self.blade_rotation + std::f64::consts::TAU * i / n;
            (a.cos(), a.sin())
        };
        let (a, b) = (vertex(k), vertex(k + 1.0));
        (r, ((1.0 - t) * a.0 + t * b.0, (1.0 - t) * a.1 + t * b.1))
    }

    /// The eye (the pinhole, or the lens's centre).
    pub fn eye(&self) -> DVec3 {
        self.eye
    }

    /// The unit view direction.
    pub fn forward(&self) -> DVec3 {
        self.forward
    }

    /// Whether rays start on a lens (and [`Camera::ray_through_lens`] needs a lens sample).
    pub fn has_lens(&self) -> bool {
        self.lens_radius > 0.0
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
        let (dx, dy) = self.shift_on_plane();
        // Camera space to NDC: X = a (x − dx z) + z/2, Y = −b (y − dy z) + z/2, Z = W = z.
        #[rustfmt::skip]
        let p = [
            a, 0.0, 0.0, 0.0,
            0.0, -b, 0.0, 0.0,
            0.5 - a * dx, 0.5 + b * dy, 1.0, 1.0,
            0.0, 0.0, 0.0, 0.0,
        ];
        let c = self.world_to_camera();
        std::array::from_fn(|k| {
            let (i, j) = (k / 4, k % 4);
            (0..4).map(|m| c[i * 4 + m] * p[m * 4 + j]).sum()
        })
    }

    /// The ray through film point `(x, y)` from lens point `lens` in [0, 1)²: from the
    /// point of the aperture that `lens` maps to (uniformly over its area: a disk of the
    /// lens's radius or the polygon its blades make, [`Camera::lens_point`]) towards where
    /// the pinhole ray through `(x, y)` meets
    /// the plane of focus, so that the plane is sharp and every other depth blurs by the
    /// circle of confusion. The pinhole ray when the camera has no lens.
    pub fn ray_through_lens(&self, x: f64, y: f64, lens: (f64, f64)) -> WorldRay {
        let pinhole = self.ray(x, y);
        if !self.has_lens() {
            return pinhole;
        }
        let focus =
            pinhole.origin + pinhole.dir * (self.focus_distance / pinhole.dir.dot(self.forward));
        // The radius first and then the offset, in this order, so a round lens's rays are
        // bit for bit those of before bladed apertures.
        let (s, (x, y)) = self.lens_point(lens);
        let r = self.lens_radius * s;
        let origin = self.eye + r * (x * self.right + y * self.up);
        WorldRay {
            origin,
            dir: (focus - origin).normalize(),
        }
    }

    /// Where on a `width × height` film (raster pixels, y down from the top left) the convex
    /// hull of `points` can be seen, through any point of the lens: the box of the points'
    /// pinhole projections (perspective keeps a convex hull's image the hull of its
    /// points' images), widened by the largest circle of confusion among them. A point at
    /// camera depth `z`, seen from the lens point `l`, lies `l (1/z − 1/f)` (tan-space
    /// units, `f` the focus distance) from its pinhole projection: the radius times
    /// `|1/z − 1/f|` at most, greatest at the least or the greatest depth. Also the points'
    /// least and greatest camera depths. `None` when a point lies at or behind the eye's
    /// plane, where the projection has no bound.
    pub fn raster_box(
        &self,
        points: &[DVec3],
        width: u32,
        height: u32,
    ) -> Option<([f64; 4], (f64, f64))> {
        let (dx, dy) = self.shift_on_plane();
        let (w, h) = (f64::from(width), f64::from(height));
        let mut b = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        let (mut near, mut far) = (f64::INFINITY, f64::NEG_INFINITY);
        for &p in points {
            let v = p - self.eye;
            let z = v.dot(self.forward);
            // (NaN too: a point that is no point has no bound either.)
            if z.is_nan() || z <= 1e-9 {
                return None;
            }
            let (sx, sy) = (v.dot(self.right) / z, v.dot(self.up) / z);
            let x = ((sx - dx) / (self.tan_half * self.aspect) + 1.0) * 0.5 * w;
            let y = (1.0 - (sy - dy) / self.tan_half) * 0.5 * h;
            b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
            near = near.min(z);
            far = far.max(z);
        }
        let focus = 1.0 / self.focus_distance;
        let blur = (1.0 / near - focus).abs().max((1.0 / far - focus).abs());
        let coc = self.lens_radius * blur * h / (2.0 * self.tan_half);
        Some((
            [b[0] - coc, b[1] - coc, b[2] + coc, b[3] + coc],
            (near, far),
        ))
    }

    /// The ray through film point `(x, y)` in [0, 1]² (y down) from the eye (the pinhole),
    /// unit direction.
    pub fn ray(&self, x: f64, y: f64) -> WorldRay {
        let (dx, dy) = self.shift_on_plane();
        let sx = (2.0 * x - 1.0) * self.tan_half * self.aspect + dx;
        let sy = (1.0 - 2.0 * y) * self.tan_half + dy;
        WorldRay {
            origin: self.eye,
            dir: (self.forward + sx * self.right + sy * self.up).normalize(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_is_seen_within_its_raster_box_through_every_lens_point() {
        // Rays through random film points and lens points, shifted, defocused, a bladed
        // aperture among them: every ray that meets the box starts in the box's raster box.
        let (lo, hi) = (DVec3::new(-0.4, 0.8, -0.3), DVec3::new(0.5, 1.9, 0.6));
        let corners = crate::deep::corners(lo, hi);
        let base = Camera::look_at(
            DVec3::new(0.3, -2.5, 0.4),
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::Z,
            35.0,
            64,
            48,
        )
        .expect("camera");
        let cameras = [
            base,
            base.with_shift(0.1, -0.05).expect("shift"),
            base.with_lens(0.2, Some(2.0)).expect("lens"),
            base.with_lens(0.3, Some(6.0))
                .and_then(|c| c.with_aperture(5, 20.0))
                .expect("blades"),
        ];
        let mut rng = crate::rng::Pcg32::new(3, 7);
        for (k, cam) in cameras.iter().enumerate() {
            let ([x0, y0, x1, y1], (near, far)) =
                cam.raster_box(&corners, 64, 48).expect("in front");
            let mut hits = 0;
            let mut seen = [
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ];
            for _ in 0..200_000 {
                let (u, v) = (f64::from(rng.next_f32()), f64::from(rng.next_f32()));
                let lens = (f64::from(rng.next_f32()), f64::from(rng.next_f32()));
                let r = cam.ray_through_lens(u, v, lens);
                // The slab test.
                let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
                for a in 0..3 {
                    let (ta, tb) = (
                        (lo[a] - r.origin[a]) / r.dir[a],
                        (hi[a] - r.origin[a]) / r.dir[a],
                    );
                    t0 = t0.max(ta.min(tb));
                    t1 = t1.min(ta.max(tb));
                }
                if t0 <= t1 {
                    hits += 1;
                    let (x, y) = (u * 64.0, v * 48.0);
                    assert!(
                        (x0..=x1).contains(&x) && (y0..=y1).contains(&y),
                        "camera {k}: ({x}, {y}) outside [{x0}, {y0}, {x1}, {y1}]"
                    );
                    seen = [
                        seen[0].min(x),
                        seen[1].min(y),
                        seen[2].max(x),
                        seen[3].max(y),
                    ];
                    let z = (r.origin + r.dir * t0 - cam.eye()).dot(cam.forward());
                    assert!(z >= near - 1e-9 && z <= far + 1e-9, "depth {z}");
                }
            }
            assert!(hits > 1000, "camera {k}: {hits} hits");
            // Not a box so wide that nothing tests it: the hits reach near each of its sides.
            let slack = [seen[0] - x0, seen[1] - y0, x1 - seen[2], y1 - seen[3]];
            // (Measured: 0.03 px at most through the pinhole, 1.6 px through the lenses,
            // whose circles of confusion are taken at the box's worst depth.)
            let most = if cam.has_lens() { 3.0 } else { 0.25 };
            assert!(
                slack.iter().all(|&d| d < most),
                "camera {k}: slack {slack:?} px"
            );
        }
        // Behind the eye: no bound.
        let behind = [DVec3::new(0.3, -3.0, 0.4)];
        assert!(base.raster_box(&behind, 64, 48).is_none());
    }

    fn apply(m: &[f64; 16], p: DVec3) -> [f64; 4] {
        let v = [p.x, p.y, p.z, 1.0];
        std::array::from_fn(|j| (0..4).map(|i| v[i] * m[i * 4 + j]).sum())
    }

    /// Every lens ray through a film point meets the pinhole ray through it on the plane of
    /// focus, starts on the lens disk, and the lens samples cover the disk uniformly: over a
    /// stratified grid of samples the mean squared radius is R²/2 and the mean offset 0.
    #[test]
    fn lens_rays_meet_on_the_plane_of_focus_from_a_uniform_disk() {
        let eye = DVec3::new(0.5, -4.0, 1.0);
        let pinhole = Camera::look_at(eye, DVec3::new(0.2, 0.3, 1.4), DVec3::Z, 35.0, 300, 200)
            .expect("camera");
        let (radius, focus) = (0.08, 3.0);
        let c = pinhole.with_lens(radius, Some(focus)).expect("lens");
        assert!(c.has_lens() && !pinhole.has_lens());
        let n = 64;
        for (x, y) in [(0.5, 0.5), (0.0, 0.0), (0.93, 0.12), (0.3, 0.77)] {
            let p = pinhole.ray(x, y);
            let on_plane = p.origin + p.dir * (focus / p.dir.dot(c.forward));
            let (mut r2, mut mean) = (0.0, DVec3::ZERO);
            for i in 0..n {
                for j in 0..n {
                    let u = (
                        (f64::from(i) + 0.5) / f64::from(n),
                        (f64::from(j) + 0.5) / f64::from(n),
                    );
                    let r = c.ray_through_lens(x, y, u);
                    let off = r.origin - eye;
                    // On the lens: in the plane normal to the view, within its radius.
                    assert!(
                        off.dot(c.forward).abs() < 1e-12 && off.length() <= radius * (1.0 + 1e-12)
                    );
                    // Towards the focus point, with a unit direction.
                    let t = (on_plane - r.origin).dot(r.dir);
                    assert!(
                        (r.origin + t * r.dir - on_plane).length() < 1e-9,
                        "({x}, {y}) {u:?}"
                    );
                    assert!((r.dir.length() - 1.0).abs() < 1e-12);
                    r2 += off.length_squared();
                    mean += off;
                }
            }
            let k = f64::from(n * n);
            assert!(
                (r2 / k / (radius * radius) - 0.5).abs() < 1e-3,
                "{}",
                r2 / k
            );
            assert!((mean / k).length() < 1e-3 * radius, "{:?}", mean / k);
        }
        // Without a lens the rays are the pinhole's; a bad lens is refused.
        assert_eq!(
            pinhole.ray_through_lens(0.2, 0.7, (0.4, 0.9)),
            pinhole.ray(0.2, 0.7)
        );
        assert_eq!(
            pinhole.with_lens(0.0, None).map(|c| c.has_lens()),
            Some(false)
        );
        for (r, f) in [
            (-0.1, 1.0),
            (0.1, 0.0),
            (f64::NAN, 1.0),
            (0.1, f64::INFINITY),
        ] {
            assert!(pinhole.with_lens(r, Some(f)).is_none(), "{r} {f}");
        }
    }

    /// A polygonal aperture of n blades: every lens ray starts inside the polygon (within
    /// the apothem R cos(π/n) of every edge's direction), reaches out to its vertices where
    /// the rotation puts them, and covers it uniformly: over a stratified grid each of the n
    /// triangles gets 1/n of the samples, the mean offset is 0 and the mean squared radius
    /// the polygon's, R² (2 + cos(2π/n)) / 6 (a triangle with a vertex at the origin and
    /// the others at A and B has E|p|² = (|A|² + |B|² + A·B) / 6). Rays still meet on the
    /// plane of focus; 1 or 2 blades are refused.
    #[test]
    fn a_bladed_aperture_is_a_uniform_regular_polygon() {
        let eye = DVec3::new(0.5, -4.0, 1.0);
        let pinhole = Camera::look_at(eye, DVec3::new(0.2, 0.3, 1.4), DVec3::Z, 35.0, 300, 200)
            .expect("camera");
        let (radius, focus, m) = (0.05, 2.5, 96);
        for (blades, rotation) in [(3u32, 0.0f64), (5, 18.0), (6, -40.0), (9, 200.0)] {
            let c = pinhole
                .with_lens(radius, Some(focus))
                .and_then(|c| c.with_aperture(blades, rotation))
                .expect("aperture");
            let n = f64::from(blades);
            let angle = |i: f64| rotation.to_radians() + std::f64::consts::TAU * i / n;
            let p = pinhole.ray(0.4, 0.6);
            let on_plane = p.origin + p.dir * (focus / p.dir.dot(c.forward));
            let (mut r2, mut mean) = (0.0, DVec3::ZERO);
            let mut per_triangle = vec![0usize; blades as usize];
            let mut reach = vec![0.0f64; blades as usize];
            for i in 0..m {
                for j in 0..m {
                    let u = (
                        (f64::from(i) + 0.5) / f64::from(m),
                        (f64::from(j) + 0.5) / f64::from(m),
                    );
                    let r = c.ray_through_lens(0.4, 0.6, u);
                    let off = r.origin - eye;
                    let (x, y) = (off.dot(c.right) / radius, off.dot(c.up) / radius);
                    assert!(off.dot(c.forward).abs() < 1e-12);
                    // Inside: towards each edge's midpoint, no further than the apothem.
                    for k in 0..blades {
                        let mid = angle(f64::from(k) + 0.5);
                        let towards = x * mid.cos() + y * mid.sin();
                        assert!(towards <= (std::f64::consts::PI / n).cos() + 1e-12);
                        let v = angle(f64::from(k));
                        let k = k as usize;
                        reach[k] = reach[k].max(x * v.cos() + y * v.sin());
                    }
                    let phi =
                        (y.atan2(x) - rotation.to_radians()).rem_euclid(std::f64::consts::TAU);
                    per_triangle
                        [((phi / std::f64::consts::TAU * n) as usize).min(blades as usize - 1)] +=
                        1;
                    let t = (on_plane - r.origin).dot(r.dir);
                    assert!((r.origin + t * r.dir - on_plane).length() < 1e-9);
                    r2 += off.length_squared();
                    mean += off;
                }
            }
            let k = f64::from(m * m);
            let want = (2.0 + (std::f64::consts::TAU / n).cos()) / 6.0;
            let got = r2 / k / (radius * radius);
            assert!(
                (got - want).abs() < 2e-3,
                "{blades} blades: {got} vs {want}"
            );
            assert!((mean / k).length() < 2e-3 * radius, "{:?}", mean / k);
            for (t, &count) in per_triangle.iter().enumerate() {
                let share = count as f64 / k;
                assert!((share - 1.0 / n).abs() < 0.01, "triangle {t}: {share}");
            }
            // The samples reach (nearly) every vertex where the rotation puts it.
            assert!(
                reach.iter().all(|&r| r > 0.97),
                "{blades} blades: {reach:?}"
            );
        }
        let lens = pinhole.with_lens(radius, None).expect("lens");
        assert!(lens.with_aperture(1, 0.0).is_none() && lens.with_aperture(2, 0.0).is_none());
        assert!(lens.with_aperture(6, f64::NAN).is_none());
        // No blades: the disk, bit for bit as it was drawn before blades existed (r = R√u,
        // φ = 2πv, the origin the eye plus r (cos φ right + sin φ up)).
        let disk = lens.with_aperture(0, 30.0).expect("disk");
        let points = (1..=4096).map(|i| {
            let a = f64::from(i);
            (
                (a * 0.618_033_988_749_894_9).fract(),
                (a * 0.754_877_666_246_692_8).fract(),
            )
        });
        for u in points {
            let ray = disk.ray_through_lens(0.3, 0.2, u);
            let (r, phi) = (radius * u.0.sqrt(), std::f64::consts::TAU * u.1);
            let origin = eye + r * (phi.cos() * disk.right + phi.sin() * disk.up);
            assert_eq!(ray.origin, origin, "{u:?}");
            assert_eq!(ray, lens.ray_through_lens(0.3, 0.2, u));
        }
    }

    #[test]
    fn a_shift_moves_the_film_in_its_plane_by_the_longer_side() {
        // A quarter of the width right, a tenth of it down (320 × 200: the width is the
        // longer side): the film point (x, y) sees what the unshifted camera's (x + 0.25,
        // y + 0.1 · 320 / 200) sees, and the camera keeps its orientation.
        let eye = DVec3::new(1.5, -5.0, 2.5);
        let c = Camera::look_at(eye, DVec3::new(1.5, 1.5, 2.2), DVec3::Z, 40.0, 320, 200)
            .expect("camera");
        let s = c.with_shift(0.25, -0.1).expect("shift");
        for (x, y) in [(0.5, 0.5), (0.0, 0.0), (0.6, 0.2)] {
            let (a, b) = (s.ray(x, y), c.ray(x + 0.25, y + 0.1 * 1.6));
            assert!((a.dir - b.dir).length() < 1e-12, "({x}, {y})");
        }
        assert_eq!(s.world_to_camera(), c.world_to_camera());
        assert!(c.with_shift(f64::NAN, 0.0).is_none());
        // A portrait frame's longer side is its height.
        let p = Camera::look_at(eye, DVec3::new(1.5, 1.5, 2.2), DVec3::Z, 40.0, 200, 320)
            .expect("camera");
        let (a, b) = (
            p.with_shift(0.0, 0.2).expect("shift").ray(0.5, 0.5),
            p.ray(0.5, 0.3),
        );
        assert!((a.dir - b.dir).length() < 1e-12);
    }

    #[test]
    fn the_exr_matrices_put_every_ray_back_on_its_film_point() {
        let eye = DVec3::new(1.5, -5.0, 2.5);
        let plain = Camera::look_at(eye, DVec3::new(1.5, 1.5, 2.2), DVec3::Z, 40.0, 320, 200)
            .expect("camera");
        for c in [plain, plain.with_shift(0.3, -0.15).expect("shift")] {
            film_points_round_trip(&c, eye);
        }
    }

    fn film_points_round_trip(c: &Camera, eye: DVec3) {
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
            // Unshifted, right of centre is +x, above centre +y.
            if c.shift == (0.0, 0.0) {
                assert_eq!(q[0] > 1e-9, x > 0.5, "{x}: {q:?}");
                assert_eq!(q[1] > 1e-9, y < 0.5, "{y}: {q:?}");
            }
            let n = apply(&to_ndc, p);
            let (nx, ny) = (n[0] / n[3], n[1] / n[3]);
            assert!(
                (nx - x).abs() < 1e-9 && (ny - y).abs() < 1e-9,
                "({x}, {y}) → ({nx}, {ny})"
            );
        }
    }
}
