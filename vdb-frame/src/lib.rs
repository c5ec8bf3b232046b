//! Reading one frame of a simulation cache into a [`Volume`].
//!
//! A frame may span files: Mantaflow writes the base grids to `fluid_data_NNNN.vdb` and the
//! noise-upres grids to `fluid_noise_NNNN.vdb`; both are read together. Which grid feeds
//! which channel is a [`GridMap`]; Mantaflow's names are the default, with `density_noise`
//! and `flame_noise` winning over the base grids when a frame has them.

use std::path::{Path, PathBuf};

use vdb_sys::{TypedGrid, VdbError, VdbFile};
use volume_core::{
    BuildError, BuildReport, Channel, ChannelBuilder, ChannelKind, IndexTransform, LeafInput,
    Lookup, NonFinitePolicy, Precision, TileInput, Volume, VolumeError, VoxelCenter,
};

/// Which VDB grid names may feed each channel, first found wins. A channel whose names are
/// the defaults is left out of a frame that has none of them (a smoke cache has no flame);
/// one a user named ([`GridMap::set`]) must be there.
#[derive(Debug, Clone, PartialEq)]
pub struct GridMap {
    pub entries: Vec<(ChannelKind, Vec<String>)>,
    /// The channels whose grid a user named: missing from a frame, they are an error.
    pub required: Vec<ChannelKind>,
}

impl GridMap {
    /// Mantaflow's (Blender's) names: noise-upres grids first.
    pub fn mantaflow() -> GridMap {
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect();
        GridMap {
            entries: vec![
                (ChannelKind::Density, names(&["density_noise", "density"])),
                (ChannelKind::Temperature, names(&["temperature", "heat"])),
                (ChannelKind::Flame, names(&["flame_noise", "flame"])),
                (ChannelKind::Velocity, names(&["velocity", "vel"])),
            ],
            required: Vec::new(),
        }
    }

    /// Only the channels in `kinds`.
    pub fn only(mut self, kinds: &[ChannelKind]) -> GridMap {
        self.entries.retain(|(k, _)| kinds.contains(k));
        self.required.retain(|k| kinds.contains(k));
        self
    }

    /// Maps `kind` to the grid `name` alone (a user's `--grid density=smoke`), which every
    /// frame read must then have.
    pub fn set(&mut self, kind: ChannelKind, name: &str) {
        match self.entries.iter_mut().find(|(k, _)| *k == kind) {
            Some((_, names)) => *names = vec![name.to_string()],
            None => self.entries.push((kind, vec![name.to_string()])),
        }
        if !self.required.contains(&kind) {
            self.required.push(kind);
        }
    }
}

/// How a frame becomes a volume.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameSettings {
    pub map: GridMap,
    pub precision: Precision,
    pub lookup: Lookup,
    /// Where voxel values sit; `None` decides by the frame ([`is_mantaflow_read`]): cell
    /// centres for a Mantaflow cache, index points for any other file.
    pub center: Option<VoxelCenter>,
    pub non_finite: NonFinitePolicy,
}

impl Default for FrameSettings {
    /// Mantaflow's grids, f32, trilinear, cell-centred voxels, NaN/Inf zeroed with a warning.
    fn default() -> FrameSettings {
        FrameSettings {
            map: GridMap::mantaflow(),
            precision: Precision::F32,
            lookup: Lookup::Trilinear,
            center: Some(VoxelCenter::Cell),
            non_finite: NonFinitePolicy::Zero,
        }
    }
}

/// Why a frame could not be read.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    #[error(transparent)]
    Vdb(#[from] VdbError),
    #[error("{path}: grid '{grid}': {source}")]
    Build {
        path: PathBuf,
        grid: String,
        source: BuildError,
    },
    #[error("{path}: grid '{grid}': {source}")]
    Transform {
        path: PathBuf,
        grid: String,
        source: volume_core::space::SpaceError,
    },
    #[error("{0}: none of the grids the channels map to is in the frame ({1})")]
    NoChannels(String, String),
    #[error("{path}: no grid '{grid}' for the {channel} channel (the frame has {have})")]
    MissingGrid {
        path: String,
        channel: &'static str,
        grid: String,
        have: String,
    },
    #[error("{0}: {1}")]
    Volume(String, VolumeError),
    #[error("{path}: grid '{grid}' has background {background}; plume reads fog volumes, whose background is 0")]
    Background {
        path: PathBuf,
        grid: String,
        background: f64,
    },
}

/// One channel's provenance and what its build changed.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelSource {
    pub kind: ChannelKind,
    pub path: PathBuf,
    pub grid: String,
    pub report: BuildReport,
    /// Whether the grid came from a Mantaflow cache ([`is_mantaflow_read`]: the file's
    /// name, or Mantaflow's metadata on the grid).
    pub mantaflow: bool,
}

/// The files of the frame that `path` names: itself, and its `fluid_noise_`/`fluid_data_`
/// sibling when there is one.
pub fn frame_files(path: &Path) -> Vec<PathBuf> {
    let mut files = vec![path.to_path_buf()];
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    for (a, b) in [
        ("fluid_data_", "fluid_noise_"),
        ("fluid_noise_", "fluid_data_"),
    ] {
        if let Some(rest) = name.strip_prefix(a) {
            let sibling = path.with_file_name(format!("{b}{rest}"));
            if sibling.is_file() {
                files.push(sibling);
            }
        }
    }
    // Noise files first: their grids win where names overlap.
    files.sort_by_key(|p| {
        !p.file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with("fluid_noise_"))
    });
    files
}

