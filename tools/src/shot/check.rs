//! A shot's rules, each named by its dotted key, and where in the file a key is set.

use super::{
    CameraSection, EmissionSection, EnvironmentSection, HoldoutSection, MediumSection,
    MotionBlurSection, OutputSection, RenderSection, Shot, SpectrumValue,
};

impl Shot {
    /// The first of the shot's rules it breaks, as a message that starts with the key's dotted
    /// name (`medium.g must lie in (−1, 1)`; `light 2: radius …` and `instance 1: scale …` for
    /// an array table's entry), which [`locate`] and [`locate_in`] find in the file.
    pub(super) fn check(&self) -> Result<(), String> {
        medium(&self.medium)?;
        camera(&self.camera)?;
        render(&self.render)?;
        output(&self.output)?;
        lights(self)?;
        if let Some(e) = &self.emission {
            emission(e, &self.render.tracking)?;
        }
        if let Some(mb) = &self.motion_blur {
            motion_blur(mb)?;
        }
        if let Some(h) = &self.holdout {
            holdout(h, &self.environment)?;
        }
        volumes(self)
    }
}

/// `[medium]`: a sigma_t (with an albedo) or sigma_a and sigma_s, each finite and ≥ 0, an
/// albedo in [0, 1], spectrum tables that parse, g in (−1, 1) and the channel weights ≥ 0.
fn medium(m: &MediumSection) -> Result<(), String> {
    let finite = |v: &Option<SpectrumValue>| {
        v.as_ref()
            .is_none_or(|v| v.values().iter().all(|x| x.is_finite() && *x >= 0.0))
    };
    match (&m.sigma_t, &m.sigma_a, &m.sigma_s) {
        (Some(_), None, None) => {}
        (None, Some(_), Some(_)) if m.albedo.is_none() => {}
        _ => {
            return Err(
                "medium needs sigma_t (with an optional albedo) or sigma_a and sigma_s".into(),
            )
        }
    }
    for (key, v) in [
        ("medium.sigma_t", &m.sigma_t),
        ("medium.sigma_a", &m.sigma_a),
        ("medium.sigma_s", &m.sigma_s),
    ] {
        if !finite(v) {
            return Err(format!("{key} must be finite and ≥ 0"));
        }
    }
    if !m
        .albedo
        .as_ref()
        .is_none_or(|v| v.values().iter().all(|x| (0.0..=1.0).contains(x)))
    {
        return Err("medium.albedo must lie in [0, 1]".into());
    }
    if m.coefficients().is_none() {
        return Err(
            "medium: a spectrum table needs as many values as increasing wavelengths (nm)".into(),
        );
    }
    if !(m.g > -1.0 && m.g < 1.0) {
        return Err("medium.g must lie in (−1, 1)".into());
    }
    if !non_negative(m.flame_density) {
        return Err("medium.flame_density must be ≥ 0".into());
    }
    if !non_negative(m.smoke_density) {
        return Err("medium.smoke_density must be ≥ 0".into());
    }
    Ok(())
}

