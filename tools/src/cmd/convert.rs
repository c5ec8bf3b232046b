//! `plume convert`: VDB frames → `.plume` assets (channels, majorant structures, metadata).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use rayon::prelude::*;
use volume_core::bounds::CellBounds;
use volume_core::temporal::{advect_channels, interpolate_channels, AdvectSettings, Tolerance};
use volume_core::walk::{CameraFocus, GlobalBound, KdParams, KdTree, Structure, SuperVoxelGrid};
use volume_core::{Asset, ChannelKind, Lookup, NonFinitePolicy, Precision, VoxelCenter};

use super::CmdError;
use plume_cli::frame::{frame_files, load_frame, FrameSettings, GridMap};
use plume_cli::inputs;

/// The super-voxel grid's block edge unless `--block` says otherwise.
const DEFAULT_BLOCK: i32 = 8;

#[derive(clap::Args)]
pub struct Args {
    /// VDB frames: files, directories or patterns (`#` = one digit). A frame's
    /// `fluid_noise_NNNN.vdb` and `fluid_data_NNNN.vdb` are read together.
    #[arg(required = true, value_name = "IN")]
    pub inputs: Vec<String>,
    /// Output asset; for several frames a pattern whose `#`s become the frame number
    /// (`out/fire_####.plume`).
    #[arg(short, long, value_name = "OUT")]
    pub output: String,
    /// Channels to keep.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "density,temperature,flame,velocity"
    )]
    pub channels: Vec<String>,
    /// Read a channel from a grid of another name: `--grid density=smoke` (repeatable).
    #[arg(long, value_name = "CHANNEL=GRID")]
    pub grid: Vec<String>,
    /// Storage precision of the channels.
    #[arg(long, default_value = "f32", value_parser = ["f16", "f32"])]
    pub precision: String,
    /// The lookup the majorants must bound.
    #[arg(long, default_value = "trilinear", value_parser = ["trilinear", "nearest"])]
    pub lookup: String,
    /// Where a voxel's value sits: `cell` (i+½: Mantaflow, Cycles), `index` (OpenVDB's i:
    /// Houdini, EmberGen), or `auto`: cell for a Mantaflow cache (named `fluid_*`, or with
    /// Mantaflow's `file_base_resolution` on its grids), index for any other file.
    #[arg(long, default_value = "auto", value_parser = ["auto", "cell", "index"])]
    pub center: String,
    /// Majorant structures to build.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "global,supervoxel,kdtree",
        value_parser = ["global", "supervoxel", "kdtree"]
    )]
    pub structures: Vec<String>,
    /// Super-voxel block edge in cells (4, 8, 16 or 32).
    #[arg(long, default_value_t = DEFAULT_BLOCK)]
    pub block: i32,
    /// Smallest kd-tree leaf edge, in cells.
    #[arg(long, default_value_t = volume_core::walk::KdParams::default().min_leaf, value_parser = crate::cmd::args::count::<i32>)]
    pub kd_min_leaf: i32,
    /// kd-tree cost of an interval step (relative).
    #[arg(long, default_value_t = KdParams::default().cost_traverse, value_parser = crate::cmd::args::positive::<f32>)]
    pub kd_cost_traverse: f32,
    /// kd-tree cost of a tentative collision, relative to an interval step (measured
    /// 1.3–2×; BENCHMARKS.md).
    #[arg(long, default_value_t = volume_core::walk::KdParams::default().cost_collision, value_parser = crate::cmd::args::positive::<f32>)]
    pub kd_cost_collision: f32,
    /// kd-tree σ: collisions per cell per density unit; default 3 / peak density
    /// (`DEFAULT_PEAK_COLLISIONS`: three expected collisions per voxel at the peak).
    #[arg(long, value_parser = crate::cmd::args::positive::<f32>)]
    pub kd_sigma: Option<f32>,
    /// Fit the kd-tree to a shot's look, as `plume render` does for `.vdb` files: its
    /// collision rate per voxel is the shot's σ_t times the smoke and flame densities (and
    /// its `[volume]` density scale), plus the emission's sampling rate on the flame.
    /// `--kd-min-leaf` and the cost constants still apply; not with `--kd-sigma`.
    #[arg(long, value_name = "SHOT.toml")]
    pub kd_shot: Option<PathBuf>,
    /// Drive the kd-tree's adaptivity from a camera (for regular tracking): fine where it
    /// looks and near it, coarse elsewhere. `EYE_X,EYE_Y,EYE_Z,AT_X,AT_Y,AT_Z,FOV_DEGREES`,
    /// world space.
    #[arg(long, value_delimiter = ',', value_name = "EYE,AT,FOV")]
    pub kd_camera: Option<Vec<f64>>,
    /// Weight of regions out of the camera's view (0–1).
    #[arg(long, default_value_t = 0.05, value_parser = crate::cmd::args::fraction, requires = "kd_camera")]
    pub kd_camera_outside: f32,
    /// Refuse NaN/Inf voxels instead of zeroing them with a warning.
    #[arg(long)]
    pub reject_nonfinite: bool,
    /// Time-resolved channels \[Wre16\] over a shutter `OPEN,CLOSE` in frames from the cached
    /// frame (e.g. `-0.25,0.25`, 180° centred): each voxel's density, flame and temperature
    /// (those converted) advected through the velocity to `--sub-frames` states,
    /// RDP-compressed; the structures then bound the extinction at every time of the
    /// shutter. Needs the velocity channel.
    #[arg(long, value_name = "OPEN,CLOSE", allow_hyphen_values = true, value_parser = crate::cmd::args::shutter)]
    pub shutter: Option<[f32; 2]>,
    /// How `--shutter` resolves the channels over time: `advected` (each voxel traced back
    /// through the velocity \[Wre16\]) or `interpolated` (a labelled baseline: each voxel
    /// linear between this frame and the files numbered one before and after it, which
    /// ghosts fast motion instead of blurring it).
    #[arg(long, default_value = "advected", value_parser = ["advected", "interpolated"], requires = "shutter")]
    pub motion: String,
    /// The channels `--shutter` resolves over time (default: density, flame and temperature,
    /// those converted); e.g. `--resolve density` for smoke rendered without fire.
    #[arg(long, value_delimiter = ',', value_name = "CHANNELS", value_parser = ["density", "flame", "temperature"], requires = "shutter")]
    pub resolve: Option<Vec<String>>,
    /// Sub-frame states sampled over the shutter (`--motion advected`; at least 2).
    #[arg(long, default_value_t = 17, value_parser = clap::value_parser!(u32).range(2..), requires = "shutter")]
    pub sub_frames: u32,
    /// RDP tolerance of the curves, relative (plus 1e-4 absolute).
    #[arg(long, default_value_t = 0.01, value_parser = crate::cmd::args::non_negative::<f32>, requires = "shutter")]
    pub rdp_tolerance: f32,
    /// Storage of the curves' samples: f16 (4 bytes a sample; values within 0.05% of
    /// themselves) or f32.
    #[arg(long, default_value = "f16", value_parser = ["f16", "f32"], requires = "shutter")]
    pub curve_precision: String,
    /// Simulation time units per frame (Mantaflow at 24 fps: 0.1 · 25 / 24); the velocity
    /// grid is in its voxels per time unit.
    #[arg(long, default_value_t = 0.1 * 25.0 / 24.0, value_parser = crate::cmd::args::positive::<f64>)]
    pub time_per_frame: f64,
}

