//! Eulerian motion blur (Kim & Ko 2007; what Cycles does): a path at shutter time `dt`
//! (frames from the cached frame) looks the density up where the velocity field says it came
//! from, `ρ(x − v(x) · dt · scale)`. The motion-blur issue's baseline: exact for a
//! constant velocity, an approximation otherwise. Its majorant is the global bound over the
//! occupied box dilated by the largest displacement over the shutter.

use volume_core::walk::{GlobalBound, Interval, MajorantWalk};
use volume_core::{ChannelKind, Volume, WalkRay, WorldRay};

use crate::track::ray_medium::Scaled;
use crate::track::{Extinction, RayMedium};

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

impl RayMedium for EulerianRay<'_> {
    type Intervals<'b>
        = Scaled<std::option::IntoIter<Interval>>
    where
        Self: 'b;
    fn intervals(&self, t_min: f32, t_max: f32) -> Self::Intervals<'_> {
        // The dilated bound's minorant is 0, so decomposition and residual tracking stay valid.
        Scaled::new(
            self.motion
                .bound
                .walk(&self.ray, t_min, t_max, self.ext.mix),
            self.ext.sigma,
        )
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
