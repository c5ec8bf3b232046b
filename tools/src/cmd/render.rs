//! `plume render SHOT.toml`: render a volume to EXR (+ PNG preview) with a summary line.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use glam::DVec3;
use integrator::camera::Camera;
use integrator::emitters::EmissionSampler;
use integrator::light::{Environment, PointLight, Sun};
use integrator::motion::Motion;
use integrator::phase::HenyeyGreenstein;
use integrator::render::{
    render, render_for, Absorption, ChromaticFlights, Emission, EmissionEstimator, EmissionWeight,
    Filter, Instance, Medium, Scene, Settings, Stats, Temperature, Tracking,
};
use integrator::track::{Control, EventProbabilities, Transmittance};
use volume_core::bounds::CellBounds;
use volume_core::temporal::{
    advect_channels, interpolate_channels, AdvectSettings, TemporalSet, Tolerance,
};
use volume_core::walk::{GlobalBound, KdParams, KdTree, Structure, SuperVoxelGrid, VoxelGrid};
use volume_core::{Asset, ChannelKind, Mix, Volume, VoxelCenter};

use super::CmdError;
use plume_cli::frame::{load_frame, FrameSettings};
use plume_cli::quick_look::Up;
use plume_cli::shot::{Shot, VolumeSection};

#[derive(clap::Args)]
pub struct Args {
    /// The shot file (TOML); or a `.vdb` frame or `.plume` asset alone, for a quick look
    /// (an extinction from its peak density, fire if it has flames, a camera framing it;
    /// change camera.width and camera.height together, as the framing keeps their aspect).
    pub shot: PathBuf,
    /// The EXR to write (overrides the shot's output.exr); a shot with a PNG preview then
    /// writes it beside the EXR, with the same name ending in .png.
    #[arg(short = 'o', long = "output", value_name = "OUT.exr")]
    pub output: Option<PathBuf>,
    /// The PNG preview to write (overrides the shot's output.png, and the PNG beside the
    /// EXR that `-o` implies).
    #[arg(long, value_name = "OUT.png")]
    pub png: Option<PathBuf>,
    /// Samples per pixel (overrides the shot's).
    #[arg(long, conflicts_with = "time_limit", value_parser = crate::cmd::args::count::<u32>)]
    pub spp: Option<u32>,
    /// Render progressively for about this many seconds (passes of the shot's spp, at least
    /// one), then write what it has.
    #[arg(long, value_name = "S", value_parser = crate::cmd::args::positive::<f64>)]
    pub time_limit: Option<f64>,
    /// The random seed (overrides the shot's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads (default: one per core).
    #[arg(long, value_parser = crate::cmd::args::count::<usize>)]
    pub threads: Option<usize>,
    /// Writes the render's figures as JSON: seconds, paths, paths_per_second,
    /// density_lookups_per_path, null_collisions_per_path, ….
    #[arg(long, value_name = "FILE")]
    pub stats_json: Option<PathBuf>,
    /// Majorant structure (overrides the shot's): global, supervoxel or kdtree.
    #[arg(long, value_parser = ["global", "supervoxel", "kdtree"])]
    pub structure: Option<String>,
    /// Render only the pixels `[X0, Y0, X1, Y1)` from the top left (as `--set
    /// camera.crop=[X0,Y0,X1,Y1]`): the EXR's data window inside the full display window.
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = crop_override)]
    pub crop: Option<plume_cli::overrides::Override>,
    /// Render a frame range `A-B` (or one frame `A`) of a sequence: the shot's volume file
    /// and outputs then carry a `####` that becomes each frame number.
    #[arg(long, value_name = "A-B")]
    pub frames: Option<String>,
    /// Overrides one of the shot's settings, by its dotted key: `--set render.spectral=hero
    /// --set camera.width=640 --set light.0.intensity=2`. The value is TOML (`64`, `0.5`,
    /// `[0, 1, 2]`, `"text"`) or else taken as text; repeatable, applied in order before the
    /// shot's checks (and before --spp, --seed and the other flags).
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = plume_cli::overrides::Override::parse)]
    pub set: Vec<plume_cli::overrides::Override>,
}

/// A volume instance's field and the structure to walk it with: an asset's own, or built
/// now; placed by the instance's transform.
fn volume_of(shot: &Shot, v: &VolumeSection) -> Result<Loaded, CmdError> {
    let path = &v.file;
    let kind = v.structure.as_str();
    let (volume, prebuilt, temporal) = if path.extension().is_some_and(|e| e == "plume") {
        let a = Asset::read(path)?;
        check_asset_settings(v, &a.volume, path)?;
        let s = a.structures.into_iter().find(|s| s.kind() == kind);
        (a.volume, s, a.temporal)
    } else {
        (load_frame(path, &frame_settings(v))?.0, None, None)
    };
    if temporal.is_some() && v.placed() {
        return Err(format!(
            "{}: a time-resolved asset cannot be placed (scale, rotate, translate) yet",
            path.display()
        )
        .into());
    }
    let volume = place(volume, v, path)?;
    let kd = shot.kd_params(v, &volume);
    let structure = match (prebuilt, &temporal) {
        (Some(s), _) => s,
        (None, None) => build_structure(&volume, kind, kd),
        (None, Some(tc)) => structure_over_time(&volume, tc, kind, kd)
            .map_err(|e| format!("{}: {e}", path.display()))?,
    };
    Ok((volume, structure, temporal))
}

/// An asset keeps the voxel centre, lookup and grids it was converted with (its majorants
/// bound that lookup); a shot that names others is refused rather than rendered otherwise
/// than it says. `auto`, the default centre and lookup, takes the asset's.
fn check_asset_settings(
    v: &VolumeSection,
    asset: &Volume,
    path: &std::path::Path,
) -> Result<(), CmdError> {
    let refuse = |key: &str, want: &str, has: &str, flag: &str| -> CmdError {
        format!(
            "{}: {key} = \"{want}\", but this asset was converted with {has} (plume convert \
             {flag}): leave {key} out (auto) or convert it again",
            path.display()
        )
        .into()
    };
    if let Some(want) = VoxelCenter::from_name(&v.voxel_center) {
        let has = asset.center();
        if want != has {
            let values = format!("its voxel values at {}", has.describe());
            let flag = format!("--center {}", has.name());
            return Err(refuse("voxel_center", want.name(), &values, &flag));
        }
    }
    if !v.grids.is_empty() {
        return Err(format!(
            "{}: grids names OpenVDB grids, and an asset's channels were read from its \
             frame's grids when it was converted (plume convert --grid CHANNEL=GRID): leave \
             grids out, or name the .vdb frame",
            path.display()
        )
        .into());
    }
    if let Some(want) = volume_core::Lookup::from_name(&v.lookup) {
        let has = asset.lookup();
        if want != has {
            let bounds = format!("majorants for {} lookups", has.name());
            let flag = format!("--lookup {}", has.name());
            return Err(refuse("lookup", want.name(), &bounds, &flag));
        }
    }
    Ok(())
}

