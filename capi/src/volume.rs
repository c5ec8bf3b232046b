//! Volumes: opening assets (and `.vdb` frames with the `vdb` feature), reference counting,
//! bounds and value ranges per channel, and the majorant structures behind the interval
//! iterator and the trackers.

use std::ffi::{c_char, CStr};
use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock};

use glam::{DVec3, IVec3};
use volume_core::bounds::CellBounds;
use volume_core::temporal::TemporalSet;
use volume_core::walk::{GlobalBound, KdParams, KdTree, Structure, SuperVoxelGrid};
use volume_core::{Asset, ChannelKind, Lookup, Volume, VoxelCenter};

use crate::handle::{Handle, Kind};
use crate::status::{arg, guard, out, Error, PlumeStatus, Result};

/// An open volume: channels, their lookup and the majorant structures. Opaque;
/// reference-counted (`plume_volume_retain` / `plume_volume_release`); immutable once
/// queried (only `plume_volume_fit_kdtree`, before the kd-tree's first use, changes it), so
/// every query may run on many threads at once.
pub struct PlumeVolume {
    _private: [u8; 0],
}

/// A channel of a volume.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlumeChannel {
    /// Smoke density (extinction channel 0).
    Density = 0,
    /// Temperature: Mantaflow's unitless heat, as stored.
    Temperature = 1,
    /// Flame (extinction channel 1).
    Flame = 2,
    /// Velocity, 3 components, de-staggered to voxel centres, in the cache's units.
    Velocity = 3,
}

impl PlumeChannel {
    pub(crate) fn from_raw(v: u32, argument: &str) -> Result<ChannelKind> {
        Ok(match v {
            0 => ChannelKind::Density,
            1 => ChannelKind::Temperature,
            2 => ChannelKind::Flame,
            3 => ChannelKind::Velocity,
            _ => return Err(Error::invalid(format!("{argument}: no channel {v} (0–3)"))),
        })
    }
}

/// A reconstruction filter.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlumeFilter {
    /// The nearest voxel's value.
    Nearest = 0,
    /// Trilinear interpolation of the 8 surrounding voxels.
    Trilinear = 1,
}

impl PlumeFilter {
    pub(crate) fn from_raw(v: u32, argument: &str) -> Result<Lookup> {
        match v {
            0 => Ok(Lookup::Nearest),
            1 => Ok(Lookup::Trilinear),
            _ => Err(Error::invalid(format!(
                "{argument}: no filter {v} (0 nearest, 1 trilinear)"
            ))),
        }
    }
    fn of(l: Lookup) -> PlumeFilter {
        match l {
            Lookup::Nearest => PlumeFilter::Nearest,
            Lookup::Trilinear => PlumeFilter::Trilinear,
        }
    }
}

/// A majorant structure.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlumeStructure {
    /// One bound over the whole volume (what Mitsuba 3 uses).
    Global = 0,
    /// A uniform grid of super voxels (the asset's, or 8³ blocks).
    Supervoxel = 1,
    /// The adaptive kd-tree of majorants (the asset's, or default settings).
    Kdtree = 2,
}

/// What a volume holds.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlumeVolumeInfo {
    /// World-space box where any channel can be non-zero (under the volume's filter).
    pub world_min: [f32; 3],
    pub world_max: [f32; 3],
    /// The filter the volume's majorants bound (trackers use it).
    pub filter: PlumeFilter,
    /// 1 if voxel values sit at cell centres (index i + ½, Mantaflow/Blender), 0 if at
    /// index points (OpenVDB).
    pub cell_centered: u32,
    /// Bit `c` set when channel `c` (a `PlumeChannel`) is present.
    pub channel_mask: u32,
    /// Active voxels over all channels.
    pub active_voxels: u64,
}

/// One channel's extent and values.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlumeChannelInfo {
    /// World-space box where the channel can be non-zero under the volume's filter.
    pub world_min: [f32; 3],
    pub world_max: [f32; 3],
    /// World size of one voxel along the index axes.
    pub voxel_size: [f32; 3],
    /// Minimum and maximum over the active voxels (of every component for velocity);
    /// inactive voxels are 0.
    pub value_min: f32,
    pub value_max: f32,
    /// Values per voxel: 3 for velocity, else 1.
    pub components: u32,
    pub active_voxels: u64,
}