/// `[camera]`: its size, filter, field of view, a frame its vectors define, the crop, the
/// lens and the shutter.
fn camera(c: &CameraSection) -> Result<(), String> {
    for (key, n) in [("camera.width", c.width), ("camera.height", c.height)] {
        if !(1..=super::camera::MAX_FILM_SIDE).contains(&n) {
            return Err(format!(
                "{key} must be 1 … {} pixels",
                super::camera::MAX_FILM_SIDE
            ));
        }
    }
    if !["box", "gaussian"].contains(&c.filter.as_str()) {
        return Err("camera.filter must be box or gaussian".into());
    }
    if !(c.filter_sigma > 0.0 && c.filter_sigma <= 4.0) {
        return Err("camera.filter_sigma must lie in (0, 4] pixels".into());
    }
    if !(c.fov > 0.0 && c.fov < 180.0) {
        return Err("camera.fov must lie in (0, 180) degrees".into());
    }
    for (key, v) in [
        ("camera.eye", c.eye),
        ("camera.look_at", c.look_at),
        ("camera.up", c.up),
    ] {
        if !v.iter().all(|x| x.is_finite()) {
            return Err(format!("{key} must be three finite numbers"));
        }
    }
    // A view with no direction, or an up along it, has no camera frame.
    let view = glam::DVec3::from(c.look_at) - glam::DVec3::from(c.eye);
    if view.length() == 0.0 {
        return Err("camera.look_at equals camera.eye: the camera looks nowhere".into());
    }
    if view.normalize().cross(glam::DVec3::from(c.up)).length() < 1e-9 {
        return Err("camera.up is zero or along the view (look_at − eye)".into());
    }
    if let Some([x0, y0, x1, y1]) = c.crop {
        if !(x0 < x1 && x1 <= c.width && y0 < y1 && y1 <= c.height) {
            return Err("camera.crop must be [x0, y0, x1, y1] pixels with x0 < x1 ≤ camera.width and y0 < y1 ≤ camera.height".into());
        }
    }
    if !c.shift.iter().all(|s| s.is_finite()) {
        return Err("camera.shift must be two finite numbers (of the image's longer side)".into());
    }
    if !(c.aperture_radius.is_finite() && c.aperture_radius >= 0.0) {
        return Err("camera.aperture_radius must be ≥ 0 world units (0: a pinhole)".into());
    }
    if c.aperture_blades == 1 || c.aperture_blades == 2 {
        return Err("camera.aperture_blades must be 0 (a round aperture) or 3 or more".into());
    }
    if !c.aperture_rotation.is_finite() {
        return Err("camera.aperture_rotation must be a finite number of degrees".into());
    }
    if c.focus_distance
        .is_some_and(|f| !(f.is_finite() && f > 0.0))
    {
        return Err("camera.focus_distance must be > 0 world units".into());
    }
    if !volume_core::temporal::valid_shutter(c.shutter) {
        return Err(
            "camera.shutter must be [open, close] with open ≤ close, within ±1 frame".into(),
        );
    }
    Ok(())
}

/// `[render]`: the sample counts, the adaptive threshold, the wavelengths and every
/// estimator's name.
fn render(r: &RenderSection) -> Result<(), String> {
    if let Some(t) = r.time_limit {
        if !positive(t) {
            return Err("render.time_limit must be a positive number of seconds".into());
        }
    }
    if r.spp == 0 {
        return Err("render.spp must be at least 1".into());
    }
    if !non_negative(r.noise_threshold) {
        return Err("render.noise_threshold must be ≥ 0 (0: no adaptive sampling)".into());
    }
    // (That it is at most render.spp is checked at render time, after --spp.)
    if r.noise_threshold > 0.0 && r.min_spp < 2 {
        return Err("render.min_spp must be at least 2".into());
    }
    if ![1, 4, 8].contains(&r.wavelengths) {
        return Err("render.wavelengths must be 1, 4 or 8".into());
    }
    if !["delta", "regular"].contains(&r.tracking.as_str()) {
        return Err("render.tracking must be delta or regular".into());
    }
    if ![
        "ratio",
        "residual_minorant",
        "residual_mean",
        "track_length",
    ]
    .contains(&r.transmittance.as_str())
    {
        return Err(
            "render.transmittance must be ratio, residual_minorant, residual_mean or track_length"
                .into(),
        );
    }
    if !["analog", "forced"].contains(&r.camera_rays.as_str()) {
        return Err("render.camera_rays must be auto, analog or forced".into());
    }
    if !["weight", "event"].contains(&r.absorption.as_str()) {
        return Err("render.absorption must be weight or event".into());
    }
    if !["delta", "decomposition"].contains(&r.free_flight.as_str()) {
        return Err("render.free_flight must be delta or decomposition".into());
    }
    if !["history", "max", "hero"].contains(&r.spectral.as_str()) {
        return Err("render.spectral must be history, max or hero".into());
    }
    if !["nee", "equiangular"].contains(&r.light_sampling.as_str()) {
        return Err("render.light_sampling must be nee or equiangular".into());
    }
    Ok(())
}

