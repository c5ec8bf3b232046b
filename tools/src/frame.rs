//! Reading one frame of a simulation cache into a volume: the `vdb-frame` crate, which the
//! C ABI's optional `.vdb` support shares, and how plume tells a Mantaflow cache.

use std::path::Path;
pub use vdb_frame::*;
use volume_core::VoxelCenter;

/// The grid metadata by which Mantaflow's caches are known: the simulation's resolution,
/// which Mantaflow's OpenVDB writer (`fileio/iovdb.cpp`) puts on every grid.
pub const MANTAFLOW_METADATA: &str = "file_base_resolution";

/// Whether the OpenVDB file at `path` is a Mantaflow (Blender) cache: named as Blender names
/// them (`fluid_data_*`, `fluid_noise_*`), or, renamed, with [`MANTAFLOW_METADATA`] on its
/// first grid. A file that cannot be opened is judged by its name alone (its reader says
/// later what is wrong with it).
pub fn is_mantaflow(path: &Path) -> bool {
    mantaflow_named(path)
        || vdb_sys::VdbFile::open(path).is_ok_and(|f| {
            f.grid_names()
                .first()
                .and_then(|name| f.read_any(name).ok())
                .is_some_and(|g| mantaflow_metadata(g.metadata()))
        })
}

/// [`is_mantaflow`] of a file already read: `path` and its first grid's metadata.
pub fn is_mantaflow_read(path: &Path, first_grid: Option<&[(String, vdb_sys::MetaValue)]>) -> bool {
    mantaflow_named(path) || first_grid.is_some_and(mantaflow_metadata)
}

fn mantaflow_named(path: &Path) -> bool {
    path.file_name()
        .is_some_and(|n| n.to_string_lossy().starts_with("fluid_"))
}

fn mantaflow_metadata(grid: &[(String, vdb_sys::MetaValue)]) -> bool {
    grid.iter().any(|(k, _)| k == MANTAFLOW_METADATA)
}

/// Where the voxel values of the frame at `path` sit when a shot or `plume convert` says
/// `auto`: at cell centres (i + ½) in Mantaflow's caches, as Blender and Cycles read them;
/// at index points (OpenVDB's convention: Houdini, EmberGen) in any other file.
pub fn auto_center(path: &Path) -> VoxelCenter {
    if is_mantaflow(path) {
        VoxelCenter::Cell
    } else {
        VoxelCenter::Index
    }
}