/// A loaded instance: its volume, structure and (from a time-resolved asset) its
/// time-resolved channels.
type Loaded = (Volume, Structure, Option<TemporalSet>);

/// How a shot's volume section reads a frame: its voxel centre and grid names.
pub fn frame_settings(v: &VolumeSection) -> FrameSettings {
    let mut settings = FrameSettings {
        lookup: volume_core::Lookup::from_name(&v.lookup).unwrap_or(volume_core::Lookup::Trilinear),
        center: VoxelCenter::from_name(&v.voxel_center),
        ..FrameSettings::default()
    };
    for (channel, grid) in &v.grids {
        if let Some(k) = ChannelKind::from_name(channel) {
            settings.map.set(k, grid);
        }
    }
    settings
}

/// `volume` placed by the instance's scale, rotation and translation.
fn place(volume: Volume, v: &VolumeSection, path: &std::path::Path) -> Result<Volume, CmdError> {
    if !v.placed() {
        return Ok(volume);
    }
    let (linear, t) = v.placement();
    Ok(volume
        .transformed(linear, t)
        .map_err(|e| format!("{}: placement: {e}", path.display()))?)
}

/// World units moved per velocity unit per frame: Mantaflow's velocity is in voxels of its
/// grid per simulation time unit.
pub fn motion_scale(velocity: &volume_core::Channel, time_per_frame: f64) -> f32 {
    (velocity.transform().min_voxel_edge() * time_per_frame) as f32
}

/// How a shot's `[motion_blur]` advects a frame with velocity channel `velocity` over
/// `shutter`: its sub-frames and tolerance (relative, plus 1e-4 absolute), steps of at most
/// one voxel.
pub fn advect_settings(
    shutter: [f32; 2],
    mb: &plume_cli::shot::MotionBlurSection,
    velocity: &volume_core::Channel,
) -> AdvectSettings {
    AdvectSettings {
        shutter,
        sub_frames: mb.sub_frames,
        max_step_voxels: 1.0,
        scale: motion_scale(velocity, mb.time_per_frame),
        tolerance: Tolerance {
            absolute: 1e-4,
            relative: mb.tolerance as f32,
        },
    }
}

/// The velocity channel motion blur needs, or the error naming the shot and the volume.
fn velocity_of<'a>(
    shot_path: &std::path::Path,
    shot: &Shot,
    v: &'a Volume,
) -> Result<&'a volume_core::Channel, CmdError> {
    Ok(v.channel(ChannelKind::Velocity).ok_or_else(|| {
        format!(
            "{}: motion_blur needs a velocity grid in {}",
            shot_path.display(),
            shot.volume.file.display()
        )
    })?)
}

/// A time-resolved asset's channels, checked against the shot: its shutter must lie within
/// the asset's.
fn stored_motion(
    shot_path: &std::path::Path,
    shot: &Shot,
    tc: TemporalSet,
) -> Result<TemporalSet, CmdError> {
    let [a, b] = tc.shutter();
    let [open, close] = shot.camera.shutter;
    if open < a || close > b {
        return Err(format!(
            "{}: camera.shutter [{open}, {close}] falls outside the shutter [{a}, {b}] the asset {} was converted for (plume convert --shutter)",
            shot_path.display(),
            shot.volume.file.display()
        )
        .into());
    }
    if let Some(m) = shot.motion_blur.as_ref().filter(|m| m.mode != "advected") {
        return Err(format!(
            "{}: motion_blur.mode = \"{}\" with a time-resolved asset: drop [motion_blur] to use the asset's curves",
            shot_path.display(),
            m.mode
        )
        .into());
    }
    Ok(tc)
}

/// With `motion_blur.mode = "advected"`: the first volume's density (and, when the shot
/// emits, its flame and temperature) resolved over the camera's shutter (time-resolved
/// voxels); with `"interpolated"`, the same channels blended between the neighbouring frames'
/// files. Its structure is rebuilt from the curves' per-voxel maxima and minima so that it
/// bounds the extinction at every time.
fn resolve_motion(
    shot_path: &std::path::Path,
    shot: &Shot,
    first: &mut (Volume, Structure),
) -> Result<Option<TemporalSet>, CmdError> {
    let Some(mb) = shot
        .motion_blur
        .as_ref()
        .filter(|m| m.mode == "advected" || m.mode == "interpolated")
    else {
        return Ok(None);
    };
    let (v, structure) = first;
    let kinds = resolved_kinds(v, shot.emission.is_some(), shot.medium.flame_density != 0.0);
    let shutter = shot.camera.shutter;
    let err = |e: &dyn std::fmt::Display| format!("{}: motion_blur: {e}", shot_path.display());
    let tc = if mb.mode == "interpolated" {
        let neighbours = neighbour_frames(&shot.volume, shutter)?;
        let mut frames: Vec<(i32, &Volume)> = vec![(0, &*v)];
        frames.extend(neighbours.iter().map(|(k, n)| (*k, n)));
        let tolerance = Tolerance {
            absolute: 1e-4,
            relative: mb.tolerance as f32,
        };
        interpolate_channels(&frames, &kinds, shutter, tolerance).map_err(|e| err(&e))?
    } else {
        let vel = velocity_of(shot_path, shot, v)?;
        let settings = advect_settings(shutter, mb, vel);
        advect_channels(v, &kinds, &settings, &|_, _| {})
            .map_err(|e| err(&e))?
            .0
    };
    let kd = shot.kd_params(&shot.volume, v);
    *structure = structure_over_time(v, &tc, structure.kind(), kd).map_err(|e| err(&e))?;
    Ok(Some(tc))
}

