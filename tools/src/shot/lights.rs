//! `[environment]`, `[sun]` and `[[light]]`: what lights the volume.

use std::path::PathBuf;

use integrator::light_groups::{LIGHTS, SKY, SUN};
use serde::{Deserialize, Serialize};

/// `[environment]`: a constant D65 sky, and an optional lat-long EXR map added to it.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentSection {
    #[serde(default = "default_env")]
    pub intensity: f32,
    /// A lat-long RGB map added to the constant sky (relative to the shot file): OpenEXR
    /// (read by the `exr` crate), or any format OpenImageIO reads (`plume_cli::image`:
    /// Radiance `.hdr`, float TIFF; 8- and 16-bit images that say they are sRGB or linear).
    pub map: Option<PathBuf>,
    /// Scale of the map's values.
    #[serde(default = "default_map_intensity")]
    pub map_intensity: f32,
    /// Degrees the map turns about the up axis (+z), counterclockwise seen from above:
    /// what the map shows at azimuth φ = atan2(y, x) is seen at φ + `map_rotation` (to put
    /// an HDRI's sun where the shot wants it). Unturned, the map lies as in Blender: its
    /// centre towards +x ([`integrator::envmap`]); a Blender world's Mapping node (type
    /// Point) turns the lookup instead, so its Z rotation θ is `map_rotation = −θ`.
    #[serde(default)]
    pub map_rotation: f64,
    /// Clamps the map's negative components (colours outside Rec.709's gamut) to 0, with a
    /// warning, where by default a map with any is refused.
    #[serde(default)]
    pub map_clamp_negative: bool,
    /// Whether camera rays that escape see the sky and the map. `false`: the volume alone
    /// over a transparent background (premultiplied, for compositing with the alpha); the
    /// environment still lights it.
    #[serde(default = "default_visible")]
    pub visible_to_camera: bool,
    /// The light group of the sky and the map (`output.light_groups`).
    #[serde(default = "default_sky_group")]
    pub light_group: String,
}

fn default_sky_group() -> String {
    SKY.into()
}

fn default_sun_group() -> String {
    SUN.into()
}

fn default_lights_group() -> String {
    LIGHTS.into()
}

fn default_visible() -> bool {
    true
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
            map_rotation: 0.0,
            map_clamp_negative: false,
            visible_to_camera: default_visible(),
            light_group: default_sky_group(),
        }
    }
}

/// `[sun]`: a distant blackbody light of a given angular radius (0: a delta light).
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
    /// The sun's light group (`output.light_groups`).
    #[serde(default = "default_sun_group")]
    pub light_group: String,
}

fn default_temperature() -> f32 {
    5800.0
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
    /// The light's light group (`output.light_groups`): lights that share a name share an
    /// AOV.
    #[serde(default = "default_lights_group")]
    pub light_group: String,
}

fn default_light_temperature() -> f32 {
    3000.0
}

/// A shot's light groups ([`super::Shot::light_groups`]): their names in the order of
/// their AOVs, and the index among them of the environment's, the sun's, each light's and
/// each volume's group (`None`: the volume's emission goes to the emission AOV).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ShotLightGroups {
    pub names: Vec<String>,
    pub sky: usize,
    pub sun: usize,
    pub lights: Vec<usize>,
    pub volumes: Vec<Option<usize>>,
}

impl super::Shot {
    /// The light groups' names in the order of their AOVs, and the group of the
    /// environment, the sun, each `[[light]]` and each volume: the distinct names of the
    /// environment's, the sun's (`sun` without a sun), each light's `light_group` (`lights`
    /// without a light) and each volume's (`[volume]`, then each `[[instance]]`; a volume
    /// without one is in none), first seen first. A shot that names none has `sky`, `sun`
    /// and `lights`.
    pub fn light_groups(&self) -> ShotLightGroups {
        let mut names: Vec<String> = Vec::new();
        let mut index = |n: &str| match names.iter().position(|m| m == n) {
            Some(i) => i,
            None => {
                names.push(n.to_string());
                names.len() - 1
            }
        };
        let sky = index(&self.environment.light_group);
        let sun = index(self.sun.as_ref().map_or(SUN, |s| s.light_group.as_str()));
        let lights: Vec<usize> = self.light.iter().map(|l| index(&l.light_group)).collect();
        if self.light.is_empty() {
            index(LIGHTS);
        }
        let volumes = std::iter::once(&self.volume)
            .chain(&self.instances)
            .map(|v| v.light_group.as_deref().map(&mut index))
            .collect();
        ShotLightGroups {
            names,
            sky,
            sun,
            lights,
            volumes,
        }
    }
}
