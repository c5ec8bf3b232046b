//! A shot's volumes: each `[volume]` or `[[instance]]` loaded from its frame or asset, checked
//! against what an asset was converted with, placed, and given its majorant structure.

use volume_core::bounds::CellBounds;
use volume_core::temporal::TemporalSet;
use volume_core::walk::{GlobalBound, KdParams, KdTree, Structure, SuperVoxelGrid};
use volume_core::{Asset, ChannelKind, Volume, VoxelCenter};

use super::motion::structure_over_time;
use super::CmdError;
use plume_cli::frame::{load_frame, FrameSettings};
use plume_cli::shot::{Shot, VolumeSection};

/// A volume instance's field and the structure to walk it with: an asset's own, or built
/// now; placed by the instance's transform.
pub(super) fn volume_of(shot: &Shot, v: &VolumeSection) -> Result<Loaded, CmdError> {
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
pub(super) type Loaded = (Volume, Structure, Option<TemporalSet>);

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
pub(super) fn place(
    volume: Volume,
    v: &VolumeSection,
    path: &std::path::Path,
) -> Result<Volume, CmdError> {
    if !v.placed() {
        return Ok(volume);
    }
    let (linear, t) = v.placement();
    Ok(volume
        .transformed(linear, t)
        .map_err(|e| format!("{}: placement: {e}", path.display()))?)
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
pub(super) fn structure_of(cells: &CellBounds, kind: &str, kd: KdParams) -> Structure {
    match kind {
        "global" => Structure::Global(GlobalBound::build(cells)),
        "supervoxel" => Structure::SuperVoxel(SuperVoxelGrid::build(cells, 8)),
        _ => Structure::KdTree(KdTree::build(cells, kd)),
    }
}

/// The majorant structure `kind` of `volume`, built now; a kd-tree with `kd`.
pub(super) fn build_structure(volume: &Volume, kind: &str, kd: KdParams) -> Structure {
    structure_of(&CellBounds::new(volume), kind, kd)
}
