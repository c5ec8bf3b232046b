//! A volume: up to one channel of each kind, the lookup its trackers use and where its
//! voxel values sit.

use glam::{DVec3, Vec3};

use crate::channel::{Channel, ChannelKind};
use crate::space::{walk_shift, Lookup, VoxelCenter, WalkRay, WorldRay};

/// The channels that can carry extinction, in the order of [`Mix`] weights and bounds.
pub const EXTINCTION: [ChannelKind; 2] = [ChannelKind::Density, ChannelKind::Flame];

/// Weights that combine extinction channels at query time: the field a tracker sees is
/// `Σ weights[c] · channel_c(x)` over [`EXTINCTION`] (e.g. density · 1 + flame · 0.3).
/// Weights must be ≥ 0 so that the combined bounds are `Σ w·min ≤ field ≤ Σ w·max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mix {
    pub weights: [f32; 2],
}

impl Mix {
    /// Density alone.
    pub const DENSITY: Mix = Mix {
        weights: [1.0, 0.0],
    };

    /// Flame alone.
    pub const FLAME: Mix = Mix {
        weights: [0.0, 1.0],
    };

    /// Density and flame with weight 1 each.
    pub const SUM: Mix = Mix {
        weights: [1.0, 1.0],
    };
}

/// A problem with the channels of a volume.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VolumeError {
    #[error("two {0} channels")]
    DuplicateChannel(&'static str),
    #[error("the density and flame channels have different transforms; extinction structures need one grid (resample one of them)")]
    ExtinctionGridsDiffer,
}

/// Channels with their lookup and voxel-centre convention.
#[derive(Debug, Clone, PartialEq)]
pub struct Volume {
    pub(crate) channels: Vec<Channel>,
    pub(crate) lookup: Lookup,
    pub(crate) center: VoxelCenter,
}

impl Volume {
    /// A volume of `channels` (at most one per kind). Density and flame, when both are
    /// present, must share one transform: the majorant structures live on their grid.
    pub fn new(
        channels: Vec<Channel>,
        lookup: Lookup,
        center: VoxelCenter,
    ) -> Result<Volume, VolumeError> {
        for (i, c) in channels.iter().enumerate() {
            if channels[..i].iter().any(|d| d.kind == c.kind) {
                return Err(VolumeError::DuplicateChannel(c.kind.name()));
            }
        }
        let ext: Vec<&Channel> = channels.iter().filter(|c| c.kind.is_extinction()).collect();
        if ext.len() == 2 && !ext[0].transform.approx_eq(&ext[1].transform, 1e-9) {
            return Err(VolumeError::ExtinctionGridsDiffer);
        }
        Ok(Volume {
            channels,
            lookup,
            center,
        })
    }

