//! Time-resolved voxels for motion blur (Wrenninge 2016, "Efficient Rendering of Volumetric
//! Motion Blur Using Temporally Unstructured Volumes"): each voxel a curve over the shutter,
//! compressed per voxel by RDP ([`compress`]), stored in a [`TemporalChannel`] whose per-voxel
//! maxima and minima feed the majorant structures (temporal majorants), and built from a
//! frame and its velocity by [`advect_channel`] — or, as a labelled baseline that ghosts
//! fast motion, by [`interpolate_channel`] between cached frames.

mod advect;
mod channel;
mod interpolate;
mod rdp;
mod set;

pub use advect::{
    advect_channel, advect_channel_with, advect_channels, max_speed, sub_frame_times, trace_back,
    AdvectError, AdvectReport, AdvectSettings, ExtendedVelocity,
};
pub use channel::{TemporalChannel, VoxelCurve};
pub use interpolate::{interpolate_channel, interpolate_channels, InterpolateError};
pub use rdp::{compress, interpolate, Tolerance};
pub use set::{TemporalSet, TemporalSetError};

/// Whether `[open, close]` (frames from the cached frame) is a shutter the time-resolved
/// channels can span: finite, open ≤ close, each within one frame, as advection traces at
/// most a frame back and interpolation reaches the neighbouring frames only.
pub fn valid_shutter([open, close]: [f32; 2]) -> bool {
    open.is_finite() && close.is_finite() && open <= close && open >= -1.0 && close <= 1.0
}
