//! RGB reflectance-like quantities (albedo, and cross sections scaled into [0, 1]) as smooth
//! spectra bounded in [0, 1]: Jakob & Hanika 2019, "A Low-Dimensional Function Space for
//! Efficient Spectral Upsampling" (Computer Graphics Forum 38(2)). A spectrum is a sigmoid of
//! a quadratic polynomial in wavelength (their eq. 3),
//! `S(λ) = ½ + x / (2 √(1 + x²))`, `x = c₀ u² + c₁ u + c₂`, `u` = λ normalised to [0, 1]
//! over 360–830 nm, so it is smooth and never leaves (0, 1) whatever the coefficients.
//!
//! The paper fits the three coefficients per RGB by Gauss–Newton on CIELAB error and stores
//! them in a 3D table for textures; plume's inputs are a few constants per scene, so each is
//! fitted directly when the scene is built (Levenberg–Marquardt on the linear sRGB error,
//! the colour under D65, which is sRGB's white). Colours a reflectance cannot reach (outside
//! the gamut of spectra bounded by 1) end at the closest fit.

use crate::spectrum::{cmf, d65, xyz_to_linear_srgb, LAMBDA_MAX, LAMBDA_MIN};

/// A sigmoid-polynomial spectrum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SigmoidSpectrum {
    /// `c₀, c₁, c₂` over the normalised wavelength.
    pub coefficients: [f64; 3],
}

impl SigmoidSpectrum {
    /// Its value at `nm`, in (0, 1).
    #[inline]
    pub fn at(&self, nm: f32) -> f32 {
        let u = (f64::from(nm) - f64::from(LAMBDA_MIN)) / f64::from(LAMBDA_MAX - LAMBDA_MIN);
        let [a, b, c] = self.coefficients;
        let x = (a * u + b) * u + c;
        (0.5 + x / (2.0 * (1.0 + x * x).sqrt())) as f32
    }

    /// The spectrum whose linear sRGB under D65 is closest to `rgb` (components clamped to
    /// [0, 1]).
    pub fn fit(rgb: [f32; 3]) -> SigmoidSpectrum {
        let target = rgb.map(|c| f64::from(c.clamp(0.0, 1.0)));
        let mut c = [0.0f64; 3];
        let mut err = residual(c, target);
        let mut damping = 1e-3;
        for _ in 0..200 {
            if norm2(err) < 1e-12 {
                break;
            }
            // The Jacobian by central differences.
            let mut j = [[0.0f64; 3]; 3];
            for k in 0..3 {
                let h = 1e-4 * (1.0 + c[k].abs());
                let (mut up, mut dn) = (c, c);
                up[k] += h;
                dn[k] -= h;
                let (ru, rd) = (residual(up, target), residual(dn, target));
                for i in 0..3 {
                    j[i][k] = (ru[i] - rd[i]) / (2.0 * h);
                }
            }
            // (JᵀJ + λ diag) δ = −Jᵀ r, accepted when it lowers the error.
            let mut a = [[0.0f64; 3]; 3];
            let mut g = [0.0f64; 3];
            for p in 0..3 {
                for q in 0..3 {
                    a[p][q] = (0..3).map(|i| j[i][p] * j[i][q]).sum();
                }
                g[p] = -(0..3).map(|i| j[i][p] * err[i]).sum::<f64>();
            }
            loop {
                let mut m = a;
                for (p, row) in m.iter_mut().enumerate() {
                    row[p] += damping * (a[p][p] + 1e-9);
                }
                let Some(d) = solve3(m, g) else {
                    damping *= 10.0;
                    if damping > 1e12 {
                        return SigmoidSpectrum { coefficients: c };
                    }
                    continue;
                };
                let trial = [c[0] + d[0], c[1] + d[1], c[2] + d[2]];
                let e = residual(trial, target);
                if norm2(e) < norm2(err) {
                    c = trial;
                    err = e;
                    damping = (damping * 0.3).max(1e-9);
                    break;
                }
                damping *= 10.0;
                if damping > 1e12 {
                    return SigmoidSpectrum { coefficients: c };
                }
            }
        }
        SigmoidSpectrum { coefficients: c }
    }

    /// Its linear sRGB under D65.
    pub fn rgb(&self) -> [f32; 3] {
        srgb_of(|nm| f64::from(self.at(nm))).map(|c| c as f32)
    }
}

/// Linear sRGB of reflectance `s` lit by D65 (white: S = 1 gives (1, 1, 1)), by a 1 nm sum.
fn srgb_of(s: impl Fn(f32) -> f64) -> [f64; 3] {
    let mut xyz = [0.0f64; 3];
    let mut y_white = 0.0f64;
    for i in 0..=(LAMBDA_MAX - LAMBDA_MIN) as usize {
        let nm = LAMBDA_MIN + i as f32;
        let e = f64::from(d65(nm, 1.0));
        let c = cmf(nm);
        let v = s(nm) * e;
        for a in 0..3 {
            xyz[a] += v * f64::from(c[a]);
        }
        y_white += e * f64::from(c[1]);
    }
    let xyz = xyz.map(|v| (v / y_white) as f32);
    xyz_to_linear_srgb(xyz).map(f64::from)
}

fn residual(c: [f64; 3], target: [f64; 3]) -> [f64; 3] {
    let rgb = srgb_of(|nm| f64::from(SigmoidSpectrum { coefficients: c }.at(nm)));
    [rgb[0] - target[0], rgb[1] - target[1], rgb[2] - target[2]]
}

fn norm2(v: [f64; 3]) -> f64 {
    v.iter().map(|x| x * x).sum()
}

/// Solves the 3×3 system `m x = b` by Cramer's rule; `None` when singular.
fn solve3(m: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(m);
    if d.abs() < 1e-300 || !d.is_finite() {
        return None;
    }
    let mut x = [0.0; 3];
    for (k, xk) in x.iter_mut().enumerate() {
        let mut mk = m;
        for i in 0..3 {
            mk[i][k] = b[i];
        }
        *xk = det(mk) / d;
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fitted_spectra_reproduce_their_colour_and_stay_in_the_unit_interval() {
        let colours = [
            [0.5, 0.5, 0.5],
            [0.9, 0.9, 0.9],
            [0.8, 0.3, 0.2],
            [0.2, 0.6, 0.3],
            [0.1, 0.2, 0.7],
            [0.95, 0.6, 0.4],
            [0.05, 0.05, 0.05],
            [0.6, 0.4, 0.8],
        ];
        for rgb in colours {
            let s = SigmoidSpectrum::fit(rgb);
            let got = s.rgb();
            for c in 0..3 {
                assert!(
                    (got[c] - rgb[c]).abs() < 2e-3,
                    "{rgb:?} fitted to {got:?} ({:?})",
                    s.coefficients
                );
            }
            for i in 0..=470 {
                let v = s.at(360.0 + i as f32);
                assert!((0.0..=1.0).contains(&v), "{rgb:?}: {v} at {} nm", 360 + i);
            }
        }
        // Smooth: a reddish albedo rises from blue to red.
        let red = SigmoidSpectrum::fit([0.8, 0.3, 0.2]);
        assert!(red.at(450.0) < red.at(550.0) && red.at(550.0) < red.at(650.0));
    }
}
