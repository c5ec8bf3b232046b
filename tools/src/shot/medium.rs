//! `[medium]` and `[emission]`: the coefficients (numbers, RGB or spectral tables) and the
//! fire's blackbody emission.

use integrator::render::Coefficient;
use serde::{Deserialize, Serialize};

use super::volume::one_of;

/// `[medium]`: the coefficients every volume shares (per density unit), its phase function
/// and the channels' weights in the density.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MediumSection {
    /// Extinction per world unit per density unit; with `albedo`. Or give `sigma_a` and
    /// `sigma_s` instead.
    pub sigma_t: Option<SpectrumValue>,
    /// Single-scattering albedo (default 0.9).
    pub albedo: Option<SpectrumValue>,
    /// Absorption per world unit per density unit (with `sigma_s`, instead of `sigma_t`).
    pub sigma_a: Option<SpectrumValue>,
    /// Scattering per world unit per density unit.
    pub sigma_s: Option<SpectrumValue>,
    #[serde(default)]
    pub g: f32,
    #[serde(default)]
    pub flame_density: f32,
    /// Weight of the density (smoke) channel in the density (default 1): with
    /// `flame_density`, separate multipliers for smoke and flame.
    #[serde(default = "default_smoke_density")]
    pub smoke_density: f32,
}

fn default_smoke_density() -> f32 {
    1.0
}

/// A quantity over wavelength: a number, an RGB triple (linear Rec.709, upsampled to a smooth
/// spectrum), or a table `{ nm = [...], value = [...] }`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum SpectrumValue {
    Scalar(f32),
    Rgb([f32; 3]),
    Table(SpectrumTable),
}

impl<'de> Deserialize<'de> for SpectrumValue {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<SpectrumValue, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Form {
            Scalar(f32),
            Rgb([f32; 3]),
            Table(SpectrumTable),
        }
        let expected =
            "expected a number, an RGB triple [r, g, b] or a table { nm = [...], value = [...] }";
        Ok(match one_of(d, expected)? {
            Form::Scalar(v) => SpectrumValue::Scalar(v),
            Form::Rgb(c) => SpectrumValue::Rgb(c),
            Form::Table(t) => SpectrumValue::Table(t),
        })
    }
}

/// A spectral table: values at increasing wavelengths in nm, linear between them and constant
/// beyond the ends.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SpectrumTable {
    pub nm: Vec<f32>,
    pub value: Vec<f32>,
}

impl SpectrumValue {
    /// Every number it holds (for range checks).
    pub(super) fn values(&self) -> Vec<f32> {
        match self {
            SpectrumValue::Scalar(v) => vec![*v],
            SpectrumValue::Rgb(c) => c.to_vec(),
            SpectrumValue::Table(t) => t.value.clone(),
        }
    }

    /// As a coefficient: `bounded` ones (albedo) are reflectance-like.
    pub fn coefficient(&self, bounded: bool) -> Option<Coefficient> {
        Some(match self {
            SpectrumValue::Scalar(v) => Coefficient::Constant(*v),
            SpectrumValue::Rgb(c) if bounded => Coefficient::reflectance(*c),
            SpectrumValue::Rgb(c) => Coefficient::cross_section(*c),
            SpectrumValue::Table(t) => Coefficient::table(&t.nm, &t.value)?,
        })
    }
}

