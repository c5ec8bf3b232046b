//! The temporally unstructured volume of one frame [Wre16]: sub-frame states over the
//! shutter from the frame and its velocity field, recorded per voxel as a curve.
//!
//! The state at time `t` (frames from the cached frame) solves the advection equation
//! `∂ρ/∂t + v·∇ρ = 0` under the frame's (steady) velocity: `ρ(x, t) = ρ(X(x, t), 0)`, with
//! `X` the characteristic through `x` traced back over `t` by midpoint (RK2) steps of at
//! most one voxel each. Each output voxel is rasterised directly at every sub-frame time (a
//! gather over the output grid, so no splatting holes), which follows curved paths through
//! the field where Eulerian blur [KK07] takes one straight step with the velocity at `x`.

use glam::{DVec3, IVec3};
use rayon::prelude::*;

use crate::builder::BuildError;
use crate::channel::{corners, trilinear, Channel, ChannelKind};
use crate::space::VoxelCenter;
use crate::volume::Volume;

use super::channel::{brick_of, TemporalChannel, VoxelCurve};
use super::rdp::Tolerance;
use super::set::TemporalSet;

/// How a frame becomes time-resolved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdvectSettings {
    /// `[open, close]` in frames from the cached frame (a 180° shutter centred on the
    /// frame: `[-0.25, 0.25]`).
    pub shutter: [f32; 2],
    /// Sub-frame states sampled over the shutter (at least 2).
    pub sub_frames: u32,
    /// Longest step of the characteristic trace, in voxels of the channel (1: follow the
    /// field voxel by voxel; a constant field is exact with any step).
    pub max_step_voxels: f32,
    /// World units moved per velocity unit per frame: Mantaflow's velocity is in voxels of
    /// its grid per simulation time unit, so this is the velocity grid's voxel size times
    /// the time units per frame (0.1 · 25 / 24 in the shipped bakes).
    pub scale: f32,
    /// RDP tolerance of the stored curves.
    pub tolerance: Tolerance,
}

/// What the build did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AdvectReport {
    /// Voxels examined (the channel's bricks dilated by the largest displacement).
    pub candidates: u64,
    /// Voxels with a non-zero curve.
    pub voxels: u64,
    /// Samples before compression (`voxels × sub_frames`) and after.
    pub raw_samples: u64,
    pub kept_samples: u64,
    /// Largest displacement over the shutter, in the channel's voxels.
    pub max_displacement_voxels: f32,
}

