//! A lat-long environment map (linear Rec.709 RGB pixels, which the `plume` CLI reads from
//! OpenEXR or through OpenImageIO) with importance sampling.
//!
//! Direction ↔ image, Blender's lat-long (Cycles' equirectangular projection): `θ = acos(z)`
//! (z up) runs down the rows, `v = θ / π`, and the azimuth `φ = atan2(y, x)` across the
//! columns the other way, `u = 1/2 − φ / 2π` (mod 1). The image's centre is seen towards
//! +x and its columns run clockwise seen from above, so that from inside the sphere the
//! image reads as photographed, its left on the viewer's left. (Until 2026-12-21 `u` was
//! `φ / 2π`, pbrt-v3's raw form: every map was seen mirrored, its centre towards −x.)
//! Pixels are drawn with probability proportional to
//! luminance × sin θ (a marginal distribution over rows, a conditional one over columns),
//! then uniformly inside, so the solid-angle density is
//! `p(ω) = P(pixel) · W · H / (2π² sin θ)`.

use glam::DVec3;

use crate::spectrum::{rgb_coefficients, Spectrum, Wavelengths};

/// An environment map ready to be looked up and sampled.
#[derive(Debug, Clone)]
pub struct EnvMap {
    width: usize,
    height: usize,
    /// Band coefficients per pixel (see [`crate::spectrum::rgb_illuminant`]), scaled.
    coeffs: Vec<[f32; 3]>,
    /// Cumulative row probabilities (height + 1 entries).
    row_cdf: Vec<f64>,
    /// Per row, cumulative column probabilities within the row (width + 1 each).
    col_cdf: Vec<f64>,
    /// Per pixel, its probability.
    prob: Vec<f64>,
    /// The map's turn about +z, as (cos, sin): what the unturned map shows at azimuth φ
    /// is seen at φ + the angle ([`EnvMap::rotated`]).
    turn: (f64, f64),
}

/// Why a map could not be used.
#[derive(Debug, thiserror::Error)]
pub enum EnvMapError {
    #[error("{0}: cannot read the environment map: {1}")]
    Read(String, String),
    #[error("{0}: the environment map has {1} NaN or infinite values")]
    NonFinite(String, usize),
    #[error("{0}: the environment map has {1} negative values (the lowest {2}), colours outside Rec.709's gamut")]
    Negative(String, usize, f32),
}

/// What [`EnvMap::checked`] does with negative values: components outside Rec.709's gamut,
/// which a colour-space conversion (ACEScg to Rec.709) or a render of saturated flames
/// leaves. A light cannot emit negative radiance, so they are refused unless clamped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Negatives {
    Refuse,
    /// Each negative component becomes 0 (the pixel's hue moves towards the gamut's edge).
    Clamp,
}

impl EnvMap {
    /// A map from linear Rec.709 pixels read from the file `name` (rows from the top),
    /// scaled by `scale`, after the checks every map gets: NaN and Inf are refused,
    /// negative components refused or clamped as `negatives` says. With the number of
    /// components clamped and the lowest of them (0 when none).
    pub fn checked(
        name: &str,
        width: usize,
        height: usize,
        mut rgb: Vec<[f32; 3]>,
        scale: f32,
        negatives: Negatives,
    ) -> Result<(EnvMap, usize, f32), EnvMapError> {
        let name = name.to_string();
        if width == 0 || height == 0 || rgb.len() != width * height {
            return Err(EnvMapError::Read(
                name,
                format!("{width}×{height} pixels with {} values", rgb.len()),
            ));
        }
        let values = || rgb.iter().flatten();
        let non_finite = values().filter(|v| !v.is_finite()).count();
        if non_finite > 0 {
            return Err(EnvMapError::NonFinite(name, non_finite));
        }
        let negative = values().filter(|v| **v < 0.0).count();
        let lowest = values().fold(0.0f32, |m, &v| m.min(v));
        if negative > 0 && negatives == Negatives::Refuse {
            return Err(EnvMapError::Negative(name, negative, lowest));
        }
        rgb.iter_mut().flatten().for_each(|v| *v = v.max(0.0));
        Ok((
            EnvMap::from_rgb(width, height, &rgb, scale),
            negative,
            lowest,
        ))
    }

