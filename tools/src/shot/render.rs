//! `[render]` and `[motion_blur]`: the estimators, sample counts and blur.

use serde::{Deserialize, Serialize};

/// `[render]`: sample counts, the tracking and spectral estimators, and adaptive sampling.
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
    /// Grey media (4 or 8 wavelengths): each light's and flame's spectrum integrated exactly
    /// against the colour-matching functions, so no colour noise; `false` estimates it from
    /// the path's wavelengths (the spectral estimate).
    #[serde(default = "default_true")]
    pub exact_colour: bool,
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
            exact_colour: true,
            free_flight: default_free_flight(),
            camera_rays: default_camera_rays(),
            noise_threshold: 0.0,
            min_spp: default_min_spp(),
        }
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
