//! A channel: one field (density, temperature, flame or velocity) as sparse 8³ bricks in a
//! flat arena, found in O(1) through a dense top-level index of brick slots.

use glam::{IVec3, Vec3};

use crate::brick::{BrickMeta, Precision, Values, BRICK};
use crate::space::{IndexTransform, Lookup, VoxelCenter};

/// What a channel holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ChannelKind {
    /// Smoke density (extinction per unit length = density · σ_t).
    Density,
    /// Mantaflow's heat (`temperature` in Blender's files; unitless, not Kelvin).
    Temperature,
    /// Mantaflow's flame (0–1): fire's emission and, optionally, its own extinction.
    Flame,
    /// Cell-centred velocity (vec3), in index voxels per simulation time unit.
    Velocity,
}

impl ChannelKind {
    /// Every kind, in asset order.
    pub const ALL: [ChannelKind; 4] = [
        ChannelKind::Density,
        ChannelKind::Temperature,
        ChannelKind::Flame,
        ChannelKind::Velocity,
    ];

    /// Values per voxel: 3 for velocity, 1 otherwise.
    pub fn components(self) -> usize {
        match self {
            ChannelKind::Velocity => 3,
            _ => 1,
        }
    }

    /// The name used on the command line and in assets.
    pub fn name(self) -> &'static str {
        match self {
            ChannelKind::Density => "density",
            ChannelKind::Temperature => "temperature",
            ChannelKind::Flame => "flame",
            ChannelKind::Velocity => "velocity",
        }
    }

    /// Parses a name as printed by [`ChannelKind::name`].
    pub fn from_name(name: &str) -> Option<ChannelKind> {
        ChannelKind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Whether the channel can take part in extinction (density and flame).
    pub fn is_extinction(self) -> bool {
        matches!(self, ChannelKind::Density | ChannelKind::Flame)
    }
}

/// Brick slot holding no brick.
pub(crate) const EMPTY_SLOT: u32 = u32::MAX;

/// A sparse field of 8³ bricks.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    pub(crate) kind: ChannelKind,
    pub(crate) transform: IndexTransform,
    /// Brick coordinate (voxel >> 3) of slot (0, 0, 0).
    pub(crate) slot_origin: IVec3,
    /// Slots per axis.
    pub(crate) slot_dims: IVec3,
    /// Brick index per slot, x-major (`(x · dy + y) · dz + z`), or `EMPTY_SLOT`.
    pub(crate) slots: Vec<u32>,
    pub(crate) bricks: Vec<BrickMeta>,
    /// Brick coordinate of each brick.
    pub(crate) brick_coords: Vec<IVec3>,
    /// `components` values per stored voxel, interleaved.
    pub(crate) values: Values,
}

impl Channel {
    /// What the channel holds.
    pub fn kind(&self) -> ChannelKind {
        self.kind
    }

    /// Index ↔ world transform of this channel's voxels.
    pub fn transform(&self) -> &IndexTransform {
        &self.transform
    }

    /// Storage precision.
    pub fn precision(&self) -> Precision {
        self.values.precision()
    }

    /// Number of bricks.
    pub fn brick_count(&self) -> usize {
        self.bricks.len()
    }

    /// Active voxels (constant bricks count 512).
    pub fn active_voxels(&self) -> u64 {
        self.bricks
            .iter()
            .map(|b| u64::from(b.active_count()))
            .sum()
    }

    /// Bytes of voxel storage: values, brick records, brick coordinates and slots.
    pub fn bytes(&self) -> usize {
        self.values.bytes()
            + self.bricks.len() * std::mem::size_of::<BrickMeta>()
            + self.brick_coords.len() * 12
            + self.slots.len() * 4
    }

    /// This channel with its values stored in `precision`.
    pub fn with_precision(&self, precision: Precision) -> Channel {
        Channel {
            values: self.values.to_precision(precision),
            ..self.clone()
        }
    }

    /// Each brick's brick coordinate (its voxels are `c · 8 .. c · 8 + 8` on each axis).
    pub fn brick_coords(&self) -> &[IVec3] {
        &self.brick_coords
    }

    /// Inclusive-exclusive voxel box of the bricks `[min, max)`, or `None` when empty.
    pub fn voxel_bounds(&self) -> Option<(IVec3, IVec3)> {
        let mut lo = IVec3::MAX;
        let mut hi = IVec3::MIN;
        for &c in &self.brick_coords {
            lo = lo.min(c);
            hi = hi.max(c);
        }
        (!self.brick_coords.is_empty()).then(|| (lo * BRICK, (hi + IVec3::ONE) * BRICK))
    }

    /// The brick holding voxel `v` and `v`'s in-brick offset.
    #[inline(always)]
    fn locate(&self, v: IVec3) -> Option<(&BrickMeta, usize)> {
        let s: IVec3 = (v >> 3i32) - self.slot_origin;
        if (s.x as u32) >= self.slot_dims.x as u32
            || (s.y as u32) >= self.slot_dims.y as u32
            || (s.z as u32) >= self.slot_dims.z as u32
        {
            return None;
        }
        let slot = ((s.x * self.slot_dims.y + s.y) * self.slot_dims.z + s.z) as usize;
        let id = self.slots[slot];
        if id == EMPTY_SLOT {
            return None;
        }
        let l = v & 7;
        Some((
            &self.bricks[id as usize],
            ((l.x << 6) | (l.y << 3) | l.z) as usize,
        ))
    }