/// What a volume handle holds.
pub(crate) struct VolumeData {
    pub volume: Volume,
    /// Time-resolved channels (an asset converted with `plume convert --shutter`): samplers,
    /// trackers and emission evaluate them at the call's time; every structure bounds the
    /// extinction over the shutter.
    pub temporal: Option<TemporalSet>,
    /// Structures from the asset, by [`PlumeStructure`] index; the rest built on first use.
    structures: [OnceLock<Structure>; 3],
    /// What the kd-tree is built with on first use, and whether that use has begun (or the
    /// asset stored it): from then on `plume_volume_fit_kdtree` is refused.
    kd: Mutex<KdBuild>,
    /// Per channel (by `PlumeChannel`): value min and max over active voxels.
    ranges: [Option<(f32, f32)>; 4],
    /// The largest side of a voxel, world units (0 without channels).
    voxel: f64,
}

/// The kd-tree's build settings until it is built.
#[derive(Debug, Clone, Copy)]
struct KdBuild {
    params: KdParams,
    frozen: bool,
}

impl Kind for VolumeData {
    const MAGIC: u32 = 0x504C_564F; // "PLVO"
    const NAME: &'static str = "volume";
}

pub(crate) fn kind_index(k: ChannelKind) -> usize {
    match k {
        ChannelKind::Density => 0,
        ChannelKind::Temperature => 1,
        ChannelKind::Flame => 2,
        ChannelKind::Velocity => 3,
    }
}

impl VolumeData {
    pub fn new(
        volume: Volume,
        stored: Vec<Structure>,
        temporal: Option<TemporalSet>,
    ) -> VolumeData {
        let structures: [OnceLock<Structure>; 3] = Default::default();
        let frozen = stored.iter().any(|s| matches!(s, Structure::KdTree(_)));
        for s in stored {
            let i = match s {
                Structure::Global(_) => 0,
                Structure::SuperVoxel(_) => 1,
                Structure::KdTree(_) => 2,
            };
            let _ = structures[i].set(s);
        }
        let mut ranges = [None; 4];
        for c in volume.channels() {
            let mut r: Option<(f32, f32)> = None;
            for (_, v) in c.active_voxels_iter() {
                for &x in &v[..c.kind().components()] {
                    r = Some(r.map_or((x, x), |(lo, hi)| (lo.min(x), hi.max(x))));
                }
            }
            ranges[kind_index(c.kind())] = r;
        }
        let voxel = volume
            .reference()
            .map_or(0.0, |c| c.transform().voxel_size().max_element());
        VolumeData {
            volume,
            temporal,
            structures,
            kd: Mutex::new(KdBuild {
                params: KdParams::default(),
                frozen,
            }),
            ranges,
            voxel,
        }
    }

    /// Fits the kd-tree, not yet built, to `params`.
    fn fit_kdtree(&self, params: KdParams) -> Result<()> {
        let mut kd = self.kd.lock().unwrap_or_else(|e| e.into_inner());
        if kd.frozen {
            return Err(Error::invalid(
                "volume: its kd-tree is already built (stored in the asset, or used by an earlier call); fit it right after opening, or convert the asset with `plume convert --kd-shot`",
            ));
        }
        kd.params = params;
        Ok(())
    }

    /// Delta tracking's collisions a voxel at the volume's peak under extinction `sigma`
    /// per density unit per world unit and `mix`: `sigma` × the mixed channels' largest
    /// values (a bound on the mixed field's) × the largest voxel side, for the trackers'
    /// [`volume_core::walk::MAX_COLLISIONS_PER_VOXEL`].
    pub fn peak_collisions(&self, sigma: f32, mix: volume_core::Mix) -> f64 {
        let max = |k| self.ranges[kind_index(k)].map_or(0.0, |(_, hi): (f32, f32)| hi.max(0.0));
        let peak = f64::from(mix.weights[0]) * f64::from(max(ChannelKind::Density))
            + f64::from(mix.weights[1]) * f64::from(max(ChannelKind::Flame));
        f64::from(sigma) * peak * self.voxel
    }

