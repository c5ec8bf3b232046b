//! The participating medium: wavelength-dependent cross sections and albedo
//! (`σ_t(x, λ) = density(x) · σ_t(λ)`, global cross sections), the phase function, how
//! channels make up the density, and fire's emission.

use volume_core::Mix;

use crate::phase::HenyeyGreenstein;
use crate::reflectance::SigmoidSpectrum;
use crate::spectrum::{Spectrum, Wavelengths};

/// A coefficient over wavelength: a constant, an RGB triple upsampled to a smooth spectrum
/// (Jakob & Hanika 2019, [`SigmoidSpectrum`]), or a table.
#[derive(Debug, Clone, PartialEq)]
pub enum Coefficient {
    Constant(f32),
    /// `scale · S(λ)` with `S` in (0, 1) fitted to `rgb / scale`: bounded by `scale`.
    Rgb {
        scale: f32,
        shape: SigmoidSpectrum,
    },
    /// `(nm, value)` pairs in increasing nm, linear between, constant beyond the ends.
    Table(Vec<(f32, f32)>),
}

impl Coefficient {
    /// A reflectance-like RGB (albedo) in [0, 1]: the bounded smooth spectrum of that colour.
    pub fn reflectance(rgb: [f32; 3]) -> Coefficient {
        Coefficient::scaled_rgb(rgb.map(|c| c.clamp(0.0, 1.0)), 1.0)
    }

    /// An RGB cross section (any values ≥ 0): the largest component scales the spectrum of
    /// the colour it normalises.
    pub fn cross_section(rgb: [f32; 3]) -> Coefficient {
        let scale = rgb.iter().fold(0.0f32, |m, &c| m.max(c));
        Coefficient::scaled_rgb(rgb, scale)
    }

    fn scaled_rgb(rgb: [f32; 3], scale: f32) -> Coefficient {
        if rgb[0] == rgb[1] && rgb[1] == rgb[2] {
            return Coefficient::Constant(rgb[0]);
        }
        Coefficient::Rgb {
            scale,
            shape: SigmoidSpectrum::fit(rgb.map(|c| c / scale)),
        }
    }

    /// A tabulated spectrum; `None` unless the wavelengths increase and the values are finite.
    pub fn table(nm: &[f32], values: &[f32]) -> Option<Coefficient> {
        let ok = !nm.is_empty()
            && nm.len() == values.len()
            && nm.windows(2).all(|w| w[0] < w[1])
            && nm.iter().chain(values).all(|v| v.is_finite());
        ok.then(|| Coefficient::Table(nm.iter().copied().zip(values.iter().copied()).collect()))
    }

    /// Its value at `nm`.
    pub fn at(&self, nm: f32) -> f32 {
        match self {
            Coefficient::Constant(c) => *c,
            Coefficient::Rgb { scale, shape } => scale * shape.at(nm),
            Coefficient::Table(t) => {
                let i = t.partition_point(|&(l, _)| l <= nm);
                if i == 0 {
                    t[0].1
                } else if i == t.len() {
                    t[t.len() - 1].1
                } else {
                    let ((l0, v0), (l1, v1)) = (t[i - 1], t[i]);
                    v0 + (v1 - v0) * (nm - l0) / (l1 - l0)
                }
            }
        }
    }

    /// Its values at a path's wavelengths.
    pub fn eval<const N: usize>(&self, w: &Wavelengths<N>) -> Spectrum<N> {
        w.nm.map(|l| self.at(l))
    }

    /// Whether it is the same at every wavelength.
    pub fn is_constant(&self) -> bool {
        match self {
            Coefficient::Constant(_) => true,
            Coefficient::Rgb { .. } => false,
            Coefficient::Table(t) => t.iter().all(|&(_, v)| v == t[0].1),
        }
    }

    /// The smallest and largest value it takes over 360–830 nm.
    pub fn range(&self) -> (f32, f32) {
        (0..=470).fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), i| {
            let v = self.at(360.0 + i as f32);
            (lo.min(v), hi.max(v))
        })
    }
}

impl From<f32> for Coefficient {
    fn from(c: f32) -> Coefficient {
        Coefficient::Constant(c)
    }
}

/// A scattering medium: `σ_t(x, λ) = sigma_t(λ) · Σ mix · channel` per world unit, a
/// fraction `albedo(λ)` of it scattering.
#[derive(Debug, Clone, PartialEq)]
pub struct Medium {
    /// Extinction per world unit per density unit.
    pub sigma_t: Coefficient,
    /// Single-scattering albedo σ_s / σ_t, in [0, 1].
    pub albedo: Coefficient,
    pub phase: HenyeyGreenstein,
    /// How channels make up the density.
    pub mix: Mix,
    /// Fire: blackbody emission from the flame channel.
    pub emission: Option<Emission>,
}

impl Medium {
    /// A medium with wavelength-independent coefficients.
    pub fn grey(sigma_t: f32, albedo: f32, g: f32, mix: Mix) -> Medium {
        Medium {
            sigma_t: sigma_t.into(),
            albedo: albedo.into(),
            phase: HenyeyGreenstein { g },
            mix,
            emission: None,
        }
    }

    /// Whether extinction depends on wavelength: then only regular tracking, which has the
    /// free-flight PDF of every wavelength, can share one flight between them.
    pub fn chromatic(&self) -> bool {
        !self.sigma_t.is_constant()
    }
}

/// Blackbody emission driven by the flame channel, in Blender's form (Cycles' Principled
/// Volume does not weigh blackbody emission by absorption): emitted radiance per unit length
/// `ε(x, λ) = flame(x) · intensity · B(λ, T(x)) / Y(B(T_max))`, with
/// `T = t_min + flame · (t_max − t_min)`: Planck's law normalised so that the hottest flame
/// emits luminance `intensity` per unit length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Emission {
    pub intensity: f32,
    pub t_min: f32,
    pub t_max: f32,
    /// Extra tentative-collision rate per flame unit (per world unit), so that flames in
    /// thin or empty smoke are sampled: any rate at or above the real extinction keeps delta
    /// tracking unbiased, the excess being null collisions.
    pub sampling_rate: f32,
    norm: f32,
}

impl Emission {
    /// Emission with flame mapped to `t_min … t_max` kelvin.
    pub fn new(intensity: f32, t_min: f32, t_max: f32, sampling_rate: f32) -> Emission {
        let peak = crate::spectrum::Blackbody::new(t_max.max(1.0), 1.0);
        // Blackbody::new(T, 1) scales Planck to Y = 1; `norm` is that scale at T_max.
        let norm = peak.at(555.0) / crate::spectrum::planck(555.0, t_max.max(1.0));
        Emission {
            intensity,
            t_min,
            t_max,
            sampling_rate,
            norm,
        }
    }

    /// `ε(x, λ)` for flame value `flame`.
    pub(crate) fn radiance<const N: usize>(&self, flame: f32, w: &Wavelengths<N>) -> Spectrum<N> {
        if flame <= 0.0 {
            return [0.0; N];
        }
        let t = self.t_min + flame.min(1.0) * (self.t_max - self.t_min);
        w.nm.map(|l| flame * self.intensity * self.norm * crate::spectrum::planck(l, t))
    }
}