/// The majorant structure `kind` bounding `volume` with its channels `set` at every time of
/// the shutter.
fn structure_over_time(
    volume: &Volume,
    set: &TemporalSet,
    kind: &str,
    kd: KdParams,
) -> Result<Structure, volume_core::VolumeError> {
    Ok(structure_of(&cells_over_time(volume, Some(set))?, kind, kd))
}

/// The cell bounds of `volume`, over the whole shutter for its time-resolved channels `set`
/// (from the curves' per-voxel maxima and minima).
fn cells_over_time(
    volume: &Volume,
    set: Option<&TemporalSet>,
) -> Result<CellBounds, volume_core::VolumeError> {
    Ok(match set {
        Some(set) => {
            let (max, min) = set.bounds_volumes(volume)?;
            CellBounds::over_time(&max, &min)
        }
        None => CellBounds::new(volume),
    })
}

/// The frames before and after `section`'s (by the number in its file name) that a shutter
/// `[open, close]` reaches, read and placed as the section says.
fn neighbour_frames(
    section: &VolumeSection,
    shutter: [f32; 2],
) -> Result<Vec<(i32, Volume)>, CmdError> {
    neighbour_volumes(&section.file, &frame_settings(section), shutter)?
        .into_iter()
        .map(|(k, path, v)| Ok((k, place(v, section, &path)?)))
        .collect()
}

/// The frames before and after `file` (by the number in its name) that a shutter
/// `[open, close]` reaches, each as (offset, path, volume), read with `settings`.
pub fn neighbour_volumes(
    file: &std::path::Path,
    settings: &FrameSettings,
    [open, close]: [f32; 2],
) -> Result<Vec<(i32, PathBuf, Volume)>, CmdError> {
    let mut out = Vec::new();
    for (k, reached) in [(-1, open < 0.0), (1, close > 0.0)] {
        if !reached {
            continue;
        }
        let path = plume_cli::inputs::neighbour_frame(file, i64::from(k)).ok_or_else(|| {
            format!(
                "{}: frame interpolation needs the frame {} this one, but the file name has no frame number to step",
                file.display(),
                if k < 0 { "before" } else { "after" }
            )
        })?;
        let (volume, _) =
            load_frame(&path, settings).map_err(|e| format!("frame interpolation: {e}"))?;
        out.push((k, path, volume));
    }
    Ok(out)
}

/// The channels of `v` that motion blur resolves over time: the density, the flame when it
/// adds extinction or the shot emits, the temperature when the shot emits.
pub fn resolved_kinds(v: &Volume, emits: bool, flame_extinction: bool) -> Vec<ChannelKind> {
    [
        (ChannelKind::Density, true),
        (ChannelKind::Flame, emits || flame_extinction),
        (ChannelKind::Temperature, emits),
    ]
    .into_iter()
    .filter(|&(k, wanted)| wanted && v.channel(k).is_some())
    .map(|(k, _)| k)
    .collect()
}

/// The majorant structure `kind` over `cells`; a kd-tree with `kd`.
fn structure_of(cells: &CellBounds, kind: &str, kd: KdParams) -> Structure {
    match kind {
        "global" => Structure::Global(GlobalBound::build(cells)),
        "supervoxel" => Structure::SuperVoxel(SuperVoxelGrid::build(cells, 8)),
        _ => Structure::KdTree(KdTree::build(cells, kd)),
    }
}

/// The majorant structure `kind` of `volume`, built now; a kd-tree with `kd`.
fn build_structure(volume: &Volume, kind: &str, kd: KdParams) -> Structure {
    structure_of(&CellBounds::new(volume), kind, kd)
}

pub fn run(a: &Args) -> Result<ExitCode, CmdError> {
    if let Some(n) = a.threads {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| format!("--threads {n}: {e}"))?;
        return pool.install(|| run_shots(a));
    }
    run_shots(a)
}

/// `--crop X0,Y0,X1,Y1` as the override `camera.crop=[X0,Y0,X1,Y1]`.
fn crop_override(arg: &str) -> Result<plume_cli::overrides::Override, String> {
    let n: Vec<&str> = arg.split(',').map(str::trim).collect();
    if n.len() != 4 || n.iter().any(|v| v.parse::<u32>().is_err()) {
        return Err(format!("{arg}: expected four pixel numbers X0,Y0,X1,Y1"));
    }
    plume_cli::overrides::Override::parse(&format!("camera.crop=[{}]", n.join(",")))
}

/// The image format a render writes to an output: its extension and its name in messages.
type Format = (&'static str, &'static str);

/// The files a render writes, each with what named it (the flag when given, else the
/// shot's key) and the image format written there (none for the figures).
fn outputs<'s>(
    a: &Args,
    shot: &'s Shot,
    stats_json: Option<&'s Path>,
) -> Vec<(&'s Path, &'static str, Option<Format>)> {
    let by = |flag: bool, flag_name, key| if flag { flag_name } else { key };
    let mut files = vec![(
        shot.output.exr.as_path(),
        by(a.output.is_some(), "-o", "output.exr"),
        Some(("exr", "an EXR")),
    )];
    if let Some(png) = &shot.output.png {
        files.push((
            png.as_path(),
            by(a.png.is_some(), "--png", "output.png"),
            Some(("png", "a PNG")),
        ));
    }
    if let Some(json) = stats_json {
        files.push((json, "--stats-json", None));
    }
    files
}

/// Refuses an output whose name says another image format than the one written to it (an
/// EXR in `beauty.png`, a PNG preview in `beauty.exr`), before anything renders.
fn check_image_names(shot: &Shot, a: &Args) -> Result<(), CmdError> {
    const IMAGES: [&str; 8] = ["exr", "png", "jpg", "jpeg", "tif", "tiff", "hdr", "dpx"];
    for (path, by, format) in outputs(a, shot, None) {
        let Some((want, written)) = format else {
            continue;
        };
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        if let Some(ext) = ext.filter(|e| IMAGES.contains(&e.as_str()) && e != want) {
            return Err(format!(
                "{}: {by} {}: plume writes {written} there, but the name ends in .{ext}",
                a.shot.display(),
                path.display(),
            )
            .into());
        }
    }
    Ok(())
}

