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
//! # light_group = "fire"  # with output.light_groups: this volume's emission goes to that
//!                         # AOV instead of emission (volumes and lights may share one)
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
//! # aperture_radius = 0.0   # depth of field: a thin lens of this radius (world units;
//! #                         # 0: a pinhole), focused at
//! # focus_distance = 4.0    # world units along the view (default: |look_at − eye|)
//! # aperture_blades = 0     # 0: a round aperture; 3 or more: a polygon, the bokeh's shape
//! # aperture_rotation = 0.0 # the polygon's turn, degrees counter-clockwise from the right
//! # shift = [0.0, 0.0]      # lens shift right and up, of the image's longer side
//! # A Blender camera instead (shot/blender_camera.rs): its object's matrix_world, four rows
//! # as Blender prints them, for eye, look_at (10 m along the view, Blender's default focus)
//! # and up; and its lens, for fov:
//! # matrix_world = [[1, 0, 0, 1.5], [0, 0, -1, -5], [0, 1, 0, 2.5], [0, 0, 0, 1]]
//! # focal_length = 50.0     # mm
//! # sensor_width = 36.0     # mm; sensor_height = 24.0 (for sensor_fit = "vertical")
//! # sensor_fit = "auto"     # auto (the width spans the longer side), horizontal, vertical
//! # shift_x = 0.0  shift_y = 0.0  # lens shift, of the side the sensor fits (Blender's)
//! # aperture_fstop = 2.8    # for aperture_radius: focal_length / (2 f-stop), mm to metres
//!
//! [render]
//! spp = 64
//! seed = 1
//! max_depth = 0       # the most scattering events light may have had (0: no limit, Russian
//!                     # roulette ends paths)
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
//! exact_colour = true   # grey media, 4 or 8 wavelengths: each light's and flame's
//!                       # spectrum integrated exactly (no colour noise); false: estimated
//!                       # from the path's wavelengths
//! light_sampling = "nee" # or "equiangular" (with regular tracking): point and sphere
//!                        # lights also sampled along each segment, MIS-combined
//!
//! [environment]
//! intensity = 0.3     # luminance of a constant D65 sky
//! # map = "sky.exr"   # optional lat-long RGB map added to it (z up), importance-sampled:
//! #                   # OpenEXR, or any image OpenImageIO reads (.hdr, float TIFF, PNG, …);
//! #                   # as Blender lays it out: its centre towards +x, unmirrored from inside
//! # map_intensity = 1.0
//! # map_rotation = 0.0  # degrees about z, counterclockwise from above
//! # map_clamp_negative = false  # true: clamp out-of-gamut (negative) components to 0
//! # visible_to_camera = true  # false: a transparent background (the volume alone,
//! #                   # premultiplied; composite as rgb + (1 − alpha) · plate)
//! # light_group = "sky"   # the AOV its light goes to (output.light_groups)
//!
//! [sun]               # optional
//! direction = [0.4, -0.3, 1.0]   # towards the sun
//! intensity = 3.0     # luminance of its irradiance
//! temperature = 5800.0
//! angular_radius = 0.27  # degrees (0: a delta light)
//! # light_group = "sun"
//!
//! [[light]]         # optional, repeatable: a point (radius 0) or spherical light
//! position = [1.5, 0.0, 1.0]
//! intensity = 2.0     # luminance of the radiant intensity (intensity / d² far away)
//! radius = 0.1
//! temperature = 3000.0
//! # light_group = "lights"  # lights that share a name share an AOV (at most 8 groups)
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
//! [output]           # optional: the shot's name with .exr and .png, beside it
//! exr = "smoke.exr"   # relative to this file (default: the shot's name with .exr)
//! png = "smoke.png"   # optional (with no [output] at all: the shot's name with .png)
//! exposure = 0.0
//! colorspace = "srgb" # of the EXR: srgb (linear Rec.709) or acescg; the PNG is always sRGB
//! compression = "zip" # of the EXR: zip, piz, rle or none (all lossless)
//! half = false        # the EXR's colour, alpha and emission in 16-bit floats (AOVs stay 32)
//! light_groups = false # AOVs NAME.R/G/B per light group (by default sky, sun, lights; the
//!                      # lights' and volumes' light_group names them): with emission, the
//!                      # colour
//! scattering = false  # AOVs direct.R/G/B and indirect.R/G/B: the light that scattered once,
//!                      # and more often, on its way to the eye
//! deep = "smoke_deep.exr" # optional: a deep OpenEXR too (relative to this file): each
//!                      # pixel's light and opacity by slab of camera depth, for deep comp
//! deep_slabs = 32      # its slabs of equal camera depth over the volumes, 1 to 64
//!
//! [holdout]          # optional: composite into a CG plate (needs visible_to_camera = false)
//! depth = "plate_depth.exr" # the plate's OpenEXR depth pass, camera.width × camera.height
//! channel = "auto"   # auto (the one channel Z or *.Z), or a channel's full name
//! measure = "planar" # planar (camera-space z: Cycles' Z pass) or distance (along the ray)
//! ```

