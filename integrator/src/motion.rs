//! Motion blur: the extinction of a volume at each path's shutter time.
//!
//! - Eulerian blur (Kim & Ko 2007; what Cycles does): a path at shutter time `dt` (frames
//!   from the cached frame) looks the density up where the velocity field says it came from,
//!   `ρ(x − v(x) · dt · scale)`. The motion-blur issue's baseline: exact for a constant
//!   velocity, an approximation otherwise. Its majorant is the global bound over the occupied
//!   box dilated by the largest displacement over the shutter.
//! - Time-resolved voxels (Wrenninge 2016): density, flame and temperature may each be a
//!   [`volume_core::temporal::TemporalChannel`] of a [`TemporalSet`], each voxel a curve over
//!   the shutter; the instance's own structure (and voxel walk), built from the curves'
//!   per-voxel maxima and minima, bounds the extinction at every time, and the trackers'
//!   [`crate::track::Extinction`] reads the curves at the path's time, so every tracker runs
//!   on it unchanged — regular tracking too, the field at one time being trilinear per cell.
//!
//! Emission moves with the smoke: [`Probe`] reads flame and temperature where the density is
//! read, at the path's time (back-advected under Eulerian blur, on the curves when they are
//! time-resolved).

use glam::{DVec3, Vec3};
use volume_core::temporal::TemporalSet;
use volume_core::walk::{GlobalBound, Interval, MajorantWalk};
use volume_core::{ChannelKind, Mix, Volume, WalkRay, WorldRay};

use crate::track::ray_medium::Scaled;
use crate::track::{RayMedium, SingleRay};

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
    /// `volume` (moving by `motion`) at distance `t` along a ray (its walk-space form `walk`,
    /// world form `world`), at time `dt`.
    #[inline]
    pub fn along(
        volume: &'a Volume,
        motion: Option<Motion<'a>>,
        walk: &WalkRay,
        world: &WorldRay,
        t: f32,
        dt: f32,
    ) -> Probe<'a> {
        let (h, x) = (walk.at(t), world.origin + f64::from(t) * world.dir);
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
        match self.resolved {
            Some(set) => set.extinction_walk(self.volume, self.h, mix, self.dt),
            None => self.volume.extinction_walk(self.h, mix),
        }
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
        let max_speed = volume_core::temporal::max_speed(v);
        // Displacement in the reference grid's cells (its smallest voxel edge).
        let edge = r.transform().min_voxel_edge() as f32;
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

/// An instance under Eulerian blur along one ray at the path's time `dt`: the field read at
/// back-advected points, under the dilated global bound. (Time-resolved channels need no ray
/// of their own: [`crate::track::Extinction::temporal`] reads them at the path's time under
/// the instance's structure.)
pub struct EulerianRay<'a, W> {
    pub motion: &'a EulerianMotion,
    /// The instance's walk of the ray (its extinction and walk-space ray).
    pub single: SingleRay<'a, W>,
    pub world: WorldRay,
    /// Frames from the cached frame.
    pub dt: f32,
}

impl<W> RayMedium for EulerianRay<'_, W> {
    type Intervals<'b>
        = Scaled<std::option::IntoIter<Interval>>
    where
        Self: 'b;
    fn intervals(&self, t_min: f32, t_max: f32) -> Self::Intervals<'_> {
        // The dilated bound's minorant is 0, so decomposition and residual tracking stay
        // valid.
        let (ext, ray) = (&self.single.ext, &self.single.ray);
        Scaled::new(
            self.motion
                .bound
                .walk(ray, t_min, t_max.min(self.single.far), ext.mix),
            ext.sigma,
        )
    }
    #[inline]
    fn mu(&self, t: f32) -> f32 {
        self.mu_at(&self.probe(t))
    }
}

impl<'a, W> EulerianRay<'a, W> {
    /// Where the instance's channels are read at distance `t` along the ray.
    #[inline]
    pub fn probe(&self, t: f32) -> Probe<'a> {
        let ext = &self.single.ext;
        Probe::along(
            ext.volume,
            Some(Motion::Eulerian(self.motion)),
            &self.single.ray,
            &self.world,
            t,
            self.dt,
        )
    }

    /// The extinction at `p`, a probe of this ray ([`EulerianRay::probe`]): what
    /// [`RayMedium::mu`] gives there, for a caller that already read the point (one
    /// back-advection serves emission and extinction both).
    #[inline]
    pub fn mu_at(&self, p: &Probe<'_>) -> f32 {
        self.single.ext.sigma * p.extinction(self.single.ext.mix)
    }
}