/// Refuses an output that cannot be written (its folder cannot be made, a folder in its
/// place, no permission) before the render, which would otherwise run to the end and then
/// have nowhere to go ([`volume_core::replace::check_writable`]: no output is touched).
fn check_writable(a: &Args, shot: &Shot, stats_json: Option<&Path>) -> Result<(), CmdError> {
    for (path, by, _) in outputs(a, shot, stats_json) {
        volume_core::replace::check_writable(path).map_err(|e| {
            format!(
                "{}: {by} {}: cannot be written ({e}), so nothing was rendered",
                a.shot.display(),
                path.display()
            )
        })?;
    }
    Ok(())
}

/// The quick look's shot when `path` is a volume (a `.vdb` frame or a `.plume` asset, by
/// its first bytes) rather than a shot file ([`plume_cli::quick_look`]). Under `--frames`
/// a `####` pattern is looked at in its first frame, and the shot keeps the pattern.
fn quick_look(
    path: &std::path::Path,
    frames: Option<&str>,
    sets: &[plume_cli::overrides::Override],
) -> Result<Option<Shot>, CmdError> {
    let pattern = path.display().to_string();
    let first = match frames {
        Some(range) if pattern.contains('#') => plume_cli::inputs::parse_frames(range)?
            .first()
            .and_then(|&n| plume_cli::inputs::fill_frame(&pattern, n))
            .map(PathBuf::from),
        _ => None,
    };
    let probe = first.as_deref().unwrap_or(path);
    // By its first bytes; a file named `.vdb` or `.plume` without them is still read as
    // one, so that its reader says what is wrong with it (truncated, foreign) rather than
    // the shot parser saying it is not TOML.
    let by_name = match probe.extension().and_then(|e| e.to_str()) {
        Some("vdb") => Some(plume_cli::shot::VDB_KIND),
        Some("plume") => Some(plume_cli::shot::ASSET_KIND),
        _ => None,
    };
    let Some(kind) = plume_cli::shot::volume_file_kind_of(probe).or(by_name) else {
        return Ok(None);
    };
    // Absolute, so that the shot in the EXR renders from anywhere (the pattern's folder
    // exists; a pattern itself names no file).
    let absolute = |p: &std::path::Path| {
        let dir = p.parent().filter(|d| !d.as_os_str().is_empty());
        let dir = std::fs::canonicalize(dir.unwrap_or(std::path::Path::new(".")));
        match (dir, p.file_name()) {
            (Ok(d), Some(n)) => d.join(n),
            _ => p.to_path_buf(),
        }
    };
    let file = absolute(probe);
    let (volume, up) = if kind == plume_cli::shot::ASSET_KIND {
        let asset = Asset::read(&file)?;
        // An asset is up as the frame it was converted from: by the origin convert wrote,
        // or (converted before that) by its source file.
        let value = |key: &dyn Fn(&str) -> bool| {
            let mut m = asset.metadata.iter();
            m.find(|(k, _)| key(k)).map(|(_, v)| v.as_str())
        };
        let up = match value(&|k| k == plume_cli::quick_look::ORIGIN_KEY) {
            Some(origin) => Up::of_origin(origin == plume_cli::quick_look::ORIGIN_MANTAFLOW),
            None => value(&|k| k.starts_with("source."))
                .map(|v| PathBuf::from(v.rsplit_once(':').map_or(v, |(p, _)| p)))
                .map_or(Up::Z, |s| Up::of_vdb(&s)),
        };
        (asset.volume, up)
    } else {
        // The reader decides the voxel centre by the frame's origin (Mantaflow's cell
        // centres, OpenVDB's index points); the up axis follows the same origin.
        let settings = FrameSettings {
            center: None,
            ..FrameSettings::default()
        };
        let (volume, sources) = load_frame(&file, &settings)?;
        (volume, Up::of_origin(sources.iter().any(|s| s.mantaflow)))
    };
    let look = plume_cli::quick_look::look(&volume)
        .map_err(|e| format!("{}: no quick look: {e}", path.display()))?;
    let text = plume_cli::quick_look::shot_text(&absolute(path), &volume, &look, up);
    let name = format!("{} (quick look)", path.display());
    let shot = Shot::from_text(&name, text, std::path::Path::new(""), sets)?;
    let collisions = plume_cli::quick_look::peak_collisions(&look);
    println!(
        "quick look at {} ({}, {}): σ_t {:.4} per density unit, {collisions} collision{} a \
         voxel at the peak density {:.4} (the shot is in the EXR's plume/shot attribute)",
        path.display(),
        if look.fire { "fire" } else { "smoke" },
        up.label(),
        plume_cli::quick_look::sigma_t(&look),
        if collisions == 1.0 { "" } else { "s" },
        look.peak
    );
    Ok(Some(shot))
}

