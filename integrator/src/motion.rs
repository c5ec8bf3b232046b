//! Motion blur: the extinction of a volume at each path's shutter time.
//!
//! - Eulerian blur (Kim & Ko 2007; what Cycles does): a path at shutter time `dt` (frames
//!   from the cached frame) looks the density up where the velocity field says it came from,
//!   `ρ(x − v(x) · dt · scale)`. The motion-blur issue's baseline: exact for a constant
//!   velocity, an approximation otherwise. Its majorant is the global bound over the occupied
//!   box dilated by the largest displacement over the shutter.
//! - Time-resolved voxels (Wrenninge 2016): density, flame and temperature may each be a
//!   [`volume_core::temporal::TemporalChannel`] of a [`TemporalSet`], each voxel a curve over
//!   the shutter; the instance's own structure, built from the curves' per-voxel maxima and
//!   minima, bounds the extinction at every time, so every tracker runs on it unchanged.
//!
//! Emission moves with the smoke: [`Probe`] reads flame and temperature where the density is
//! read, at the path's time (back-advected under Eulerian blur, on the curves when they are
//! time-resolved).

use glam::{DVec3, Vec3};
use volume_core::temporal::TemporalSet;
use volume_core::walk::{GlobalBound, Interval, MajorantWalk};
use volume_core::{ChannelKind, Mix, Volume, WalkRay, WorldRay};

use crate::track::ray_medium::Scaled;
use crate::track::{Extinction, RayMedium, SingleRay};

/// How an instance moves over the shutter.
#[derive(Debug, Clone, Copy)]
pub enum Motion<'a> {
    /// Eulerian blur through the velocity channel.
    Eulerian(&'a EulerianMotion),
    /// Time-resolved channels: the instance's structure must bound them over the shutter
    /// (built from `CellBounds::over_time`).
    Resolved(&'a TemporalSet),
}

/// Where an instance's channels are read at one point of a path at the path's time: the
/// static channels at the point (back-advected under Eulerian blur), the time-resolved
/// ones on their curves.
#[derive(Clone, Copy)]
pub struct Probe<'a> {
    volume: &'a Volume,
    resolved: Option<&'a TemporalSet>,
    /// Walk-space and world point the channels are read at.
    h: Vec3,
    x: DVec3,
    /// Frames from the cached frame.
    dt: f32,
}

impl<'a> Probe<'a> {
    /// `volume` (moving by `motion`) at walk-space point `h`, world point `x`, time `dt`.
    #[inline]
    pub fn new(
        volume: &'a Volume,
        motion: Option<Motion<'a>>,
        h: Vec3,
        x: DVec3,
        dt: f32,
    ) -> Probe<'a> {
        let at = |h, x, resolved| Probe {
            volume,
            resolved,
            h,
            x,
            dt,
        };
        match motion {
            None => at(h, x, None),
            Some(Motion::Resolved(set)) => at(h, x, Some(set)),
            Some(Motion::Eulerian(m)) => {
                let (h, x) = m.displaced(volume, x, dt).unwrap_or((h, x));
                at(h, x, None)
            }
        }
    }

    /// Channel `kind` there (0 without it): extinction channels on the structures' walk
    /// grid, the others (temperature, which may have its own resolution) at the world point.
    #[inline]
    pub fn value(&self, kind: ChannelKind) -> f32 {
        let v = self.volume;
        let on_walk = kind == ChannelKind::Density || kind == ChannelKind::Flame;
        if let Some(t) = self.resolved.and_then(|s| s.get(kind)) {
            return if on_walk {
                t.sample_walk(self.h, v.lookup(), self.dt)
            } else {
                t.sample_world(self.x, v.lookup(), v.center(), self.dt)
            };
        }
        match v.channel(kind) {
            Some(c) if on_walk => c.sample_walk(self.h, v.lookup(), 0),
            Some(c) => c.sample_world(self.x, v.lookup(), v.center(), 0),
            None => 0.0,
        }
    }

    /// The mixed extinction field (density units) there.
    #[inline]
    pub fn extinction(&self, mix: Mix) -> f32 {
        let [wd, wf] = mix.weights;
        let part = |w: f32, k| if w != 0.0 { w * self.value(k) } else { 0.0 };
        part(wd, ChannelKind::Density) + part(wf, ChannelKind::Flame)
    }
}

/// What Eulerian blur of one volume needs.
#[derive(Debug, Clone)]
pub struct EulerianMotion {
    /// The global bound dilated by the largest displacement over the shutter.
    pub bound: GlobalBound,
    /// World units moved per velocity unit per frame (voxel size × time units per frame for
    /// Mantaflow's velocity, in voxels per time unit).
    pub scale: f32,
    /// The largest displacement over the shutter, in walk-space cells (rounded up, plus one
    /// for the lookup's footprint): how far the bound is dilated, and an emitter's reach.
    pub reach_cells: i32,
}

