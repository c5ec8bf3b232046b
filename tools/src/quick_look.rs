//! A shot for a volume alone: `plume render cache.vdb` (as OpenVDB's `vdb_render` renders a
//! file without a scene), so that a cache can be looked at before anyone writes a shot.
//!
//! The shot is TOML text, parsed and checked like a file's, so `--set` edits it and the EXR's
//! `plume/shot` attribute holds it, ready to be saved and refined. What it picks:
//! - **Extinction** for [`PEAK_COLLISIONS`] expected collisions per voxel edge at the densest
//!   voxel: the same measure of optical thickness the kd-tree is built for, so a thin cache
//!   and a dense one both render as smoke rather than as a haze or a solid; a fire's soot
//!   [`FIRE_PEAK_COLLISIONS`], so that its flames show through.
//! - **Fire** when the flame channel has values above Blender's cutoff (0.01): blackbody
//!   emission by Blender's mapping, stretched so that the hottest flame is 3000 K and as
//!   bright as flame 1 ([`flame_mapping`]), sooty albedo, a dim sky and a weak sun, as the
//!   shipped fire shot; otherwise smoke under a sun and a sky.
//! - **Camera**: a little above the centre of the voxels that hold anything, far enough
//!   that their box fills the frame with a margin; the image keeps the box's aspect. The up
//!   axis is the cache's ([`Up`]): z for Mantaflow's caches (Blender's convention), looking
//!   along +y; y for other OpenVDB files (Houdini's and OpenVDB's `vdb_render`'s), looking
//!   along −z.

use std::fmt::Write as _;
use std::path::Path;

use glam::{DVec3, IVec3};
use volume_core::{ChannelKind, Volume};

/// Expected collisions per voxel edge at the densest voxel of smoke.
pub const PEAK_COLLISIONS: f64 = 3.0;

/// The same for the soot of a fire, thinner so that the flames inside it show.
pub const FIRE_PEAK_COLLISIONS: f64 = 1.0;

/// Values at or below this do not count towards the framed box (nor as flame).
const EMPTY: f32 = 0.01;

/// Vertical field of view, degrees.
const FOV: f64 = 30.0;

/// What the quick look found in the volume.
#[derive(Debug, Clone, PartialEq)]
pub struct Look {
    /// World box of the voxels above [`EMPTY`] (of the reference channel's peak, and of the
    /// flame).
    pub lo: DVec3,
    pub hi: DVec3,
    /// The densest voxel of the extinction (density, else flame).
    pub peak: f32,
    /// The shortest voxel edge, world units.
    pub voxel: f64,
    /// Whether the flame channel holds fire.
    pub fire: bool,
    /// The flame channel's largest value (0 without one).
    pub flame_peak: f32,
}