fn run_shots(a: &Args) -> Result<ExitCode, CmdError> {
    let sets: Vec<_> = a.set.iter().chain(&a.crop).cloned().collect();
    let mut shot = match quick_look(&a.shot, a.frames.as_deref(), &sets)? {
        Some(shot) => shot,
        None => Shot::load_with(&a.shot, &sets)?,
    };
    if let Some(spp) = a.spp {
        shot.render.spp = spp;
    }
    if let Some(seed) = a.seed {
        shot.render.seed = seed;
    }
    if let Some(t) = a.time_limit {
        shot.render.time_limit = Some(t);
    } else if a.spp.is_some() {
        shot.render.time_limit = None;
    }
    if let Some(o) = &a.output {
        shot.output.exr = o.clone();
        // The preview follows the EXR it previews: `-o shots/a.exr` writes `shots/a.png`,
        // not the shot's own PNG, which two renders to different EXRs would both overwrite.
        if shot.output.png.is_some() {
            shot.output.png = Some(o.with_extension("png"));
        }
    }
    if let Some(p) = &a.png {
        shot.output.png = Some(p.clone());
    }
    if let Some(st) = &a.structure {
        shot.volume.structure = st.clone();
    }
    check_image_names(&shot, a)?;
    // Work that can stop cleanly catches interrupts: passes of a progressive render, the
    // frames of a sequence (plume_cli::interrupt).
    if progressive(&shot) {
        plume_cli::interrupt::arm("the pass in hand");
    } else if a.frames.is_some() {
        plume_cli::interrupt::arm("the frame in hand");
    }
    let Some(range) = &a.frames else {
        return render_shot(a, &shot, a.stats_json.as_deref());
    };
    let frames = plume_cli::inputs::parse_frames(range)?;
    let pattern = |p: &std::path::Path, what: &str| -> Result<String, CmdError> {
        let s = p.display().to_string();
        if !s.contains('#') {
            return Err(format!(
                "{}: --frames needs a #### frame pattern in {what} ({s})",
                a.shot.display()
            )
            .into());
        }
        Ok(s)
    };
    let vol = pattern(&shot.volume.file, "volume.file")?;
    let exr = pattern(&shot.output.exr, "output.exr")?;
    let png = shot
        .output
        .png
        .as_deref()
        .map(|p| pattern(p, "output.png"))
        .transpose()?;
    let stats_json = a
        .stats_json
        .as_deref()
        .map(|p| pattern(p, "--stats-json"))
        .transpose()?;
    let t = Instant::now();
    let mut failed = 0;
    let mut done = 0;
    for &n in &frames {
        if plume_cli::interrupt::requested() {
            break;
        }
        done += 1;
        let mut f = shot.clone();
        let fill = |p: &str| {
            std::path::PathBuf::from(
                plume_cli::inputs::fill_frame(p, n).unwrap_or_else(|| p.to_string()),
            )
        };
        f.volume.file = fill(&vol);
        for i in &mut f.instances {
            // Instances follow the sequence where their file names a frame pattern.
            i.file = fill(&i.file.display().to_string());
        }
        f.output.exr = fill(&exr);
        f.output.png = png.as_deref().map(fill);
        let stats = stats_json.as_deref().map(fill);
        if let Err(e) = render_shot(a, &f, stats.as_deref()) {
            eprintln!("plume: error: frame {n}: {e}");
            failed += 1;
        }
    }
    // Stopped short: frames left out, or the last frame's passes ended early. An interrupt
    // during a fixed-sample last frame cut nothing.
    plume_cli::interrupt::acknowledge();
    let interrupted =
        plume_cli::interrupt::signal().filter(|_| done < frames.len() || progressive(&shot));
    println!(
        "rendered {} of {} frames in {:.2} s{}",
        done - failed,
        frames.len(),
        t.elapsed().as_secs_f64(),
        interrupted.map_or(String::new(), |(name, _)| format!(
            " (stopped by {name} after frame {})",
            frames[done - 1]
        ))
    );
    Ok(match interrupted {
        Some((_, code)) => ExitCode::from(code),
        None if failed > 0 => ExitCode::FAILURE,
        None => ExitCode::SUCCESS,
    })
}

/// The shot's emission model.
fn emission_of(e: &plume_cli::shot::EmissionSection) -> Emission {
    let model = if e.model == "physical" {
        Emission::with(
            EmissionWeight::Absorption,
            Temperature::Channel {
                offset: e.temperature_offset,
                scale: e.temperature_scale,
                cutoff: e.temperature_cutoff,
            },
            e.intensity,
            (e.normalize_at > 0.0).then_some(e.normalize_at),
            e.sampling_rate,
        )
    } else {
        Emission::with(
            EmissionWeight::Flame,
            Temperature::FromFlame {
                t_min: e.temperature_min,
                t_max: e.temperature_max,
                cutoff: e.flame_cutoff,
            },
            e.intensity,
            Some(e.temperature_max),
            e.sampling_rate,
        )
    };
    model.with_near_field(e.near_field)
}

/// Refuses an `[emission]` none of whose volumes has the grid it emits from (the flame for
/// Blender's form, the temperature for pbrt's), which would render no fire without a word.
fn emission_channel_of(
    shot_path: &std::path::Path,
    shot: &Shot,
    e: &plume_cli::shot::EmissionSection,
    loaded: &[(Volume, Structure)],
) -> Result<(), CmdError> {
    let kind = if e.model == "physical" {
        ChannelKind::Temperature
    } else {
        ChannelKind::Flame
    };
    if loaded.iter().any(|(v, _)| v.channel(kind).is_some()) {
        return Ok(());
    }
    let files: Vec<String> = std::iter::once(&shot.volume)
        .chain(&shot.instances)
        .zip(loaded)
        .map(|(sec, (v, _))| {
            let have: Vec<&str> = v.channels().iter().map(|c| c.kind().name()).collect();
            format!("{} has {}", sec.file.display(), have.join(", "))
        })
        .collect();
    Err(format!(
        "{}: [emission] (model {}) emits from the {} channel, and no volume has one ({})",
        shot_path.display(),
        e.model,
        kind.name(),
        files.join("; ")
    )
    .into())
}

/// User + system CPU seconds of this process so far, all threads (getrusage).
pub fn cpu_seconds() -> f64 {
    // SAFETY: getrusage writes only into the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) } != 0 {
        return 0.0;
    }
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    tv(u.ru_utime) + tv(u.ru_stime)
}

/// A progress bar of `len` steps, or a hidden one.
fn bar_or_hidden(show: bool, len: u64, what: &str) -> indicatif::ProgressBar {
    if show {
        plume_cli::progress::bar(len, what)
    } else {
        indicatif::ProgressBar::hidden()
    }
}

/// A finished render: the film, its cost, seconds rendering and loading, the structure used.
pub struct Rendered {
    pub film: integrator::film::Film,
    pub stats: Stats,
    pub secs: f64,
    /// CPU seconds of the render, all threads.
    pub cpu_secs: f64,
    pub load: f64,
    pub structure: &'static str,
    /// What adaptive sampling did, when the shot asked for it.
    pub adaptive: Option<integrator::adaptive::AdaptiveReport>,
}

/// Loads the shot's volume and renders it (no files written).
pub fn render_film(
    shot_path: &std::path::Path,
    shot: &Shot,
    progress_bar: bool,
) -> Result<Rendered, CmdError> {
    render_film_with(shot_path, shot, progress_bar, None)
}

