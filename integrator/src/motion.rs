//! Motion blur: the extinction of a volume at each path's shutter time.
//!
//! - Eulerian blur (Kim & Ko 2007; what Cycles does): a path at shutter time `dt` (frames
//!   from the cached frame) looks the density up where the velocity field says it came from,
//!   `ρ(x − v(x) · dt · scale)`. The motion-blur issue's baseline: exact for a constant
//!   velocity, an approximation otherwise. Its majorant is the global bound over the occupied
//!   box dilated by the largest displacement over the shutter.
//! - Time-resolved voxels (Wrenninge 2016): the density is a [`TemporalChannel`], each voxel
//!   a curve over the shutter; the instance's own structure, built from the curves' per-voxel
//!   maxima and minima, bounds it at every time, so every tracker runs on it unchanged.

use volume_core::temporal::TemporalChannel;
use volume_core::walk::{GlobalBound, Interval, MajorantWalk};
use volume_core::{ChannelKind, Volume, WalkRay, WorldRay};

use crate::track::ray_medium::Scaled;
use crate::track::{Extinction, RayMedium, SingleRay};

/// How an instance moves over the shutter.
#[derive(Debug, Clone, Copy)]
pub enum Motion<'a> {
    /// Eulerian blur through the velocity channel.
    Eulerian(&'a EulerianMotion),
    /// Time-resolved density: the instance's structure must bound it over the shutter
    /// (built from `CellBounds::over_time`).
    Resolved(&'a TemporalChannel),
}

/// What Eulerian blur of one volume needs.
#[derive(Debug, Clone)]
pub struct EulerianMotion {
    /// The global bound dilated by the largest displacement over the shutter.
    pub bound: GlobalBound,
    /// World units moved per velocity unit per frame (voxel size × time units per frame for
    /// Mantaflow's velocity, in voxels per time unit).
    pub scale: f32,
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
        })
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
        let Some(vel) = v.channel(ChannelKind::Velocity) else {
            return self.ext.at(self.ray.at(t));
        };
        let vel_at = |c| vel.sample_world(x, v.lookup(), v.center(), c);
        let d = glam::DVec3::new(
            f64::from(vel_at(0)),
            f64::from(vel_at(1)),
            f64::from(vel_at(2)),
        ) * f64::from(self.motion.scale * self.dt);
        let Some(r) = v.reference() else {
            return 0.0;
        };
        let h = r.world_to_walk(x - d, v.lookup(), v.center());
        self.ext.at(h)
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
            Motion::Resolved(tc) => {
                let ext = &self.single.ext;
                let h = self.single.ray.at(t);
                let v = ext.volume;
                // Flame, when weighted, stays as cached (only density is time-resolved).
                let w = ext.mix.weights[1];
                let flame = match (w != 0.0).then(|| v.channel(ChannelKind::Flame)).flatten() {
                    Some(f) => w * f.sample_walk(h, v.lookup(), 0),
                    None => 0.0,
                };
                ext.sigma * (ext.mix.weights[0] * tc.sample_walk(h, v.lookup(), self.dt) + flame)
            }
        }
    }
}
