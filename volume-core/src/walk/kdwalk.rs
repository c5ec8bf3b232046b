//! The kd-tree's ray traversal with neighbour links ("ropes", Havran, Bittner & Žára 1998;
//! Popov et al. 2007, *Stackless KD-Tree Traversal for High Performance GPU Ray Tracing*).
//!
//! Each leaf keeps, per face, a link to the deepest node whose box holds the whole slab of
//! cells beyond that face. A walk finds its first leaf from an entry grid (per 4³ block of
//! cells, the deepest node holding the block grown by a cell); from then on it leaves each
//! leaf through the face its exit time picks, follows that face's link and locates the leaf
//! it enters within the linked subtree, which is usually a leaf or a level or two above
//! one. Locating compares the point at `t` with each plane and picks the child without a
//! branch, where a stack-based walk takes an unpredictable branch at every interior node it
//! meets between two leaves (5–6 nodes per leaf on `fire_hr`).
//!
//! **Robustness.** Leaf entry and exit times come from one formula, `(face − o) / d`. A leaf
//! the position picked is accepted only if the ray has entered it by `t` by that formula;
//! otherwise (the position rounded across a plane) the leaf is located again from the entry
//! grid by time, comparing `t` with each plane's crossing time by the same formula, so on a
//! face just crossed the two agree bit for bit and the tie goes forward. Every interval
//! handed out therefore passes the exact slab test of its leaf, and intervals follow each
//! other without gaps. Along an axis the ray does not move on (`d = 0`), plane times are ±∞
//! and the ray lies on the side its origin is on (on the plane: the upper side, as
//! half-open cells have it). Each step enters a leaf beyond a face crossed forward, so a
//! walk ends; rounding can only make a leaf's interval empty, never repeat it.

use crate::bounds::{weighted, Bounds};
use crate::space::{CellBox, WalkRay};
use crate::volume::Mix;

use super::kdtree::{KdNode, KdTree, EMPTY_LEAF, LEAF};
use super::{Interval, MajorantWalk};

/// No link: the face lies on the tree's extent.
const NONE: u32 = u32::MAX;

/// A node as the walk reads it: a leaf's payload is its [`RopeLeaf`] index.
#[derive(Debug, Clone, Copy, PartialEq)]
struct WalkNode {
    split: f32,
    /// Bits 0–1: axis or `LEAF`; bits 2–31: right child or rope-leaf index.
    meta: u32,
}

/// A link whose target is a leaf: the rope-leaf index, tagged, so that the walk goes
/// straight to it without reading the node (one dependent load less a step).
const LEAF_LINK: u32 = 1 << 31;

/// One leaf (empty ones included: the walk crosses them) with its box and face links:
/// exactly one cache line, so a step of the walk touches one line of leaf data (the
/// leaf's means, read only for intervals handed out, live apart in [`Ropes::means`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
struct RopeLeaf {
    /// Per axis and side (`2·axis + 1` for the upper face): the node beyond (or, tagged
    /// with [`LEAF_LINK`], the leaf), or `NONE`.
    next: [u32; 6],
    /// Box faces relative to the extent's minimum: `faces[0]` the minimum corner,
    /// `faces[1]` the maximum, in cells.
    faces: [[f32; 3]; 2],
    /// Per channel, the leaf's majorant (zero for an empty leaf).
    max: [f32; 2],
    /// Per channel, the leaf's minorant.
    min: [f32; 2],
}

/// The kd-tree's traversal links, derived from its nodes (never stored in an asset).
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct Ropes {
    /// The extent's minimum corner: walk nodes and leaf faces are relative to it.
    origin: glam::Vec3,
    nodes: Vec<WalkNode>,
    leaves: Vec<RopeLeaf>,
    /// Per rope leaf, each channel's mean (the control residual ratio tracking uses).
    means: Vec<[f32; 2]>,
    /// Where a walk starts its first descent: per block of `ENTRY`³ cells of the extent,
    /// the deepest node holding the block grown by one cell on every side, so that the
    /// start point, however it rounds, lies inside it. Tracking restarts a walk at every
    /// scattering vertex and a shadow ray often ends within a leaf or two, so the descent
    /// from the root (17 levels on `fire_hr`) would otherwise be much of a walk's cost.
    entry: Vec<u32>,
    /// Blocks per axis of `entry`.
    entry_dims: glam::IVec3,
}