/// [`render_film`], with the shot's volume replaced by `volume` when given.
pub fn render_film_with(
    shot_path: &std::path::Path,
    shot: &Shot,
    progress_bar: bool,
    volume: Option<Volume>,
) -> Result<Rendered, CmdError> {
    let t_load = Instant::now();
    let (first, stored) = match volume {
        Some(v) => {
            let v = place(v, &shot.volume, &shot.volume.file)?;
            let kd = shot.kd_params(&shot.volume, &v);
            let s = build_structure(&v, &shot.volume.structure, kd);
            ((v, s), None)
        }
        None => {
            let (v, s, t) = volume_of(shot, &shot.volume)?;
            ((v, s), t)
        }
    };
    let mut loaded = vec![first];
    for i in &shot.instances {
        let (v, s, t) = volume_of(shot, i)?;
        if t.is_some() {
            return Err(format!(
                "{}: {}: only the first volume may be time-resolved",
                shot_path.display(),
                i.file.display()
            )
            .into());
        }
        loaded.push((v, s));
    }
    if let Some(e) = &shot.emission {
        emission_channel_of(shot_path, shot, e, &loaded)?;
    }
    let resolved = match stored {
        Some(tc) => Some(stored_motion(shot_path, shot, tc)?),
        None => resolve_motion(shot_path, shot, &mut loaded[0])?,
    };
    let load = t_load.elapsed().as_secs_f64();
    let c = &shot.camera;
    let camera = Camera::look_at(
        DVec3::from(c.eye),
        DVec3::from(c.look_at),
        DVec3::from(c.up),
        c.fov,
        c.width,
        c.height,
    )
    .ok_or_else(|| {
        format!(
            "{}: camera: eye equals look_at, or up is parallel to the view",
            shot_path.display()
        )
    })?;
    let sun = match &shot.sun {
        Some(s) => Some(
            Sun::new(DVec3::from(s.direction), s.temperature, s.intensity)
                .ok_or_else(|| format!("{}: sun.direction is zero", shot_path.display()))?
                .with_angular_radius(s.angular_radius.to_radians()),
        ),
        None => None,
    };
    let m = &shot.medium;
    let (sigma_t, albedo) = m
        .coefficients()
        .ok_or_else(|| format!("{}: medium: bad coefficients", shot_path.display()))?;
    let env_map = match &shot.environment.map {
        Some(p) => Some(integrator::envmap::EnvMap::load(
            p,
            shot.environment.map_intensity,
        )?),
        None => None,
    };
    let tracking = if shot.render.tracking == "regular" {
        Tracking::Regular
    } else {
        Tracking::DeltaRatio
    };
    // Regular tracking's voxel walk; a time-resolved volume's covers it over the shutter.
    let voxels: Vec<Option<VoxelGrid>> = loaded
        .iter()
        .enumerate()
        .map(|(k, (v, _))| {
            if tracking != Tracking::Regular {
                return Ok(None);
            }
            let set = resolved.as_ref().filter(|_| k == 0);
            Ok(Some(VoxelGrid::build(&cells_over_time(v, set)?)))
        })
        .collect::<Result<_, volume_core::VolumeError>>()
        .map_err(|e| format!("{}: motion_blur: {e}", shot_path.display()))?;
    let base = Medium {
        sigma_t,
        albedo,
        phase: HenyeyGreenstein { g: m.g },
        mix: Mix {
            weights: [m.smoke_density, m.flame_density],
        },
        emission: shot.emission.as_ref().map(emission_of),
    };
    let sections: Vec<&VolumeSection> = std::iter::once(&shot.volume)
        .chain(&shot.instances)
        .collect();
    let media: Vec<Medium> = sections
        .iter()
        .map(|sec| Medium {
            albedo: sec
                .albedo
                .as_ref()
                .and_then(|a| a.coefficient(true))
                .unwrap_or_else(|| base.albedo.clone()),
            phase: HenyeyGreenstein {
                g: sec.g.unwrap_or(m.g),
            },
            mix: Mix {
                weights: base.mix.weights.map(|w| w * sec.density_scale),
            },
            ..base.clone()
        })
        .collect();
    let estimator = match shot.emission.as_ref().map(|e| e.estimator.as_str()) {
        Some("nee") => EmissionEstimator::Nee,
        Some("line") => EmissionEstimator::Line,
        Some("line_nee") => EmissionEstimator::LineNee,
        Some("line_fnee") => EmissionEstimator::LineFnee,
        Some("fnee") => EmissionEstimator::Fnee,
        _ => EmissionEstimator::Collision,
    };
    // Eulerian motion blur of the (one) volume over the camera's shutter.
    let motion = match &shot.motion_blur {
        Some(mb) if mb.mode == "eulerian" => {
            let v = &loaded[0].0;
            let vel = velocity_of(shot_path, shot, v)?;
            let reach = c.shutter[0].abs().max(c.shutter[1].abs());
            integrator::motion::EulerianMotion::new(v, reach, motion_scale(vel, mb.time_per_frame))
        }
        _ => None,
    };
    // Only the first volume moves (Scene::check refuses more).
    let first_motion = match (&resolved, &motion) {
        (Some(tc), _) => Some(Motion::Resolved(tc)),
        (None, Some(m)) => Some(Motion::Eulerian(m)),
        (None, None) => None,
    };
    let motion_of = |k: usize| if k == 0 { first_motion } else { None };
    // Where each instance emits, for the next-event estimators (a moving volume's emitter
    // covers where its emission goes over the shutter).
    let emitters: Vec<Option<EmissionSampler>> = loaded
        .iter()
        .zip(&media)
        .enumerate()
        .map(|(k, ((v, _), med))| {
            if matches!(
                estimator,
                EmissionEstimator::Collision | EmissionEstimator::Line
            ) {
                return Ok(None);
            }
            EmissionSampler::build_moving(v, med, motion_of(k))
                .map_err(|e| format!("{}: motion_blur: {e}", shot_path.display()))
        })
        .collect::<Result<_, String>>()?;
    let instances = loaded
        .iter()
        .zip(&voxels)
        .zip(media)
        .zip(&emitters)
        .enumerate()
        .map(
            |(k, ((((volume, structure), voxels), medium), emitter))| Instance {
                volume,
                walk: structure,
                voxels: voxels.as_ref(),
                medium,
                emitter: emitter.as_ref(),
                motion: motion_of(k),
            },
        )
        .collect::<Vec<_>>();
    let scene = Scene {
        instances,
        tracking,
        emission: estimator,
        decomposition: shot.render.free_flight == "decomposition",
        forced_first: shot.render.camera_rays == "forced",
        chromatic: match shot.render.spectral.as_str() {
            "hero" => ChromaticFlights::HeroMis,
            p => ChromaticFlights::Spectral {
                events: if p == "max" {
                    EventProbabilities::Max
                } else {
                    EventProbabilities::History
                },
                roulette: shot.render.wavelength_roulette,
            },
        },
        transmittance: match shot.render.transmittance.as_str() {
            "residual_minorant" => Transmittance::ResidualRatio(Control::Minorant),
            "residual_mean" => Transmittance::ResidualRatio(Control::Mean),
            "track_length" => Transmittance::TrackLength,
            _ => Transmittance::ResidualRatio(Control::Zero),
        },
        camera,
        environment: Environment {
            intensity: shot.environment.intensity,
        },
        sun,
        env_map: env_map.as_ref(),
        equiangular: shot.render.light_sampling == "equiangular",
        lights: shot
            .light
            .iter()
            .map(|l| {
                PointLight::new(
                    DVec3::from(l.position),
                    l.radius,
                    l.temperature,
                    l.intensity,
                )
            })
            .collect(),
    };
    let filter = if c.filter == "gaussian" {
        Filter::Gaussian {
            sigma: c.filter_sigma,
        }
    } else {
        Filter::Box
    };
    let settings = Settings {
        width: c.width,
        height: c.height,
        spp: shot.render.spp,
        seed: shot.render.seed,
        max_depth: shot.render.max_depth,
        rr_depth: shot.render.rr_depth,
        absorption: if shot.render.absorption == "event" {
            Absorption::Event
        } else {
            Absorption::Weight
        },
        filter,
        shutter: (c.shutter[0], c.shutter[1]),
        crop: c.crop,
    };
    scene
        .check()
        .map_err(|e| format!("{}: {e}", shot_path.display()))?;
    let t = Instant::now();
    let cpu0 = cpu_seconds();
    let mut adaptive_report = None;
    let r = &shot.render;
    if r.noise_threshold > 0.0 && r.time_limit.is_none() && r.min_spp > r.spp {
        return Err(format!(
            "{}: render.min_spp ({}) must be at most render.spp ({}), each pixel's most under adaptive sampling",
            shot_path.display(),
            r.min_spp,
            r.spp
        )
        .into());
    }
    let (film, stats) = if shot.render.noise_threshold > 0.0 {
        let adaptive = integrator::adaptive::Adaptive {
            threshold: shot.render.noise_threshold,
            min_spp: shot.render.min_spp,
        };
        let limit = shot
            .render
            .time_limit
            .map(std::time::Duration::from_secs_f64);
        // The bar counts thousandths: of the pixels converged, or of the time budget.
        let bar = bar_or_hidden(progress_bar, 1000, "render");
        let progress = |f: f64| {
            bar.set_position((f.clamp(0.0, 1.0) * 1000.0) as u64);
            !plume_cli::interrupt::requested()
        };
        use integrator::adaptive::render_adaptive;
        let (film, stats, report) = match shot.render.wavelengths {
            1 => render_adaptive::<_, 1>(&scene, &settings, &adaptive, limit, &progress),
            8 => render_adaptive::<_, 8>(&scene, &settings, &adaptive, limit, &progress),
            _ => render_adaptive::<_, 4>(&scene, &settings, &adaptive, limit, &progress),
        }?;
        bar.finish_and_clear();
        adaptive_report = Some(report);
        (film, stats)
    } else if let Some(limit) = shot.render.time_limit {
        // One sample per pixel per pass, so the budget is met closely.
        let settings = Settings { spp: 1, ..settings };
        // Progressive: the bar counts tenths of the time budget.
        let bar = bar_or_hidden(progress_bar, (limit * 10.0).ceil() as u64, "render");
        let progress = |secs: f64| {
            bar.set_position((secs * 10.0) as u64);
            !plume_cli::interrupt::requested()
        };
        let limit = std::time::Duration::from_secs_f64(limit);
        let (film, stats, _passes) = match shot.render.wavelengths {
            1 => render_for::<_, 1>(&scene, &settings, limit, &progress),
            8 => render_for::<_, 8>(&scene, &settings, limit, &progress),
            _ => render_for::<_, 4>(&scene, &settings, limit, &progress),
        }?;
        bar.finish_and_clear();
        (film, stats)
    } else {
        let [_, y0, _, y1] = settings.window();
        let bar = bar_or_hidden(progress_bar, u64::from(y1 - y0), "render");
        let progress = || bar.inc(1);
        let r = match shot.render.wavelengths {
            1 => render::<_, 1>(&scene, &settings, &progress),
            8 => render::<_, 8>(&scene, &settings, &progress),
            _ => render::<_, 4>(&scene, &settings, &progress),
        }?;
        bar.finish_and_clear();
        r
    };
    let secs = t.elapsed().as_secs_f64();
    let cpu_secs = cpu_seconds() - cpu0;
    Ok(Rendered {
        film,
        stats,
        secs,
        cpu_secs,
        load,
        structure: loaded[0].1.kind(),
        adaptive: adaptive_report,
    })
}