fn settings(a: &Args) -> Result<FrameSettings, CmdError> {
    let mut kinds = Vec::new();
    for c in &a.channels {
        kinds.push(ChannelKind::from_name(c).ok_or_else(|| {
            format!("--channels: unknown channel '{c}' (density, temperature, flame, velocity)")
        })?);
    }
    let mut map = GridMap::mantaflow().only(&kinds);
    for g in &a.grid {
        let (c, name) = g
            .split_once('=')
            .ok_or_else(|| format!("--grid {g}: expected CHANNEL=GRID"))?;
        let kind = ChannelKind::from_name(c)
            .ok_or_else(|| format!("--grid {g}: unknown channel '{c}'"))?;
        map.set(kind, name);
    }
    Ok(FrameSettings {
        map,
        precision: if a.precision == "f16" {
            Precision::F16
        } else {
            Precision::F32
        },
        // clap checked both; `auto` (None) is decided by each frame as it is read.
        lookup: Lookup::from_name(&a.lookup).unwrap_or(Lookup::Trilinear),
        center: VoxelCenter::from_name(&a.center),
        non_finite: if a.reject_nonfinite {
            NonFinitePolicy::Reject
        } else {
            NonFinitePolicy::Zero
        },
    })
}

/// The output path of frame `number`: the `#` run of `pattern` replaced, zero-padded.
pub fn output_path(pattern: &str, number: Option<u64>, several: bool) -> Result<PathBuf, CmdError> {
    if !pattern.contains('#') {
        if several {
            return Err(format!(
                "-o {pattern}: several frames need a #### pattern in the output name"
            )
            .into());
        }
        return Ok(PathBuf::from(pattern));
    }
    let n =
        number.ok_or_else(|| format!("-o {pattern}: an input has no frame number for the #s"))?;
    Ok(PathBuf::from(
        inputs::fill_frame(pattern, n).unwrap_or_else(|| pattern.to_string()),
    ))
}