/// The box, peak and fire of `volume`, or why it cannot be looked at.
pub fn look(volume: &Volume) -> Result<Look, String> {
    let reference = volume
        .reference()
        .ok_or("it has neither a density nor a flame channel")?;
    let peak = reference
        .active_voxels_iter()
        .fold(0.0f32, |m, (_, v)| m.max(v[0]));
    if peak <= 0.0 {
        return Err("it holds no value above 0".into());
    }
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    let off = volume.center().offset() - 0.5;
    // The world box of `c`'s voxels above `floor`, corner to corner; whether there was one.
    let mut cover = |c: &volume_core::Channel, floor: f32| {
        let t = c.transform();
        let mut any = false;
        for (v, _) in c.active_voxels_iter().filter(|(_, x)| x[0] > floor) {
            any = true;
            for k in 0..8 {
                let corner = v + IVec3::new(k & 1, (k >> 1) & 1, (k >> 2) & 1);
                let p = t.index_to_world(corner.as_dvec3() + off);
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        any
    };
    cover(reference, EMPTY * peak);
    let flame = volume.channel(ChannelKind::Flame);
    let fire = reference.kind() == ChannelKind::Density && flame.is_some_and(|f| cover(f, EMPTY));
    let flame_peak = flame.map_or(0.0, |f| {
        f.active_voxels_iter()
            .fold(0.0f32, |m, (_, v)| m.max(v[0]))
            .min(1.0)
    });
    Ok(Look {
        lo,
        hi,
        peak,
        voxel: reference.transform().min_voxel_edge(),
        fire,
        flame_peak,
    })
}

/// Blender's flame-to-kelvin mapping at its defaults (flame 0 and flame 1), and the
/// luminance per metre the quick look gives its hottest flame.
const FLAME_KELVIN: (f64, f64) = (1500.0, 3000.0);
const FLAME_INTENSITY: f64 = 8.0;

/// The fire's `temperature_max` and `intensity`: Blender's mapping stretched so that the
/// frame's hottest flame is the 3000 K that flame 1 is, as bright as flame 1 would be, so
/// that a frame whose flame peaks at 0.69 (the explosion's) does not render as a dull red
/// glow. The extinction is normalised by the peak density the same way. Under the shot's
/// mantaflow model ε = intensity · flame · B(T) / Y(B(temperature_max)), so the peak's
/// luminance stays `FLAME_INTENSITY` when intensity = FLAME_INTENSITY ·
/// Y(B(temperature_max)) / (peak · Y(B(3000 K))).
pub fn flame_mapping(look: &Look) -> (f64, f64) {
    let (t0, t1) = FLAME_KELVIN;
    let peak = f64::from(look.flame_peak).clamp(0.05, 1.0);
    let t_max = t0 + (t1 - t0) / peak;
    // Y(B(T)) up to a constant: Blackbody scales Planck's law to luminance 1.
    let y = |t: f64| {
        let t = t as f32;
        f64::from(integrator::spectrum::planck(555.0, t))
            / f64::from(integrator::spectrum::Blackbody::new(t, 1.0).at(555.0))
    };
    (t_max, FLAME_INTENSITY * y(t_max) / (peak * y(t1)))
}

/// The asset metadata that says where its frame came from: [`ORIGIN_MANTAFLOW`] or
/// [`ORIGIN_OPENVDB`] (`plume convert` writes it).
pub const ORIGIN_KEY: &str = "source_origin";
/// [`ORIGIN_KEY`] of an asset converted from a Mantaflow cache.
pub const ORIGIN_MANTAFLOW: &str = "mantaflow";
/// [`ORIGIN_KEY`] of an asset converted from any other OpenVDB file.
pub const ORIGIN_OPENVDB: &str = "openvdb";

/// Which world axis is up in a cache, and so where the quick look's camera stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Up {
    /// Blender and Mantaflow: z up; the camera looks along +y.
    Z,
    /// Houdini, EmberGen and OpenVDB's own tools: y up; the camera looks along −z.
    Y,
}

impl Up {
    /// The up axis of the OpenVDB file at `file`, opened to tell its origin
    /// ([`crate::frame::is_mantaflow`]): what an asset converted before [`ORIGIN_KEY`]
    /// existed takes from its `source.*` file. A frame being loaded gets its origin from the
    /// reader ([`crate::frame::ChannelSource::mantaflow`]) instead.
    pub fn of_vdb(file: &Path) -> Up {
        Up::of_origin(crate::frame::is_mantaflow(file))
    }

    /// z for a Mantaflow cache, y for any other OpenVDB file.
    pub fn of_origin(mantaflow: bool) -> Up {
        if mantaflow {
            Up::Z
        } else {
            Up::Y
        }
    }

    /// (right, up, forward): the camera's axes in the world.
    fn axes(self) -> (DVec3, DVec3, DVec3) {
        match self {
            Up::Z => (DVec3::X, DVec3::Z, DVec3::Y),
            Up::Y => (DVec3::X, DVec3::Y, DVec3::NEG_Z),
        }
    }

    /// `z up` or `y up`.
    pub fn label(self) -> &'static str {
        match self {
            Up::Z => "z up",
            Up::Y => "y up",
        }
    }
}

/// The extinction per density unit for [`PEAK_COLLISIONS`] per voxel edge at the peak.
pub fn sigma_t(look: &Look) -> f64 {
    peak_collisions(look) / (f64::from(look.peak) * look.voxel)
}