/// Why a frame could not be made time-resolved.
#[derive(Debug, thiserror::Error)]
pub enum AdvectError {
    #[error("the frame has no velocity channel to advect with")]
    NoVelocity,
    #[error("the frame has no {0} channel")]
    NoChannel(&'static str),
    #[error(
        "shutter [{0}, {1}] must be finite with open ≤ close, within one frame of the cached frame"
    )]
    BadShutter(f32, f32),
    #[error("at least 2 sub-frames are needed, got {0}")]
    TooFewSubFrames(u32),
    #[error(transparent)]
    Build(#[from] BuildError),
    #[error(transparent)]
    Set(#[from] super::set::TemporalSetError),
}

/// The sub-frame times: `sub_frames` evenly over the shutter.
pub fn sub_frame_times(s: &AdvectSettings) -> Vec<f32> {
    let n = s.sub_frames.max(2);
    (0..n)
        .map(|k| s.shutter[0] + (s.shutter[1] - s.shutter[0]) * k as f32 / (n - 1) as f32)
        .collect()
}

/// A velocity field on a dense grid, extended beyond the cache's active voxels.
///
/// Mantaflow stores velocity only where there is density, so at the frame the field is 0
/// just outside the smoke; tracing a characteristic back from a voxel the smoke moves into
/// over the shutter would then stand still and find nothing. The field is extended `layers`
/// voxels outward, layer by layer, each new voxel the mean of its known 6-neighbours (a
/// constant extrapolation along the normal, as level-set solvers extend velocities).
pub struct ExtendedVelocity {
    transform: crate::space::IndexTransform,
    center: VoxelCenter,
    /// Index-space voxel of `values[0]`.
    origin: IVec3,
    dims: IVec3,
    values: Vec<[f32; 3]>,
}

impl ExtendedVelocity {
    /// `velocity`'s active voxels extended by `layers` voxels.
    pub fn new(velocity: &Channel, center: VoxelCenter, layers: i32) -> ExtendedVelocity {
        let (lo, hi) = velocity
            .voxel_bounds()
            .unwrap_or((IVec3::ZERO, IVec3::ZERO));
        let origin = lo - IVec3::splat(layers);
        let dims = (hi - lo + IVec3::splat(2 * layers)).max(IVec3::ZERO);
        let n = (dims.x * dims.y * dims.z) as usize;
        let mut values = vec![[0.0f32; 3]; n];
        let mut known = vec![false; n];
        let index = |v: IVec3| -> Option<usize> {
            let l = v - origin;
            (l.cmpge(IVec3::ZERO).all() && l.cmplt(dims).all())
                .then(|| ((l.x * dims.y + l.y) * dims.z + l.z) as usize)
        };
        for (v, c) in velocity.active_voxels_iter() {
            if let Some(i) = index(v) {
                values[i] = c;
                known[i] = true;
            }
        }
        const NEIGHBOURS: [IVec3; 6] = [
            IVec3::X,
            IVec3::NEG_X,
            IVec3::Y,
            IVec3::NEG_Y,
            IVec3::Z,
            IVec3::NEG_Z,
        ];
        for _ in 0..layers {
            let mut next = Vec::new();
            for x in 0..dims.x {
                for y in 0..dims.y {
                    for z in 0..dims.z {
                        let v = origin + IVec3::new(x, y, z);
                        let Some(i) = index(v) else { continue };
                        if known[i] {
                            continue;
                        }
                        let (mut sum, mut k) = ([0.0f32; 3], 0);
                        for d in NEIGHBOURS {
                            if let Some(j) = index(v + d).filter(|&j| known[j]) {
                                for c in 0..3 {
                                    sum[c] += values[j][c];
                                }
                                k += 1;
                            }
                        }
                        if k > 0 {
                            next.push((i, sum.map(|s| s / k as f32)));
                        }
                    }
                }
            }
            if next.is_empty() {
                break;
            }
            for (i, v) in next {
                values[i] = v;
                known[i] = true;
            }
        }
        ExtendedVelocity {
            transform: *velocity.transform(),
            center,
            origin,
            dims,
            values,
        }
    }

    /// The velocity at world point `p`, trilinear between voxel values (0 beyond the
    /// extension).
    pub fn at(&self, p: DVec3) -> DVec3 {
        let g = self.transform.world_to_index(p) - DVec3::splat(self.center.offset());
        let c = g.floor();
        let f = (g - c).as_vec3();
        let base = c.as_ivec3();
        let voxel = |v: IVec3, k: usize| {
            let l = v - self.origin;
            if l.cmpge(IVec3::ZERO).all() && l.cmplt(self.dims).all() {
                self.values[((l.x * self.dims.y + l.y) * self.dims.z + l.z) as usize][k]
            } else {
                0.0
            }
        };
        DVec3::new(
            f64::from(trilinear(&corners(base, |v| voxel(v, 0)), f)),
            f64::from(trilinear(&corners(base, |v| voxel(v, 1)), f)),
            f64::from(trilinear(&corners(base, |v| voxel(v, 2)), f)),
        )
    }
}

/// The largest speed `|v|` over a velocity channel's active voxels.
pub fn max_speed(velocity: &Channel) -> f32 {
    velocity
        .active_voxels_iter()
        .map(|(_, c)| (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt())
        .fold(0.0f32, f32::max)
}

/// The point the characteristic through world point `x` at time `t` started from at time 0
/// (in frames; `scale` converts the field's units to world units a frame): `steps` midpoint
/// (RK2) steps back through the frame's `velocity`, held fixed over the shutter.
pub fn trace_back(velocity: &ExtendedVelocity, x: DVec3, t: f32, scale: f32, steps: u32) -> DVec3 {
    let dt = f64::from(t) / f64::from(steps.max(1)) * f64::from(scale);
    let mut p = x;
    for _ in 0..steps.max(1) {
        let mid = p - velocity.at(p) * (0.5 * dt);
        p -= velocity.at(mid) * dt;
    }
    p
}

/// Channel `kind` of `volume` resolved over the shutter by advection with its velocity: each
/// voxel's curve samples the frame's field, under the volume's lookup, at the back-traced
/// points.
pub fn advect_channel(
    volume: &Volume,
    kind: ChannelKind,
    s: &AdvectSettings,
) -> Result<(TemporalChannel, AdvectReport), AdvectError> {
    advect_channel_with(volume, kind, s, &|_, _| {})
}

/// [`advect_channel`] reporting progress: `progress(done, total)` in candidate bricks, from
/// the worker threads (for a progress bar).
pub fn advect_channel_with(
    volume: &Volume,
    kind: ChannelKind,
    s: &AdvectSettings,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<(TemporalChannel, AdvectReport), AdvectError> {
    let (set, mut reports) = advect_channels(volume, &[kind], s, progress)?;
    let c = set
        .get(kind)
        .cloned()
        .ok_or(AdvectError::NoChannel(kind.name()))?;
    Ok((c, reports.remove(0)))
}

/// Channels `kinds` of `volume` resolved over the shutter by advection with its velocity
/// (one extended velocity field serves them all; the temperature of a fire moves with its
/// flame), with one report per channel. `progress(done, total)` counts candidate bricks
/// over all the channels.
pub fn advect_channels(
    volume: &Volume,
    kinds: &[ChannelKind],
    s: &AdvectSettings,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<(TemporalSet, Vec<AdvectReport>), AdvectError> {
    let [open, close] = s.shutter;
    if !super::valid_shutter([open, close]) {
        return Err(AdvectError::BadShutter(open, close));
    }
    if s.sub_frames < 2 {
        return Err(AdvectError::TooFewSubFrames(s.sub_frames));
    }
    let velocity = volume
        .channel(ChannelKind::Velocity)
        .ok_or(AdvectError::NoVelocity)?;
    let channels = kinds
        .iter()
        .map(|&k| volume.channel(k).ok_or(AdvectError::NoChannel(k.name())))
        .collect::<Result<Vec<_>, _>>()?;
    let max_speed = max_speed(velocity);
    let t_abs = open.abs().max(close.abs());
    // The velocity extended as far as anything moves over the shutter, in its own voxels.
    let vedge = velocity.transform().min_voxel_edge() as f32;
    let layers = (max_speed * s.scale * t_abs / vedge).ceil() as i32 + 2;
    let extended = ExtendedVelocity::new(velocity, volume.center(), layers);
    let field = Advection {
        volume,
        velocity: &extended,
        max_speed,
        settings: s,
    };
    let sets: Vec<Vec<(i32, i32, i32)>> = channels.iter().map(|c| field.candidates(c)).collect();
    let total: u64 = sets.iter().map(|b| b.len() as u64).sum();
    let mut done = 0u64;
    let mut out = Vec::with_capacity(kinds.len());
    let mut reports = Vec::with_capacity(kinds.len());
    for (c, set) in channels.iter().zip(&sets) {
        let base = done;
        let (t, r) = field.resolve(c, set, &|k, _| progress(base + k, total))?;
        done += set.len() as u64;
        out.push(t);
        reports.push(r);
    }
    let set = TemporalSet::new(out)?;
    Ok((set, reports))
}

/// One frame's velocity, extended, and how to advect through it.
struct Advection<'a> {
    volume: &'a Volume,
    velocity: &'a ExtendedVelocity,
    max_speed: f32,
    settings: &'a AdvectSettings,
}

impl Advection<'_> {
    /// The channel's smallest voxel edge (world units) and largest displacement over the
    /// shutter in those voxels.
    fn reach(&self, channel: &Channel) -> (f32, f32) {
        let edge = channel.transform().min_voxel_edge() as f32;
        let [open, close] = self.settings.shutter;
        let t_abs = open.abs().max(close.abs());
        (edge, self.max_speed * self.settings.scale * t_abs / edge)
    }

    /// Candidate bricks: the channel's bricks dilated by the largest displacement (+1 for
    /// the trilinear footprint).
    fn candidates(&self, channel: &Channel) -> Vec<(i32, i32, i32)> {
        let (_, disp_voxels) = self.reach(channel);
        let reach = (disp_voxels.ceil() as i32 + 1 + 7) / 8;
        let bricks: std::collections::BTreeSet<[i32; 3]> = channel
            .active_voxels_iter()
            .map(|(v, _)| brick_of(v).to_array())
            .collect();
        let mut set = std::collections::BTreeSet::new();
        for b in &bricks {
            for dx in -reach..=reach {
                for dy in -reach..=reach {
                    for dz in -reach..=reach {
                        set.insert((b[0] + dx, b[1] + dy, b[2] + dz));
                    }
                }
            }
        }
        set.into_iter().collect()
    }

    /// `channel`'s curves over the candidate bricks `set`: each voxel's samples of the
    /// frame's field, under the volume's lookup, at the back-traced points.
    fn resolve(
        &self,
        channel: &Channel,
        set: &[(i32, i32, i32)],
        progress: &(dyn Fn(u64, u64) + Sync),
    ) -> Result<(TemporalChannel, AdvectReport), AdvectError> {
        let s = self.settings;
        let (center, lookup) = (self.volume.center(), self.volume.lookup());
        let (edge, disp_voxels) = self.reach(channel);
        let times = sub_frame_times(s);
        let step = s.max_step_voxels.max(1e-3);
        let transform = *channel.transform();
        let offset = center.offset();
        let mut report = AdvectReport {
            max_displacement_voxels: disp_voxels,
            candidates: set.len() as u64 * 512,
            ..Default::default()
        };
        // Each brick's voxels independently, in parallel; then in brick order.
        let done = std::sync::atomic::AtomicU64::new(0);
        let total = set.len() as u64;
        let per_brick: Vec<Vec<VoxelCurve>> = set
            .par_iter()
            .map(|&(bx, by, bz)| {
                let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                if k % 64 == 0 || k == total {
                    progress(k, total);
                }
                let o = IVec3::new(bx, by, bz) * 8;
                let mut out = Vec::new();
                for n in 0..512 {
                    let v = o + IVec3::new(n >> 6, (n >> 3) & 7, n & 7);
                    let x = transform.index_to_world(v.as_dvec3() + DVec3::splat(offset));
                    // Outward from the frame's time on each side, each time's point traced
                    // on from the one before: the field is held fixed, so tracing back over
                    // t₂ is tracing back over t₁ and then over t₂ − t₁. From the frame each
                    // time, the nine sub-frames of a shutter took 2.5 times the steps.
                    let mut samples = vec![(0.0f32, 0.0f32); times.len()];
                    let zero = times.partition_point(|&t| t < 0.0);
                    let sides: [&mut dyn Iterator<Item = usize>; 2] =
                        [&mut (zero..times.len()), &mut (0..zero).rev()];
                    for side in sides {
                        let (mut p, mut at) = (x, 0.0f32);
                        for i in side {
                            let t = times[i];
                            // Steps of at most `max_step_voxels` of displacement.
                            let steps = (self.max_speed * s.scale * (t - at).abs() / (edge * step))
                                .ceil() as u32;
                            if steps > 0 {
                                p = trace_back(self.velocity, p, t - at, s.scale, steps);
                            }
                            at = t;
                            samples[i] = (t, channel.sample_world(p, lookup, center, 0).max(0.0));
                        }
                    }
                    if samples.iter().any(|p| p.1 != 0.0) {
                        out.push(VoxelCurve { voxel: v, samples });
                    }
                }
                out
            })
            .collect();
        let curves: Vec<VoxelCurve> = per_brick.into_iter().flatten().collect();
        report.voxels = curves.len() as u64;
        report.raw_samples = report.voxels * times.len() as u64;
        let t = TemporalChannel::from_curves(
            channel.kind(),
            transform,
            curves,
            s.tolerance,
            s.shutter,
        )?;
        report.kept_samples = t.sample_count() as u64;
        Ok((t, report))
    }
}
