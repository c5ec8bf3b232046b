//! `[camera]` and `[output]`: the view, the film and the files written.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// `[camera]`: a pinhole look-at camera, its film size, pixel filter, shutter and crop.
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
    /// Depth of field: the thin lens's radius in world units (0, the default: a pinhole).
    #[serde(default)]
    pub aperture_radius: f64,
    /// The distance along the view of the plane in focus, world units (default: from the eye
    /// to look_at).
    #[serde(default)]
    pub focus_distance: Option<f64>,
    /// The aperture's blades: 0 (the default) a round aperture, 3 or more a regular polygon
    /// inscribed in the lens's circle, the shape out-of-focus highlights take.
    #[serde(default)]
    pub aperture_blades: u32,
    /// The polygon's turn, degrees counter-clockwise from the image's right (its first
    /// vertex there at 0).
    #[serde(default)]
    pub aperture_rotation: f64,
    /// Lens shift: the film moved in its plane, right and up, in units of the image's
    /// longer side (Blender's `shift_x` and `shift_y` under its automatic sensor fit).
    #[serde(default)]
    pub shift: [f64; 2],
}

/// The largest film side a shot may ask for, pixels (the merge's 32-bit slots hold a
/// frame of this squared).
pub const MAX_FILM_SIDE: u32 = 16384;

impl CameraSection {
    /// The film scaled by `f` (`plume render --resolution-scale`, Blender's resolution %):
    /// width and height rounded to whole pixels, and the crop's edges rounded alike, so
    /// crops that tile the frame still tile it. The view, the lens and the filter (in
    /// pixels) stay. An error names the size out of range or the crop that vanishes.
    pub fn scale_resolution(&mut self, f: f64) -> Result<(), String> {
        let scaled = |n: u32| (f64::from(n) * f).round();
        let (w, h) = (scaled(self.width), scaled(self.height));
        let side = 1.0..=f64::from(MAX_FILM_SIDE);
        if !(f.is_finite() && f > 0.0 && side.contains(&w) && side.contains(&h)) {
            return Err(format!(
                "--resolution-scale {f}: the {}x{} film would be {w}x{h} pixels; each side must be 1 … {MAX_FILM_SIDE}",
                self.width, self.height
            ));
        }
        if let Some(c) = self.crop {
            let [x0, y0, x1, y1] = c.map(|e| scaled(e) as u32);
            if x0 >= x1 || y0 >= y1 {
                return Err(format!(
                    "--resolution-scale {f}: camera.crop {c:?} vanishes at {w}x{h} ([{x0}, {y0}, {x1}, {y1}])"
                ));
            }
            self.crop = Some([x0, y0, x1, y1]);
        }
        (self.width, self.height) = (w as u32, h as u32);
        Ok(())
    }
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

/// `[output]`: the EXR and PNG written, the preview's exposure, and the EXR's colour space,
/// compression and precision. Without `exr` the EXR is the shot's name with `.exr`, beside
/// it; a shot without `[output]` also gets its PNG preview so named
/// ([`OutputSection::absent`]; `Shot::from_text` fills them in).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Empty until resolved: no `exr` key.
    #[serde(default)]
    pub exr: PathBuf,
    /// `Some("")` until resolved: no `[output]` table, so a preview by default.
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
    /// Light-group AOVs: the part of the colour each light group lit (`NAME.R/G/B`; with
    /// `emission` they sum to the colour). By default the groups are by kind, `sky` (the
    /// sky and map), `sun` and `lights` (the point and sphere lights); `light_group` in
    /// `[environment]`, `[sun]` and each `[[light]]` names them.
    #[serde(default)]
    pub light_groups: bool,
    /// Scattering AOVs: the part of the colour whose light scattered once on its way to
    /// the eye (`direct.R/G/B`) and more than once (`indirect.R/G/B`), every light's and
    /// every volume's emission alike (what is left, the colour less both, never scattered:
    /// the background through the volume, and the emission the camera sees).
    #[serde(default)]
    pub scattering: bool,
    /// A deep OpenEXR to write beside the flat one (relative to the shot; `None`: none):
    /// each pixel's light and opacity by slab of camera depth over the volumes, for deep
    /// compositing ([`integrator::deep`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deep: Option<PathBuf>,
    /// The deep image's slabs of camera depth, 1 to 64.
    #[serde(default = "default_deep_slabs")]
    pub deep_slabs: u32,
}

fn default_deep_slabs() -> u32 {
    32
}

impl OutputSection {
    /// What a shot without `[output]` has before its file names are filled in: every
    /// default, no EXR name yet, and an empty PNG name that stands for "a preview beside
    /// the EXR".
    pub fn absent() -> OutputSection {
        OutputSection {
            exr: PathBuf::new(),
            png: Some(PathBuf::new()),
            exposure: 0.0,
            colorspace: default_colorspace(),
            compression: default_compression(),
            half: false,
            light_groups: false,
            scattering: false,
            deep: None,
            deep_slabs: default_deep_slabs(),
        }
    }
}

fn default_compression() -> String {
    "zip".into()
}

fn default_colorspace() -> String {
    "srgb".into()
}