/// `[output]`: the exposure, the EXR's compression and colour space, the deep slabs.
fn output(o: &OutputSection) -> Result<(), String> {
    if !o.exposure.is_finite() {
        return Err("output.exposure must be a finite number of stops".into());
    }
    if integrator::film::ExrCompression::from_name(&o.compression).is_none() {
        return Err("output.compression must be zip, piz, rle or none".into());
    }
    if !["srgb", "acescg"].contains(&o.colorspace.as_str()) {
        return Err("output.colorspace must be srgb or acescg".into());
    }
    let most = integrator::deep::DeepSlabs::MAX;
    if !(1..=most).contains(&o.deep_slabs) {
        return Err(format!("output.deep_slabs must be 1 to {most}"));
    }
    Ok(())
}

/// Whether `name` can prefix a light group's channels: letters, digits and `_`, and not
/// `emission` (the emission AOV's).
fn light_group_name(name: &str) -> bool {
    !name.is_empty()
        && name != "emission"
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

const LIGHT_GROUP_RULE: &str =
    "must be letters, digits and _ (the prefix of its AOV's channels), not emission";

/// `[environment]`, `[sun]` and each `[[light]]`, and their light groups.
fn lights(shot: &Shot) -> Result<(), String> {
    if !light_group_name(&shot.environment.light_group) {
        return Err(format!("environment.light_group {LIGHT_GROUP_RULE}"));
    }
    if let Some(s) = &shot.sun {
        if !light_group_name(&s.light_group) {
            return Err(format!("sun.light_group {LIGHT_GROUP_RULE}"));
        }
    }
    for (n, l) in shot.light.iter().enumerate() {
        if !light_group_name(&l.light_group) {
            return Err(format!("light {}: light_group {LIGHT_GROUP_RULE}", n + 1));
        }
    }
    // Volume n as its errors name it: `volume`, then `instance 1`, ….
    let label = |n: usize| {
        if n == 0 {
            "volume".to_string()
        } else {
            format!("instance {n}")
        }
    };
    for (n, v) in std::iter::once(&shot.volume)
        .chain(&shot.instances)
        .enumerate()
    {
        let Some(name) = &v.light_group else {
            continue;
        };
        let what = label(n);
        let dot = if n == 0 { "." } else { ": " };
        if !light_group_name(name) {
            return Err(format!("{what}{dot}light_group {LIGHT_GROUP_RULE}"));
        }
        if shot.emission.is_none() {
            return Err(format!(
                "{what}{dot}light_group {name:?} names the group of the volume's emission, \
                 but the shot has no [emission]"
            ));
        }
    }
    let max = integrator::light_groups::MAX_LIGHT_GROUPS;
    let groups = shot.light_groups();
    let names = &groups.names;
    // The first light, then volume, of a group past the last that fits (the environment's
    // and the sun's come first).
    let of_light =
        (groups.lights.iter().enumerate()).map(|(n, &g)| (g, format!("light {}", n + 1)));
    let of_volume =
        (groups.volumes.iter().enumerate()).filter_map(|(n, g)| g.map(|g| (g, label(n))));
    if let Some((g, what)) = of_light.chain(of_volume).find(|&(g, _)| g >= max) {
        return Err(format!(
            "{what}: light_group {:?} is the shot's light group {}: plume renders at most \
             {max} ({})",
            names[g],
            g + 1,
            names.join(", ")
        ));
    }
    // The scattering AOVs' channels beside the light groups' (when both are written).
    let aovs = integrator::render::scattering_aovs(shot.output.scattering);
    if let Some(name) = names.iter().find(|n| aovs.contains(&n.as_str())) {
        if shot.output.light_groups {
            return Err(format!(
                "light group {name:?}: output.scattering writes the AOV {name}.R/G/B; name \
                 the group otherwise"
            ));
        }
    }
    if !non_negative(shot.environment.map_intensity) {
        return Err("environment.map_intensity must be ≥ 0".into());
    }
    if !shot.environment.map_rotation.is_finite() {
        return Err("environment.map_rotation must be a finite number of degrees".into());
    }
    if !non_negative(shot.environment.intensity) {
        return Err("environment.intensity must be ≥ 0".into());
    }
    if let Some(s) = &shot.sun {
        if !non_negative(s.intensity) {
            return Err("sun.intensity must be finite and ≥ 0".into());
        }
        if !positive(s.temperature) {
            return Err("sun.temperature must be finite and > 0 K".into());
        }
        if !s.direction.iter().all(|x| x.is_finite()) {
            return Err("sun.direction must be three finite numbers".into());
        }
        if s.direction.iter().all(|&x| x == 0.0) {
            return Err("sun.direction must not be zero (it points towards the sun)".into());
        }
        if !(0.0..=90.0).contains(&s.angular_radius) {
            return Err("sun.angular_radius must lie in [0, 90] degrees".into());
        }
    }
    for (n, l) in shot.light.iter().enumerate() {
        let n = n + 1;
        if !l.position.iter().all(|x| x.is_finite()) {
            return Err(format!("light {n}: position must be three finite numbers"));
        }
        for (key, ok, rule) in [
            ("intensity", non_negative(l.intensity), "finite and ≥ 0"),
            ("radius", non_negative(l.radius), "finite and ≥ 0"),
            ("temperature", positive(l.temperature), "finite and > 0 K"),
        ] {
            if !ok {
                return Err(format!("light {n}: {key} must be {rule}"));
            }
        }
    }
    Ok(())
}

/// `[emission]`: its numbers, model and estimator, which must suit `tracking`.
fn emission(e: &EmissionSection, tracking: &str) -> Result<(), String> {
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
            return Err(format!("emission.{key} must be {rule}"));
        }
    }
    if !["mantaflow", "physical"].contains(&e.model.as_str()) {
        return Err("emission.model must be mantaflow or physical".into());
    }
    for (key, ok) in [
        ("flame_cutoff", e.flame_cutoff.is_finite()),
        ("temperature_offset", e.temperature_offset.is_finite()),
        ("temperature_scale", e.temperature_scale.is_finite()),
        ("temperature_cutoff", e.temperature_cutoff.is_finite()),
    ] {
        if !ok {
            return Err(format!("emission.{key} must be finite"));
        }
    }
    if !non_negative(e.normalize_at) {
        return Err("emission.normalize_at must be finite and ≥ 0 K (0: absolute Planck)".into());
    }
    if !non_negative(e.near_field) {
        return Err(format!(
            "emission.near_field = {}: expected a finite distance ≥ 0 in voxel edges",
            e.near_field
        ));
    }
    let line = e.estimator.starts_with("line");
    if !["collision", "nee", "fnee", "line", "line_nee", "line_fnee"]
        .contains(&e.estimator.as_str())
    {
        return Err(
            "emission.estimator must be auto, collision, nee, fnee, line, line_nee or line_fnee"
                .into(),
        );
    }
    if line != (tracking == "regular") {
        return Err(String::from(if line {
            "emission.estimator line, line_nee and line_fnee integrate along regular tracking's flights: set render.tracking = \"regular\""
        } else {
            "emission.estimator collision, nee and fnee gather emission by delta tracking: set render.tracking = \"delta\" (or use line, line_nee, line_fnee)"
        }));
    }
    Ok(())
}

