//! Depth of field: a thin lens blurs what lies off its plane of focus by the circle of
//! confusion, against an independent estimate made from the pinhole image.

use super::{plume, read_exr, smoke_shot, tmp};
use std::path::Path;

/// The luminance and the variance of its mean (the AOV), per pixel, of an EXR (linear
/// Rec.709).
fn luminance(path: &Path) -> (usize, Vec<f64>, Vec<f64>) {
    let e = read_exr(path);
    let c = |n: &str| &e.channels[n];
    let y = (0..e.width * e.height)
        .map(|i| {
            0.212_672_9 * f64::from(c("R")[i])
                + 0.715_152_2 * f64::from(c("G")[i])
                + 0.072_175 * f64::from(c("B")[i])
        })
        .collect();
    let var = c("variance").iter().map(|&v| f64::from(v)).collect();
    (e.width, y, var)
}

/// A lens aperture's shape: round (0 blades) or a regular polygon of `blades` sides, its
/// first vertex `rotation` degrees counter-clockwise from the image's right.
#[derive(Clone, Copy, Debug)]
struct Aperture {
    blades: u32,
    rotation: f64,
}

const ROUND: Aperture = Aperture {
    blades: 0,
    rotation: 0.0,
};

impl Aperture {
    /// Whether the image offset (x right, y up) lies in the aperture's shape of
    /// circumradius `radius`: within it, or within the apothem of every edge's direction.
    fn holds(&self, x: f64, y: f64, radius: f64) -> bool {
        if self.blades == 0 {
            return x * x + y * y <= radius * radius;
        }
        let n = f64::from(self.blades);
        (0..self.blades).all(|k| {
            let mid = self.rotation.to_radians() + std::f64::consts::TAU * (f64::from(k) + 0.5) / n;
            x * mid.cos() + y * mid.sin() <= radius * (std::f64::consts::PI / n).cos()
        })
    }
}

/// The weights of the aperture's shape of circumradius `radius` pixels over a pixel grid
/// (offsets right and down): each offset's share of the shape's area (by 16 × 16 points a
/// pixel), summing to 1 (radius 0: the identity). A point off the plane of focus images as
/// the aperture scaled, upright: a film point sees it from lens offset o at o (1/F − 1/d)
/// on the plane of focus's scale.
fn aperture_kernel(radius: f64, aperture: Aperture) -> Vec<(i32, i32, f64)> {
    if radius == 0.0 {
        return vec![(0, 0, 1.0)];
    }
    let reach = radius.ceil() as i32 + 1;
    let mut k = Vec::new();
    for dy in -reach..=reach {
        for dx in -reach..=reach {
            let mut inside = 0;
            for sy in 0..16 {
                for sx in 0..16 {
                    let x = f64::from(dx) - 0.5 + (f64::from(sx) + 0.5) / 16.0;
                    let y = f64::from(dy) - 0.5 + (f64::from(sy) + 0.5) / 16.0;
                    inside += usize::from(aperture.holds(x, -y, radius));
                }
            }
            if inside > 0 {
                k.push((dx, dy, inside as f64));
            }
        }
    }
    let total: f64 = k.iter().map(|w| w.2).sum();
    k.into_iter().map(|(x, y, w)| (x, y, w / total)).collect()
}

/// The smoke seen from 60 m away through a 2.57° field of view (the test shot's framing), so
/// that its 3 m of depth are 5% of the distance: a lens focused at 6 m blurs all of it by
/// one circle of confusion, of radius ρ = R (1/F − 1/d) · (height/2) / tan(fov/2) pixels
/// (R the lens radius, F the focus distance, d the smoke's distance), and the render is the
/// pinhole image convolved with a disk of radius ρ. The smoke only absorbs (albedo 0), so a
/// pixel is the sky's luminance 0.25 times the fraction of its camera rays that escape: a
/// binomial estimate, whose variance under the hypothesis is known from the expected
/// fraction, also where a blurred edge makes escapes rare and a sample variance would be
/// near 0 (blocks that expect fewer than 25 rays either way are left out, as a normal z
/// does not describe so few). The pinhole is rendered at twice the resolution, convolved with a disk of 2ρ and
/// averaged 2 × 2; 4 × 4 blocks of the lens render then agree with it within 4.5 standard
/// errors (the lens render's from the binomial variance, the pinhole's from its AOV), and
/// the mean z² within 4 of its own standard errors of 1. The pinhole image unblurred, or
/// blurred by 0.9ρ or 1.1ρ, fails the same test.
#[test]
fn a_thin_lens_blurs_what_is_off_its_focus_plane_by_the_circle_of_confusion() {
    let wrong = [0.0, 0.9, 1.1].map(|r| (r, ROUND));
    blurs_by_the_aperture("lens", 3.0, ROUND, &wrong);
}

