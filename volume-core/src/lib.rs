//! # volume-core
//!
//! Sparse voxel channels, majorant structures and (to come) the decomposition,
//! time-resolved voxels and the asset file, for Monte Carlo volume rendering. It does not
//! know OpenVDB: its [`ChannelBuilder`] takes 8³ leaf blocks, active tiles and an
//! index-to-world transform, which `vdb-sys` produces and `tools` hands over. It does not
//! render: trackers in `integrator` consume its [`walk::MajorantWalk`]s.
//!
//! Data flow: leaf blocks → [`ChannelBuilder`] → [`Channel`]s → [`Volume`] →
//! [`bounds::CellBounds`] (per-cell bounds in walk space) → [`walk::GlobalBound`],
//! [`walk::SuperVoxelGrid`], [`walk::KdTree`].

pub mod asset;
pub mod bounds;
pub mod brick;
pub mod builder;
pub mod channel;
pub mod metrics;
pub mod replace;
pub mod space;
pub mod temporal;
pub mod volume;
pub mod walk;

pub use asset::{Asset, AssetError, AssetErrorKind};
pub use brick::Precision;
pub use builder::{BuildError, BuildReport, ChannelBuilder, LeafInput, NonFinitePolicy, TileInput};
pub use channel::{Channel, ChannelKind};
pub use space::{IndexTransform, Lookup, VoxelCenter, WalkRay, WorldRay};
pub use volume::{Mix, Volume, VolumeError};