/// Renders one shot (one frame), writes its outputs and prints its summary line.
fn render_shot(
    a: &Args,
    shot: &Shot,
    stats_json: Option<&std::path::Path>,
) -> Result<ExitCode, CmdError> {
    if shot.render.noise_threshold > 0.0 && shot.render.min_spp < 16 {
        eprintln!(
            "plume: warning: {}: render.min_spp {} is below 16: with so few samples a pixel's \
             variance estimate is often near 0 and it stops early with a biased mean \
             (BENCHMARKS.md, adaptive sampling)",
            a.shot.display(),
            shot.render.min_spp
        );
    }
    check_writable(a, shot, stats_json)?;
    let Rendered {
        mut film,
        stats,
        secs,
        cpu_secs,
        load,
        structure,
        adaptive,
    } = render_film(&a.shot, shot, true)?;
    if progressive(shot) {
        plume_cli::interrupt::acknowledge();
    }
    let c = &shot.camera;
    film.compression =
        integrator::film::ExrCompression::from_name(&shot.output.compression).unwrap_or_default();
    film.half = shot.output.half;
    film.settings = Some(shot.rendered_settings());
    if shot.output.colorspace == "acescg" {
        film.colorspace = integrator::film::ColorSpace::AcesCg;
    }
    film.write_exr(&shot.output.exr)?;
    if let Some(png) = &shot.output.png {
        film.write_png(png, shot.output.exposure)?;
    }
    let threads = rayon::current_num_threads();
    let paths = stats.paths.max(1) as f64;
    let spp = film.samples.first().copied().unwrap_or(0);
    let (spp_min, spp_max) = film
        .samples
        .iter()
        .fold((u32::MAX, 0), |(lo, hi), &n| (lo.min(n), hi.max(n)));
    let spp_mean = stats.paths as f64 / film.samples.len().max(1) as f64;
    // "48 spp", or adaptive: "16–256 spp (adaptive: mean 37.5, threshold 0.01, 0
    // pixels above it)".
    let spp_label = match &adaptive {
        Some(r) => format!(
            "{} spp (adaptive: mean {spp_mean:.1}, threshold {}, {} pixels above it)",
            if spp_min == spp_max {
                spp_min.to_string()
            } else {
                format!("{spp_min}–{spp_max}")
            },
            r.threshold,
            r.unconverged
        ),
        None => format!("{spp} spp"),
    };
    if let Some(path) = stats_json {
        let json = serde_json::json!({
            "seconds": secs,
            "cpu_seconds": cpu_secs,
            "load_seconds": load,
            "paths": stats.paths,
            "paths_per_second": paths / secs,
            "paths_per_second_per_core": paths / secs / threads as f64,
            "density_lookups_per_path": stats.lookups as f64 / paths,
            "null_collisions_per_path": stats.null_collisions as f64 / paths,
            "non_finite_samples": stats.non_finite,
            "wavelengths_dropped_per_path": stats.wavelengths_dropped as f64 / paths,
            "spp": spp,
            "spp_min": spp_min,
            "spp_max": spp_max,
            "spp_mean": spp_mean,
            "noise_threshold": adaptive.map(|r| r.threshold),
            "width": c.width,
            "height": c.height,
            "crop": c.crop,
            "wavelengths": shot.render.wavelengths,
            "tracking": shot.render.tracking,
            "structure": structure,
            "threads": threads,
            // The signal that stopped a progressive render early, or null.
            "interrupted": plume_cli::interrupt::signal()
                .filter(|_| progressive(shot))
                .map(|(name, _)| name),
        });
        volume_core::replace::write_bytes_replacing(path, format!("{json:#}\n").as_bytes())
            .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    }
    println!(
        "rendered {}x{}{} at {}, {} wavelengths, {}{}, {} structure in {secs:.2} s ({threads} thread{}; load {load:.2} s): {:.2} M paths/s ({:.2} M per core), {:.1} lookups and {:.1} null collisions per path{}{} → {}{}",
        c.width,
        c.height,
        c.crop.map_or(String::new(), |[x0, y0, x1, y1]| format!(
            " (crop {x0},{y0}–{x1},{y1}: {}x{})",
            x1 - x0,
            y1 - y0
        )),
        spp_label,
        shot.render.wavelengths,
        tracking_label(shot),
        estimators_label(shot),
        structure,
        if threads == 1 { "" } else { "s" },
        paths / secs / 1e6,
        paths / secs / 1e6 / threads as f64,
        stats.lookups as f64 / paths,
        stats.null_collisions as f64 / paths,
        if stats.wavelengths_dropped > 0 { format!(", {:.2} wavelengths dropped per 100 paths", 100.0 * stats.wavelengths_dropped as f64 / paths) } else { String::new() },
        if stats.non_finite > 0 { format!(", {} non-finite samples dropped", stats.non_finite) } else { String::new() },
        shown(&shot.output.exr),
        shot.output.png.as_ref().map_or(String::new(), |p| format!(", {}", shown(p))),
    );
    // An interrupted progressive render wrote what it had: say so, and exit as the signal
    // would have (128 + its number), so that a farm sees the job as stopped.
    if let Some((name, code)) = plume_cli::interrupt::signal().filter(|_| progressive(shot)) {
        println!("stopped early by {name}: the images hold the passes rendered before it");
        return Ok(ExitCode::from(code));
    }
    Ok(ExitCode::SUCCESS)
}

