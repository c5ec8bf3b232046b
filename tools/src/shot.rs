//! Shot files: the TOML a user writes to render a volume.
//!
//! ```toml
//! [volume]
//! file = "../smoke/fluid_data_0020.vdb"   # a .vdb frame or a .plume asset, relative to this file
//! structure = "kdtree"                    # global | supervoxel | kdtree
//! # grids = { density = "density_noise" } # VDB grid per channel (Mantaflow's names by default)
//! # lookup = "trilinear"                  # or "nearest" (default "auto": trilinear, or an asset's)
//! voxel_center = "cell"                   # "cell" (i + ½, Blender/Mantaflow's), "index"
//!                                         # (OpenVDB's: values at integer points) or "auto"
//!                                         # (the default: cell for a Mantaflow cache)
//! # scale = 1.0  rotate = [0, 0, 0]  translate = [0, 0, 0]   # placement (degrees; xyz)
//! # density_scale = 1.0  albedo = 0.9  g = 0.3               # over [medium], this volume only
//!
//! # [[instance]]      # optional, repeatable: more volumes, with the keys of [volume]; they
//! # file = "…"        # may overlap (their walks merge with summed majorants; delta tracking)
//!
//! [medium]
//! sigma_t = 60.0      # extinction per world unit (m⁻¹) per density unit
//! albedo = 0.9        # single-scattering albedo
//! # Either may be an RGB triple ([0.9, 0.6, 0.4], upsampled to a smooth spectrum) or a
//! # table { nm = [400, 700], value = [0.2, 0.9] }; or give sigma_a and sigma_s instead.
//! # A sigma_t that varies with wavelength: delta tracking uses spectral tracking or
//! # hero-wavelength MIS (render.spectral), regular tracking hero-wavelength MIS, with or
//! # without emission. Any setting can also be given as `plume render --set KEY=VALUE`.
//! g = 0.3             # Henyey–Greenstein mean cosine
//! flame_density = 0.0 # weight of the flame channel in the density
//! smoke_density = 1.0 # weight of the density (smoke) channel
//!
//! [camera]
//! eye = [1.5, -5.0, 2.5]
//! look_at = [1.5, 1.5, 2.2]
//! up = [0.0, 0.0, 1.0]
//! fov = 40.0          # vertical, degrees
//! width = 320
//! height = 400
//! filter = "box"      # or "gaussian", with filter_sigma = 0.5 (pixels)
//! shutter = [0.0, 0.0] # open, close in frames (e.g. [-0.25, 0.25] for 180°)
//! # crop = [0, 0, 160, 200] # render only pixels [x0, y0, x1, y1) from the top left (the
//! #                         # EXR's data window; its display window is width × height)
//!
//! [render]
//! spp = 64
//! seed = 1
//! max_depth = 0       # 0: Russian roulette ends paths
//! rr_depth = 3        # scattering events before Russian roulette plays
//! absorption = "weight" # a real collision scatters with the albedo as weight; "event":
//!                       # Russian roulette on the albedo first (the analog absorption)
//! wavelengths = 4     # hero wavelengths per path: 1, 4 or 8
//! tracking = "delta"  # delta (+ ratio) over the structure, or regular (+ exact)
//! # time_limit = 30.0 # seconds: progressive passes of `spp` instead of one pass
//! transmittance = "ratio" # shadow rays under delta tracking: ratio, residual_minorant,
//!                         # residual_mean or track_length
//! camera_rays = "auto"  # forced when the shot emits, else analog; "forced": camera rays
//!                       # ratio-tracked through (delta tracking), the first vertex drawn
//!                       # among their tentative collisions
//! free_flight = "delta"  # or "decomposition" (delta tracking with the minorant as an
//!                        # analytic control [KHLN17]; flights that gather emission do not)
//! spectral = "history"   # chromatic media under delta tracking: spectral tracking's event
//!                        # probabilities, "history" or "max" [KHLN17], or "hero": the
//!                        # hero's flight, every wavelength weighted by its null-scattering
//!                        # path PDF (hero-wavelength MIS) [MGJ19]
//! wavelength_roulette = true # spectral tracking: Russian roulette drops the wavelength
//!                        # that sets the majorant once its weight is small, and later
//!                        # flights run at the majorant of the wavelengths left
//! noise_threshold = 0.0 # adaptive sampling when > 0: after min_spp samples, a pixel is
//!                       # sampled (up to spp) while the standard error of its sRGB-encoded
//!                       # luminance exceeds this (0.01 ≈ 2.5 of 255 code values)
//! min_spp = 16          # adaptive sampling: every pixel's first samples
//! light_sampling = "nee" # or "equiangular" (with regular tracking): point and sphere
//!                        # lights also sampled along each segment, MIS-combined
//!
//! [environment]
//! intensity = 0.3     # luminance of a constant D65 sky
//! # map = "sky.exr"   # optional lat-long RGB EXR added to it (z up), importance-sampled
//! # map_intensity = 1.0
//!
//! [sun]               # optional
//! direction = [0.4, -0.3, 1.0]   # towards the sun
//! intensity = 3.0     # luminance of its irradiance
//! temperature = 5800.0
//! angular_radius = 0.27  # degrees (0: a delta light)
//!
//! [[light]]         # optional, repeatable: a point (radius 0) or spherical light
//! position = [1.5, 0.0, 1.0]
//! intensity = 2.0     # luminance of the radiant intensity (intensity / d² far away)
//! radius = 0.1
//! temperature = 3000.0
//!
//! [emission]        # optional: fire
//! model = "mantaflow" # Blender's form (flame-weighted, T from flame) or "physical"
//!                     # (pbrt-v4's: σ_a-weighted, T from the temperature grid)
//! intensity = 8.0     # luminance per metre of a blackbody at the normalisation temperature
//! temperature_min = 1500.0  temperature_max = 3000.0  flame_cutoff = 0.01   # mantaflow
//! # temperature_offset = 0.0  temperature_scale = 1000.0  temperature_cutoff = 0.0
//! # normalize_at = 1500.0    # physical: kelvin of unit luminance (0: absolute Planck)
//! sampling_rate = 10.0 # collision/nee/fnee: extra tentative collisions per metre per flame unit
//! estimator = "auto"  # fnee under delta tracking, line_fnee under regular; or collision |
//!                     # nee | fnee (delta tracking); line | line_nee | line_fnee (regular)
//! near_field = 1.0    # nee: voxel edges from a vertex within which emission is gathered
//!                     # along the next flight (0: NEE everywhere, infinite variance inside
//!                     # the flame)
//!
//! [motion_blur]     # optional: blur over camera.shutter (one volume; fire moves with
//! mode = "eulerian"  # the smoke; eulerian needs tracking = "delta"):
//!                    # eulerian (back-advected lookups, as Cycles) or advected
//!                    # (time-resolved voxels: each voxel's density, flame and temperature a
//!                    # curve over the shutter, advected through the velocity at load,
//!                    # RDP-compressed), or interpolated (a labelled baseline: each voxel
//!                    # linear between this frame and the files numbered one before and
//!                    # after it; fast motion ghosts instead of blurring)
//! time_per_frame = 0.1041667  # simulation time units per frame (Mantaflow at 24 fps); the
//!                    # velocity grid is in its voxels per simulation time unit
//! sub_frames = 17    # advected: sub-frame states over the shutter
//! tolerance = 0.01   # advected: RDP tolerance, relative (plus 1e-4 absolute)
//!
//! [output]
//! exr = "smoke.exr"   # relative to this file
//! png = "smoke.png"
//! exposure = 0.0
//! colorspace = "srgb" # of the EXR: srgb (linear Rec.709) or acescg; the PNG is always sRGB
//! compression = "zip" # of the EXR: zip, piz, rle or none (all lossless)
//! half = false        # the EXR's colour, alpha and emission in 16-bit floats (AOVs stay 32)
//! ```