mod blender_camera;
mod camera;
mod check;
mod file_kind;
mod holdout;
mod lights;
mod medium;
mod render;
mod volume;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use camera::{CameraSection, OutputSection};
pub use file_kind::{first_bytes, volume_file_kind, volume_file_kind_of, ASSET_KIND, VDB_KIND};
pub use holdout::HoldoutSection;
pub use lights::{EnvironmentSection, LightSection, ShotLightGroups, SunSection};
pub use medium::{EmissionSection, MediumSection, SpectrumTable, SpectrumValue};
pub use render::{MotionBlurSection, RenderSection};
pub use volume::{ScaleValue, VolumeSection};

use check::{locate, locate_in};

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
    #[serde(default = "OutputSection::absent")]
    pub output: OutputSection,
    /// The CG plate's depth, which ends camera rays.
    pub holdout: Option<HoldoutSection>,
}

impl Shot {
    /// The pixels the shot renders, `[x0, y0, x1, y1)`: its crop, or the whole frame.
    pub fn render_window(&self) -> [u32; 4] {
        let c = &self.camera;
        c.crop.unwrap_or([0, 0, c.width, c.height])
    }

    /// About the most memory rendering the shot holds: [`Shot::flat_film_bytes`], and its
    /// deep slabs as if every ray crossed all of them
    /// ([`integrator::deep::DeepFilm::bytes_to_render`]); what `plume info` can say before
    /// the volumes are read.
    pub fn film_bytes(&self) -> u64 {
        let [x0, y0, x1, y1] = self.render_window();
        let pixels = u64::from(x1 - x0) * u64::from(y1 - y0);
        self.flat_film_bytes()
            + integrator::deep::DeepFilm::bytes_to_render(pixels, self.deep_slabs())
    }

    /// About the most memory rendering the shot's flat film holds
    /// ([`integrator::film::Film::bytes_to_render`] of its pixels, with the light groups it
    /// keeps): what `plume render` checks is free before it reads the volumes (and then,
    /// with deep output, with the deep slabs its volumes can fill).
    pub fn flat_film_bytes(&self) -> u64 {
        let [x0, y0, x1, y1] = self.render_window();
        let pixels = u64::from(x1 - x0) * u64::from(y1 - y0);
        let groups = if self.output.light_groups {
            self.light_groups().names.len()
        } else {
            0
        };
        let scattering = integrator::render::scattering_aovs(self.output.scattering).len();
        integrator::film::Film::bytes_to_render(pixels, groups + scattering)
    }

    /// The deep image's slabs ([`integrator::render::Settings::deep`]): 0 without
    /// `output.deep`.
    pub fn deep_slabs(&self) -> u32 {
        match self.output.deep {
            Some(_) => self.output.deep_slabs,
            None => 0,
        }
    }

