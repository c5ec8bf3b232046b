//! The voxel walk of regular tracking: a two-level DDA (8³-cell blocks, skipping empty ones,
//! then the unit cells inside) that yields each cell the ray crosses with the field along
//! it in closed form, so optical depth is exact.
//!
//! - Nearest lookups: a cell holds one voxel, the field is constant on the segment.
//! - Trilinear lookups: a cell interpolates its 8 corner voxels; along a line the trilinear
//!   polynomial is a cubic in `t`. Its integral is exact, and [`CellSegment::invert`] places
//!   a collision at a given optical depth (Newton's method safeguarded by bisection).
//!   Treating such cells as homogeneous would be biased.

use glam::{IVec3, Vec3};

use crate::bounds::CellBounds;
use crate::space::{Lookup, WalkRay};
use crate::temporal::TemporalSet;
use crate::volume::{Mix, Volume};

use super::dda::GridDda;
use super::supervoxel::{SuperVoxelGrid, SuperVoxelWalk};
use super::MajorantWalk;

/// One cell crossed by a ray: the mixed field is `Σ_k poly[k] · (t − t0)^k` on `[t0, t1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellSegment {
    pub t0: f32,
    pub t1: f32,
    /// The walk-space cell.
    pub cell: IVec3,
    /// Cubic coefficients in `s = t − t0` (nearest lookups: a constant).
    pub poly: [f32; 4],
}

impl CellSegment {
    /// The field at `t`.
    #[inline]
    pub fn eval(&self, t: f32) -> f32 {
        let s = t - self.t0;
        let p = self.poly;
        p[0] + s * (p[1] + s * (p[2] + s * p[3]))
    }

    /// ∫ field dt from `t0` to `t0 + s`.
    #[inline]
    pub fn integral_to(&self, s: f32) -> f32 {
        let p = self.poly;
        s * (p[0] + s * (p[1] / 2.0 + s * (p[2] / 3.0 + s * p[3] / 4.0)))
    }

    /// Optical depth of the whole segment (density units × length).
    #[inline]
    pub fn optical_depth(&self) -> f32 {
        self.integral_to(self.t1 - self.t0)
    }

    /// The `t` at which the optical depth from `t0` reaches `tau`, or `None` when the segment
    /// holds less. The field is ≥ 0, so the integral is monotone: Newton steps are kept
    /// inside a shrinking bracket and replaced by bisection when they leave it.
    pub fn invert(&self, tau: f32) -> Option<f32> {
        let len = self.t1 - self.t0;
        let total = self.integral_to(len);
        if tau > total || len <= 0.0 {
            return None;
        }
        if self.poly[1] == 0.0 && self.poly[2] == 0.0 && self.poly[3] == 0.0 {
            return Some(
                self.t0
                    + if self.poly[0] > 0.0 {
                        tau / self.poly[0]
                    } else {
                        len
                    },
            );
        }
        let (mut lo, mut hi) = (0.0f32, len);
        let mut s = len * (tau / total.max(f32::MIN_POSITIVE));
        for _ in 0..40 {
            let f = self.integral_to(s) - tau;
            if f.abs() <= 1e-6 * tau.max(1e-12) {
                break;
            }
            if f > 0.0 {
                hi = s;
            } else {
                lo = s;
            }
            let d = self.eval(self.t0 + s);
            let newton = s - f / d;
            s = if d > 0.0 && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            if hi - lo <= 1e-7 * len {
                break;
            }
        }
        Some(self.t0 + s)
    }
}

/// Blocks of 8³ cells that tell the voxel walk where the field is non-zero.
#[derive(Debug, Clone, PartialEq)]
pub struct VoxelGrid {
    blocks: SuperVoxelGrid,
}

impl VoxelGrid {
    /// Builds the block level from a volume's cell bounds.
    pub fn build(cells: &CellBounds) -> VoxelGrid {
        VoxelGrid {
            blocks: SuperVoxelGrid::build(cells, 8),
        }
    }