/// Whether the shot renders in passes that an interrupt can end between.
fn progressive(shot: &Shot) -> bool {
    shot.render.time_limit.is_some() || shot.render.noise_threshold > 0.0
}

/// A written file as the summary names it: its real path (symbolic links resolved, so no
/// `shots/../..`), relative to the working directory when it lies below it; as given when
/// it cannot be resolved.
fn shown(path: &Path) -> String {
    let real = std::fs::canonicalize(path);
    let cwd = std::env::current_dir().and_then(std::fs::canonicalize);
    match (real, cwd) {
        (Ok(r), Ok(c)) => r.strip_prefix(&c).unwrap_or(&r).display().to_string(),
        (Ok(r), Err(_)) => r.display().to_string(),
        _ => path.display().to_string(),
    }
}

/// What the summary line adds after the tracking: `, forced camera rays` under delta
/// tracking with them, `, absorption events` with `render.absorption = "event"`, and `, ESTIMATOR emission` when the shot emits (the values `auto`
/// resolved to, so that a log says what ran).
fn estimators_label(shot: &Shot) -> String {
    let mut label = String::new();
    if shot.render.camera_rays == "forced" && shot.render.tracking == "delta" {
        label.push_str(", forced camera rays");
    }
    if shot.render.absorption == "event" {
        label.push_str(", absorption events");
    }
    if let Some(e) = &shot.emission {
        label.push_str(&format!(", {} emission", e.estimator));
    }
    label
}

/// The free flights a shot's render uses, as the summary line names them: regular
/// tracking, or delta tracking (by decomposition tracking when asked and some flights do
/// not gather emission) and, for a chromatic medium, how its wavelengths share the flights.
fn tracking_label(shot: &Shot) -> String {
    let r = &shot.render;
    if r.tracking == "regular" {
        return "regular tracking".into();
    }
    // Flights that gather emission do not decompose: under collision gathering (and FNEE,
    // which adds to it), none does.
    let gathers_all = shot
        .emission
        .as_ref()
        .is_some_and(|e| matches!(e.estimator.as_str(), "collision" | "fnee"));
    let flights = if r.free_flight == "decomposition" && !gathers_all {
        "decomposition tracking"
    } else {
        "delta tracking"
    };
    let chromatic = shot.chromatic();
    match (chromatic, r.spectral.as_str()) {
        (false, _) => flights.into(),
        (true, "hero") => format!("{flights} with hero-wavelength MIS"),
        (true, p) if r.wavelength_roulette => {
            format!("{flights} with spectral tracking ({p} probabilities, wavelength roulette)")
        }
        (true, p) => format!("{flights} with spectral tracking ({p} probabilities)"),
    }
}