/// One frame converted: its asset, what to warn about, and its figures.
struct Converted {
    out: PathBuf,
    voxels: u64,
    bytes: u64,
    warnings: Vec<String>,
}

fn convert_frame(
    path: &Path,
    out: &Path,
    a: &Args,
    s: &FrameSettings,
    shot: Option<&plume_cli::shot::Shot>,
    bar: Option<&indicatif::ProgressBar>,
) -> Result<Converted, CmdError> {
    // Before the work: an output that cannot be written is found now, not after the build.
    volume_core::replace::check_writable(out).map_err(|e| {
        format!(
            "{}: cannot be written ({e}), so {} was not converted",
            out.display(),
            path.display()
        )
    })?;
    let (volume, sources) = load_frame(path, s)?;
    let mut warnings = Vec::new();
    let mut metadata = vec![(
        "plume.version".to_string(),
        env!("CARGO_PKG_VERSION").to_string(),
    )];
    for src in &sources {
        let r = src.report;
        if r.non_finite_zeroed > 0 {
            warnings.push(format!(
                "{}: grid '{}': {} NaN/Inf values set to 0",
                src.path.display(),
                src.grid,
                r.non_finite_zeroed
            ));
        }
        if r.negative_clamped > 0 {
            warnings.push(format!(
                "{}: grid '{}': {} negative values clamped to 0",
                src.path.display(),
                src.grid,
                r.negative_clamped
            ));
        }
        metadata.push((
            format!("source.{}", src.kind.name()),
            format!("{}:{}", src.path.display(), src.grid),
        ));
    }
    for (k, v) in [
        ("settings.precision", &a.precision),
        ("settings.lookup", &a.lookup),
        ("settings.center", &volume.center().name().to_string()),
    ] {
        metadata.push((k.to_string(), v.clone()));
    }
    // Where the frame came from, for what the asset's quick look takes as up when the frame
    // itself is gone.
    let origin = if sources.iter().any(|s| s.mantaflow) {
        plume_cli::quick_look::ORIGIN_MANTAFLOW
    } else {
        plume_cli::quick_look::ORIGIN_OPENVDB
    };
    metadata.push((
        plume_cli::quick_look::ORIGIN_KEY.to_string(),
        origin.to_string(),
    ));
    let shutter = a.shutter;
    let temporal = match shutter {
        Some(sh) => {
            let t = Instant::now();
            let tolerance = Tolerance {
                absolute: 1e-4,
                relative: a.rdp_tolerance,
            };
            // Every scalar channel moves: density, and a fire's flame and temperature.
            let kinds = match &a.resolve {
                None => crate::cmd::render::resolved_kinds(&volume, true, true),
                Some(names) => names
                    .iter()
                    .map(|n| {
                        ChannelKind::from_name(n)
                            .filter(|k| k.components() == 1)
                            .ok_or_else(|| {
                                format!("--resolve: '{n}' is not a scalar channel (density, flame, temperature)")
                            })
                            .and_then(|k| {
                                volume.channel(k).map(|_| k).ok_or_else(|| {
                                    format!("--resolve: {} has no {n} channel", path.display())
                                })
                            })
                    })
                    .collect::<Result<Vec<_>, _>>()?,
            };
            let shutter_error =
                |e: &dyn std::fmt::Display| format!("{}: --shutter: {e}", path.display());
            let (tc, samples) = if a.motion == "interpolated" {
                let near = crate::cmd::render::neighbour_volumes(path, s, sh)?;
                let mut frames: Vec<(i32, &volume_core::Volume)> = vec![(0, &volume)];
                frames.extend(near.iter().map(|(k, _, v)| (*k, v)));
                let tc = interpolate_channels(&frames, &kinds, sh, tolerance)
                    .map_err(|e| shutter_error(&e))?;
                let samples: Vec<(u64, u64)> = tc
                    .channels()
                    .iter()
                    .map(|c| (c.sample_count() as u64, 0))
                    .collect();
                (tc, samples)
            } else {
                let vel = volume.channel(ChannelKind::Velocity).ok_or_else(|| {
                    format!(
                        "{}: --shutter needs the velocity channel (keep it in --channels)",
                        path.display()
                    )
                })?;
                let settings = AdvectSettings {
                    shutter: sh,
                    sub_frames: a.sub_frames,
                    max_step_voxels: 1.0,
                    scale: crate::cmd::render::motion_scale(vel, a.time_per_frame),
                    tolerance,
                };
                let progress = |done: u64, total: u64| {
                    if let Some(b) = bar {
                        b.set_length(total);
                        b.set_position(done);
                        b.set_message("bricks advected");
                    }
                };
                let (tc, reports) = advect_channels(&volume, &kinds, &settings, &progress)
                    .map_err(|e| shutter_error(&e))?;
                let samples = reports
                    .iter()
                    .map(|r| (r.kept_samples, r.raw_samples))
                    .collect();
                (tc, samples)
            };
            let tc = if a.curve_precision == "f16" {
                tc.to_half()
                    .map_err(|e| format!("{}: --shutter: {e}", path.display()))?
            } else {
                tc
            };
            metadata.push((
                "build_seconds.temporal".into(),
                format!("{:.4}", t.elapsed().as_secs_f64()),
            ));
            metadata.push(("settings.shutter".into(), format!("{},{}", sh[0], sh[1])));
            metadata.push(("settings.motion".into(), a.motion.clone()));
            if a.motion == "advected" {
                metadata.push(("settings.sub_frames".into(), a.sub_frames.to_string()));
            }
            for (k, (kept, raw)) in kinds.iter().zip(&samples) {
                let text = if *raw > 0 {
                    format!("{kept} of {raw}")
                } else {
                    kept.to_string()
                };
                metadata.push((format!("temporal.samples.{}", k.name()), text));
            }
            Some(tc)
        }
        None => None,
    };
    let t = Instant::now();
    let cells = match &temporal {
        Some(tc) => {
            let (max, min) = tc
                .bounds_volumes(&volume)
                .map_err(|e| format!("{}: --shutter: {e}", path.display()))?;
            CellBounds::over_time(&max, &min)
        }
        None => CellBounds::new(&volume),
    };
    metadata.push((
        "build_seconds.cell_bounds".into(),
        format!("{:.4}", t.elapsed().as_secs_f64()),
    ));
    let mut structures = Vec::new();
    for name in &a.structures {
        let t = Instant::now();
        let s = match name.as_str() {
            "global" => Structure::Global(GlobalBound::build(&cells)),
            "supervoxel" => Structure::SuperVoxel(SuperVoxelGrid::build(&cells, a.block)),
            "kdtree" => {
                // The look the topology is fitted to: a shot's, or the defaults.
                let look = match shot {
                    Some(sh) => sh.kd_params(&sh.volume, &volume),
                    None => KdParams {
                        sigma: a.kd_sigma,
                        ..KdParams::default()
                    },
                };
                Structure::KdTree(KdTree::build(
                    &cells,
                    KdParams {
                        min_leaf: a.kd_min_leaf,
                        cost_traverse: a.kd_cost_traverse,
                        cost_collision: a.kd_cost_collision,
                        camera: camera_focus(a, &volume, &cells)?,
                        ..look
                    },
                ))
            }
            other => {
                return Err(format!(
                    "--structures: unknown structure '{other}' (global, supervoxel, kdtree)"
                )
                .into())
            }
        };
        metadata.push((
            format!("build_seconds.{name}"),
            format!("{:.4}", t.elapsed().as_secs_f64()),
        ));
        structures.push(s);
    }
    let voxels = volume.active_voxels();
    let asset = Asset {
        volume,
        structures,
        temporal,
        metadata,
    };
    asset.write(out)?;
    let bytes = std::fs::metadata(out).map(|m| m.len()).unwrap_or(0);
    Ok(Converted {
        out: out.to_path_buf(),
        voxels,
        bytes,
        warnings,
    })
}