    /// The part of `[t_min, t_max]` where `ray` crosses the box the walk covers (every
    /// cell that may hold a non-zero field lies inside it).
    pub fn clip(&self, ray: &WalkRay, t_min: f32, t_max: f32) -> Option<(f32, f32)> {
        let e = self.blocks.extent();
        crate::space::clip_box(e.min.as_vec3(), e.max.as_vec3(), ray, t_min, t_max)
    }

    /// The cells of `ray` in `[t_min, t_max]` where the mixed field of `volume` may be
    /// non-zero, front to back.
    pub fn walk<'a>(
        &'a self,
        volume: &'a Volume,
        ray: &WalkRay,
        t_min: f32,
        t_max: f32,
        mix: Mix,
    ) -> VoxelWalk<'a> {
        self.walk_covering(volume, ray, t_min, t_max, mix, Mix { weights: [0.0; 2] })
    }

    /// [`VoxelGrid::walk`], also yielding the cells where the field of mix `cover` is
    /// non-zero (with the polynomial of `mix`, which may be 0 there): emission integrated along
    /// a flight must visit flames in empty smoke.
    pub fn walk_covering<'a>(
        &'a self,
        volume: &'a Volume,
        ray: &WalkRay,
        t_min: f32,
        t_max: f32,
        mix: Mix,
        cover: Mix,
    ) -> VoxelWalk<'a> {
        let covers = cover.weights != [0.0; 2];
        let both = Mix {
            weights: [
                mix.weights[0].abs() + cover.weights[0].abs(),
                mix.weights[1].abs() + cover.weights[1].abs(),
            ],
        };
        VoxelWalk {
            volume,
            temporal: None,
            mix,
            cover: covers.then_some(both),
            ray: *ray,
            blocks: self
                .blocks
                .walk(ray, t_min, t_max, if covers { both } else { mix }),
            block_origin: IVec3::ZERO,
            cells: None,
        }
    }
}

/// The two-level walk of one ray.
pub struct VoxelWalk<'a> {
    volume: &'a Volume,
    /// The volume's time-resolved channels and the time to read them at.
    temporal: Option<(&'a TemporalSet, f32)>,
    mix: Mix,
    /// Also visit cells where this mix's field is non-zero.
    cover: Option<Mix>,
    ray: WalkRay,
    blocks: SuperVoxelWalk<'a>,
    /// The current block's first cell; `cells` walks the block's cells relative to it.
    block_origin: IVec3,
    cells: Option<GridDda>,
}