/// Edge of an entry block, in cells.
const ENTRY: i32 = 4;

impl Ropes {
    /// Links for the tree of `nodes` over `extent`, whose non-empty leaves hold `bounds`.
    pub(crate) fn new(extent: CellBox, nodes: &[KdNode], bounds: &[Bounds]) -> Ropes {
        let origin = extent.min;
        let mut walk_nodes = vec![
            WalkNode {
                split: 0.0,
                meta: LEAF | (EMPTY_LEAF << 2),
            };
            nodes.len()
        ];
        let mut leaves = Vec::new();
        let mut means = Vec::new();
        // Per rope leaf, its box relative to the extent (for the links below).
        let mut boxes = Vec::new();
        let rel = |b: CellBox| CellBox {
            min: b.min - extent.min,
            max: b.max - extent.min,
        };
        // Leaves get their rope index in visiting order.
        KdTree::visit_node_boxes(extent, nodes, |n, node, b| {
            let b = rel(b);
            walk_nodes[n] = if node.axis() == LEAF {
                let bounds = match node.payload() {
                    EMPTY_LEAF => Bounds::default(),
                    i => bounds.get(i as usize).copied().unwrap_or_default(),
                };
                leaves.push(RopeLeaf {
                    faces: [b.min.as_vec3().to_array(), b.max.as_vec3().to_array()],
                    next: [NONE; 6],
                    max: [bounds[0].max, bounds[1].max],
                    min: [bounds[0].min, bounds[1].min],
                });
                means.push([bounds[0].mean, bounds[1].mean]);
                boxes.push(b);
                WalkNode {
                    split: 0.0,
                    meta: LEAF | ((leaves.len() as u32 - 1) << 2),
                }
            } else {
                WalkNode {
                    split: node.split - extent.min[node.axis() as usize] as f32,
                    meta: node.meta,
                }
            };
        });
        let extent = rel(extent);
        let entry_dims = (extent.dims() + glam::IVec3::splat(ENTRY - 1)) / ENTRY;
        let mut ropes = Ropes {
            origin: origin.as_vec3(),
            nodes: walk_nodes,
            leaves,
            means,
            entry: Vec::new(),
            entry_dims: entry_dims.max(glam::IVec3::ZERO),
        };
        if !extent.is_empty() {
            let d = ropes.entry_dims;
            ropes.entry.reserve((d.x * d.y * d.z) as usize);
            for x in 0..d.x {
                for y in 0..d.y {
                    for z in 0..d.z {
                        let lo = glam::IVec3::new(x, y, z) * ENTRY;
                        let grown = CellBox {
                            min: lo - glam::IVec3::ONE,
                            max: lo + glam::IVec3::splat(ENTRY + 1),
                        };
                        ropes.entry.push(ropes.deepest(&grown));
                    }
                }
            }
        }
        for (i, b) in boxes.iter().enumerate() {
            for a in 0..3 {
                for upper in [false, true] {
                    // The slab of cells just beyond this face.
                    let mut region = *b;
                    if upper {
                        if b.max[a] >= extent.max[a] {
                            continue;
                        }
                        region.min[a] = b.max[a];
                        region.max[a] = b.max[a] + 1;
                    } else {
                        if b.min[a] <= extent.min[a] {
                            continue;
                        }
                        region.max[a] = b.min[a];
                        region.min[a] = b.min[a] - 1;
                    }
                    ropes.leaves[i].next[2 * a + usize::from(upper)] =
                        ropes.link(ropes.deepest(&region));
                }
            }
        }
        ropes
    }