/// The `--kd-camera` in the volume's walk space; the falloff is the occupied box's diagonal.
fn camera_focus(
    a: &Args,
    volume: &volume_core::Volume,
    cells: &CellBounds,
) -> Result<Option<CameraFocus>, CmdError> {
    let Some(c) = &a.kd_camera else {
        return Ok(None);
    };
    let [ex, ey, ez, ax, ay, az, fov] = c[..] else {
        return Err(
            "--kd-camera takes 7 numbers: EYE_X,EYE_Y,EYE_Z,AT_X,AT_Y,AT_Z,FOV_DEGREES".into(),
        );
    };
    let eye = glam::DVec3::new(ex, ey, ez);
    let dir = glam::DVec3::new(ax, ay, az) - eye;
    if dir.length() == 0.0 || !(0.0..180.0).contains(&fov) || fov == 0.0 {
        return Err(format!(
            "--kd-camera: the eye must differ from the target and the fov lie in (0, 180): {c:?}"
        )
        .into());
    }
    let ray = volume
        .walk_ray(&volume_core::WorldRay { origin: eye, dir })
        .ok_or("--kd-camera: the volume has no extinction channel")?;
    let b = cells.tight_box(volume_core::Mix::SUM);
    Ok(Some(CameraFocus {
        eye: ray.origin,
        forward: ray.dir.normalize(),
        tan_half_fov: (0.5 * fov).to_radians().tan() as f32,
        falloff: (b.max - b.min).as_vec3().length().max(1.0),
        outside: a.kd_camera_outside.clamp(0.0, 1.0),
    }))
}