use std::path::{Path, PathBuf};

use integrator::render::Coefficient;
use serde::{Deserialize, Serialize};

/// A shot file's contents.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Shot {
    pub volume: VolumeSection,
    /// Further volumes: `[[instance]]` tables, with the keys of `[volume]`.
    #[serde(default, rename = "instance")]
    pub instances: Vec<VolumeSection>,
    pub medium: MediumSection,
    pub camera: CameraSection,
    #[serde(default)]
    pub render: RenderSection,
    #[serde(default)]
    pub environment: EnvironmentSection,
    pub sun: Option<SunSection>,
    /// Point and spherical lights: `[[light]]` tables.
    #[serde(default)]
    pub light: Vec<LightSection>,
    pub emission: Option<EmissionSection>,
    /// Eulerian motion blur over `camera.shutter`.
    pub motion_blur: Option<MotionBlurSection>,
    pub output: OutputSection,
}

impl Shot {
    /// The settings a film was rendered with, as a shot file: every section and key as
    /// rendered (after `--set` and the command's flags), input files by absolute path, and
    /// without `output.exr` and `output.png`, so that the same render written to two places
    /// writes the same EXR bytes. The EXR carries it as the string attribute `plume/shot`;
    /// given an `output.exr`, it renders the same image again.
    pub fn rendered_settings(&self) -> String {
        // Input files by absolute path: the text then renders the same from anywhere.
        let mut shot = self.clone();
        let absolute = |p: &mut PathBuf| {
            if let Ok(a) = std::fs::canonicalize(&*p) {
                *p = a;
            }
        };
        absolute(&mut shot.volume.file);
        shot.instances
            .iter_mut()
            .for_each(|i| absolute(&mut i.file));
        if let Some(m) = shot.environment.map.as_mut() {
            absolute(m);
        }
        let mut table = match toml::Table::try_from(&shot) {
            Ok(t) => t,
            Err(e) => return format!("# the settings could not be written: {e}\n"),
        };
        if let Some(toml::Value::Table(out)) = table.get_mut("output") {
            out.remove("exr");
            out.remove("png");
        }
        // No `instance = []` or `light = []` for a shot that has none.
        table.retain(|_, v| !matches!(v, toml::Value::Array(a) if a.is_empty()));
        for (_, v) in table.iter_mut() {
            shortest_floats(v);
        }
        toml::to_string(&table)
            .unwrap_or_else(|e| format!("# the settings could not be written: {e}\n"))
    }
}

/// Writes every float of `v` that is exactly an `f32` (the shot's f32 keys, widened by the
/// serializer) as the shortest decimal that reads back as that `f32`: `0.03`, not
/// `0.029999999329447746`. An f64 value keeps its digits.
fn shortest_floats(v: &mut toml::Value) {
    match v {
        toml::Value::Float(x) => {
            let single = *x as f32;
            if f64::from(single) == *x {
                if let Ok(short) = single.to_string().parse::<f64>() {
                    *x = short;
                }
            }
        }
        toml::Value::Array(a) => a.iter_mut().for_each(shortest_floats),
        toml::Value::Table(t) => t.iter_mut().for_each(|(_, v)| shortest_floats(v)),
        _ => {}
    }
}

/// Eulerian motion blur \[KK07\]: each path looks the density up where the velocity grid says
/// it was at the path's shutter time. Velocity is in voxels (of its grid) per simulation time
/// unit; `time_per_frame` converts (Mantaflow's default, 0.1 · 25 / 24 at 24 fps).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MotionBlurSection {
    #[serde(default = "default_motion_mode")]
    pub mode: String,
    #[serde(default = "default_time_per_frame")]
    pub time_per_frame: f64,
    /// `advected`: sub-frame states sampled over the shutter.
    #[serde(default = "default_sub_frames")]
    pub sub_frames: u32,
    /// `advected`: relative RDP tolerance of the voxel curves (absolute 1e-4 besides).
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
}