/// The same with a bladed aperture, three blades with a vertex up: what lies behind the
/// plane of focus blurs by the triangle scaled by ρ, upright (as a shaped aperture shows in
/// a photograph's background). The disk of the same radius, the disk of the same area and
/// the triangle upside down (the bokeh of what lies in front of the plane) fail the test.
/// Five or six blades at this blur are too near a disk for the smoke's soft edges to tell
/// them from the disk of their area.
#[test]
fn a_bladed_aperture_blurs_by_its_polygon() {
    let triangle = Aperture {
        blades: 3,
        rotation: 90.0,
    };
    // The disk of the triangle's area: (3/2) sin 120° R² = π r².
    let same_area = ((1.5 * 120f64.to_radians().sin()) / std::f64::consts::PI).sqrt();
    let upside_down = Aperture {
        rotation: -90.0,
        ..triangle
    };
    let wrong = [(1.0, ROUND), (same_area, ROUND), (1.0, upside_down)];
    blurs_by_the_aperture("lens-blades", 4.0, triangle, &wrong);
}

/// The test above for a circle of confusion of `radius_px` pixels through `aperture`, each
/// of `wrong` (a share of that radius, and a shape) failing it.
fn blurs_by_the_aperture(
    name: &str,
    radius_px: f64,
    aperture: Aperture,
    wrong: &[(f64, Aperture)],
) {
    let dir = tmp(name);
    let s = smoke_shot(&dir, "");
    let s = s.to_str().expect("utf-8");
    let (look_at, d) = ([1.48, 1.48, 1.35], 60.0);
    let tan_half: f64 = 16f64.to_radians().tan() * 4.69 / d;
    let fov = 2.0 * tan_half.atan().to_degrees();
    let eye = format!(
        "camera.eye=[{},{},{}]",
        look_at[0],
        look_at[1] - d,
        look_at[2]
    );
    let fov_set = format!("camera.fov={fov}");
    let (focus, sky, spp) = (6.0, 0.25, 128.0);
    let lens_radius = radius_px / ((1.0 / focus - 1.0 / d) * 24.0 / tan_half);
    let render = |name: &str, extra: &[&str]| {
        let out = dir.join(name);
        let mut args = vec![
            "render",
            s,
            "-o",
            out.to_str().expect("utf-8"),
            "--set",
            &eye,
            "--set",
            &fov_set,
            "--set",
            "medium.albedo=0",
        ];
        args.extend_from_slice(extra);
        let r = plume(&args);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        luminance(&out)
    };
    let aperture_at = format!("camera.aperture_radius={lens_radius}");
    let focus_at = format!("camera.focus_distance={focus}");
    let blades = format!("camera.aperture_blades={}", aperture.blades);
    let rotation = format!("camera.aperture_rotation={}", aperture.rotation);
    let (w, lens, _) = render(
        "lens.exr",
        &[
            "--spp",
            "128",
            "--seed",
            "3",
            "--set",
            &aperture_at,
            "--set",
            &focus_at,
            "--set",
            &blades,
            "--set",
            &rotation,
        ],
    );
    let (w2, pin, pin_var) = render(
        "pinhole.exr",
        &[
            "--spp",
            "64",
            "--seed",
            "4",
            "--set",
            "camera.width=96",
            "--set",
            "camera.height=96",
        ],
    );
    assert_eq!((w, w2), (48, 96));
    // A clear pixel is the sky's luminance exactly (grey media, exact colour).
    assert!((lens[0] - sky).abs() < 1e-6, "{}", lens[0]);
    // The pinhole image convolved with the aperture's shape of `r` pixels (of the 48-pixel
    // frame) and reduced to 48 × 48: each pixel's weights over the 96-pixel image (the
    // frame's edge clamped: it is sky). A convolution, L(x) = Σ K(k) P(x − k): film point x
    // through lens offset o sees what the pinhole sees at x − o (1/F − 1/d), so a point
    // behind the plane of focus spreads over x + that, the aperture upright.
    let blurred_weights = |r: f64, shape: Aperture| -> Vec<Vec<(usize, f64)>> {
        let kernel = aperture_kernel(2.0 * r, shape);
        (0..48 * 48)
            .map(|p: usize| {
                let (px, py) = ((p % 48) as i32, (p / 48) as i32);
                let mut weights = std::collections::HashMap::new();
                for (sx, sy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    for &(dx, dy, k) in &kernel {
                        let x = (2 * px + sx - dx).clamp(0, 95) as usize;
                        let y = (2 * py + sy - dy).clamp(0, 95) as usize;
                        *weights.entry(y * 96 + x).or_insert(0.0) += k / 4.0;
                    }
                }
                weights.into_iter().collect()
            })
            .collect()
    };
    // z-scores of the 4 × 4 blocks that hold smoke (the outer ring of blocks left out), the
    // lens render against the pinhole blurred by `r`.
    let z_scores = |r: f64, shape: Aperture| -> Vec<f64> {
        let weights = blurred_weights(r, shape);
        let mut z = Vec::new();
        for by in 1..11 {
            for bx in 1..11 {
                let (mut a, mut va, mut b, mut vb) = (0.0, 0.0, 0.0, 0.0);
                let (mut hits, mut escapes) = (0.0, 0.0);
                for y in 4 * by..4 * by + 4 {
                    for x in 4 * bx..4 * bx + 4 {
                        let p = y * 48 + x;
                        let model: f64 = weights[p].iter().map(|&(q, k)| k * pin[q]).sum();
                        let t = (model / sky).clamp(0.0, 1.0);
                        a += lens[p] / 16.0;
                        va += sky * sky * t * (1.0 - t) / spp / 256.0;
                        (hits, escapes) = (hits + spp * (1.0 - t), escapes + spp * t);
                        b += model / 16.0;
                        vb += weights[p]
                            .iter()
                            .map(|&(q, k)| k * k * pin_var[q])
                            .sum::<f64>()
                            / 256.0;
                    }
                }
                // Only blocks where the hypothesis expects at least 25 camera rays to end in
                // the smoke and 25 to escape, for the binomial count to be near normal: a
                // block at the blur's rim expecting 2 hits sees 5 about 5% of the time,
                // which a normal z would call 6σ. (Clear sky, with no variance, drops out.)
                if hits >= 25.0 && escapes >= 25.0 {
                    z.push((a - b) / (va + vb).sqrt());
                }
            }
        }
        z
    };
    // The worst |z|, the mean z², and that mean's allowance: 4 of its standard errors
    // (z² of a normal z has variance 2).
    let summary = |z: &[f64]| {
        let worst = z.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mean_sq = z.iter().map(|v| v * v).sum::<f64>() / z.len() as f64;
        (worst, mean_sq, 1.0 + 4.0 * (2.0 / z.len() as f64).sqrt())
    };
    let z = z_scores(radius_px, aperture);
    assert!(z.len() > 30, "{} blocks hold smoke", z.len());
    let (worst, mean_sq, allowed) = summary(&z);
    assert!(
        worst < 4.5 && mean_sq < allowed,
        "the circle of confusion: worst |z| {worst:.2}, mean z² {mean_sq:.2} (allowed \
         {allowed:.2}) over {} blocks",
        z.len()
    );
    // The test tells the blur from others: none, a circle 10% off from the right one, the
    // wrong shape.
    for &(share, shape) in wrong {
        let (worst, mean_sq, allowed) = summary(&z_scores(share * radius_px, shape));
        assert!(
            worst >= 4.5 || mean_sq >= allowed,
            "{shape:?} of {share} of {radius_px} px passes too: worst |z| {worst:.2}, mean z² \
             {mean_sq:.2}"
        );
    }
}

/// A bad lens is refused by its key before anything renders.
#[test]
fn a_lens_of_negative_radius_or_focus_is_refused_by_its_key() {
    let dir = tmp("lens-bad");
    let s = smoke_shot(&dir, "");
    let s = s.to_str().expect("utf-8");
    for (set, key) in [
        ("camera.aperture_radius=-0.1", "camera.aperture_radius"),
        ("camera.aperture_radius=nan", "camera.aperture_radius"),
        ("camera.focus_distance=0", "camera.focus_distance"),
        ("camera.focus_distance=-2", "camera.focus_distance"),
        ("camera.aperture_blades=2", "camera.aperture_blades"),
        ("camera.aperture_rotation=nan", "camera.aperture_rotation"),
    ] {
        let r = plume(&["render", s, "--set", set]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(1), "{set}: {err}");
        assert!(
            err.contains(key) && !err.contains("panicked"),
            "{set}: {err}"
        );
        assert!(!dir.join("out.exr").exists(), "{set}");
    }
}