pub fn run(a: &Args) -> Result<ExitCode, CmdError> {
    if ![4, 8, 16, 32].contains(&a.block) {
        return Err(format!("--block {}: expected 4, 8, 16 or 32", a.block).into());
    }
    // A structure's options without the structure would change nothing: refused, not
    // ignored. (An option at its default value changes nothing either way.)
    let kd = KdParams::default();
    let builds = |s: &str| a.structures.iter().any(|x| x == s);
    let for_structure = [
        ("supervoxel", "--block", a.block != DEFAULT_BLOCK),
        ("kdtree", "--kd-min-leaf", a.kd_min_leaf != kd.min_leaf),
        (
            "kdtree",
            "--kd-cost-traverse",
            a.kd_cost_traverse != kd.cost_traverse,
        ),
        (
            "kdtree",
            "--kd-cost-collision",
            a.kd_cost_collision != kd.cost_collision,
        ),
        ("kdtree", "--kd-sigma", a.kd_sigma.is_some()),
        ("kdtree", "--kd-shot", a.kd_shot.is_some()),
        ("kdtree", "--kd-camera", a.kd_camera.is_some()),
    ];
    if let Some((structure, flag, _)) = for_structure
        .iter()
        .find(|(structure, _, given)| *given && !builds(structure))
    {
        return Err(format!(
            "{flag} shapes the {structure} structure, which --structures {} does not build",
            a.structures.join(",")
        )
        .into());
    }
    if let Some(c) = &a.kd_camera {
        if c.len() != 7 || !(c[6] > 0.0 && c[6] < 180.0) {
            return Err(format!("--kd-camera {c:?}: expected EYE_X,EYE_Y,EYE_Z,AT_X,AT_Y,AT_Z,FOV_DEGREES with 0 < fov < 180").into());
        }
    }
    if a.kd_shot.is_some() && a.kd_sigma.is_some() {
        return Err("--kd-shot and --kd-sigma: give one (the shot sets the kd-tree's σ)".into());
    }
    let shot = match &a.kd_shot {
        Some(p) => Some(plume_cli::shot::Shot::load(p).map_err(|e| format!("--kd-shot: {e}"))?),
        None => None,
    };
    let s = settings(a)?;
    // Frames: one per base file; a noise file whose data sibling is also named is not a
    // frame of its own.
    let mut frames = Vec::new();
    for arg in &a.inputs {
        for seq in inputs::expand(arg)? {
            frames.extend(seq.frames);
        }
    }
    let named: Vec<PathBuf> = frames.iter().map(|f| f.path.clone()).collect();
    frames.retain(|f| {
        let siblings = frame_files(&f.path);
        let is_noise = f
            .path
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with("fluid_noise_"));
        !(is_noise && siblings.iter().any(|p| p != &f.path && named.contains(p)))
    });
    let several = frames.len() > 1;
    let jobs: Vec<(PathBuf, PathBuf)> = frames
        .iter()
        .map(|f| Ok((f.path.clone(), output_path(&a.output, f.number, several)?)))
        .collect::<Result<_, CmdError>>()?;
    let bar = plume_cli::progress::bar(jobs.len() as u64, "convert");
    let t = Instant::now();
    // A sequence stops starting frames at an interrupt; the frames in hand are written
    // (plume_cli::interrupt). A single frame keeps the default action.
    if several {
        plume_cli::interrupt::arm("the frames in hand");
    }
    let results: Vec<Option<Result<Converted, String>>> = jobs
        .par_iter()
        .map(|(inp, out)| {
            if !plume_cli::interrupt::begin() {
                return None;
            }
            // One frame: the bar follows its advection (the long part of `--shutter`).
            let step = (!several).then_some(&bar);
            let r = convert_frame(inp, out, a, &s, shot.as_ref(), step).map_err(|e| e.to_string());
            match bar.length().filter(|_| !several) {
                Some(len) => bar.set_position(len),
                None => bar.inc(1),
            }
            Some(r)
        })
        .collect();
    bar.finish_and_clear();
    let skipped = results.iter().filter(|r| r.is_none()).count();
    let results: Vec<_> = results.into_iter().flatten().collect();
    let secs = t.elapsed().as_secs_f64();
    let (mut ok, mut voxels, mut bytes, mut failed) = (0, 0u64, 0u64, 0);
    for r in &results {
        match r {
            Ok(c) => {
                for w in &c.warnings {
                    eprintln!("plume: warning: {w}");
                }
                ok += 1;
                voxels += c.voxels;
                bytes += c.bytes;
                if !several {
                    println!("wrote {}", c.out.display());
                }
            }
            Err(e) => {
                eprintln!("plume: error: {e}");
                failed += 1;
            }
        }
    }
    plume_cli::interrupt::acknowledge();
    let interrupted = plume_cli::interrupt::signal().filter(|_| skipped > 0);
    println!(
        "converted {ok} frame{} ({} failed{}): {voxels} active voxels, {:.1} MB, {:.2} bytes/voxel, {secs:.2} s, {:.2} M voxels/s",
        if ok == 1 { "" } else { "s" },
        failed,
        interrupted.map_or(String::new(), |(name, _)| format!(
            ", {skipped} not started: stopped by {name}"
        )),
        bytes as f64 / 1e6,
        bytes as f64 / voxels.max(1) as f64,
        voxels as f64 / secs / 1e6
    );
    Ok(match interrupted {
        Some((_, code)) => ExitCode::from(code),
        None if failed > 0 => ExitCode::FAILURE,
        None => ExitCode::SUCCESS,
    })
}