fn default_sub_frames() -> u32 {
    17
}

fn default_tolerance() -> f64 {
    0.01
}

fn default_motion_mode() -> String {
    "eulerian".into()
}

fn default_time_per_frame() -> f64 {
    0.1 * 25.0 / 24.0
}

/// A point (radius 0) or spherical light.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LightSection {
    pub position: [f64; 3],
    /// Luminance of the radiant intensity (irradiance intensity / d² far away).
    pub intensity: f32,
    #[serde(default)]
    pub radius: f64,
    #[serde(default = "default_light_temperature")]
    pub temperature: f32,
}

fn default_light_temperature() -> f32 {
    3000.0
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

/// A volume instance: `[volume]`, and any further `[[instance]]` tables, which may overlap.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct VolumeSection {
    pub file: PathBuf,
    #[serde(default = "default_structure")]
    pub structure: String,
    /// VDB grid names per channel (`density = "smoke"`), over Mantaflow's names.
    #[serde(default)]
    pub grids: std::collections::BTreeMap<String, String>,
    /// Where voxel values sit: `index` (OpenVDB's: voxel i at index point i), `cell` (i + ½,
    /// where Mantaflow and Blender's Cycles put them; only under it do a frame's base and
    /// noise-upres grids line up), or `auto` (the default: `cell` for a Mantaflow cache,
    /// `index` for any other file; [`crate::frame::FrameSettings::center`]). An asset keeps the
    /// centre it was converted with: `auto` takes it, and naming the other is refused.
    #[serde(default = "default_voxel_center")]
    pub voxel_center: String,
    /// The lookup trackers use: `trilinear`, `nearest`, or `auto` (the default: trilinear on
    /// a `.vdb`; an asset's own, which its majorants bound, and naming the other is
    /// refused).
    #[serde(default = "default_lookup")]
    pub lookup: String,
    /// Placement in the world: scale, then rotate (degrees about x, then y, then z), then
    /// translate.
    #[serde(default)]
    pub translate: [f64; 3],
    #[serde(default = "default_scale")]
    pub scale: ScaleValue,
    #[serde(default)]
    pub rotate: [f64; 3],
    /// Multiplies this instance's density (and flame) extinction.
    #[serde(default = "default_density_scale")]
    pub density_scale: f32,
    /// This instance's albedo and g, over the shot's `[medium]`.
    pub albedo: Option<SpectrumValue>,
    pub g: Option<f32>,
}

/// A uniform or per-axis scale.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ScaleValue {
    Uniform(f64),
    Axes([f64; 3]),
}

impl<'de> Deserialize<'de> for ScaleValue {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<ScaleValue, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Form {
            Uniform(f64),
            Axes([f64; 3]),
        }
        Ok(
            match one_of(d, "expected a number or one per axis [x, y, z]")? {
                Form::Uniform(s) => ScaleValue::Uniform(s),
                Form::Axes(a) => ScaleValue::Axes(a),
            },
        )
    }
}

/// An untagged form of a value, with `expected` for its error: serde's own for an untagged
/// enum says only "data did not match any variant", not which forms there are.
fn one_of<'de, D: serde::Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
    expected: &'static str,
) -> Result<T, D::Error> {
    T::deserialize(d).map_err(|_| serde::de::Error::custom(expected))
}

impl ScaleValue {
    pub fn axes(self) -> [f64; 3] {
        match self {
            ScaleValue::Uniform(s) => [s; 3],
            ScaleValue::Axes(a) => a,
        }
    }
}

fn default_scale() -> ScaleValue {
    ScaleValue::Uniform(1.0)
}

fn default_density_scale() -> f32 {
    1.0
}

fn default_lookup() -> String {
    "auto".into()
}

fn default_voxel_center() -> String {
    "auto".into()
}

impl VolumeSection {
    /// The instance's placement `world' = linear · world + translation`.
    pub fn placement(&self) -> (glam::DMat3, glam::DVec3) {
        let [rx, ry, rz] = self.rotate.map(f64::to_radians);
        let r = glam::DMat3::from_rotation_z(rz)
            * glam::DMat3::from_rotation_y(ry)
            * glam::DMat3::from_rotation_x(rx);
        (
            r * glam::DMat3::from_diagonal(glam::DVec3::from(self.scale.axes())),
            glam::DVec3::from(self.translate),
        )
    }

    /// Whether the placement is the identity.
    pub fn placed(&self) -> bool {
        self.translate != [0.0; 3] || self.rotate != [0.0; 3] || self.scale.axes() != [1.0; 3]
    }
}

fn default_structure() -> String {
    "kdtree".into()
}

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

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SpectrumTable {
    pub nm: Vec<f32>,
    pub value: Vec<f32>,
}

