//! Time-resolved channels (Wrenninge 2016): each active voxel holds a piecewise-linear curve
//! `(time, value)` over the shutter, compressed by RDP, stored as one sample array with a
//! per-voxel offset. The voxels sit in the masked bricks of a static [`Channel`] holding each
//! voxel's maximum over the shutter — so the majorant structures built from it bound the
//! field at every time (temporal majorants) — and a second one holding the minimum (the
//! minorants). A lookup finds the voxel's slot in O(1) through the bricks and evaluates its
//! curve at the path's time.

use glam::{DVec3, IVec3, Vec3};
use half::f16;

use crate::builder::{BuildError, ChannelBuilder, LeafInput, NonFinitePolicy};
use crate::channel::{corners, floor_cell, trilinear, Channel, ChannelKind};
use crate::space::{IndexTransform, Lookup, VoxelCenter};

use super::rdp::{compress, interpolate, Tolerance};

/// The 8³ brick holding voxel `v`.
pub(crate) fn brick_of(v: IVec3) -> IVec3 {
    IVec3::new(v.x >> 3, v.y >> 3, v.z >> 3)
}

fn curve_max(c: &[(f32, f32)]) -> f32 {
    c.iter().map(|s| s.1).fold(f32::NEG_INFINITY, f32::max)
}

fn curve_min(c: &[(f32, f32)]) -> f32 {
    c.iter().map(|s| s.1).fold(f32::INFINITY, f32::min)
}

/// A channel of one value per voxel, from `(voxel, value)` sorted by brick.
fn bound_channel(
    kind: ChannelKind,
    transform: IndexTransform,
    items: impl Iterator<Item = (IVec3, f32)>,
) -> Result<Channel, BuildError> {
    let mut b = ChannelBuilder::new(kind, transform, NonFinitePolicy::Zero);
    let mut items = items.peekable();
    while let Some(&(first, _)) = items.peek() {
        let brick = brick_of(first);
        let mut values = [0.0f32; 512];
        let mut mask = [0u64; 8];
        while let Some((v, x)) = items.next_if(|(v, _)| brick_of(*v) == brick) {
            let l = v - brick * 8;
            let n = ((l.x << 6) | (l.y << 3) | l.z) as usize;
            values[n] = x;
            mask[n / 64] |= 1 << (n % 64);
        }
        b.add_leaf(&LeafInput {
            origin: (brick * 8).to_array(),
            values: &values,
            mask: &mask,
        })?;
    }
    b.finish().map(|(c, _)| c)
}

/// A channel whose voxels vary over the shutter.
#[derive(Debug, Clone, PartialEq)]
pub struct TemporalChannel {
    /// Per voxel: the maximum of its curve (the support and the temporal majorants).
    max: Channel,
    /// Per voxel: the minimum of its curve (the temporal minorants), on the same voxels.
    min: Channel,
    /// Per slot of `max`: its curve is `samples[offsets[s] .. offsets[s + 1]]`.
    offsets: Vec<u32>,
    /// `(time, value)`, time in frames from the cached frame.
    samples: Vec<(f32, f32)>,
    /// The shutter `[open, close]` (frames) the curves cover.
    shutter: [f32; 2],
    /// Largest and mean absolute error of the compressed curves at the input samples.
    error: (f32, f64),
}

/// One voxel's samples over the shutter, before compression.
pub struct VoxelCurve {
    pub voxel: IVec3,
    /// Sorted by time.
    pub samples: Vec<(f32, f32)>,
}

