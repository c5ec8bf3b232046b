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
        self.samples()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    }

    /// Its mean over 360–830 nm, the range hero wavelengths are drawn from.
    pub fn mean(&self) -> f32 {
        self.samples().sum::<f32>() / 471.0
    }

    /// Its values at every nanometre of 360–830 nm.
    fn samples(&self) -> impl Iterator<Item = f32> + '_ {
        (0..=470).map(|i| self.at(360.0 + i as f32))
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

    /// Whether extinction depends on wavelength: then a flight the path's wavelengths share
    /// needs every wavelength's PDF of it (regular tracking's exact ones, or delta
    /// tracking's null-scattering ones) or spectral tracking's weights.
    pub fn chromatic(&self) -> bool {
        !self.sigma_t.is_constant()
    }
}

/// What weighs the blackbody in the emission `ε(x, λ) = w(x) · intensity · B(λ, T(x))`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EmissionWeight {
    /// The flame channel: Blender's form (Cycles' Principled Volume does not weigh
    /// blackbody emission by absorption). The Mantaflow preset.
    Flame,
    /// The absorption coefficient `σ_a(x, λ) = (1 − albedo(λ)) σ_t(λ) density(x)`:
    /// pbrt-v4's physically based form, emission in proportion to absorption.
    Absorption,
}

/// Where the temperature `T(x)` comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Temperature {
    /// Flame mapped linearly to `t_min … t_max` kelvin; no emission where flame is at or
    /// below `cutoff` (Blender: T = 1000 K · (1.5 + 1.5 · flame) where flame > 0.01).
    FromFlame { t_min: f32, t_max: f32, cutoff: f32 },
    /// The temperature channel: `T = (value − offset) · scale` kelvin, no emission at or
    /// below `cutoff` kelvin (pbrt-v4's temperature offset, scale and cutoff). Mantaflow's
    /// heat is unitless (0–3 in the shipped caches), so a scale near 1000 makes it kelvin.
    Channel {
        offset: f32,
        scale: f32,
        cutoff: f32,
    },
}

/// Blackbody emission: emitted radiance per unit length
/// `ε(x, λ) = w(x) · intensity · B(λ, T(x)) / Y(B(T_ref))` — Planck's law normalised so
/// that a blackbody at the reference temperature `T_ref` has luminance 1 (under the flame
/// weight, the hottest flame emits luminance `intensity` per unit length) — or, without a
/// reference, Planck's law in W·sr⁻¹·m⁻²·nm⁻¹ times `intensity`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Emission {
    pub weight: EmissionWeight,
    pub temperature: Temperature,
    pub intensity: f32,
    /// Extra tentative-collision rate per flame unit (per world unit), so that flames in
    /// thin or empty smoke are sampled: any rate at or above the real extinction keeps delta
    /// tracking unbiased, the excess being null collisions.
    pub sampling_rate: f32,
    /// Under point NEE (`EmissionEstimator::Nee`), the distance from a vertex, in voxel
    /// edges, within which its emission is gathered along the next flight instead of
    /// sampled (default 1; 0 = NEE everywhere, the textbook estimator, whose variance is
    /// infinite at vertices inside the emission).
    pub near_field: f32,
    /// `1 / Y(B(T_ref))`, or 1 without normalisation.
    norm: f32,
}

impl Emission {
    /// [`Emission::near_field`] unless set: one voxel edge.
    pub const DEFAULT_NEAR_FIELD: f32 = 1.0;

    /// Blender's form: flame-weighted, flame mapped to `t_min … t_max` kelvin, normalised at
    /// `t_max`.
    pub fn new(intensity: f32, t_min: f32, t_max: f32, sampling_rate: f32) -> Emission {
        Emission::with(
            EmissionWeight::Flame,
            Temperature::FromFlame {
                t_min,
                t_max,
                cutoff: 0.0,
            },
            intensity,
            Some(t_max),
            sampling_rate,
        )
    }

    /// Any form; `normalize_at` is `T_ref` (kelvin), `None` for absolute Planck.
    pub fn with(
        weight: EmissionWeight,
        temperature: Temperature,
        intensity: f32,
        normalize_at: Option<f32>,
        sampling_rate: f32,
    ) -> Emission {
        let norm = normalize_at.map_or(1.0, |t| {
            // Blackbody::new(T, 1) scales Planck to Y = 1: its factor is 1 / Y(B(T)).
            let t = t.max(1.0);
            crate::spectrum::Blackbody::new(t, 1.0).at(555.0) / crate::spectrum::planck(555.0, t)
        });
        Emission {
            weight,
            temperature,
            intensity,
            sampling_rate,
            near_field: Emission::DEFAULT_NEAR_FIELD,
            norm,
        }
    }

    /// The same with point NEE's near field set to `voxels` voxel edges.
    pub fn with_near_field(self, voxels: f32) -> Emission {
        Emission {
            near_field: voxels,
            ..self
        }
    }

    /// The temperature (kelvin) for flame value `flame` and temperature-channel value
    /// `heat`, or `None` where nothing emits.
    #[inline]
    pub fn kelvin(&self, flame: f32, heat: f32) -> Option<f32> {
        match self.temperature {
            Temperature::FromFlame {
                t_min,
                t_max,
                cutoff,
            } => (flame > cutoff).then(|| t_min + flame.min(1.0) * (t_max - t_min)),
            Temperature::Channel {
                offset,
                scale,
                cutoff,
            } => {
                let t = (heat - offset) * scale;
                (t > cutoff).then_some(t)
            }
        }
    }

    /// `ε(x, λ)` from the values at `x`: `flame`, the temperature channel's `heat`, and
    /// `sigma_a` (the absorption coefficient per wavelength there, for that weight), at the
    /// wavelengths of `planck` (or, for exact colour, as its proxy).
    #[inline]
    pub(crate) fn radiance<const N: usize>(
        &self,
        flame: f32,
        heat: f32,
        sigma_a: &Spectrum<N>,
        planck: &crate::colour::BlackbodyAt<N>,
    ) -> Spectrum<N> {
        let Some(t) = self.kelvin(flame, heat) else {
            return [0.0; N];
        };
        let k = self.intensity * self.norm;
        let b = planck.radiance(t);
        match self.weight {
            EmissionWeight::Flame => b.map(|b| flame.max(0.0) * k * b),
            EmissionWeight::Absorption => std::array::from_fn(|j| sigma_a[j].max(0.0) * k * b[j]),
        }
    }

    /// `ε(x, λ)` at one wavelength `nm` from the values at `x` (see `Emission::radiance`;
    /// `sigma_a` matters only under [`EmissionWeight::Absorption`]).
    pub fn radiance_at(&self, flame: f32, heat: f32, sigma_a: f32, nm: f32) -> f32 {
        let planck = crate::colour::BlackbodyAt::Sampled(crate::spectrum::PlanckAt::new(&[nm]));
        self.radiance(flame, heat, &[sigma_a], &planck)[0]
    }

    /// Whether `ε` needs the temperature channel.
    pub fn needs_temperature(&self) -> bool {
        matches!(self.temperature, Temperature::Channel { .. })
    }
}
