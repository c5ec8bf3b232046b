//! `[holdout]`: the depth of the CG plate the volume is composited into.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// `[holdout]`: camera rays end at a depth pass's depth (`integrator::holdout`), so that
/// the render holds the volume in front of the plate's CG alone and composites over the
/// plate as `rgb + (1 − alpha) · plate`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct HoldoutSection {
    /// An OpenEXR depth pass of the whole frame, `camera.width × camera.height` (relative
    /// to the shot file).
    pub depth: PathBuf,
    /// Its channel: `auto` (the one channel named `Z` or ending in `.Z`: Blender's
    /// `ViewLayer.Depth.Z`, Nuke's `depth.Z`), or a channel's full name.
    #[serde(default = "default_channel")]
    pub channel: String,
    /// What its values measure: `planar` (camera-space depth along the view axis, as
    /// Cycles' Z pass) or `distance` (from the eye along the ray).
    #[serde(default = "default_measure")]
    pub measure: String,
}

fn default_channel() -> String {
    "auto".into()
}

fn default_measure() -> String {
    "planar".into()
}