impl EulerianMotion {
    /// For `volume` over a shutter whose times lie within `max_frames` of the cached frame,
    /// `scale` as above; `None` without a velocity channel or extinction.
    pub fn new(volume: &Volume, max_frames: f32, scale: f32) -> Option<EulerianMotion> {
        let v = volume.channel(ChannelKind::Velocity)?;
        let r = volume.reference()?;
        let max_speed = v
            .active_voxels_iter()
            .map(|(_, c)| (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt())
            .fold(0.0f32, f32::max);
        // Displacement in the reference grid's cells (its smallest voxel edge).
        let size = r.transform().voxel_size();
        let edge = size.x.min(size.y).min(size.z) as f32;
        let cells = (max_speed * scale * max_frames.abs() / edge).ceil() as i32 + 1;
        let cells_bounds = volume_core::bounds::CellBounds::new(volume);
        Some(EulerianMotion {
            bound: GlobalBound::build(&cells_bounds).dilated(cells),
            scale,
            reach_cells: cells,
        })
    }
}

impl EulerianMotion {
    /// Where the field at world point `x` and time `dt` came from, `x − v(x) · dt · scale`,
    /// as a walk-space and a world point (`None` without velocity or extinction channels).
    #[inline]
    pub fn displaced(&self, volume: &Volume, x: DVec3, dt: f32) -> Option<(Vec3, DVec3)> {
        let vel = volume.channel(ChannelKind::Velocity)?;
        let r = volume.reference()?;
        let vel_at = |c| f64::from(vel.sample_world(x, volume.lookup(), volume.center(), c));
        let d = DVec3::new(vel_at(0), vel_at(1), vel_at(2)) * f64::from(self.scale * dt);
        let y = x - d;
        Some((r.world_to_walk(y, volume.lookup(), volume.center()), y))
    }
}

/// One volume's extinction along a world ray at shutter time `dt`, back-advected.
pub struct EulerianRay<'a> {
    pub motion: &'a EulerianMotion,
    pub ext: Extinction<'a>,
    pub world: WorldRay,
    pub ray: WalkRay,
    /// Frames from the cached frame.
    pub dt: f32,
}

impl<'a> EulerianRay<'a> {
    /// The dilated bound's interval (borrowing only the motion, not the ray).
    fn intervals_owned(&self, t_min: f32, t_max: f32) -> Scaled<std::option::IntoIter<Interval>> {
        // The dilated bound's minorant is 0, so decomposition and residual tracking stay valid.
        Scaled::new(
            self.motion
                .bound
                .walk(&self.ray, t_min, t_max, self.ext.mix),
            self.ext.sigma,
        )
    }
}

impl RayMedium for EulerianRay<'_> {
    type Intervals<'b>
        = Scaled<std::option::IntoIter<Interval>>
    where
        Self: 'b;
    fn intervals(&self, t_min: f32, t_max: f32) -> Self::Intervals<'_> {
        self.intervals_owned(t_min, t_max)
    }
    fn mu(&self, t: f32) -> f32 {
        let v = self.ext.volume;
        let x = self.world.origin + f64::from(t) * self.world.dir;
        match self.motion.displaced(v, x, self.dt) {
            Some((h, _)) => self.ext.at(h),
            None => self.ext.at(self.ray.at(t)),
        }
    }
}

/// A moving instance's extinction along one ray at the path's time `dt`.
pub struct MovingRay<'a, W> {
    pub motion: Motion<'a>,
    /// The instance's static walk of the ray (its intervals serve time-resolved density).
    pub single: SingleRay<'a, W>,
    pub world: WorldRay,
    /// Frames from the cached frame.
    pub dt: f32,
}

/// [`MovingRay`]'s intervals.
pub enum MovingIntervals<A, B> {
    Eulerian(A),
    Resolved(B),
}

impl<A, B> Iterator for MovingIntervals<A, B>
where
    A: Iterator<Item = Interval>,
    B: Iterator<Item = Interval>,
{
    type Item = Interval;
    #[inline]
    fn next(&mut self) -> Option<Interval> {
        match self {
            MovingIntervals::Eulerian(a) => a.next(),
            MovingIntervals::Resolved(b) => b.next(),
        }
    }
}

impl<W: MajorantWalk> RayMedium for MovingRay<'_, W> {
    type Intervals<'b>
        = MovingIntervals<Scaled<std::option::IntoIter<Interval>>, Scaled<W::Walk<'b>>>
    where
        Self: 'b;
    fn intervals(&self, t_min: f32, t_max: f32) -> Self::Intervals<'_> {
        match self.motion {
            Motion::Eulerian(m) => MovingIntervals::Eulerian(
                EulerianRay {
                    motion: m,
                    ext: self.single.ext,
                    world: self.world,
                    ray: self.single.ray,
                    dt: self.dt,
                }
                .intervals_owned(t_min, t_max),
            ),
            Motion::Resolved(_) => MovingIntervals::Resolved(self.single.intervals(t_min, t_max)),
        }
    }
    #[inline]
    fn mu(&self, t: f32) -> f32 {
        match self.motion {
            Motion::Eulerian(m) => EulerianRay {
                motion: m,
                ext: self.single.ext,
                world: self.world,
                ray: self.single.ray,
                dt: self.dt,
            }
            .mu(t),
            Motion::Resolved(_) => {
                let ext = &self.single.ext;
                let x = self.world.origin + f64::from(t) * self.world.dir;
                let p = Probe::new(
                    ext.volume,
                    Some(self.motion),
                    self.single.ray.at(t),
                    x,
                    self.dt,
                );
                ext.sigma * p.extinction(ext.mix)
            }
        }
    }
}