    /// A map from linear Rec.709 pixels, rows from the top (θ = 0).
    pub fn from_rgb(width: usize, height: usize, rgb: &[[f32; 3]], scale: f32) -> EnvMap {
        let coeffs: Vec<[f32; 3]> = rgb
            .iter()
            .map(|c| rgb_coefficients(c.map(|v| v * scale)))
            .collect();
        let mut prob = vec![0.0f64; width * height];
        for y in 0..height {
            let sin = ((y as f64 + 0.5) / height as f64 * std::f64::consts::PI).sin();
            for x in 0..width {
                let c = rgb[y * width + x];
                let lum = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
                prob[y * width + x] = f64::from(lum.max(0.0)) * sin;
            }
        }
        let total: f64 = prob.iter().sum();
        if total > 0.0 {
            prob.iter_mut().for_each(|p| *p /= total);
        } else {
            prob.iter_mut()
                .for_each(|p| *p = 1.0 / (width * height) as f64);
        }
        let mut row_cdf = vec![0.0f64; height + 1];
        let mut col_cdf = vec![0.0f64; height * (width + 1)];
        for y in 0..height {
            let row: f64 = prob[y * width..(y + 1) * width].iter().sum();
            row_cdf[y + 1] = row_cdf[y] + row;
            let base = y * (width + 1);
            for x in 0..width {
                col_cdf[base + x + 1] =
                    col_cdf[base + x] + prob[y * width + x] / row.max(f64::MIN_POSITIVE);
            }
        }
        EnvMap {
            width,
            height,
            coeffs,
            row_cdf,
            col_cdf,
            prob,
            turn: (1.0, 0.0),
        }
    }

    /// The map turned about the up axis (+z) by `degrees`, counterclockwise seen from
    /// above: what it showed at azimuth φ = atan2(y, x) it shows at φ + `degrees`. A turn
    /// keeps solid angles, so the sampling densities move with the directions unchanged.
    pub fn rotated(mut self, degrees: f64) -> EnvMap {
        let r = degrees.to_radians();
        self.turn = (r.cos(), r.sin());
        self
    }

    /// A world direction in the map's own frame (turned back).
    fn to_map(&self, d: DVec3) -> DVec3 {
        let (c, s) = self.turn;
        DVec3::new(c * d.x + s * d.y, -s * d.x + c * d.y, d.z)
    }

    /// A direction of the map's own frame in the world (turned).
    fn to_world(&self, d: DVec3) -> DVec3 {
        let (c, s) = self.turn;
        DVec3::new(c * d.x - s * d.y, s * d.x + c * d.y, d.z)
    }

    /// The texel that world direction `d` sees, and sin θ there.
    fn pixel_of(&self, d: DVec3) -> (usize, usize, f64) {
        let d = self.to_map(d);
        let theta = d.z.clamp(-1.0, 1.0).acos();
        let u = (0.5 - d.y.atan2(d.x) / std::f64::consts::TAU).rem_euclid(1.0);
        let x = (u * self.width as f64) as usize;
        let y = ((theta / std::f64::consts::PI) * self.height as f64) as usize;
        (x.min(self.width - 1), y.min(self.height - 1), theta.sin())
    }

    /// Radiance arriving from direction `d` (unit, pointing away from the scene).
    pub fn radiance<const N: usize>(&self, d: DVec3, w: &Wavelengths<N>) -> Spectrum<N> {
        let (x, y, _) = self.pixel_of(d);
        let c = self.coeffs[y * self.width + x];
        w.nm.map(|l| crate::spectrum::rgb_illuminant_from_coefficients(c, l))
    }