/// [`PEAK_COLLISIONS`], or [`FIRE_PEAK_COLLISIONS`] for a fire.
pub fn peak_collisions(look: &Look) -> f64 {
    if look.fire {
        FIRE_PEAK_COLLISIONS
    } else {
        PEAK_COLLISIONS
    }
}

/// The quick look's shot for the volume in `file`, as TOML: `out/STEM.exr` and `.png`
/// relative to where it is parsed.
pub fn shot_text(file: &Path, volume: &Volume, look: &Look, up: Up) -> String {
    let sigma_t = sigma_t(look);
    let centre = 0.5 * (look.lo + look.hi);
    let (right, upward, forward) = up.axes();
    let extent = 0.5 * (look.hi - look.lo);
    // The box's half extents across the image, up it, and along the view.
    let half = DVec3::new(
        extent.dot(right).abs(),
        extent.dot(forward).abs(),
        extent.dot(upward).abs(),
    );
    let aspect = (half.x / half.z.max(1e-9)).clamp(0.5, 2.0);
    let height = 400u32;
    let width = ((f64::from(height) * aspect / 8.0).round() as u32 * 8).max(8);
    // Far enough that the box's near face fits: its width in the horizontal field, its
    // height in the vertical one; 15% margin.
    let tan_half = (0.5 * FOV).to_radians().tan();
    let fit = (half.x / (tan_half * aspect)).max(half.z / tan_half);
    let distance = 1.15 * fit + half.y;
    let elevation = 10f64.to_radians();
    let eye = centre + distance * (elevation.sin() * upward - elevation.cos() * forward);
    let stem = file
        .file_stem()
        .map_or("volume".into(), |s| s.to_string_lossy().into_owned());
    let center = volume.center().name();
    let v3 = |v: DVec3| format!("[{:.4}, {:.4}, {:.4}]", v.x, v.y, v.z);
    let mut t = String::new();
    // Writing to a String cannot fail.
    let _ = writeln!(
        t,
        "# plume's quick look at {file}: peak {peak}, voxel {voxel:.4}\n\
         [volume]\nfile = {file_toml}\nstructure = \"kdtree\"\nvoxel_center = \"{center}\"\n\n\
         [medium]\nsigma_t = {sigma_t:.4}  # {collisions} collisions per voxel at the peak\n\
         albedo = {albedo}\ng = 0.3\n",
        file = file.display(),
        file_toml = toml_string(&file.display().to_string()),
        peak = look.peak,
        voxel = look.voxel,
        albedo = if look.fire { 0.5 } else { 0.9 },
        collisions = peak_collisions(look),
    );
    if look.fire {
        let (t_max, intensity) = flame_mapping(look);
        let _ = writeln!(
            t,
            "[emission]\nintensity = {intensity:.3}\ntemperature_max = {t_max:.1}  \
             # the peak flame {peak:.3} at {hot} K\n",
            peak = look.flame_peak,
            hot = FLAME_KELVIN.1,
        );
    }
    let _ = writeln!(
        t,
        "[camera]\neye = {eye}\nlook_at = {at}\nup = {up}  # {up_label}\nfov = {FOV}\n\
         width = {width}\nheight = {height}\n\n\
         [render]\nspp = 32\nseed = 1\nwavelengths = 4\n\n\
         [environment]\nintensity = {sky}\n\n\
         [sun]\ndirection = {sun_dir}\nintensity = {sun}\n\n\
         [output]\nexr = {exr}\npng = {png}",
        eye = v3(eye),
        at = v3(centre),
        up = v3(upward),
        // From the right, above, and a little from behind the camera.
        sun_dir = v3(0.8 * right + 0.6 * upward - 0.3 * forward),
        up_label = up.label(),
        sky = if look.fire { 0.03 } else { 0.25 },
        sun = if look.fire { 0.6 } else { 4.0 },
        exr = toml_string(&format!("out/{stem}.exr")),
        png = toml_string(&format!("out/{stem}.png")),
    );
    t
}

/// `s` as a TOML basic string.
fn toml_string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}
