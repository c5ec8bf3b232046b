//! `plume info SHOT.toml`: what a shot will render, without rendering it — its volumes and
//! their light groups, the frame and its sampling, the lights, the holdout, the outputs
//! and the memory the film will take — after the checks `plume render` makes before it
//! reads any volume. `--shot` prints its every setting, defaults included.

use std::path::Path;

use serde::Serialize;

use plume_cli::inputs::tidy;
use plume_cli::shot::{Shot, VolumeSection};

/// One volume of a shot as `--json` prints it.
#[derive(Serialize)]
pub(super) struct VolumeJson {
    /// As the shot resolves it (relative to the shot file's folder).
    file: String,
    structure: String,
    /// The light group its emission goes to (`null`: the emission AOV).
    light_group: Option<String>,
}

/// One shot as `--json` prints it.
#[derive(Serialize)]
pub(super) struct ShotJson {
    path: String,
    volumes: Vec<VolumeJson>,
    width: u32,
    height: u32,
    /// `[x0, y0, x1, y1)`, or null for the whole frame.
    crop: Option<[u32; 4]>,
    spp: u32,
    wavelengths: u32,
    tracking: String,
    /// `null` when the shot does not emit.
    emission_estimator: Option<String>,
    /// The light groups in the order of their AOVs (written with `output.light_groups`).
    light_groups: Vec<String>,
    /// The scattering AOVs it writes (`output.scattering`; none without).
    scattering: Vec<String>,
    /// `motion_blur.mode`, or null without motion blur.
    motion_blur: Option<String>,
    /// The holdout's depth pass, or null.
    holdout: Option<String>,
    exr: String,
    png: Option<String>,
    /// The deep EXR (`output.deep`), or null.
    deep: Option<String>,
    /// Its slabs of camera depth (0 without one).
    deep_slabs: u32,
    /// About the most memory the render will hold (the check `plume render` makes; with
    /// deep output, as if every ray crossed every slab: `plume render --check` gives the
    /// figure for the slabs its volumes can fill).
    film_bytes: u64,
    /// Every setting, defaults included: a shot file (`plume info --shot`).
    settings: String,
}

/// Whether `path` names a shot (a `.toml` file).
pub(super) fn is_shot(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"))
}

/// The shot at `path`, loaded and checked as `plume render` loads it; the error names the
/// file and what is wrong.
pub(super) fn load(path: &Path) -> Result<Shot, String> {
    Shot::load(path).map_err(|e| e.to_string())
}

fn volumes(s: &Shot) -> impl Iterator<Item = &VolumeSection> {
    std::iter::once(&s.volume).chain(&s.instances)
}

pub(super) fn to_json(path: &Path, s: &Shot) -> ShotJson {
    ShotJson {
        path: path.display().to_string(),
        volumes: volumes(s)
            .map(|v| VolumeJson {
                file: tidy(&v.file).display().to_string(),
                structure: v.structure.clone(),
                light_group: v.light_group.clone(),
            })
            .collect(),
        width: s.camera.width,
        height: s.camera.height,
        crop: s.camera.crop,
        spp: s.render.spp,
        wavelengths: s.render.wavelengths,
        tracking: s.render.tracking.clone(),
        emission_estimator: s.emission.as_ref().map(|e| e.estimator.clone()),
        light_groups: s.light_groups().names,
        scattering: integrator::render::scattering_aovs(s.output.scattering)
            .iter()
            .map(|n| n.to_string())
            .collect(),
        motion_blur: s.motion_blur.as_ref().map(|m| m.mode.clone()),
        holdout: s
            .holdout
            .as_ref()
            .map(|h| tidy(&h.depth).display().to_string()),
        exr: tidy(&s.output.exr).display().to_string(),
        png: s.output.png.as_ref().map(|p| tidy(p).display().to_string()),
        deep: s
            .output
            .deep
            .as_ref()
            .map(|p| tidy(p).display().to_string()),
        deep_slabs: s.deep_slabs(),
        film_bytes: s.film_bytes(),
        settings: s.rendered_settings(),
    }
}

/// The shot's lines: what it renders, and with `metadata` its every setting.
pub(super) fn print(path: &Path, s: &Shot, metadata: bool) {
    let n = 1 + s.instances.len();
    println!(
        "{}  (a shot: {n} volume{})",
        path.display(),
        if n == 1 { "" } else { "s" }
    );
    for v in volumes(s) {
        let group = v.light_group.as_ref().map_or(String::new(), |g| {
            format!(", its emission in light group {g}")
        });
        println!(
            "  volume {} ({}{group})",
            tidy(&v.file).display(),
            v.structure
        );
    }
    let c = &s.camera;
    let crop = c.crop.map_or(String::new(), |[a, b, x, y]| {
        format!(", pixels [{a}, {b}, {x}, {y}) of it")
    });
    let emission = s
        .emission
        .as_ref()
        .map_or(String::new(), |e| format!(", {} emission", e.estimator));
    println!(
        "  {}x{}{crop} at {} spp, {} wavelengths, {} tracking{emission}",
        c.width, c.height, s.render.spp, s.render.wavelengths, s.render.tracking
    );
    let mut lights = vec![format!("sky {}", s.environment.intensity)];
    if let Some(m) = &s.environment.map {
        lights.push(format!("map {}", tidy(m).display()));
    }
    if let Some(sun) = &s.sun {
        lights.push(format!("sun {} ({} K)", sun.intensity, sun.temperature));
    }
    if !s.light.is_empty() {
        lights.push(format!("{} point or sphere lights", s.light.len()));
    }
    let groups = if s.output.light_groups {
        format!("; light groups {}", s.light_groups().names.join(" "))
    } else {
        String::new()
    };
    let scattering = match integrator::render::scattering_aovs(s.output.scattering) {
        [] => String::new(),
        aovs => format!("; scattering AOVs {}", aovs.join(" ")),
    };
    println!("  lights: {}{groups}{scattering}", lights.join(", "));
    if let Some(m) = &s.motion_blur {
        let [open, close] = s.camera.shutter;
        println!(
            "  motion blur: {} over the shutter [{open}, {close}] frames",
            m.mode
        );
    }
    if let Some(h) = &s.holdout {
        println!(
            "  held out by {} ({}, {})",
            tidy(&h.depth).display(),
            h.channel,
            h.measure
        );
    }
    let png = s
        .output
        .png
        .as_ref()
        .map_or(String::new(), |p| format!(" and {}", tidy(p).display()));
    let deep = s.output.deep.as_ref().map_or(String::new(), |p| {
        format!(
            ", {} (deep, {} slabs)",
            tidy(p).display(),
            s.output.deep_slabs
        )
    });
    // The deep slabs as if every ray crossed them all: which of them the volumes can fill
    // is known once they are read.
    let deep_bytes = match s.film_bytes() - s.flat_film_bytes() {
        0 => String::new(),
        d => format!(
            ", and its deep slabs at most {} (plume render --check counts those its volumes \
             can fill)",
            plume_cli::memory::shown(d)
        ),
    };
    println!(
        "  writes {}{deep}{png}; the film needs about {}{deep_bytes}",
        tidy(&s.output.exr).display(),
        plume_cli::memory::shown(s.flat_film_bytes())
    );
    if metadata {
        println!("  its settings (plume info --shot prints them alone):");
        for line in s.rendered_settings().lines() {
            println!("    {line}");
        }
    } else {
        println!(
            "  its settings, defaults included: plume info --shot {}",
            path.display()
        );
    }
}