    /// The same volume placed by `linear` and `translation` (`world' = linear · world +
    /// translation`): every channel's index-to-world transform is composed with it, so the
    /// bricks, their bounds and every structure built on them are unchanged (instances).
    pub fn transformed(
        &self,
        linear: glam::DMat3,
        translation: DVec3,
    ) -> Result<Volume, crate::space::SpaceError> {
        let channels = self
            .channels
            .iter()
            .map(|c| {
                let t = &c.transform;
                Ok(Channel {
                    transform: crate::space::IndexTransform::new(
                        linear * t.linear(),
                        linear * t.translation() + translation,
                    )?,
                    ..c.clone()
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Volume {
            channels,
            lookup: self.lookup,
            center: self.center,
        })
    }

    /// The channel of `kind`, if present.
    pub fn channel(&self, kind: ChannelKind) -> Option<&Channel> {
        self.channels.iter().find(|c| c.kind == kind)
    }

    /// All channels.
    pub fn channels(&self) -> &[Channel] {
        &self.channels
    }

    /// The lookup trackers use.
    pub fn lookup(&self) -> Lookup {
        self.lookup
    }

    /// Where voxel values sit.
    pub fn center(&self) -> VoxelCenter {
        self.center
    }

    /// The grid the majorant structures live on: density's, else flame's.
    pub fn reference(&self) -> Option<&Channel> {
        self.channel(ChannelKind::Density)
            .or_else(|| self.channel(ChannelKind::Flame))
    }

    /// The extinction channels in [`EXTINCTION`] order.
    pub fn extinction_channels(&self) -> [Option<&Channel>; 2] {
        EXTINCTION.map(|k| self.channel(k))
    }

    /// A world ray in the structures' walk space (same `t`).
    pub fn walk_ray(&self, ray: &WorldRay) -> Option<WalkRay> {
        let r = self.reference()?;
        let t = r.transform();
        let shift = DVec3::splat(walk_shift(self.lookup, self.center));
        Some(WalkRay {
            origin: (t.world_to_index(ray.origin) + shift).as_vec3(),
            dir: t.world_dir_to_index(ray.dir).as_vec3(),
        })
    }

    /// The world point of walk-space point `h` (the inverse of [`Volume::walk_ray`]'s map).
    pub fn walk_to_world(&self, h: Vec3) -> Option<DVec3> {
        let r = self.reference()?;
        let shift = DVec3::splat(walk_shift(self.lookup, self.center));
        Some(r.transform().index_to_world(h.as_dvec3() - shift))
    }

    /// The mixed extinction field (density units) at walk-space point `h`.
    #[inline]
    pub fn extinction_walk(&self, h: Vec3, mix: Mix) -> f32 {
        let mut sum = 0.0;
        for (c, w) in self.extinction_channels().into_iter().zip(mix.weights) {
            if let Some(c) = c {
                if w != 0.0 {
                    sum += w * c.sample_walk(h, self.lookup, 0);
                }
            }
        }
        sum
    }

    /// Active voxels over all channels.
    pub fn active_voxels(&self) -> u64 {
        self.channels.iter().map(Channel::active_voxels).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builder::{ChannelBuilder, NonFinitePolicy, TileInput};
    use crate::space::IndexTransform;
    use glam::DMat3;

    #[test]
    fn a_transformed_volume_holds_the_same_field_at_the_moved_points() {
        let mut b = ChannelBuilder::new(
            ChannelKind::Density,
            IndexTransform::uniform(0.1),
            NonFinitePolicy::Reject,
        );
        for (i, v) in [0.5f32, 1.0].into_iter().enumerate() {
            b.add_tile(&TileInput {
                origin: [8 * i as i32, 0, 0],
                dim: 8,
                value: [v, 0.0, 0.0],
            })
            .expect("tile");
        }
        let v = Volume::new(
            vec![b.finish().expect("build").0],
            Lookup::Trilinear,
            VoxelCenter::Cell,
        )
        .expect("volume");
        let linear = DMat3::from_rotation_z(0.7) * DMat3::from_diagonal(DVec3::new(2.0, 1.0, 0.5));
        let shift = DVec3::new(3.0, -1.0, 0.25);
        let moved = v.transformed(linear, shift).expect("transform");
        let d0 = v.channel(ChannelKind::Density).expect("density");
        let d1 = moved.channel(ChannelKind::Density).expect("density");
        for p in [
            DVec3::new(0.3, 0.4, 0.4),
            DVec3::new(0.8, 0.4, 0.4),
            DVec3::new(1.2, 0.1, 0.7),
            DVec3::new(-0.5, 0.4, 0.4),
        ] {
            let a = d0.sample_world(p, Lookup::Trilinear, VoxelCenter::Cell, 0);
            let b = d1.sample_world(linear * p + shift, Lookup::Trilinear, VoxelCenter::Cell, 0);
            assert!((a - b).abs() < 1e-5, "{p}: {a} vs {b}");
        }
        assert!(v.transformed(DMat3::ZERO, shift).is_err());
    }
}
