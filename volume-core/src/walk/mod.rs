//! Majorant walks: the one interface between structures and trackers (DESIGN.md).
//!
//! For a ray and a `t` range, a walk hands out front-to-back [`Interval`]s
//! `(t0, t1, majorant, minorant)` that cover the part of the ray where the field can be
//! non-zero exactly once; empty space between them is skipped. Bounds are kept per
//! extinction channel and combined with a [`Mix`] at query time, so one structure serves
//! every look. Majorants are in density units (the tracker multiplies by σ_t(λ)).
//!
//! Three structures: [`GlobalBound`] (the baseline), [`SuperVoxelGrid`] \[SKTM11\] walked
//! by 3D DDA, and the adaptive [`KdTree`] \[YIC*11\]. Hot loops are generic over
//! [`MajorantWalk`]; [`Structure`] is the enum for code that picks one at run time.

mod dda;
mod global;
pub(crate) mod kdtree;
mod kdwalk;
mod supervoxel;
mod voxel;

pub use dda::GridDda;
pub use global::GlobalBound;
pub use kdtree::{CameraFocus, KdParams, KdTree, DEFAULT_PEAK_COLLISIONS};
pub use supervoxel::SuperVoxelGrid;
pub use voxel::{CellSegment, VoxelGrid, VoxelWalk};

use crate::space::WalkRay;
use crate::volume::Mix;

/// A piece of a ray with bounds of the mixed field on it, in density units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub t0: f32,
    pub t1: f32,
    /// Upper bound of the field on `(t0, t1)`.
    pub majorant: f32,
    /// Lower bound of the field on `(t0, t1)` (the control of decomposition tracking).
    pub minorant: f32,
    /// The field's mean over the region the interval crosses (the control residual ratio
    /// tracking works best with \[NSJ14\]; any control keeps it unbiased).
    pub mean: f32,
}

/// A structure that walks rays front to back in intervals of bounded field.
pub trait MajorantWalk {
    /// The interval iterator.
    type Walk<'a>: Iterator<Item = Interval>
    where
        Self: 'a;

    /// Intervals of `ray` (in the volume's walk space) within `[t_min, t_max]`.
    fn walk(&self, ray: &WalkRay, t_min: f32, t_max: f32, mix: Mix) -> Self::Walk<'_>;
}

/// The most collisions a voxel's length at a volume's peak that delta tracking is asked to
/// meet (σ_t × the peak density × the voxel size): its cost grows with them, and dense
/// smoke has 1–100 (the shipped frames 1.4–4). At a million a path takes seconds and a
/// frame years, with no interrupt able to end the pixel in hand; an opaque solid is a
/// holdout, not a medium. `plume render` and the C ABI's trackers refuse more.
pub const MAX_COLLISIONS_PER_VOXEL: f64 = 1e5;

/// Which structure, for code that chooses at run time.
#[derive(Debug, Clone, PartialEq)]
pub enum Structure {
    Global(GlobalBound),
    SuperVoxel(SuperVoxelGrid),
    KdTree(KdTree),
}

impl Structure {
    /// A short name: `global`, `supervoxel` or `kdtree`.
    pub fn kind(&self) -> &'static str {
        match self {
            Structure::Global(_) => "global",
            Structure::SuperVoxel(_) => "supervoxel",
            Structure::KdTree(_) => "kdtree",
        }
    }

    /// The largest majorant anywhere under `mix` (density units): the field's bound at
    /// its peak, as the trackers see it.
    pub fn peak(&self, mix: Mix) -> f32 {
        let of = |b: &crate::bounds::Bounds| crate::bounds::mixed(b, mix).0;
        match self {
            Structure::Global(g) => of(&g.bounds()),
            Structure::SuperVoxel(s) => s.block_bounds().iter().map(of).fold(0.0, f32::max),
            Structure::KdTree(k) => k.leaves().map(|(_, b)| of(b)).fold(0.0, f32::max),
        }
    }
}

/// The walk of whichever structure a [`Structure`] holds.
pub enum StructureWalk<'a> {
    Global(<GlobalBound as MajorantWalk>::Walk<'a>),
    SuperVoxel(<SuperVoxelGrid as MajorantWalk>::Walk<'a>),
    KdTree(<KdTree as MajorantWalk>::Walk<'a>),
}

impl Iterator for StructureWalk<'_> {
    type Item = Interval;
    #[inline]
    fn next(&mut self) -> Option<Interval> {
        match self {
            StructureWalk::Global(w) => w.next(),
            StructureWalk::SuperVoxel(w) => w.next(),
            StructureWalk::KdTree(w) => w.next(),
        }
    }
}

impl MajorantWalk for Structure {
    type Walk<'a> = StructureWalk<'a>;
    fn walk(&self, ray: &WalkRay, t_min: f32, t_max: f32, mix: Mix) -> StructureWalk<'_> {
        match self {
            Structure::Global(s) => StructureWalk::Global(s.walk(ray, t_min, t_max, mix)),
            Structure::SuperVoxel(s) => StructureWalk::SuperVoxel(s.walk(ray, t_min, t_max, mix)),
            Structure::KdTree(s) => StructureWalk::KdTree(s.walk(ray, t_min, t_max, mix)),
        }
    }
}