    /// The structure of kind `raw` (a `PlumeStructure`), built on first use.
    pub fn structure(&self, raw: u32) -> Result<&Structure> {
        let i = raw as usize;
        let cell = self.structures.get(i).ok_or_else(|| {
            Error::invalid(format!(
                "structure: no structure {raw} (0 global, 1 supervoxel, 2 kdtree)"
            ))
        })?;
        Ok(cell.get_or_init(|| {
            let over_time = self
                .temporal
                .as_ref()
                .and_then(|t| t.bounds_volumes(&self.volume).ok());
            let cells = match over_time {
                Some((max, min)) => CellBounds::over_time(&max, &min),
                None => CellBounds::new(&self.volume),
            };
            match i {
                0 => Structure::Global(GlobalBound::build(&cells)),
                1 => Structure::SuperVoxel(SuperVoxelGrid::build(&cells, 8)),
                _ => {
                    // Held through the build, so that a fit racing this first use either
                    // lands before it or is refused after it.
                    let mut kd = self.kd.lock().unwrap_or_else(|e| e.into_inner());
                    kd.frozen = true;
                    Structure::KdTree(KdTree::build(&cells, kd.params))
                }
            }
        }))
    }

    /// The world box where channel `c` can be non-zero under the volume's lookup.
    pub fn channel_box(&self, c: &volume_core::Channel) -> Option<(DVec3, DVec3)> {
        let (lo, hi) = c.voxel_bounds()?;
        let off = self.volume.center().offset();
        // Voxel values sit at grid points lo … hi−1 (index = grid + off); the field reaches
        // half a voxel beyond them (nearest) or a whole one (trilinear).
        let reach = match self.volume.lookup() {
            Lookup::Nearest => 0.5,
            Lookup::Trilinear => 1.0,
        };
        let a = lo.as_dvec3() + DVec3::splat(off - reach);
        let b = (hi - IVec3::ONE).as_dvec3() + DVec3::splat(off + reach);
        let t = c.transform();
        let mut wmin = DVec3::splat(f64::INFINITY);
        let mut wmax = DVec3::splat(f64::NEG_INFINITY);
        for k in 0..8 {
            let p = DVec3::new(
                if k & 4 != 0 { b.x } else { a.x },
                if k & 2 != 0 { b.y } else { a.y },
                if k & 1 != 0 { b.z } else { a.z },
            );
            let w = t.index_to_world(p);
            wmin = wmin.min(w);
            wmax = wmax.max(w);
        }
        Some((wmin, wmax))
    }
}

pub(crate) type VolumeHandle = Handle<VolumeData>;

/// The volume behind a caller's handle.
///
/// # Safety
/// `v` is NULL or a pointer plume returned.
pub(crate) unsafe fn volume<'a>(v: *const PlumeVolume, argument: &str) -> Result<&'a VolumeData> {
    VolumeHandle::get(v.cast(), argument)
}

/// A caller's C string as a path.
///
/// # Safety
/// `s` is NULL or a NUL-terminated string.
pub(crate) unsafe fn c_path<'a>(s: *const c_char, argument: &str) -> Result<&'a Path> {
    let s = arg(s, argument)?;
    let s = CStr::from_ptr(s)
        .to_str()
        .map_err(|_| Error::invalid(format!("{argument} is not UTF-8")))?;
    Ok(Path::new(s))
}

fn publish(data: VolumeData, out_volume: &mut *mut PlumeVolume) {
    *out_volume = VolumeHandle::create(Arc::new(data)).cast();
}