fn build_channel<T: vdb_sys::LeafValue>(
    kind: ChannelKind,
    grid: &TypedGrid<T>,
    settings: &FrameSettings,
) -> Result<(Channel, BuildReport), FrameError> {
    let info = grid.info();
    let path = grid.grid().path().to_path_buf();
    if info.background.iter().any(|&b| b != 0.0) {
        return Err(FrameError::Background {
            path,
            grid: info.name.clone(),
            background: info.background[0],
        });
    }
    let transform = IndexTransform::from_vdb_mat4(&info.index_to_world).map_err(|source| {
        FrameError::Transform {
            path: path.clone(),
            grid: info.name.clone(),
            source,
        }
    })?;
    let err = |source| FrameError::Build {
        path: path.clone(),
        grid: info.name.clone(),
        source,
    };
    let mut b = ChannelBuilder::new(kind, transform, settings.non_finite);
    let mut flat: Vec<f32> = Vec::with_capacity(512 * kind.components());
    for leaf in grid.leaves() {
        let leaf = leaf?;
        flat.clear();
        for v in leaf.values.iter() {
            flat.extend_from_slice(&v.components()[..kind.components()]);
        }
        b.add_leaf(&LeafInput {
            origin: leaf.origin,
            values: &flat,
            mask: &leaf.mask,
        })
        .map_err(err)?;
    }
    for t in grid.tiles()? {
        b.add_tile(&TileInput {
            origin: t.origin,
            dim: t.dim,
            value: t.value.components(),
        })
        .map_err(err)?;
    }
    let (mut channel, report) = b.finish().map_err(err)?;
    if kind == ChannelKind::Velocity && info.grid_class == "staggered" {
        channel = channel.destaggered();
    }
    Ok((channel.with_precision(settings.precision), report))
}

/// Reads the frame `path` names (with its sibling file) into a volume.
pub fn load_frame(
    path: &Path,
    settings: &FrameSettings,
) -> Result<(Volume, Vec<ChannelSource>), FrameError> {
    let files: Vec<VdbFile> = frame_files(path)
        .iter()
        .map(VdbFile::open)
        .collect::<Result<_, _>>()?;
    let mut channels = Vec::new();
    let mut sources = Vec::new();
    for (kind, names) in &settings.map.entries {
        let found = names.iter().find_map(|n| {
            files
                .iter()
                .find(|f| f.grid_names().contains(n))
                .map(|f| (f, n))
        });
        let Some((file, name)) = found else {
            if settings.map.required.contains(kind) {
                let have: Vec<&str> = files
                    .iter()
                    .flat_map(|f| f.grid_names())
                    .map(String::as_str)
                    .collect();
                return Err(FrameError::MissingGrid {
                    path: path.display().to_string(),
                    channel: kind.name(),
                    grid: names.join(", "),
                    have: have.join(", "),
                });
            }
            continue;
        };
        let origin = |g: &vdb_sys::Grid| is_mantaflow_read(file.path(), Some(g.metadata()));
        let ((channel, report), mantaflow) = match kind.components() {
            3 => {
                let grid = file.read::<[f32; 3]>(name)?;
                (build_channel(*kind, &grid, settings)?, origin(grid.grid()))
            }
            _ => {
                let grid = file.read::<f32>(name)?;
                (build_channel(*kind, &grid, settings)?, origin(grid.grid()))
            }
        };
        channels.push(channel);
        sources.push(ChannelSource {
            kind: *kind,
            path: file.path().to_path_buf(),
            grid: name.clone(),
            report,
            mantaflow,
        });
    }
    if channels.is_empty() {
        let wanted: Vec<String> = settings
            .map
            .entries
            .iter()
            .flat_map(|(_, n)| n.clone())
            .collect();
        return Err(FrameError::NoChannels(
            path.display().to_string(),
            wanted.join(", "),
        ));
    }
    // Every source is judged by its file's name as well as its grid's metadata.
    let mantaflow = sources.iter().any(|s| s.mantaflow);
    let center = settings.center.unwrap_or(if mantaflow {
        VoxelCenter::Cell
    } else {
        VoxelCenter::Index
    });
    let volume = Volume::new(channels, settings.lookup, center)
        .map_err(|e| FrameError::Volume(path.display().to_string(), e))?;
    Ok((volume, sources))
}

/// The grid metadata by which Mantaflow's caches are known: the simulation's resolution,
/// which Mantaflow's OpenVDB writer (`fileio/iovdb.cpp`) puts on every grid.
pub const MANTAFLOW_METADATA: &str = "file_base_resolution";

/// Whether the OpenVDB file at `path` is a Mantaflow (Blender) cache: named as Blender names
/// them (`fluid_data_*`, `fluid_noise_*`), or, renamed, with [`MANTAFLOW_METADATA`] on its
/// first grid. A file that cannot be opened is judged by its name alone (its reader says
/// later what is wrong with it).
pub fn is_mantaflow(path: &Path) -> bool {
    mantaflow_named(path)
        || VdbFile::open(path).is_ok_and(|f| {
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