impl TemporalChannel {
    /// Builds the channel from per-voxel curves (voxels whose samples are all zero are left
    /// out), each compressed to `tol`.
    pub fn from_curves(
        kind: ChannelKind,
        transform: IndexTransform,
        curves: Vec<VoxelCurve>,
        tol: Tolerance,
        shutter: [f32; 2],
    ) -> Result<TemporalChannel, BuildError> {
        // Bricks of kept voxels: max, min and the compressed curve per voxel.
        let (mut worst, mut sum, mut n) = (0.0f32, 0.0f64, 0u64);
        let mut kept: Vec<(IVec3, Vec<(f32, f32)>)> = curves
            .into_iter()
            .filter(|c| c.samples.iter().any(|s| s.1 != 0.0))
            .map(|c| {
                let k = compress(&c.samples, tol);
                for &(t, v) in &c.samples {
                    let e = (interpolate(&k, t) - v).abs();
                    worst = worst.max(e);
                    sum += f64::from(e);
                    n += 1;
                }
                (c.voxel, k)
            })
            .collect();
        kept.sort_by_key(|(v, _)| (brick_of(*v).to_array(), v.to_array()));
        let build = |pick: fn(&[(f32, f32)]) -> f32| {
            bound_channel(kind, transform, kept.iter().map(|(v, c)| (*v, pick(c))))
        };
        let max = build(curve_max)?;
        let min = build(curve_min)?;
        let mut curves: Vec<Option<&[(f32, f32)]>> = vec![None; kept.len()];
        for (v, c) in &kept {
            if let Some(s) = max.value_slot(*v) {
                if let Some(slot) = curves.get_mut(s) {
                    *slot = Some(c);
                }
            }
        }
        let mut offsets = Vec::with_capacity(kept.len() + 1);
        let mut samples = Vec::new();
        offsets.push(0u32);
        for c in curves {
            samples.extend_from_slice(c.unwrap_or(&[]));
            offsets.push(samples.len() as u32);
        }
        Ok(TemporalChannel {
            max,
            min,
            offsets,
            samples,
            shutter,
            error: (worst, if n > 0 { sum / n as f64 } else { 0.0 }),
        })
    }

    /// A static channel as a time-resolved one with a single sample per voxel (the same
    /// field at every time).
    pub fn constant(channel: &Channel, shutter: [f32; 2]) -> Result<TemporalChannel, BuildError> {
        let curves = channel
            .active_voxels_iter()
            .map(|(v, c)| VoxelCurve {
                voxel: v,
                samples: vec![(shutter[0], c[0])],
            })
            .collect();
        TemporalChannel::from_curves(
            channel.kind(),
            *channel.transform(),
            curves,
            Tolerance {
                absolute: 0.0,
                relative: 0.0,
            },
            shutter,
        )
    }

    pub fn kind(&self) -> ChannelKind {
        self.max.kind()
    }

    /// The per-voxel maximum over the shutter (what temporal majorants are built from).
    pub fn max(&self) -> &Channel {
        &self.max
    }

    /// The per-voxel minimum over the shutter (the temporal minorants).
    pub fn min(&self) -> &Channel {
        &self.min
    }

    pub fn shutter(&self) -> [f32; 2] {
        self.shutter
    }

    /// What the asset stores: the shutter, the maxima channel, the offsets and the samples.
    #[allow(clippy::type_complexity)]
    pub(crate) fn parts(&self) -> ([f32; 2], &Channel, &[u32], &[(f32, f32)], (f32, f64)) {
        (
            self.shutter,
            &self.max,
            &self.offsets,
            &self.samples,
            self.error,
        )
    }