/// Opens a `.plume` asset (written by `plume convert`). Everything is validated first
/// (magic, version, checksums, offsets): a missing, truncated, foreign or damaged file is
/// `PLUME_STATUS_IO` with a message naming the file and the problem.
///
/// On success `*out_volume` holds a new handle with one reference, released by
/// `plume_volume_release`; on failure it is set to NULL.
///
/// # Safety
/// `path` is a NUL-terminated UTF-8 string; `out_volume` points to writable storage.
#[no_mangle]
pub unsafe extern "C" fn plume_volume_open(
    path: *const c_char,
    out_volume: *mut *mut PlumeVolume,
) -> PlumeStatus {
    guard("plume_volume_open", || {
        let o = out(out_volume, "out_volume")?;
        *o = std::ptr::null_mut();
        let path = c_path(path, "path")?;
        let asset = Asset::read(path).map_err(|e| Error::new(PlumeStatus::Io, e.to_string()))?;
        publish(
            VolumeData::new(asset.volume, asset.structures, asset.temporal),
            o,
        );
        Ok(())
    })
}

/// Which grid of a `.vdb` frame feeds each channel: a grid name, NULL for Mantaflow's
/// default names (`density_noise`/`density`, `temperature`/`heat`, `flame_noise`/`flame`,
/// `velocity`/`vel`; a frame's `fluid_noise_*` and `fluid_data_*` files are read together),
/// or "" to leave the channel out. A frame without a grid named here is an error
/// (`PLUME_STATUS_IO`, naming the grid and the frame's grids); a default name may be missing.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct PlumeGridMap {
    pub density: *const c_char,
    pub temperature: *const c_char,
    pub flame: *const c_char,
    pub velocity: *const c_char,
}

/// Opens one frame of an OpenVDB cache (only in builds with the `vdb` feature, which links
/// OpenVDB; otherwise `PLUME_STATUS_UNSUPPORTED`). `map` may be NULL (Mantaflow's names for
/// every channel). `filter` is the lookup the majorants will bound; `cell_centered` 1 puts
/// voxel values at cell centres (Mantaflow, Blender), 0 at index points (OpenVDB), and 2
/// decides by the file as `plume convert --center auto` does: cell centres for a Mantaflow
/// cache (a `fluid_*` name, or Mantaflow's `file_base_resolution` on its grids), index
/// points for any other file.
/// Non-finite voxels are zeroed and negative density clamped (as `plume convert` does).
///
/// # Safety
/// `path` and the names in `*map` are NULL or NUL-terminated; `out_volume` is writable.
#[no_mangle]
pub unsafe extern "C" fn plume_volume_open_vdb(
    path: *const c_char,
    map: *const PlumeGridMap,
    filter: u32,
    cell_centered: u32,
    out_volume: *mut *mut PlumeVolume,
) -> PlumeStatus {
    guard("plume_volume_open_vdb", || {
        let o = out(out_volume, "out_volume")?;
        *o = std::ptr::null_mut();
        let path = c_path(path, "path")?;
        let lookup = PlumeFilter::from_raw(filter, "filter")?;
        let center = match cell_centered {
            0 => Some(VoxelCenter::Index),
            1 => Some(VoxelCenter::Cell),
            2 => None,
            v => {
                return Err(Error::invalid(format!(
                    "cell_centered: {v} is not 0 (index points), 1 (cell centres) or 2 (auto)"
                )))
            }
        };
        let names: [Option<String>; 4] = match map.as_ref() {
            None => Default::default(),
            Some(m) => {
                let name = |p: *const c_char, a: &str| -> Result<Option<String>> {
                    if p.is_null() {
                        return Ok(None);
                    }
                    CStr::from_ptr(p)
                        .to_str()
                        .map(|s| Some(s.to_string()))
                        .map_err(|_| Error::invalid(format!("map->{a} is not UTF-8")))
                };
                [
                    name(m.density, "density")?,
                    name(m.temperature, "temperature")?,
                    name(m.flame, "flame")?,
                    name(m.velocity, "velocity")?,
                ]
            }
        };
        publish(open_vdb(path, &names, lookup, center)?, o);
        Ok(())
    })
}