impl SpectrumValue {
    /// Every number it holds (for range checks).
    fn values(&self) -> Vec<f32> {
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

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSection {
    pub eye: [f64; 3],
    pub look_at: [f64; 3],
    #[serde(default = "default_up")]
    pub up: [f64; 3],
    #[serde(default = "default_fov")]
    pub fov: f64,
    pub width: u32,
    pub height: u32,
    /// `box` (default) or `gaussian`.
    #[serde(default = "default_filter")]
    pub filter: String,
    /// The Gaussian's standard deviation, pixels.
    #[serde(default = "default_filter_sigma")]
    pub filter_sigma: f32,
    /// Shutter open and close, in frames relative to the rendered frame (each path gets a
    /// time between them; static volumes ignore it).
    #[serde(default)]
    pub shutter: [f32; 2],
    /// Only the pixels `[x0, y0, x1, y1)`, from the top left, are rendered.
    #[serde(default)]
    pub crop: Option<[u32; 4]>,
}

fn default_filter() -> String {
    "box".into()
}

fn default_filter_sigma() -> f32 {
    0.5
}

fn default_up() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

fn default_fov() -> f64 {
    40.0
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RenderSection {
    #[serde(default = "default_spp")]
    pub spp: u32,
    #[serde(default = "default_seed")]
    pub seed: u64,
    #[serde(default)]
    pub max_depth: u32,
    /// Scattering events before Russian roulette plays (from then on a path survives with
    /// its throughput's probability, clamped to [0.05, 0.95]).
    #[serde(default = "default_rr_depth")]
    pub rr_depth: u32,
    /// What a real collision does with the absorption: `weight` (scatter, the throughput
    /// times the albedo) or `event` (Russian roulette on the albedo before the vertex's
    /// light sampling: the analog absorption event). Spectral tracking has its own events.
    #[serde(default = "default_absorption")]
    pub absorption: String,
    #[serde(default = "default_wavelengths")]
    pub wavelengths: u32,
    /// `delta` (delta + ratio tracking over the structure) or `regular` (regular tracking and
    /// exact transmittance over the voxel walk).
    #[serde(default = "default_tracking")]
    pub tracking: String,
    /// Render progressively (passes of `spp`) for about this many seconds instead.
    pub time_limit: Option<f64>,
    /// Shadow rays' transmittance under delta tracking: `ratio`, `residual_minorant`,
    /// `residual_mean` (residual ratio tracking with that control) or `track_length`.
    #[serde(default = "default_transmittance")]
    pub transmittance: String,
    /// Free flights under `tracking = "delta"`: `delta` tracking, or `decomposition`
    /// tracking \[KHLN17\] (the structure's minorant as an analytic control).
    #[serde(default = "default_free_flight")]
    pub free_flight: String,
    /// Camera rays under `tracking = "delta"`: `auto` (the default: `forced` when the shot
    /// emits, `analog` otherwise, as measured at equal time in BENCHMARKS.md), `analog` (delta tracking:
    /// each sample scatters or sees through) or `forced` (ratio-tracked through, the
    /// background weighted by the transmittance, the first vertex drawn among the
    /// tentative collisions: every sample does both).
    #[serde(default = "default_camera_rays")]
    pub camera_rays: String,
    /// A chromatic medium under delta tracking: spectral tracking's event probabilities,
    /// `history` (weighted by the path's throughput) or `max` \[KHLN17\]; or `hero`, the hero
    /// wavelength's flight with hero-wavelength MIS over null-scattering path PDFs.
    #[serde(default = "default_spectral")]
    pub spectral: String,
    /// Spectral tracking: wavelength-wise Russian roulette at each vertex on the wavelength
    /// that sets the common majorant, so that later flights and shadow rays run at the
    /// majorant of the wavelengths the path still carries.
    #[serde(default = "default_true")]
    pub wavelength_roulette: bool,
    /// Point and sphere lights by next-event estimation at collisions (`nee`), or also by
    /// equi-angular sampling along each segment, MIS-combined (`equiangular`; regular
    /// tracking only).
    #[serde(default = "default_light_sampling")]
    pub light_sampling: String,
    /// Adaptive sampling (0: off): after `min_spp` samples, pixels are sampled further only
    /// while the standard error of their sRGB-encoded luminance (averaged over 3 × 3
    /// pixels) exceeds this; `spp` is then each pixel's most. Under `time_limit` the
    /// threshold halves whenever fewer than 1 pixel in 20 exceeds it, so the whole budget is
    /// spent.
    #[serde(default)]
    pub noise_threshold: f32,
    /// Adaptive sampling: every pixel's first samples (at least 2).
    #[serde(default = "default_min_spp")]
    pub min_spp: u32,
}

fn default_rr_depth() -> u32 {
    3
}

fn default_absorption() -> String {
    "weight".into()
}

fn default_min_spp() -> u32 {
    16
}

fn default_free_flight() -> String {
    "delta".into()
}

fn default_camera_rays() -> String {
    "auto".into()
}

fn default_true() -> bool {
    true
}

fn default_spectral() -> String {
    "history".into()
}

fn default_transmittance() -> String {
    "ratio".into()
}

fn default_light_sampling() -> String {
    "nee".into()
}

fn default_tracking() -> String {
    "delta".into()
}

fn default_spp() -> u32 {
    16
}
fn default_seed() -> u64 {
    1
}
fn default_wavelengths() -> u32 {
    4
}

impl Default for RenderSection {
    fn default() -> RenderSection {
        RenderSection {
            spp: default_spp(),
            seed: default_seed(),
            max_depth: 0,
            rr_depth: default_rr_depth(),
            absorption: default_absorption(),
            wavelengths: default_wavelengths(),
            tracking: default_tracking(),
            time_limit: None,
            light_sampling: default_light_sampling(),
            transmittance: default_transmittance(),
            spectral: default_spectral(),
            wavelength_roulette: true,
            free_flight: default_free_flight(),
            camera_rays: default_camera_rays(),
            noise_threshold: 0.0,
            min_spp: default_min_spp(),
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentSection {
    #[serde(default = "default_env")]
    pub intensity: f32,
    /// A lat-long RGB OpenEXR map added to the constant sky (relative to the shot file).
    pub map: Option<PathBuf>,
    /// Scale of the map's values.
    #[serde(default = "default_map_intensity")]
    pub map_intensity: f32,
}

fn default_map_intensity() -> f32 {
    1.0
}

fn default_env() -> f32 {
    0.3
}

impl Default for EnvironmentSection {
    fn default() -> EnvironmentSection {
        EnvironmentSection {
            intensity: default_env(),
            map: None,
            map_intensity: default_map_intensity(),
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SunSection {
    pub direction: [f64; 3],
    pub intensity: f32,
    #[serde(default = "default_temperature")]
    pub temperature: f32,
    /// Angular radius of the sun's disc in degrees (0: a delta light; the sun's is 0.27).
    #[serde(default)]
    pub angular_radius: f64,
}

fn default_temperature() -> f32 {
    5800.0
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    pub exr: PathBuf,
    pub png: Option<PathBuf>,
    #[serde(default)]
    pub exposure: f32,
    /// The EXR's colour space: `srgb` (linear Rec.709) or `acescg`.
    #[serde(default = "default_colorspace")]
    pub colorspace: String,
    /// The EXR's compression: `zip`, `piz`, `rle` or `none`.
    #[serde(default = "default_compression")]
    pub compression: String,
    /// The EXR's colour, alpha and emission channels in half floats.
    #[serde(default)]
    pub half: bool,
}

fn default_compression() -> String {
    "zip".into()
}

fn default_colorspace() -> String {
    "srgb".into()
}

/// Where `key` (`table.key`, or a top-level `key`) is set in TOML `text`: its 1-based line
/// and column, or `None` when the file leaves it at its default (or uses inline tables).
fn locate(text: &str, key: &str) -> Option<(usize, usize)> {
    let (table, leaf) = key.rsplit_once('.').unwrap_or(("", key));
    locate_in(text, table, 1, leaf)
}

/// Where `leaf` is set in the `nth` (1-based) table named `table` (`[table]` or an array
/// `[[table]]` entry); for a leaf left at its default, the table's header.
fn locate_in(text: &str, table: &str, nth: usize, leaf: &str) -> Option<(usize, usize)> {
    let mut current: Option<String> = None;
    let mut seen = 0;
    let mut header = None;
    for (i, line) in text.lines().enumerate() {
        let body = line.split('#').next().unwrap_or("").trim();
        let col = line.len() - line.trim_start().len() + 1;
        if let Some(h) = body.strip_prefix('[') {
            let name = h
                .trim_matches(|c| c == '[' || c == ']' || c == ' ')
                .to_string();
            if name == table {
                seen += 1;
                if seen == nth {
                    header = Some((i + 1, col));
                }
            }
            current = Some(name);
            continue;
        }
        let inside = match &current {
            None => table.is_empty(),
            Some(c) => c == table && seen == nth,
        };
        if inside {
            if let Some((k, _)) = body.split_once('=') {
                if k.trim() == leaf {
                    return Some((i + 1, col));
                }
            }
        }
    }
    header
}

/// Whether a shot's number is finite and ≥ 0.
fn non_negative(x: impl Into<f64>) -> bool {
    let x = x.into();
    x.is_finite() && x >= 0.0
}

/// Whether a shot's number is finite and > 0.
fn positive(x: impl Into<f64>) -> bool {
    let x = x.into();
    x.is_finite() && x > 0.0
}

/// [`volume_file_kind`] of an OpenVDB file.
pub const VDB_KIND: &str = "an OpenVDB file";
/// [`volume_file_kind`] of a `.plume` asset.
pub const ASSET_KIND: &str = "a .plume asset";

/// What a volume file handed where a shot belongs is, by its first bytes: an OpenVDB file
/// (the magic number 0x56444220, "VDB " little-endian) or a `.plume` asset.
pub fn volume_file_kind(bytes: &[u8]) -> Option<&'static str> {
    if bytes.starts_with(&0x5644_4220_i32.to_le_bytes()) {
        Some(VDB_KIND)
    } else if bytes.starts_with(&volume_core::asset::MAGIC) {
        Some(ASSET_KIND)
    } else {
        None
    }
}

/// [`volume_file_kind`] of the file at `path` (`None` when it cannot be read, too).
pub fn volume_file_kind_of(path: &Path) -> Option<&'static str> {
    use std::io::Read;
    let mut head = [0u8; 8];
    let n = std::fs::File::open(path)
        .and_then(|mut f| f.read(&mut head))
        .ok()?;
    volume_file_kind(&head[..n])
}

/// A shot file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ShotError {
    #[error("{0}: cannot read: {1}")]
    Read(String, std::io::Error),
    #[error("{0}: {1}")]
    Parse(String, String),
    #[error("{0}: {1}")]
    Invalid(String, String),
}

impl Shot {
    /// Whether the medium's extinction varies with wavelength (a shot whose coefficients do
    /// not parse counts as grey; the medium's own check reports it).
    pub fn chromatic(&self) -> bool {
        self.medium
            .coefficients()
            .is_some_and(|(sigma_t, _)| !sigma_t.is_constant())
    }

    /// The kd-tree this shot renders `section`'s (placed) `volume` with (and `plume convert
    /// --kd-shot` stores), built for what its free flights track: per voxel, σ_t times the
    /// smoke and flame densities (times the section's density scale), plus the emission's
    /// sampling rate on the flame — rather than the defaults' plain sum of the channels at
    /// [`volume_core::walk::DEFAULT_PEAK_COLLISIONS`] per voxel at the peak. σ_t is the
    /// strongest wavelength's, which spectral tracking's common majorant runs at, or under
    /// hero-wavelength MIS (`render.spectral = "hero"`) its mean over 360–830 nm, the hero's
    /// on average. A shot whose coefficients do not parse keeps the defaults (the medium's
    /// own check reports it).
    pub fn kd_params(
        &self,
        section: &VolumeSection,
        volume: &volume_core::Volume,
    ) -> volume_core::walk::KdParams {
        let m = &self.medium;
        let (Some((sigma_t, _)), Some(edge)) = (
            m.coefficients(),
            volume
                .reference()
                .map(|c| c.transform().min_voxel_edge() as f32),
        ) else {
            return volume_core::walk::KdParams::default();
        };
        let hero = self.render.spectral == "hero" && self.render.tracking == "delta";
        let sigma_t = if hero {
            sigma_t.mean()
        } else {
            sigma_t.range().1
        };
        let sigma = sigma_t * section.density_scale;
        let rate = self.emission.as_ref().map_or(0.0, |e| e.sampling_rate);
        let rates = [sigma * m.smoke_density, sigma * m.flame_density + rate];
        volume_core::walk::KdParams::for_rates(rates, edge).unwrap_or_default()
    }

    /// Reads and checks a shot file; relative paths in it are resolved against its folder.
    /// The `auto` settings made concrete from the shot's others: `emission.estimator`
    /// from the tracking, `render.camera_rays` from whether the shot emits.
    fn resolve_auto(&mut self) {
        let regular = self.render.tracking == "regular";
        if let Some(e) = self.emission.as_mut().filter(|e| e.estimator == "auto") {
            e.estimator = if regular { "line_fnee" } else { "fnee" }.into();
        }
        if self.render.camera_rays == "auto" {
            let forced = self.emission.is_some() && !regular;
            self.render.camera_rays = if forced { "forced" } else { "analog" }.into();
        }
    }

    pub fn load(path: &Path) -> Result<Shot, ShotError> {
        Shot::load_with(path, &[])
    }

    /// [`Shot::load`] with `sets` applied to the file's text first
    /// ([`crate::overrides::apply`]): errors then name the file "with --set …", and their
    /// lines are the edited text's (the file's own where a value was replaced in place).
    pub fn load_with(path: &Path, sets: &[crate::overrides::Override]) -> Result<Shot, ShotError> {
        let file = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| ShotError::Read(file.clone(), e))?;
        if let Some(what) = volume_file_kind(&bytes) {
            return Err(ShotError::Invalid(
                file,
                format!(
                    "{what}, not a shot: a shot is a TOML file whose [volume] file names \
                     the volume (data/shots/smoke.toml is an example)"
                ),
            ));
        }
        let text = String::from_utf8(bytes).map_err(|_| {
            ShotError::Parse(
                file.clone(),
                "not a shot file: a shot is TOML text, and this file is not UTF-8".into(),
            )
        })?;
        Shot::from_text(&file, text, path.parent().unwrap_or(Path::new(".")), sets)
    }

    /// A shot from its TOML `text`, named `file` in errors, its relative paths resolved
    /// against `base`, with `sets` applied to the text first.
    pub fn from_text(
        file: &str,
        text: String,
        base: &Path,
        sets: &[crate::overrides::Override],
    ) -> Result<Shot, ShotError> {
        let file = file.to_string();
        let (name, text) = if sets.is_empty() {
            (file, text)
        } else {
            let edited = crate::overrides::apply(&text, sets)
                .map_err(|e| ShotError::Invalid(file.clone(), e))?;
            let keys: Vec<String> = sets.iter().map(|s| s.path.join(".")).collect();
            (format!("{file} (with --set {})", keys.join(", ")), edited)
        };
        let mut shot: Shot = toml::from_str(&text).map_err(|e| {
            // One line: TOML's message draws the offending line under it.
            let msg = e.to_string();
            let first = msg.lines().next().unwrap_or("").trim().to_string();
            let last = msg
                .lines()
                .rfind(|l| !l.trim().is_empty())
                .unwrap_or("")
                .trim()
                .to_string();
            ShotError::Parse(
                name.clone(),
                if first == last {
                    first
                } else {
                    format!("{first}: {last}")
                },
            )
        })?;
        let resolve = |p: &Path| {
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                base.join(p)
            }
        };
        shot.volume.file = resolve(&shot.volume.file);
        for i in &mut shot.instances {
            i.file = resolve(&i.file);
        }
        shot.output.exr = resolve(&shot.output.exr);
        shot.output.png = shot.output.png.as_deref().map(resolve);
        shot.environment.map = shot.environment.map.as_deref().map(resolve);
        shot.resolve_auto();
        let bad = |what: &str| {
            // Point at the offending key: the message starts with its dotted name.
            let key = what.split_whitespace().next().unwrap_or("");
            // "instance N: key …" and "light N: key …" name an array table's entry.
            let mut words = what.split_whitespace();
            let array = match (words.next(), words.next(), words.next()) {
                (Some(t @ ("instance" | "light")), Some(n), Some(k)) => n
                    .trim_end_matches(':')
                    .parse::<usize>()
                    .ok()
                    .map(|n| (t, n, k.trim_end_matches(':'))),
                _ => None,
            };
            let at = array
                .and_then(|(t, n, k)| locate_in(&text, t, n, k))
                .or_else(|| locate(&text, key))
                .map_or(String::new(), |(l, c)| format!("line {l}, column {c}: "));
            Err(ShotError::Invalid(name.clone(), format!("{at}{what}")))
        };
        let m = &shot.medium;
        let finite = |v: &Option<SpectrumValue>| {
            v.as_ref()
                .is_none_or(|v| v.values().iter().all(|x| x.is_finite() && *x >= 0.0))
        };
        match (&m.sigma_t, &m.sigma_a, &m.sigma_s) {
            (Some(_), None, None) => {}
            (None, Some(_), Some(_)) if m.albedo.is_none() => {}
            _ => {
                return bad("medium needs sigma_t (with an optional albedo) or sigma_a and sigma_s")
            }
        }
        for (key, v) in [
            ("medium.sigma_t", &m.sigma_t),
            ("medium.sigma_a", &m.sigma_a),
            ("medium.sigma_s", &m.sigma_s),
        ] {
            if !finite(v) {
                return bad(&format!("{key} must be finite and ≥ 0"));
            }
        }
        if !m
            .albedo
            .as_ref()
            .is_none_or(|v| v.values().iter().all(|x| (0.0..=1.0).contains(x)))
        {
            return bad("medium.albedo must lie in [0, 1]");
        }
        if m.coefficients().is_none() {
            return bad(
                "medium: a spectrum table needs as many values as increasing wavelengths (nm)",
            );
        }
        if !(m.g > -1.0 && m.g < 1.0) {
            return bad("medium.g must lie in (−1, 1)");
        }
        if !non_negative(m.flame_density) {
            return bad("medium.flame_density must be ≥ 0");
        }
        if !non_negative(m.smoke_density) {
            return bad("medium.smoke_density must be ≥ 0");
        }
        let c = &shot.camera;
        for (key, n) in [("camera.width", c.width), ("camera.height", c.height)] {
            if !(1..=16384).contains(&n) {
                return bad(&format!("{key} must be 1 … 16384 pixels"));
            }
        }
        if !["box", "gaussian"].contains(&c.filter.as_str()) {
            return bad("camera.filter must be box or gaussian");
        }
        if !(c.filter_sigma > 0.0 && c.filter_sigma <= 4.0) {
            return bad("camera.filter_sigma must lie in (0, 4] pixels");
        }
        if !(c.fov > 0.0 && c.fov < 180.0) {
            return bad("camera.fov must lie in (0, 180) degrees");
        }
        for (key, v) in [
            ("camera.eye", c.eye),
            ("camera.look_at", c.look_at),
            ("camera.up", c.up),
        ] {
            if !v.iter().all(|x| x.is_finite()) {
                return bad(&format!("{key} must be three finite numbers"));
            }
        }
        // A view with no direction, or an up along it, has no camera frame.
        let view = glam::DVec3::from(c.look_at) - glam::DVec3::from(c.eye);
        if view.length() == 0.0 {
            return bad("camera.look_at equals camera.eye: the camera looks nowhere");
        }
        if view.normalize().cross(glam::DVec3::from(c.up)).length() < 1e-9 {
            return bad("camera.up is zero or along the view (look_at − eye)");
        }
        if !shot.output.exposure.is_finite() {
            return bad("output.exposure must be a finite number of stops");
        }
        if let Some([x0, y0, x1, y1]) = c.crop {
            if !(x0 < x1 && x1 <= c.width && y0 < y1 && y1 <= c.height) {
                return bad(
                    "camera.crop must be [x0, y0, x1, y1] pixels with x0 < x1 ≤ camera.width and y0 < y1 ≤ camera.height",
                );
            }
        }
        if let Some(t) = shot.render.time_limit {
            if !positive(t) {
                return bad("render.time_limit must be a positive number of seconds");
            }
        }
        if shot.render.spp == 0 {
            return bad("render.spp must be at least 1");
        }
        let r = &shot.render;
        if !non_negative(r.noise_threshold) {
            return bad("render.noise_threshold must be ≥ 0 (0: no adaptive sampling)");
        }
        // (That it is at most render.spp is checked at render time, after --spp.)
        if r.noise_threshold > 0.0 && r.min_spp < 2 {
            return bad("render.min_spp must be at least 2");
        }
        if ![1, 4, 8].contains(&shot.render.wavelengths) {
            return bad("render.wavelengths must be 1, 4 or 8");
        }
        if !volume_core::temporal::valid_shutter(c.shutter) {
            return bad("camera.shutter must be [open, close] with open ≤ close, within ±1 frame");
        }
        if integrator::film::ExrCompression::from_name(&shot.output.compression).is_none() {
            return bad("output.compression must be zip, piz, rle or none");
        }
        if !["srgb", "acescg"].contains(&shot.output.colorspace.as_str()) {
            return bad("output.colorspace must be srgb or acescg");
        }
        if !non_negative(shot.environment.map_intensity) {
            return bad("environment.map_intensity must be ≥ 0");
        }
        if !non_negative(shot.environment.intensity) {
            return bad("environment.intensity must be ≥ 0");
        }
        if let Some(s) = &shot.sun {
            if !non_negative(s.intensity) {
                return bad("sun.intensity must be finite and ≥ 0");
            }
            if !positive(s.temperature) {
                return bad("sun.temperature must be finite and > 0 K");
            }
            if !s.direction.iter().all(|x| x.is_finite()) {
                return bad("sun.direction must be three finite numbers");
            }
            if s.direction.iter().all(|&x| x == 0.0) {
                return bad("sun.direction must not be zero (it points towards the sun)");
            }
            if !(0.0..=90.0).contains(&s.angular_radius) {
                return bad("sun.angular_radius must lie in [0, 90] degrees");
            }
        }
        for (n, l) in shot.light.iter().enumerate() {
            let n = n + 1;
            if !l.position.iter().all(|x| x.is_finite()) {
                return bad(&format!("light {n}: position must be three finite numbers"));
            }
            for (key, ok, rule) in [
                ("intensity", non_negative(l.intensity), "finite and ≥ 0"),
                ("radius", non_negative(l.radius), "finite and ≥ 0"),
                ("temperature", positive(l.temperature), "finite and > 0 K"),
            ] {
                if !ok {
                    return bad(&format!("light {n}: {key} must be {rule}"));
                }
            }
        }
        if let Some(e) = &shot.emission {
            for (key, ok, rule) in [
                ("intensity", non_negative(e.intensity), "finite and ≥ 0"),
                (
                    "temperature_min",
                    positive(e.temperature_min),
                    "finite and > 0 K",
                ),
                (
                    "temperature_max",
                    positive(e.temperature_max) && e.temperature_max >= e.temperature_min,
                    "finite and ≥ emission.temperature_min",
                ),
                ("sampling_rate", positive(e.sampling_rate), "finite and > 0"),
            ] {
                if !ok {
                    return bad(&format!("emission.{key} must be {rule}"));
                }
            }
            if !["mantaflow", "physical"].contains(&e.model.as_str()) {
                return bad("emission.model must be mantaflow or physical");
            }
            for (key, ok) in [
                ("flame_cutoff", e.flame_cutoff.is_finite()),
                ("temperature_offset", e.temperature_offset.is_finite()),
                ("temperature_scale", e.temperature_scale.is_finite()),
                ("temperature_cutoff", e.temperature_cutoff.is_finite()),
            ] {
                if !ok {
                    return bad(&format!("emission.{key} must be finite"));
                }
            }
            if !non_negative(e.normalize_at) {
                return bad("emission.normalize_at must be finite and ≥ 0 K (0: absolute Planck)");
            }
            if !non_negative(e.near_field) {
                return bad(&format!(
                    "emission.near_field = {}: expected a finite distance ≥ 0 in voxel edges",
                    e.near_field
                ));
            }
            let line = e.estimator.starts_with("line");
            if !["collision", "nee", "fnee", "line", "line_nee", "line_fnee"]
                .contains(&e.estimator.as_str())
            {
                return bad(
                    "emission.estimator must be auto, collision, nee, fnee, line, line_nee or line_fnee",
                );
            }
            if line != (shot.render.tracking == "regular") {
                return bad(if line {
                    "emission.estimator line, line_nee and line_fnee integrate along regular tracking's flights: set render.tracking = \"regular\""
                } else {
                    "emission.estimator collision, nee and fnee gather emission by delta tracking: set render.tracking = \"delta\" (or use line, line_nee, line_fnee)"
                });
            }
        }
        if !["delta", "regular"].contains(&shot.render.tracking.as_str()) {
            return bad("render.tracking must be delta or regular");
        }
        if ![
            "ratio",
            "residual_minorant",
            "residual_mean",
            "track_length",
        ]
        .contains(&shot.render.transmittance.as_str())
        {
            return bad(
                "render.transmittance must be ratio, residual_minorant, residual_mean or track_length",
            );
        }
        if !["analog", "forced"].contains(&shot.render.camera_rays.as_str()) {
            return bad("render.camera_rays must be auto, analog or forced");
        }
        if !["weight", "event"].contains(&shot.render.absorption.as_str()) {
            return bad("render.absorption must be weight or event");
        }
        if !["delta", "decomposition"].contains(&shot.render.free_flight.as_str()) {
            return bad("render.free_flight must be delta or decomposition");
        }
        if let Some(mb) = &shot.motion_blur {
            if !["eulerian", "advected", "interpolated"].contains(&mb.mode.as_str()) {
                return bad("motion_blur.mode must be eulerian, advected or interpolated");
            }
            if !(2..=1024).contains(&mb.sub_frames) {
                return bad("motion_blur.sub_frames must be 2 to 1024");
            }
            if !(mb.tolerance.is_finite() && (0.0..1.0).contains(&mb.tolerance)) {
                return bad("motion_blur.tolerance must be in [0, 1)");
            }
            if !positive(mb.time_per_frame) {
                return bad("motion_blur.time_per_frame must be a positive number");
            }
        }
        if !["history", "max", "hero"].contains(&shot.render.spectral.as_str()) {
            return bad("render.spectral must be history, max or hero");
        }
        if !["nee", "equiangular"].contains(&shot.render.light_sampling.as_str()) {
            return bad("render.light_sampling must be nee or equiangular");
        }
        for (n, v) in std::iter::once(&shot.volume)
            .chain(&shot.instances)
            .enumerate()
        {
            let key = |k: &str| {
                if n == 0 {
                    format!("volume.{k}")
                } else {
                    format!("instance {n}: {k}")
                }
            };
            if !["auto", "trilinear", "nearest"].contains(&v.lookup.as_str()) {
                return bad(&format!(
                    "{} must be auto, trilinear or nearest",
                    key("lookup")
                ));
            }
            if !["auto", "cell", "index"].contains(&v.voxel_center.as_str()) {
                return bad(&format!(
                    "{} must be auto, cell or index",
                    key("voxel_center")
                ));
            }
            if let Some(k) = v
                .grids
                .keys()
                .find(|k| volume_core::ChannelKind::from_name(k).is_none())
            {
                return bad(&format!(
                    "{} names an unknown channel '{k}' (density, temperature, flame, velocity)",
                    key("grids")
                ));
            }
            let (linear, t) = v.placement();
            if !(linear.is_finite() && t.is_finite() && linear.determinant().abs() > 1e-12) {
                return bad(&format!(
                    "{} must be finite and non-zero (with rotate and translate)",
                    key("scale")
                ));
            }
            if !non_negative(v.density_scale) {
                return bad(&format!("{} must be ≥ 0", key("density_scale")));
            }
            if v.g.is_some_and(|g| !(g > -1.0 && g < 1.0)) {
                return bad(&format!("{} must lie in (−1, 1)", key("g")));
            }
            if v.albedo.as_ref().is_some_and(|a| {
                a.values().iter().any(|x| !(0.0..=1.0).contains(x)) || a.coefficient(true).is_none()
            }) {
                return bad(&format!("{} must lie in [0, 1]", key("albedo")));
            }
            if !["global", "supervoxel", "kdtree"].contains(&v.structure.as_str()) {
                return bad(&format!(
                    "{} must be global, supervoxel or kdtree",
                    key("structure")
                ));
            }
        }
        if !["global", "supervoxel", "kdtree"].contains(&shot.volume.structure.as_str()) {
            return bad("volume.structure must be global, supervoxel or kdtree");
        }
        Ok(shot)
    }
}

#[cfg(test)]
mod tests {
    use super::shortest_floats;

    /// An f32 key widened by the serializer is written as its shortest decimal; an f64
    /// keeps every digit, even one an f32 would round.
    #[test]
    fn floats_are_written_in_their_shortest_form() {
        let mut v = toml::Value::Array(vec![
            toml::Value::Float(f64::from(0.03f32)),
            toml::Value::Float(1.48),
            toml::Value::Float(0.1 * 25.0 / 24.0),
            toml::Value::Float(f64::from(150.0f32)),
        ]);
        shortest_floats(&mut v);
        let got: Vec<f64> = v
            .as_array()
            .expect("array")
            .iter()
            .map(|x| x.as_float().expect("float"))
            .collect();
        assert_eq!(got, vec![0.03, 1.48, 0.1 * 25.0 / 24.0, 150.0]);
    }
}