    /// The entry grid's node for point `p` (relative to the extent): it holds `p` even when
    /// `p` is a rounding error off its block (the clamp takes a point a rounding error
    /// outside the extent back in; NaN casts to 0).
    fn entry_node(&self, p: glam::Vec3) -> u32 {
        let d = self.entry_dims;
        let c = (p / ENTRY as f32).floor().as_ivec3().clamp(
            glam::IVec3::ZERO,
            (d - glam::IVec3::ONE).max(glam::IVec3::ZERO),
        );
        self.entry
            .get(((c.x * d.y + c.y) * d.z + c.z) as usize)
            .copied()
            .unwrap_or(0)
    }

    /// The link to node `n`: the leaf itself, tagged, when `n` is a leaf.
    fn link(&self, n: u32) -> u32 {
        match self.nodes.get(n as usize) {
            Some(node) if node.meta & 3 == LEAF => LEAF_LINK | (node.meta >> 2),
            _ => n,
        }
    }

    /// The deepest node whose box holds all of `region` (relative to the extent).
    fn deepest(&self, region: &CellBox) -> u32 {
        let mut n = 0usize;
        while let Some(node) = self.nodes.get(n) {
            let a = (node.meta & 3) as usize;
            if a == LEAF as usize {
                break;
            }
            let plane = node.split as i32;
            if region.max[a] <= plane {
                n += 1;
            } else if region.min[a] >= plane {
                n = (node.meta >> 2) as usize;
            } else {
                break;
            }
        }
        n as u32
    }
}

/// The walk of one ray through a [`KdTree`]: the leaf it is in and where it entered it.
pub struct KdWalk<'a> {
    ropes: &'a Ropes,
    mix: Mix,
    /// The ray's origin relative to the extent's minimum.
    origin: [f32; 3],
    /// 1 / direction per axis (+∞ along axes the ray does not move on).
    inv_dir: [f32; 3],
    dir: [f32; 3],
    /// Whether the ray moves up each axis (axes it does not move on count as up).
    up: [bool; 3],
    t: f32,
    t_end: f32,
    /// The node to locate the next leaf from (at `t`), or `NONE` once the walk is over.
    node: u32,
    /// Leaves left before the walk gives up (a guard that never trips on a valid tree).
    budget: usize,
}

impl KdWalk<'_> {
    /// The point at `t`, relative to the extent.
    #[inline(always)]
    fn point(&self, t: f32) -> glam::Vec3 {
        glam::Vec3::from(self.origin) + t * glam::Vec3::from(self.dir)
    }

    /// The leaf holding the ray at `t`, from `node` down, deciding by position: the point
    /// at `t` is on a plane's upper side when it lies above it, or on it while the ray
    /// moves up (or not at all along that axis). One compare a level; the position's
    /// rounding can disagree with [`Self::locate_exact`] only within an ulp of a plane, and
    /// [`Iterator::next`] checks every leaf this picks.
    #[inline(always)]
    fn locate(&self, mut node: u32, t: f32) -> u32 {
        if node & LEAF_LINK != 0 {
            return node & !LEAF_LINK;
        }
        let p = self.point(t).to_array();
        loop {
            let Some(n) = self.ropes.nodes.get(node as usize) else {
                return NONE; // never on a valid tree; `next` then ends the walk
            };
            let a = (n.meta & 3) as usize;
            if a == LEAF as usize {
                return n.meta >> 2;
            }
            let upper = p[a] > n.split || (p[a] == n.split && self.up[a]);
            node = if upper { n.meta >> 2 } else { node + 1 };
        }
    }

    /// The leaf holding the ray at `t`, from `node` down, deciding by time: at each plane
    /// the ray is on the upper side when it has crossed it by `t` (moving up) or not yet
    /// reached it (moving down); ties go the way the ray moves. The same formula gives the
    /// leaves' exit times, so this agrees with them bit for bit.
    fn locate_exact(&self, mut node: u32, t: f32) -> u32 {
        loop {
            let Some(n) = self.ropes.nodes.get(node as usize) else {
                return NONE;
            };
            let a = (n.meta & 3) as usize;
            if a == LEAF as usize {
                return n.meta >> 2;
            }
            let ts = (n.split - self.origin[a]) * self.inv_dir[a];
            let upper = (t < ts) != self.up[a];
            node = if upper { n.meta >> 2 } else { node + 1 };
        }
    }
}