impl<'a> VoxelWalk<'a> {
    /// The walk with the channels of `temporal` read on their curves at its time: the field
    /// at that time is still trilinear per cell, so the segments stay exact. The grid must
    /// bound the field over the shutter (built from `CellBounds::over_time`).
    pub fn at_time(mut self, temporal: Option<(&'a TemporalSet, f32)>) -> VoxelWalk<'a> {
        self.temporal = temporal;
        self
    }

    /// The mixed value of voxel `v`.
    #[inline]
    fn voxel(&self, mix: Mix, v: IVec3) -> f32 {
        if let Some((set, time)) = self.temporal {
            let mut sum = 0.0;
            for (k, w) in crate::volume::EXTINCTION.into_iter().zip(mix.weights) {
                if w != 0.0 {
                    sum += w * set.voxel(self.volume, k, v, time);
                }
            }
            return sum;
        }
        let mut sum = 0.0;
        for (c, w) in self
            .volume
            .extinction_channels()
            .into_iter()
            .zip(mix.weights)
        {
            if let (Some(c), true) = (c, w != 0.0) {
                sum += w * c.voxel(v);
            }
        }
        sum
    }

    fn segment(&self, cell: IVec3, t0: f32, t1: f32) -> CellSegment {
        self.segment_of(self.mix, cell, t0, t1)
    }

    /// The segment of the field of `mix` in `cell` over `[t0, t1]`.
    fn segment_of(&self, mix: Mix, cell: IVec3, t0: f32, t1: f32) -> CellSegment {
        let poly = match self.volume.lookup() {
            Lookup::Nearest => [self.voxel(mix, cell), 0.0, 0.0, 0.0],
            Lookup::Trilinear => {
                let c = |dx, dy, dz| self.voxel(mix, cell + IVec3::new(dx, dy, dz));
                let (c000, c100, c010, c001) = (c(0, 0, 0), c(1, 0, 0), c(0, 1, 0), c(0, 0, 1));
                let (c110, c101, c011, c111) = (c(1, 1, 0), c(1, 0, 1), c(0, 1, 1), c(1, 1, 1));
                let k0 = c000;
                let (kx, ky, kz) = (c100 - c000, c010 - c000, c001 - c000);
                let kxy = c110 - c100 - c010 + c000;
                let kxz = c101 - c100 - c001 + c000;
                let kyz = c011 - c010 - c001 + c000;
                let kxyz = c111 - c110 - c101 - c011 + c100 + c010 + c001 - c000;
                let p = (self.ray.at(t0) - cell.as_vec3()).clamp(Vec3::ZERO, Vec3::ONE);
                let (a, b, cz) = (p.x, p.y, p.z);
                let Vec3 { x: u, y: v, z: w } = self.ray.dir;
                [
                    k0 + kx * a
                        + ky * b
                        + kz * cz
                        + kxy * a * b
                        + kxz * a * cz
                        + kyz * b * cz
                        + kxyz * a * b * cz,
                    kx * u
                        + ky * v
                        + kz * w
                        + kxy * (a * v + b * u)
                        + kxz * (a * w + cz * u)
                        + kyz * (b * w + cz * v)
                        + kxyz * (a * b * w + a * cz * v + b * cz * u),
                    kxy * u * v
                        + kxz * u * w
                        + kyz * v * w
                        + kxyz * (a * v * w + b * u * w + cz * u * v),
                    kxyz * u * v * w,
                ]
            }
        };
        CellSegment { t0, t1, cell, poly }
    }
}

impl Iterator for VoxelWalk<'_> {
    type Item = CellSegment;

    fn next(&mut self) -> Option<CellSegment> {
        loop {
            while let Some((c, t0, t1)) = self.cells.as_mut().and_then(Iterator::next) {
                if t1 <= t0 {
                    continue;
                }
                let seg = self.segment(self.block_origin + c, t0, t1);
                if seg.poly != [0.0; 4] {
                    return Some(seg);
                }
                if let Some(cover) = self.cover {
                    if self.segment_of(cover, self.block_origin + c, t0, t1).poly != [0.0; 4] {
                        return Some(seg);
                    }
                }
            }
            let (origin, t0, t1, _) = self.blocks.next_block()?;
            self.block_origin = origin;
            self.cells = Some(GridDda::new(origin, 1, IVec3::splat(8), &self.ray, t0, t1));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inversion_finds_the_depth_of_a_cubic() {
        let seg = CellSegment {
            t0: 1.0,
            t1: 3.0,
            cell: IVec3::ZERO,
            poly: [0.2, 0.5, -0.1, 0.03],
        };
        for k in 1..10 {
            let tau = seg.optical_depth() * k as f32 / 10.0;
            let t = seg.invert(tau).expect("inside");
            assert!(
                (seg.integral_to(t - seg.t0) - tau).abs() < 1e-5,
                "tau {tau} at t {t}"
            );
        }
        assert!(seg.invert(seg.optical_depth() * 1.01).is_none());
        let flat = CellSegment {
            poly: [2.0, 0.0, 0.0, 0.0],
            ..seg
        };
        assert_eq!(flat.invert(1.0), Some(1.5));
    }
}