/// `[motion_blur]`: its mode, sub-frames, tolerance and time per frame.
fn motion_blur(mb: &MotionBlurSection) -> Result<(), String> {
    if !["eulerian", "advected", "interpolated"].contains(&mb.mode.as_str()) {
        return Err("motion_blur.mode must be eulerian, advected or interpolated".into());
    }
    if !(2..=1024).contains(&mb.sub_frames) {
        return Err("motion_blur.sub_frames must be 2 to 1024".into());
    }
    if !(mb.tolerance.is_finite() && (0.0..1.0).contains(&mb.tolerance)) {
        return Err("motion_blur.tolerance must be in [0, 1)".into());
    }
    if !positive(mb.time_per_frame) {
        return Err("motion_blur.time_per_frame must be a positive number".into());
    }
    Ok(())
}

/// `[volume]` and each `[[instance]]`: lookup, voxel centre, grids, placement, per-volume
/// overrides and structure.
fn volumes(shot: &Shot) -> Result<(), String> {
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
            return Err(format!(
                "{} must be auto, trilinear or nearest",
                key("lookup")
            ));
        }
        if !["auto", "cell", "index"].contains(&v.voxel_center.as_str()) {
            return Err(format!(
                "{} must be auto, cell or index",
                key("voxel_center")
            ));
        }
        if let Some(k) = v
            .grids
            .keys()
            .find(|k| volume_core::ChannelKind::from_name(k).is_none())
        {
            return Err(format!(
                "{} names an unknown channel '{k}' (density, temperature, flame, velocity)",
                key("grids")
            ));
        }
        let (linear, t) = v.placement();
        if !(linear.is_finite() && t.is_finite() && linear.determinant().abs() > 1e-12) {
            return Err(format!(
                "{} must be finite and non-zero (with rotate and translate)",
                key("scale")
            ));
        }
        if !non_negative(v.density_scale) {
            return Err(format!("{} must be ≥ 0", key("density_scale")));
        }
        if v.g.is_some_and(|g| !(g > -1.0 && g < 1.0)) {
            return Err(format!("{} must lie in (−1, 1)", key("g")));
        }
        if v.albedo.as_ref().is_some_and(|a| {
            a.values().iter().any(|x| !(0.0..=1.0).contains(x)) || a.coefficient(true).is_none()
        }) {
            return Err(format!("{} must lie in [0, 1]", key("albedo")));
        }
        if !["global", "supervoxel", "kdtree"].contains(&v.structure.as_str()) {
            return Err(format!(
                "{} must be global, supervoxel or kdtree",
                key("structure")
            ));
        }
    }
    Ok(())
}