    /// The XYZ of [`EnvMap::radiance`] in direction `d`, integrated over the spectrum: its
    /// texel's band coefficients times the bands' XYZ.
    pub fn xyz(&self, d: DVec3) -> [f32; 3] {
        let (x, y, _) = self.pixel_of(d);
        let c = self.coeffs[y * self.width + x];
        let b = crate::spectrum::band_xyz();
        [0, 1, 2].map(|a| {
            (b[a][0] * f64::from(c[0]) + b[a][1] * f64::from(c[1]) + b[a][2] * f64::from(c[2]))
                as f32
        })
    }

    /// The solid-angle density of sampling direction `d`.
    pub fn pdf(&self, d: DVec3) -> f64 {
        let (x, y, sin) = self.pixel_of(d);
        if sin <= 0.0 {
            return 0.0;
        }
        self.prob[y * self.width + x] * (self.width * self.height) as f64
            / (2.0 * std::f64::consts::PI * std::f64::consts::PI * sin)
    }

    /// A direction drawn by luminance and its solid-angle density.
    pub fn sample(&self, u: [f32; 4]) -> (DVec3, f64) {
        let find = |cdf: &[f64], x: f64| {
            cdf.partition_point(|&c| c <= x)
                .saturating_sub(1)
                .min(cdf.len() - 2)
        };
        let y = find(&self.row_cdf, f64::from(u[0]) * self.row_cdf[self.height]);
        let row = &self.col_cdf[y * (self.width + 1)..(y + 1) * (self.width + 1)];
        let x = find(row, f64::from(u[1]) * row[self.width]);
        let uu = (x as f64 + f64::from(u[2])) / self.width as f64;
        let vv = (y as f64 + f64::from(u[3])) / self.height as f64;
        let (theta, phi) = (
            vv * std::f64::consts::PI,
            (0.5 - uu) * std::f64::consts::TAU,
        );
        let d = self.to_world(DVec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        ));
        let sin = theta.sin();
        let pdf = if sin > 0.0 {
            self.prob[y * self.width + x] * (self.width * self.height) as f64
                / (2.0 * std::f64::consts::PI * std::f64::consts::PI * sin)
        } else {
            0.0
        };
        (d, pdf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Pcg32;

    #[test]
    fn importance_sampling_integrates_the_map() {
        // A dim map with a bright patch: E[L/p] over samples = Σ L ΔΩ over pixels.
        let (w, h) = (32usize, 16usize);
        let rgb: Vec<[f32; 3]> = (0..w * h)
            .map(|i| {
                if (i % w) / 4 == 3 && (i / w) / 4 == 1 {
                    [20.0, 10.0, 5.0]
                } else {
                    [0.1, 0.1, 0.2]
                }
            })
            .collect();
        let m = EnvMap::from_rgb(w, h, &rgb, 1.0);
        let lum = |c: [f32; 3]| f64::from(0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]);
        let mut exact = 0.0;
        for y in 0..h {
            let (t0, t1) = (
                y as f64 / h as f64 * std::f64::consts::PI,
                (y + 1) as f64 / h as f64 * std::f64::consts::PI,
            );
            let d_omega = std::f64::consts::TAU / w as f64 * (t0.cos() - t1.cos());
            for x in 0..w {
                exact += lum(rgb[y * w + x]) * d_omega;
            }
        }
        // Turned or not: a turn moves the samples with the map and keeps their densities.
        for turn in [0.0, 90.0, -33.3] {
            let m = m.clone().rotated(turn);
            let mut rng = Pcg32::new(2, 2);
            let n = 200_000;
            let (mut sum, mut sum2) = (0.0f64, 0.0f64);
            for _ in 0..n {
                let (d, pdf) = m.sample([
                    rng.next_f32(),
                    rng.next_f32(),
                    rng.next_f32(),
                    rng.next_f32(),
                ]);
                assert!(
                    (m.pdf(d) - pdf).abs() <= 1e-6 * pdf.max(1.0),
                    "turn {turn}: pdf of a sample disagrees"
                );
                let (x, y, _) = m.pixel_of(d);
                let v = lum(rgb[y * w + x]) / pdf;
                sum += v;
                sum2 += v * v;
            }
            let mean = sum / n as f64;
            let se = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
            assert!(
                (mean - exact).abs() < 4.0 * se + 1e-3 * exact,
                "turn {turn}: E[L/p] {mean} vs ∫L dω {exact}"
            );
        }
    }