    /// The settings a film was rendered with, as a shot file: every section and key as
    /// rendered (after `--set` and the command's flags), input files by absolute path, and
    /// without `output.exr` and `output.png`, so that the same render written to two places
    /// writes the same EXR bytes. The EXR carries it as the string attribute `plume/shot`;
    /// saved as a shot, it renders the same image again, to the file's own name.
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
        if let Some(h) = shot.holdout.as_mut() {
            absolute(&mut h.depth);
        }
        shot.settings_table()
            .and_then(|t| toml::to_string(&t))
            .unwrap_or_else(|e| format!("# the settings could not be written: {e}\n"))
    }

    /// The shot as [`Shot::rendered_settings`] writes it, as a table (its paths as they
    /// are): every key, the defaults included, without the output paths.
    fn settings_table(&self) -> Result<toml::Table, toml::ser::Error> {
        let mut table = toml::Table::try_from(self)?;
        if let Some(toml::Value::Table(out)) = table.get_mut("output") {
            out.remove("exr");
            out.remove("png");
            out.remove("deep");
        }
        // No `instance = []` or `light = []` for a shot that has none.
        table.retain(|_, v| !matches!(v, toml::Value::Array(a) if a.is_empty()));
        for (_, v) in table.iter_mut() {
            shortest_floats(v);
        }
        Ok(table)
    }

    /// A render's `plume/shot` settings in today's form: every key this version knows,
    /// with its default where the render's text has none (a key added since it was
    /// rendered, such as `camera.aperture_radius`, is then its default, which is what that
    /// render had). `None` when the text is not a shot this version reads (a key it no
    /// longer knows); the text's own table is then all there is.
    pub fn settings_in_todays_form(table: &toml::Table) -> Option<toml::Table> {
        let shot: Shot = table.clone().try_into().ok()?;
        shot.settings_table().ok()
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

    /// Reads and checks a shot file; relative paths in it are resolved against its folder.
    pub fn load(path: &Path) -> Result<Shot, ShotError> {
        Shot::load_with(path, &[])
    }

    /// [`Shot::load`] with `sets` applied to the file's text first
    /// ([`crate::overrides::apply`]): errors then name the file "with --set …", and their
    /// lines are the edited text's (the file's own where a value was replaced in place).
    pub fn load_with(path: &Path, sets: &[crate::overrides::Override]) -> Result<Shot, ShotError> {
        let file = path.display().to_string();
        // A render plume wrote carries its shot: that shot, whose input files are absolute,
        // read from the header alone (not the pixels, which may be hundreds of MB).
        if crate::rendered::is_openexr_file(path) {
            let text = crate::rendered::shot_text(path).map_err(|e| {
                let why = e
                    .strip_prefix(&format!("{file}: "))
                    .unwrap_or(&e)
                    .to_string();
                ShotError::Invalid(file.clone(), why)
            })?;
            let name = format!("{file} (the shot it carries)");
            return Shot::from_text(&name, text, path.parent().unwrap_or(Path::new(".")), sets);
        }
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
        let stem = Path::new(file)
            .file_stem()
            .map_or("render".into(), |s| s.to_string_lossy().into_owned());
        let file = file.to_string();
        let (name, text) = if sets.is_empty() {
            (file, text)
        } else {
            let edited = crate::overrides::apply(&text, sets)
                .map_err(|e| ShotError::Invalid(file.clone(), e))?;
            let keys: Vec<String> = sets.iter().map(|s| s.path.join(".")).collect();
            (format!("{file} (with --set {})", keys.join(", ")), edited)
        };
        // Blender's camera keys become the look-at camera's before the shot is read.
        let blender = match text.parse::<toml::Table>() {
            Ok(mut table) if blender_camera::present(&table) => Some(
                blender_camera::resolve(&mut table)
                    .map(|()| table)
                    .map_err(|what| invalid(&name, &text, &what)),
            ),
            _ => None,
        }
        .transpose()?;
        let read = match blender {
            Some(table) => table.try_into::<Shot>(),
            None => toml::from_str(&text),
        };
        let mut shot: Shot = read.map_err(|e| {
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
        // Unnamed outputs are the shot's own name beside it (`STEM_####` for a sequence,
        // whose volume file names a frame pattern).
        let named = |ext: &str| {
            let sequence = shot.volume.file.to_string_lossy().contains('#');
            PathBuf::from(if sequence {
                format!("{stem}_####.{ext}")
            } else {
                format!("{stem}.{ext}")
            })
        };
        if shot.output.exr.as_os_str().is_empty() {
            shot.output.exr = named("exr");
        }
        if shot
            .output
            .png
            .as_ref()
            .is_some_and(|p| p.as_os_str().is_empty())
        {
            shot.output.png = Some(named("png"));
        }
        shot.output.exr = resolve(&shot.output.exr);
        shot.output.png = shot.output.png.as_deref().map(resolve);
        shot.output.deep = shot.output.deep.as_deref().map(resolve);
        shot.environment.map = shot.environment.map.as_deref().map(resolve);
        if let Some(h) = shot.holdout.as_mut() {
            h.depth = resolve(&h.depth);
        }
        shot.resolve_auto();
        shot.check().map_err(|what| invalid(&name, &text, &what))?;
        Ok(shot)
    }
}

/// The shot `name` is invalid for `what`, pointing at the offending key in its `text`: the
/// message starts with its dotted name ("instance N: key …" and "light N: key …" name an
/// array table's entry).
fn invalid(name: &str, text: &str, what: &str) -> ShotError {
    let key = what.split_whitespace().next().unwrap_or("");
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
        .and_then(|(t, n, k)| locate_in(text, t, n, k))
        .or_else(|| locate(text, key))
        .map_or(String::new(), |(l, c)| format!("line {l}, column {c}: "));
    ShotError::Invalid(name.to_string(), format!("{at}{what}"))
}

#[cfg(test)]
mod tests {
    use super::{shortest_floats, Shot};

    /// A render's settings from before a key existed read as today's with that key's
    /// default, so the two compare equal; a key this version does not know leaves the text
    /// as it is (`None`).
    #[test]
    fn settings_from_before_a_key_existed_read_with_its_default() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/shots/smoke.toml");
        let shot = Shot::load(&path).expect("the shipped smoke shot");
        let today: toml::Table = shot.rendered_settings().parse().expect("toml");
        let mut old = today.clone();
        let Some(toml::Value::Table(camera)) = old.get_mut("camera") else {
            panic!("no [camera] in {today}");
        };
        assert!(camera.remove("aperture_radius").is_some());
        assert_ne!(old, today);
        assert_eq!(Shot::settings_in_todays_form(&old), Some(today.clone()));
        assert_eq!(Shot::settings_in_todays_form(&today), Some(today.clone()));
        let mut unknown = today;
        unknown.insert("lens_flare".into(), toml::Value::Boolean(true));
        assert_eq!(Shot::settings_in_todays_form(&unknown), None);
    }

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
