//! `[volume]` and `[[instance]]`: which volume file, its grids, lookup, voxel centre,
//! placement and per-volume overrides.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::SpectrumValue;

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
    /// The light group its emission goes to (`output.light_groups`), rather than the
    /// emission AOV; volumes that share a name, with each other or with lights, share an
    /// AOV.
    pub light_group: Option<String>,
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
pub(super) fn one_of<'de, D: serde::Deserializer<'de>, T: Deserialize<'de>>(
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