    /// The channel from stored parts, validated: one curve per active voxel of `max`,
    /// offsets increasing to the sample count, times finite, sorted and within the shutter,
    /// values finite and non-negative, each voxel's maximum its curve's. The minima are
    /// derived.
    pub(crate) fn from_parts(
        shutter: [f32; 2],
        max: Channel,
        offsets: Vec<u32>,
        samples: Vec<(f32, f32)>,
        error: (f32, f64),
    ) -> Result<TemporalChannel, String> {
        if !(shutter[0].is_finite() && shutter[1].is_finite() && shutter[0] <= shutter[1]) {
            return Err(format!("shutter {shutter:?} is not an interval"));
        }
        let n = max.active_voxels() as usize;
        if offsets.len() != n + 1 || offsets.first() != Some(&0) {
            return Err(format!("{} offsets for {n} voxels", offsets.len()));
        }
        if offsets.windows(2).any(|w| w[0] >= w[1]) || offsets[n] as usize != samples.len() {
            return Err("curve offsets do not increase to the sample count".into());
        }
        let mut mins = Vec::with_capacity(n);
        for (v, c) in max.active_voxels_iter() {
            let s = max.value_slot(v).ok_or("a voxel without a slot")?;
            let curve = &samples[offsets[s] as usize..offsets[s + 1] as usize];
            let ok = curve.iter().all(|&(t, x)| {
                t.is_finite() && (shutter[0]..=shutter[1]).contains(&t) && x.is_finite() && x >= 0.0
            }) && curve.windows(2).all(|w| w[0].0 <= w[1].0);
            if !ok || curve_max(curve) != c[0] {
                return Err(format!(
                    "the curve of voxel {v} is malformed or exceeds its bound"
                ));
            }
            mins.push((v, curve_min(curve)));
        }
        mins.sort_by_key(|(v, _)| (brick_of(*v).to_array(), v.to_array()));
        let min = bound_channel(max.kind(), *max.transform(), mins.into_iter())
            .map_err(|e| e.to_string())?;
        Ok(TemporalChannel {
            max,
            min,
            offsets,
            samples,
            shutter,
            error,
        })
    }

    /// The same curves with times and values rounded to half precision (the asset then
    /// stores 4 bytes a sample instead of 8): values move by at most 2⁻¹¹ of themselves
    /// (0.05%, well inside a 1% tolerance), times stay sorted and within the shutter. The
    /// bounds are rebuilt from the rounded curves, so they stay exact.
    pub fn to_half(&self) -> Result<TemporalChannel, BuildError> {
        let [open, close] = self.shutter;
        let round = |x: f32| f16::from_f32(x).to_f32();
        let mut samples = Vec::with_capacity(self.samples.len());
        for &(t, v) in &self.samples {
            samples.push((round(t).clamp(open, close), round(v).max(0.0)));
        }
        let mut max_of = Vec::new();
        let mut min_of = Vec::new();
        for (v, _) in self.max.active_voxels_iter() {
            let Some(s) = self.max.value_slot(v) else {
                continue;
            };
            let c = &samples[self.offsets[s] as usize..self.offsets[s + 1] as usize];
            max_of.push((v, curve_max(c)));
            min_of.push((v, curve_min(c)));
        }
        let key = |(v, _): &(IVec3, f32)| (brick_of(*v).to_array(), v.to_array());
        max_of.sort_by_key(key);
        min_of.sort_by_key(key);
        let (kind, transform) = (self.kind(), *self.max.transform());
        let max = bound_channel(kind, transform, max_of.into_iter())?;
        let min = bound_channel(kind, transform, min_of.into_iter())?;
        // Rebuilt bricks keep the voxels, so the slots (and the offsets) are the same.
        let peak = samples.iter().map(|s| s.1).fold(0.0f32, f32::max);
        Ok(TemporalChannel {
            max,
            min,
            offsets: self.offsets.clone(),
            samples,
            shutter: self.shutter,
            error: (self.error.0 + peak * 2f32.powi(-11), self.error.1),
        })
    }

    /// Whether every sample is exact in half precision (how the asset stores them).
    pub(crate) fn is_half(&self) -> bool {
        let exact = |x: f32| f16::from_f32(x).to_f32() == x;
        self.samples.iter().all(|&(t, v)| exact(t) && exact(v))
    }