    /// Component `c` of voxel `v`; inactive voxels are 0 (the fog-volume background).
    #[inline(always)]
    pub fn voxel_component(&self, v: IVec3, c: usize) -> f32 {
        match self.locate(v) {
            Some((b, n)) => match b.value_index(n) {
                Some(i) => self.values.get(i as usize * self.kind.components() + c),
                None => 0.0,
            },
            None => 0.0,
        }
    }

    /// The value of scalar voxel `v` (component 0); 0 where inactive.
    #[inline(always)]
    pub fn voxel(&self, v: IVec3) -> f32 {
        self.voxel_component(v, 0)
    }

    /// Where voxel `v`'s value sits among the channel's active voxels (a dense index
    /// `0 … active_voxels`), or `None` where inactive: per-voxel side data (a time-resolved
    /// curve) is kept in arrays indexed by it.
    #[inline(always)]
    pub fn value_slot(&self, v: IVec3) -> Option<usize> {
        let (b, n) = self.locate(v)?;
        b.value_index(n).map(|i| i as usize)
    }

    /// Whether voxel `v` is active.
    pub fn is_active(&self, v: IVec3) -> bool {
        self.locate(v)
            .is_some_and(|(b, n)| b.value_index(n).is_some())
    }

    /// Component `c` of the field at walk-space point `h` (see [`crate::space`]) under
    /// `lookup`: the voxel of cell `floor(h)` (nearest), or the trilinear blend of voxels
    /// `floor(h) … floor(h)+1` (trilinear).
    #[inline]
    pub fn sample_walk(&self, h: Vec3, lookup: Lookup, c: usize) -> f32 {
        let v = floor_cell(h);
        let base = v.as_vec3();
        match lookup {
            Lookup::Nearest => self.voxel_component(v, c),
            Lookup::Trilinear => {
                let f = h - base;
                // Corners in x, y, z bit order: corner k is v + (k>>2 & 1, k>>1 & 1, k & 1).
                let mut k = [0.0f32; 8];
                let l = v & 7;
                if l.x < 7 && l.y < 7 && l.z < 7 {
                    // All 8 corners in one brick (2 cases in 3): find it once.
                    if let Some((b, n)) = self.locate(v) {
                        let comps = self.kind.components();
                        for (j, kj) in k.iter_mut().enumerate() {
                            let off = n + ((j >> 2) << 6) + (((j >> 1) & 1) << 3) + (j & 1);
                            if let Some(i) = b.value_index(off) {
                                *kj = self.values.get(i as usize * comps + c);
                            }
                        }
                    }
                } else {
                    k = corners(v, |u| self.voxel_component(u, c));
                }
                trilinear(&k, f)
            }
        }
    }

    /// Walk-space position of a world point for this channel under `lookup` and `center`.
    pub fn world_to_walk(&self, p: glam::DVec3, lookup: Lookup, center: VoxelCenter) -> Vec3 {
        let shift = crate::space::walk_shift(lookup, center);
        (self.transform.world_to_index(p) + glam::DVec3::splat(shift)).as_vec3()
    }

    /// Component `c` at a world point.
    pub fn sample_world(
        &self,
        p: glam::DVec3,
        lookup: Lookup,
        center: VoxelCenter,
        c: usize,
    ) -> f32 {
        self.sample_walk(self.world_to_walk(p, lookup, center), lookup, c)
    }

    /// Every active voxel's coordinate and components (scalar channels fill `[0]`).
    pub fn active_voxels_iter(&self) -> impl Iterator<Item = (IVec3, [f32; 3])> + '_ {
        let comps = self.kind.components();
        self.bricks
            .iter()
            .zip(&self.brick_coords)
            .flat_map(move |(b, &bc)| {
                (0..512usize).filter_map(move |n| {
                    let i = b.value_index(n)? as usize;
                    let v = bc * BRICK
                        + IVec3::new((n >> 6) as i32, ((n >> 3) & 7) as i32, (n & 7) as i32);
                    let mut out = [0.0f32; 3];
                    for (c, o) in out.iter_mut().enumerate().take(comps) {
                        *o = self.values.get(i * comps + c);
                    }
                    Some((v, out))
                })
            })
    }
}

/// The cell `floor(h)` of walk-space point `h`, by truncation and a correction below zero:
/// the hottest line of a render, and `f32::floor` is a libm call on targets without SSE4.1
/// (the workspace builds for x86-64-v2, but a build may override it).
#[inline(always)]
pub fn floor_cell(h: Vec3) -> IVec3 {
    let t = h.as_ivec3();
    t - IVec3::select(h.cmplt(t.as_vec3()), IVec3::ONE, IVec3::ZERO)
}

/// The 8 corner values `value(v + d)` of trilinear cell `v`, in x, y, z bit order (corner k is
/// `v + (k>>2 & 1, k>>1 & 1, k & 1)`).
#[inline(always)]
pub fn corners(v: IVec3, mut value: impl FnMut(IVec3) -> f32) -> [f32; 8] {
    std::array::from_fn(|j| {
        value(v + IVec3::new((j >> 2) as i32 & 1, (j >> 1) as i32 & 1, j as i32 & 1))
    })
}

/// The trilinear blend of corner values `k` (see [`corners`]) at fractions `f` in the cell.
#[inline(always)]
pub fn trilinear(k: &[f32; 8], f: Vec3) -> f32 {
    let x00 = k[0] + f.x * (k[4] - k[0]);
    let x10 = k[2] + f.x * (k[6] - k[2]);
    let x01 = k[1] + f.x * (k[5] - k[1]);
    let x11 = k[3] + f.x * (k[7] - k[3]);
    let y0 = x00 + f.y * (x10 - x00);
    let y1 = x01 + f.y * (x11 - x01);
    y0 + f.z * (y1 - y0)
}