/// The frame at `path` with the channels `names` asks for, its majorants bounding `lookup`,
/// its voxel values at `center` (`None`: by the file, as `vdb_frame::FrameSettings` says).
#[cfg(feature = "vdb")]
fn open_vdb(
    path: &Path,
    names: &[Option<String>; 4],
    lookup: Lookup,
    center: Option<VoxelCenter>,
) -> Result<VolumeData> {
    let mut settings = vdb_frame::FrameSettings {
        lookup,
        center,
        ..Default::default()
    };
    let mut keep = Vec::new();
    for (kind, name) in ChannelKind::ALL.into_iter().zip(names) {
        match name.as_deref() {
            Some("") => {}
            Some(n) => {
                settings.map.set(kind, n);
                keep.push(kind);
            }
            None => keep.push(kind),
        }
    }
    settings.map = settings.map.only(&keep);
    let (volume, _) = vdb_frame::load_frame(path, &settings)
        .map_err(|e| Error::new(PlumeStatus::Io, e.to_string()))?;
    Ok(VolumeData::new(volume, Vec::new(), None))
}

#[cfg(not(feature = "vdb"))]
fn open_vdb(
    path: &Path,
    _: &[Option<String>; 4],
    _: Lookup,
    _: Option<VoxelCenter>,
) -> Result<VolumeData> {
    Err(Error::new(
        PlumeStatus::Unsupported,
        format!(
            "{}: this libplume was built without .vdb support (cargo feature `vdb`); convert the frame with `plume convert` and open the asset",
            path.display()
        ),
    ))
}

/// Fits `volume`'s kd-tree to the host's look before its first use, as `plume render` fits
/// one to a shot: `density_rate` and `flame_rate` are the expected tentative collisions per
/// world unit per unit of density and of flame that the host's free flights will see (σ_t
/// times the channel's weight in its extinction, plus any emission-sampling rate). Without
/// it the tree is built for three collisions per voxel at the peak of density plus flame.
/// Only the topology changes: the leaves' per-channel bounds stay valid for any mix.
///
/// `PLUME_STATUS_INVALID_ARGUMENT` when a rate is negative or not finite, both are 0, the
/// volume has no channel to size a voxel by, or the kd-tree is already built (stored in the
/// asset, or used by an earlier call on this volume).
///
/// # Safety
/// `volume` is NULL or a handle plume returned.
#[no_mangle]
pub unsafe extern "C" fn plume_volume_fit_kdtree(
    volume: *const PlumeVolume,
    density_rate: f32,
    flame_rate: f32,
) -> PlumeStatus {
    guard("plume_volume_fit_kdtree", || {
        let v = self::volume(volume, "volume")?;
        for (rate, name) in [(density_rate, "density_rate"), (flame_rate, "flame_rate")] {
            if !(rate.is_finite() && rate >= 0.0) {
                return Err(Error::invalid(format!(
                    "{name}: {rate} is not a finite rate >= 0"
                )));
            }
        }
        if density_rate == 0.0 && flame_rate == 0.0 {
            return Err(Error::invalid(
                "density_rate, flame_rate: both 0 (no collisions to fit a tree to)",
            ));
        }
        let edge = v
            .volume
            .reference()
            .map(|c| c.transform().min_voxel_edge() as f32)
            .ok_or_else(|| Error::invalid("volume: no channel to size a voxel by"))?;
        let params = KdParams::for_rates([density_rate, flame_rate], edge).ok_or_else(|| {
            Error::invalid(format!(
                "density_rate, flame_rate: {density_rate}, {flame_rate} per world unit overflow at a voxel edge of {edge}"
            ))
        })?;
        v.fit_kdtree(params)
    })
}

/// Adds a reference to `volume`.
///
/// # Safety
/// `volume` is NULL or a handle plume returned.
#[no_mangle]
pub unsafe extern "C" fn plume_volume_retain(volume: *const PlumeVolume) -> PlumeStatus {
    guard("plume_volume_retain", || {
        VolumeHandle::retain(volume.cast(), "volume")
    })
}