    /// Each voxel's maximum and minimum over the part `[t0, t1]` of the shutter (the curve at
    /// both ends and its samples between): the bounds of one time bin, on the voxels of
    /// [`TemporalChannel::max`].
    pub fn bounds_over(&self, [t0, t1]: [f32; 2]) -> Result<(Channel, Channel), BuildError> {
        let range = |c: &[(f32, f32)]| {
            let ends = [interpolate(c, t0), interpolate(c, t1)];
            let inside = c.iter().filter(|s| s.0 > t0 && s.0 < t1).map(|s| s.1);
            ends.into_iter()
                .chain(inside)
                .fold((f32::NEG_INFINITY, f32::INFINITY), |(hi, lo), v| {
                    (hi.max(v), lo.min(v))
                })
        };
        let ranges: Vec<(IVec3, (f32, f32))> = self.curves().map(|(v, c)| (v, range(c))).collect();
        let transform = *self.max.transform();
        let max = bound_channel(
            self.kind(),
            transform,
            ranges.iter().map(|(v, r)| (*v, r.0)),
        )?;
        let min = bound_channel(
            self.kind(),
            transform,
            ranges.iter().map(|(v, r)| (*v, r.1)),
        )?;
        Ok((max, min))
    }

    /// Largest and mean absolute error of the stored curves at the samples they were built
    /// from (the RDP tolerance bounds each).
    pub fn compression_error(&self) -> (f32, f64) {
        self.error
    }

    /// A static channel of the field at `time` (every voxel's curve evaluated there).
    pub fn frozen(&self, time: f32) -> Result<Channel, BuildError> {
        // Active voxels come brick by brick, as `bound_channel` takes them.
        let values = self.curves().map(|(v, c)| (v, interpolate(c, time)));
        bound_channel(self.kind(), *self.max.transform(), values)
    }

    /// Stored `(time, value)` samples over all voxels.
    pub fn sample_count(&self) -> usize {
        self.samples.len()
    }

    /// Voxels with a curve.
    pub fn active_voxels(&self) -> u64 {
        self.max.active_voxels()
    }

    /// Bytes of the curves (offsets and f32 samples) and the two bound channels.
    pub fn bytes(&self) -> usize {
        self.offsets.len() * 4 + self.samples.len() * 8 + self.max.bytes() + self.min.bytes()
    }

    /// The curve of voxel `v` (empty where inactive).
    pub fn curve(&self, v: IVec3) -> &[(f32, f32)] {
        match self.max.value_slot(v) {
            Some(s) => {
                let (a, b) = (self.offsets[s] as usize, self.offsets[s + 1] as usize);
                &self.samples[a..b]
            }
            None => &[],
        }
    }

    /// Voxel `v`'s value at `time` (0 where inactive; the end values beyond the shutter).
    #[inline]
    pub fn voxel_at(&self, v: IVec3, time: f32) -> f32 {
        let c = self.curve(v);
        if c.is_empty() {
            0.0
        } else {
            interpolate(c, time)
        }
    }

    /// The field at walk-space point `h` and `time` under `lookup` (as
    /// [`Channel::sample_walk`], every voxel evaluated at `time`).
    #[inline]
    pub fn sample_walk(&self, h: Vec3, lookup: Lookup, time: f32) -> f32 {
        let v = floor_cell(h);
        match lookup {
            Lookup::Nearest => self.voxel_at(v, time),
            Lookup::Trilinear => {
                let k = corners(v, |u| self.voxel_at(u, time));
                trilinear(&k, h - v.as_vec3())
            }
        }
    }

    /// The field at world point `p` and `time`.
    pub fn sample_world(&self, p: DVec3, lookup: Lookup, center: VoxelCenter, time: f32) -> f32 {
        self.sample_walk(self.max.world_to_walk(p, lookup, center), lookup, time)
    }

    /// Every voxel with a curve, and the curve.
    pub fn curves(&self) -> impl Iterator<Item = (IVec3, &[(f32, f32)])> + '_ {
        self.max
            .active_voxels_iter()
            .map(|(v, _)| (v, self.curve(v)))
    }
}
