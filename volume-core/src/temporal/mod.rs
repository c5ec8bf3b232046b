//! Time-resolved voxels for motion blur (Wrenninge 2016, "Efficient Rendering of Volumetric
//! Motion Blur Using Temporally Unstructured Volumes"): each voxel a curve over the shutter,
//! compressed per voxel. This session lands the compressor; the time-resolved channels,
//! temporal majorants and rendering with a shutter follow (the motion-blur issue).

mod rdp;

pub use rdp::{compress, interpolate, Tolerance};