/// Drops a reference to `volume`; the last one frees it (samplers hold their own
/// references). Interval iterators do not: release a volume only after its iterations end.
///
/// # Safety
/// `volume` is NULL or a handle plume returned; no other thread uses this reference.
#[no_mangle]
pub unsafe extern "C" fn plume_volume_release(volume: *const PlumeVolume) -> PlumeStatus {
    guard("plume_volume_release", || {
        VolumeHandle::release(volume.cast(), "volume")
    })
}

/// What `volume` holds: its world box, filter, voxel convention and channels.
///
/// # Safety
/// `volume` is NULL or a handle plume returned; `out_info` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn plume_volume_info(
    volume: *const PlumeVolume,
    out_info: *mut PlumeVolumeInfo,
) -> PlumeStatus {
    guard("plume_volume_info", || {
        let v = self::volume(volume, "volume")?;
        let o = out(out_info, "out_info")?;
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        let mut mask = 0;
        for c in v.volume.channels() {
            mask |= 1 << kind_index(c.kind());
            if let Some((a, b)) = v.channel_box(c) {
                lo = lo.min(a);
                hi = hi.max(b);
            }
        }
        if lo.x > hi.x {
            (lo, hi) = (DVec3::ZERO, DVec3::ZERO);
        }
        *o = PlumeVolumeInfo {
            world_min: lo.as_vec3().to_array(),
            world_max: hi.as_vec3().to_array(),
            filter: PlumeFilter::of(v.volume.lookup()),
            cell_centered: (v.volume.center() == VoxelCenter::Cell) as u32,
            channel_mask: mask,
            active_voxels: v.volume.active_voxels(),
        };
        Ok(())
    })
}

/// Extent and value range of one channel (`PLUME_STATUS_INVALID_ARGUMENT` if the volume
/// lacks it).
///
/// # Safety
/// `volume` is NULL or a handle plume returned; `out_info` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn plume_volume_channel_info(
    volume: *const PlumeVolume,
    channel: u32,
    out_info: *mut PlumeChannelInfo,
) -> PlumeStatus {
    guard("plume_volume_channel_info", || {
        let v = self::volume(volume, "volume")?;
        let kind = PlumeChannel::from_raw(channel, "channel")?;
        let o = out(out_info, "out_info")?;
        let c = v.volume.channel(kind).ok_or_else(|| {
            Error::invalid(format!(
                "channel: the volume has no {} channel",
                kind.name()
            ))
        })?;
        let (lo, hi) = v.channel_box(c).unwrap_or((DVec3::ZERO, DVec3::ZERO));
        let (vmin, vmax) = v.ranges[kind_index(kind)].unwrap_or((0.0, 0.0));
        *o = PlumeChannelInfo {
            world_min: lo.as_vec3().to_array(),
            world_max: hi.as_vec3().to_array(),
            voxel_size: c.transform().voxel_size().as_vec3().to_array(),
            value_min: vmin,
            value_max: vmax,
            components: kind.components() as u32,
            active_voxels: c.active_voxels(),
        };
        Ok(())
    })
}

/// An error unless `time` is finite and, for a time-resolved volume, within its shutter.
pub(crate) fn check_time_of(v: &VolumeData, time: f32, argument: &str) -> Result<()> {
    if !time.is_finite() {
        return Err(Error::invalid(format!("{argument} = {time} is not finite")));
    }
    if let Some(t) = &v.temporal {
        let [a, b] = t.shutter();
        if !(a..=b).contains(&time) {
            return Err(Error::invalid(format!(
                "{argument} = {time} lies outside the shutter [{a}, {b}] the volume was converted for"
            )));
        }
    }
    Ok(())
}

/// Channel `channel` (a `PlumeChannel`) of `v`, or the error naming `argument`.
pub(crate) fn channel_of<'a>(
    v: &'a VolumeData,
    channel: u32,
    argument: &str,
) -> Result<&'a volume_core::Channel> {
    let kind = PlumeChannel::from_raw(channel, argument)?;
    v.volume.channel(kind).ok_or_else(|| {
        Error::invalid(format!(
            "{argument}: the volume has no {} channel",
            kind.name()
        ))
    })
}