    /// Blender's lat-long: the map's centre column is seen towards +x, its first column
    /// towards −x (the seam), its columns run clockwise seen from above (column W/4
    /// towards +y, 3W/4 towards −y), so that a viewer inside looking towards +x, z up,
    /// sees the columns to the right of the centre on the right (towards −y); the top
    /// row is the zenith. A mirrored map fails each but the ±y columns.
    #[test]
    fn the_map_is_seen_from_inside_as_photographed() {
        let (w, h) = (8usize, 4usize);
        // Column x holds x + 1 in red, row y holds y + 1 in green.
        let rgb: Vec<[f32; 3]> = (0..w * h)
            .map(|i| [(i % w + 1) as f32, (i / w + 1) as f32, 0.0])
            .collect();
        let m = EnvMap::from_rgb(w, h, &rgb, 1.0);
        let column = |phi_deg: f64| {
            let phi = phi_deg.to_radians();
            m.pixel_of(DVec3::new(phi.cos(), phi.sin(), 0.05)).0
        };
        assert_eq!(column(1.0), 3, "just left of +x");
        assert_eq!(column(-1.0), 4, "just right of +x");
        assert_eq!(column(90.0 - 1.0), 2, "+y: a quarter in");
        assert_eq!(column(-90.0 + 1.0), 5, "−y: three quarters in");
        assert_eq!(column(179.0), 0, "−x, left of the seam");
        assert_eq!(column(-179.0), 7, "−x, right of the seam");
        assert_eq!(
            m.pixel_of(DVec3::new(0.01, 0.0, 1.0)).1,
            0,
            "zenith: the top row"
        );
        assert_eq!(m.pixel_of(DVec3::new(0.01, 0.0, -1.0)).1, h - 1);
        // A sample drawn in a pixel points where that pixel is seen.
        let only = (0..w * h)
            .map(|i| {
                if i == 2 * w + 6 {
                    [1.0f32; 3]
                } else {
                    [0.0; 3]
                }
            })
            .collect::<Vec<_>>();
        let lone = EnvMap::from_rgb(w, h, &only, 1.0);
        let mut rng = Pcg32::new(5, 5);
        for _ in 0..100 {
            let (d, _) = lone.sample([0.0; 4].map(|_: f32| rng.next_f32()));
            assert_eq!(lone.pixel_of(d).0, 6);
            assert_eq!(lone.pixel_of(d).1, 2);
        }
    }

    /// A turn of 90° shows at +y what the map showed at +x, counterclockwise from above,
    /// and leaves the zenith where it was.
    #[test]
    fn a_turned_map_shows_each_azimuth_turned() {
        let (w, h) = (8usize, 4usize);
        // Column x holds x + 1 in red: every azimuth its own value.
        let rgb: Vec<[f32; 3]> = (0..w * h).map(|i| [(i % w + 1) as f32, 0.0, 0.0]).collect();
        let m = EnvMap::from_rgb(w, h, &rgb, 1.0);
        let turned = m.clone().rotated(90.0);
        let horizon = |phi: f64| DVec3::new(phi.cos(), phi.sin(), 0.05);
        for k in 0..w {
            let phi = (0.5 - (k as f64 + 0.5) / w as f64) * std::f64::consts::TAU;
            let quarter = phi + std::f64::consts::FRAC_PI_2;
            assert_eq!(
                m.xyz(horizon(phi)),
                turned.xyz(horizon(quarter)),
                "column {k}"
            );
            assert_ne!(m.xyz(horizon(phi)), turned.xyz(horizon(phi)), "column {k}");
            assert!((m.pdf(horizon(phi)) - turned.pdf(horizon(quarter))).abs() < 1e-12);
        }
        let up = DVec3::new(0.0, 0.0, 1.0);
        assert_eq!(m.pixel_of(up).1, turned.pixel_of(up).1);
    }
}