impl Iterator for KdWalk<'_> {
    type Item = Interval;

    #[inline]
    fn next(&mut self) -> Option<Interval> {
        while self.node != NONE {
            // The next leaf is located only when asked for: a tracker that stops in this
            // interval never pays for it.
            let mut leaf = self.locate(self.node, self.t);
            let Some(mut l) = self.ropes.leaves.get(leaf as usize) else {
                self.node = NONE;
                break;
            };
            // The ray must have entered the leaf by `t` by the exit times' own formula;
            // where the position's rounding put it in a leaf just ahead, decide by time.
            let mut entry = f32::NEG_INFINITY;
            for a in 0..3 {
                let face = l.faces[usize::from(!self.up[a])][a];
                entry = entry.max((face - self.origin[a]) * self.inv_dir[a]);
            }
            if entry > self.t {
                leaf = self.locate_exact(self.ropes.entry_node(self.point(self.t)), self.t);
                let Some(exact) = self.ropes.leaves.get(leaf as usize) else {
                    self.node = NONE;
                    break;
                };
                l = exact;
            }
            // Exit time: the nearest of the three faces ahead (NaN, from a ray lying in a
            // face plane it does not move across, loses every `<`).
            let mut exit = f32::INFINITY;
            let mut axis = 0usize;
            for a in 0..3 {
                let face = l.faces[usize::from(self.up[a])][a];
                let ta = (face - self.origin[a]) * self.inv_dir[a];
                if ta < exit {
                    exit = ta;
                    axis = a;
                }
            }
            let t0 = self.t;
            let t1 = exit.min(self.t_end).max(t0);
            self.t = t1;
            self.budget = self.budget.saturating_sub(1);
            self.node = if exit >= self.t_end || self.budget == 0 {
                NONE
            } else {
                l.next[2 * axis + usize::from(self.up[axis])]
            };
            if t1 > t0 {
                let majorant = weighted(l.max, self.mix);
                if majorant > 0.0 {
                    let mean = self
                        .ropes
                        .means
                        .get(leaf as usize)
                        .copied()
                        .unwrap_or([0.0; 2]);
                    return Some(Interval {
                        t0,
                        t1,
                        majorant,
                        minorant: weighted(l.min, self.mix),
                        mean: weighted(mean, self.mix),
                    });
                }
            }
        }
        None
    }
}

impl MajorantWalk for KdTree {
    type Walk<'a> = KdWalk<'a>;

    fn walk(&self, ray: &WalkRay, t_min: f32, t_max: f32, mix: Mix) -> KdWalk<'_> {
        let mut inv_dir = [f32::INFINITY; 3];
        let mut up = [true; 3];
        for a in 0..3 {
            let d = ray.dir[a];
            if d != 0.0 {
                inv_dir[a] = 1.0 / d;
                up[a] = d > 0.0;
            }
        }
        let mut w = KdWalk {
            ropes: &self.ropes,
            mix,
            origin: (ray.origin - self.ropes.origin).to_array(),
            inv_dir,
            dir: ray.dir.to_array(),
            up,
            t: 0.0,
            t_end: 0.0,
            node: NONE,
            budget: self.ropes.leaves.len() + 1,
        };
        if self.ropes.leaves.is_empty() {
            return w;
        }
        if let Some((t0, t1)) = self.extent.clip(ray, t_min, t_max) {
            w.t = t0;
            w.t_end = t1;
            w.node = self.ropes.entry_node(w.point(t0));
        }
        w
    }
}
