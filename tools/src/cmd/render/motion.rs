//! Motion over the shutter: the velocity grid's scale, time-resolved voxels advected at load
//! (or an asset's stored ones), neighbour frames for interpolation, and the structures and
//! cells that cover the volume over the shutter.

use std::path::PathBuf;

use volume_core::bounds::CellBounds;
use volume_core::temporal::{
    advect_channels, interpolate_channels, AdvectSettings, TemporalSet, Tolerance,
};
use volume_core::walk::{KdParams, Structure};
use volume_core::{ChannelKind, Volume};

use super::volumes::{frame_settings, place, resolved_kinds, structure_of};
use super::CmdError;
use plume_cli::frame::{load_frame, FrameSettings};
use plume_cli::shot::{Shot, VolumeSection};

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
pub(super) fn velocity_of<'a>(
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
pub(super) fn stored_motion(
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
pub(super) fn resolve_motion(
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
pub(super) fn structure_over_time(
    volume: &Volume,
    set: &TemporalSet,
    kind: &str,
    kd: KdParams,
) -> Result<Structure, volume_core::VolumeError> {
    Ok(structure_of(&cells_over_time(volume, Some(set))?, kind, kd))
}

/// The cell bounds of `volume`, over the whole shutter for its time-resolved channels `set`
/// (from the curves' per-voxel maxima and minima).
pub(super) fn cells_over_time(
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