/// Where `key` (`table.key`, or a top-level `key`) is set in TOML `text`: its 1-based line
/// and column, or `None` when the file leaves it at its default (or uses inline tables).
pub(super) fn locate(text: &str, key: &str) -> Option<(usize, usize)> {
    let (table, leaf) = key.rsplit_once('.').unwrap_or(("", key));
    locate_in(text, table, 1, leaf)
}

/// Where `leaf` is set in the `nth` (1-based) table named `table` (`[table]` or an array
/// `[[table]]` entry); for a leaf left at its default, the table's header.
pub(super) fn locate_in(text: &str, table: &str, nth: usize, leaf: &str) -> Option<(usize, usize)> {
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

/// `[holdout]`: a known measure, and a camera that does not see the environment (the plate
/// is the background).
fn holdout(h: &HoldoutSection, e: &EnvironmentSection) -> Result<(), String> {
    if !["planar", "distance"].contains(&h.measure.as_str()) {
        return Err("holdout.measure must be planar or distance".into());
    }
    if h.channel.is_empty() {
        return Err("holdout.channel must be auto or a channel's name".into());
    }
    if e.visible_to_camera {
        return Err(
            "holdout.depth composites the volume into a plate, which is the background: set \
             environment.visible_to_camera = false (the environment still lights the volume)"
                .into(),
        );
    }
    Ok(())
}