impl MediumSection {
    /// The medium's extinction and albedo over wavelength. From `sigma_a` and `sigma_s`:
    /// constants stay constants, otherwise both are tabulated every 5 nm.
    pub fn coefficients(&self) -> Option<(Coefficient, Coefficient)> {
        match (&self.sigma_a, &self.sigma_s) {
            (Some(a), Some(s)) => {
                let (a, s) = (a.coefficient(false)?, s.coefficient(false)?);
                if a.is_constant() && s.is_constant() {
                    let (a, s) = (a.at(550.0), s.at(550.0));
                    let t = a + s;
                    return Some((t.into(), (if t > 0.0 { s / t } else { 0.0 }).into()));
                }
                let nm: Vec<f32> = (0..=94).map(|i| 360.0 + 5.0 * i as f32).collect();
                let t: Vec<f32> = nm.iter().map(|&l| a.at(l) + s.at(l)).collect();
                let alb: Vec<f32> = nm
                    .iter()
                    .zip(&t)
                    .map(|(&l, &t)| if t > 0.0 { s.at(l) / t } else { 0.0 })
                    .collect();
                Some((Coefficient::table(&nm, &t)?, Coefficient::table(&nm, &alb)?))
            }
            _ => Some((
                self.sigma_t.as_ref()?.coefficient(false)?,
                self.albedo
                    .as_ref()
                    .map_or(Some(Coefficient::Constant(default_albedo())), |a| {
                        a.coefficient(true)
                    })?,
            )),
        }
    }
}

fn default_albedo() -> f32 {
    0.9
}

/// Fire: blackbody emission. `model = "mantaflow"` (the default) is Blender's form:
/// flame-weighted, the temperature mapped from flame (Blender: 1500–3000 K where flame >
/// 0.01). `model = "physical"` is pbrt-v4's: weighted by the absorption coefficient, the
/// temperature from the temperature grid, `(value − temperature_offset) · temperature_scale`
/// kelvin, nothing at or below `temperature_cutoff`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EmissionSection {
    #[serde(default = "default_emission_model")]
    pub model: String,
    /// Luminance emitted per unit length by a blackbody at the normalisation temperature
    /// (mantaflow: the hottest flame) under unit weight.
    pub intensity: f32,
    /// Kelvin at flame 0 and flame 1 (mantaflow).
    #[serde(default = "default_t_min")]
    pub temperature_min: f32,
    #[serde(default = "default_t_max")]
    pub temperature_max: f32,
    /// No emission at or below this flame value (mantaflow).
    #[serde(default = "default_flame_cutoff")]
    pub flame_cutoff: f32,
    /// The temperature grid's mapping to kelvin (physical).
    #[serde(default)]
    pub temperature_offset: f32,
    #[serde(default = "default_temperature_scale")]
    pub temperature_scale: f32,
    #[serde(default)]
    pub temperature_cutoff: f32,
    /// Normalise Planck's law so that a blackbody at this many kelvin has luminance 1
    /// (physical; mantaflow normalises at temperature_max). 0: absolute Planck radiance.
    #[serde(default = "default_normalize_at")]
    pub normalize_at: f32,
    /// Extra tentative collisions per world unit per flame unit.
    #[serde(default = "default_sampling_rate")]
    pub sampling_rate: f32,
    /// How emission is estimated: `collision`, `nee` or `fnee` (delta tracking), `line`,
    /// `line_nee` or `line_fnee` (regular tracking); `auto` (the default) is `fnee` under
    /// delta tracking and `line_fnee` under regular tracking: on every emissive shot measured
    /// at equal time, the best relMSE or tied with it, and an MSE within 2 se of the best
    /// (BENCHMARKS.md).
    #[serde(default = "default_emission_estimator")]
    pub estimator: String,
    /// With `nee`: the distance from a vertex, in voxel edges, within which emission is
    /// gathered along the next flight rather than sampled (0: NEE everywhere).
    #[serde(default = "default_near_field")]
    pub near_field: f32,
}

fn default_near_field() -> f32 {
    integrator::medium::Emission::DEFAULT_NEAR_FIELD
}

fn default_emission_estimator() -> String {
    "auto".into()
}

fn default_emission_model() -> String {
    "mantaflow".into()
}
fn default_flame_cutoff() -> f32 {
    0.01
}
fn default_temperature_scale() -> f32 {
    1000.0
}
fn default_normalize_at() -> f32 {
    1500.0
}
fn default_t_min() -> f32 {
    1500.0
}
fn default_t_max() -> f32 {
    3000.0
}
fn default_sampling_rate() -> f32 {
    // The shipped shots' rate: best or within noise of the best at equal time on every
    // emissive frame measured (BENCHMARKS.md, "The emission's sampling rate").
    10.0
}
