//! Frame interpolation: each voxel piecewise linear in time through its values in the
//! cached frames — the motion-blur issue's labelled option (1b), beside the temporally
//! unstructured volume of [`super::advect_channels`].
//!
//! It needs no velocity, but it blends two positions of the smoke instead of moving it: a
//! puff that travels `d` voxels between frames fades out at its old place and in at its new
//! one, so over a shutter it shows two ghosts where advection shows one streak. The shipped
//! explosion moves up to ~36 voxels a frame, so this is a baseline to measure against, not
//! the default.

use std::collections::BTreeSet;

use glam::IVec3;

use crate::channel::{Channel, ChannelKind};
use crate::volume::Volume;

use super::channel::{brick_of, VoxelCurve};
use super::rdp::Tolerance;
use super::set::{TemporalSet, TemporalSetError};
use super::TemporalChannel;

/// Why frames could not be interpolated.
#[derive(Debug, thiserror::Error)]
pub enum InterpolateError {
    #[error(
        "shutter [{0}, {1}] must be finite with open ≤ close, within one frame of the cached frame"
    )]
    BadShutter(f32, f32),
    #[error(
        "the shutter [{open}, {close}] needs the frame at {need:+} (frames from the cached one)"
    )]
    MissingFrame { open: f32, close: f32, need: i32 },
    #[error("frame {0:+} has no {1} channel")]
    NoChannel(i32, &'static str),
    #[error("frame {0:+}'s {1} grid has another transform than the cached frame's: frames must share one grid to interpolate voxel by voxel")]
    Transform(i32, &'static str),
    #[error(transparent)]
    Build(#[from] crate::builder::BuildError),
    #[error(transparent)]
    Set(#[from] TemporalSetError),
}

/// Channel `kind` over `shutter` from `frames` — `(offset, volume)` with offsets −1, 0, +1
/// frames from the cached frame (0 must be there, and every frame the shutter reaches): each
/// voxel's curve takes its frame values at the frame times inside the shutter and the linear
/// blend of the two frames around each shutter end, compressed by RDP to `tol`.
pub fn interpolate_channel(
    frames: &[(i32, &Volume)],
    kind: ChannelKind,
    shutter: [f32; 2],
    tol: Tolerance,
) -> Result<TemporalChannel, InterpolateError> {
    let [open, close] = shutter;
    if !super::valid_shutter([open, close]) {
        return Err(InterpolateError::BadShutter(open, close));
    }
    // The frames the shutter spans and the cached one (its grid is the curves'), in order.
    let lo = (open.floor() as i32).min(0);
    let hi = (close.ceil() as i32).max(0);
    let mut used: Vec<(i32, &Channel)> = Vec::new();
    for need in lo..=hi {
        let (_, v) = frames
            .iter()
            .find(|(k, _)| *k == need)
            .ok_or(InterpolateError::MissingFrame { open, close, need })?;
        let c = v
            .channel(kind)
            .ok_or(InterpolateError::NoChannel(need, kind.name()))?;
        used.push((need, c));
    }
    let base = used.iter().find(|(k, _)| *k == 0).map(|(_, c)| *c).ok_or(
        InterpolateError::MissingFrame {
            open,
            close,
            need: 0,
        },
    )?;
    for (k, c) in &used {
        if c.transform() != base.transform() {
            return Err(InterpolateError::Transform(*k, kind.name()));
        }
    }
    // Sample times: the shutter's ends and every frame time between them.
    let mut times = vec![open];
    times.extend(
        used.iter()
            .map(|(k, _)| *k as f32)
            .filter(|&t| t > open && t < close),
    );
    if close > open {
        times.push(close);
    }
    // Every voxel active in any frame used, brick by brick.
    let voxels: BTreeSet<([i32; 3], [i32; 3])> = used
        .iter()
        .flat_map(|(_, c)| c.active_voxels_iter().map(|(v, _)| v))
        .map(|v| (brick_of(v).to_array(), v.to_array()))
        .collect();
    let value_at = |v: IVec3, t: f32| {
        // The frames around `t` (the last pair when `t` is the last frame's time).
        let i = used
            .windows(2)
            .position(|w| t <= w[1].0 as f32)
            .unwrap_or(0);
        match used.get(i..i + 2) {
            Some([(ka, a), (_, b)]) => {
                let w = t - *ka as f32;
                let (x, y) = (a.voxel(v).max(0.0), b.voxel(v).max(0.0));
                // Exact at the frames, never negative between them.
                if w <= 0.0 {
                    x
                } else if w >= 1.0 {
                    y
                } else {
                    x + (y - x) * w
                }
            }
            _ => used[0].1.voxel(v).max(0.0),
        }
    };
    let curves = voxels
        .into_iter()
        .map(|(_, v)| {
            let v = IVec3::from_array(v);
            VoxelCurve {
                voxel: v,
                samples: times.iter().map(|&t| (t, value_at(v, t))).collect(),
            }
        })
        .collect();
    Ok(TemporalChannel::from_curves(
        kind,
        *base.transform(),
        curves,
        tol,
        shutter,
    )?)
}

/// [`interpolate_channel`] for each of `kinds`.
pub fn interpolate_channels(
    frames: &[(i32, &Volume)],
    kinds: &[ChannelKind],
    shutter: [f32; 2],
    tol: Tolerance,
) -> Result<TemporalSet, InterpolateError> {
    let channels = kinds
        .iter()
        .map(|&k| interpolate_channel(frames, k, shutter, tol))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(TemporalSet::new(channels)?)
}
