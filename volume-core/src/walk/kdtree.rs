//! An adaptive kd-tree of majorants [YIC*11]: leaves are boxes of cells with per-channel
//! bounds, split where that lowers the expected cost of tracking a random ray.
//!
//! **Cost model.** For uniformly random lines, the chance that a line meets a convex box is
//! proportional to its surface area S, and the mean chord through it is 4V/S (Cauchy). A
//! leaf with majorant μ therefore costs, per line meeting the root,
//! `(c_traverse · S + c_collision · σ · 4 · μ · V) / S_root`: one interval step for
//! each leaf crossed, and σ·μ tentative collisions per unit length (σ = collisions per
//! cell length per density unit, since majorants are in density units). The builder
//! splits a node at the candidate plane (every cell boundary along each axis, leaving at
//! least `min_leaf` cells on each side) that minimises the children's summed leaf cost —
//! the surface area heuristic's choice — recursively, then collapses, bottom up, every
//! subtree that costs more than a leaf. The cost constants are exposed in [`KdParams`].
//! The walk (`kdwalk.rs`) follows face links between leaves.

use crate::bounds::{Bounds, CellBounds};
use crate::space::CellBox;
use crate::volume::Mix;

use super::kdwalk::Ropes;

/// Build settings of the kd-tree.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KdParams {
    /// Smallest leaf edge in cells (a split leaves at least this many on each side).
    pub min_leaf: i32,
    /// Cost of stepping into one leaf (an interval), relative to `cost_collision`.
    pub cost_traverse: f32,
    /// Cost of one tentative collision (a density lookup and its arithmetic).
    pub cost_collision: f32,
    /// Expected collisions per cell length per density unit: the σ_t the tree is built for,
    /// times the voxel size. `None` picks [`DEFAULT_PEAK_COLLISIONS`]` / max`: a cell at the
    /// volume's peak mixed density holds that many expected collisions.
    pub sigma: Option<f32>,
    /// The mix whose majorant the topology is optimised for (bounds are stored per channel).
    pub mix: Mix,
    /// Deepest level.
    pub max_depth: u32,
    /// Drive adaptivity from a camera: fine in its frustum and near it, coarse elsewhere.
    pub camera: Option<CameraFocus>,
}

/// A camera that drives the kd-tree's adaptivity (course slide 38, for regular tracking,
/// whose cost is the cells it walks): the collision term of a region's cost is weighted by
/// `1 / (1 + (d / falloff)²)` at distance `d` from the eye, times `outside` when the region
/// lies out of the view cone. Regions the camera sees close up are refined; the rest stays
/// coarse. All in walk space (cells).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraFocus {
    /// Eye position.
    pub eye: glam::Vec3,
    /// Unit view direction.
    pub forward: glam::Vec3,
    /// Tangent of half the view cone's opening angle.
    pub tan_half_fov: f32,
    /// Distance (cells) at which a region's weight halves.
    pub falloff: f32,
    /// Weight of regions out of the view cone (0–1).
    pub outside: f32,
}

impl CameraFocus {
    /// The weight of box `b`: its centre's distance falloff, and `outside` unless the
    /// cone meets the box's bounding sphere.
    pub fn weight(&self, b: &CellBox) -> f32 {
        let lo = b.min.as_vec3();
        let hi = b.max.as_vec3();
        let centre = 0.5 * (lo + hi);
        let radius = 0.5 * (hi - lo).length();
        let v = centre - self.eye;
        let d = v.length();
        let falloff = 1.0 / (1.0 + (d / self.falloff.max(1e-6)).powi(2));
        if d <= radius {
            return 1.0; // the eye is inside the box
        }
        let along = v.dot(self.forward);
        let across = (d * d - along * along).max(0.0).sqrt();
        // In the cone if the sphere reaches within the cone's radius at that depth.
        let seen = along + radius > 0.0
            && across <= along.max(0.0) * self.tan_half_fov + radius * (1.0 + self.tan_half_fov);
        falloff * if seen { 1.0 } else { self.outside }
    }
}

impl KdParams {
    /// The defaults, with the topology fitted to a look whose free flights see `rates[0]`
    /// expected tentative collisions per world unit per unit of density and `rates[1]` per
    /// unit of flame (σ_t times the channel's weight, plus any emission-sampling rate),
    /// on a volume whose walk space has cells `voxel_edge` world units long: the mix is the
    /// rates per cell and σ is 1. `None` unless the rates are finite, ≥ 0 and not both 0,
    /// and the edge finite and > 0.
    pub fn for_rates(rates: [f32; 2], voxel_edge: f32) -> Option<KdParams> {
        let weights = rates.map(|r| r * voxel_edge);
        let valid = voxel_edge.is_finite()
            && voxel_edge > 0.0
            && weights.iter().all(|w| w.is_finite() && *w >= 0.0)
            && weights.iter().any(|&w| w > 0.0);
        valid.then(|| KdParams {
            sigma: Some(1.0),
            mix: Mix { weights },
            ..KdParams::default()
        })
    }
}

impl Default for KdParams {
    fn default() -> KdParams {
        KdParams {
            min_leaf: 2,
            cost_traverse: 1.0,
            // Measured by `plume bench structures` on the 2-core Xeon of BENCHMARKS.md: a
            // tentative collision (exponential step, trilinear lookup) costs 64–104 ns, a
            // step of the linked walk from leaf to leaf 47–51 ns.
            cost_collision: 2.0,
            sigma: None,
            mix: Mix::SUM,
            max_depth: 40,
            camera: None,
        }
    }
}

/// Expected collisions per voxel at the peak mixed density that a tree built without a σ
/// ([`KdParams::sigma`] `None`) is optimised for: the thin end of what the shipped shots
/// see (the explosion about 3, the fire_hr core 3.2, the smoke 4.5, the fire about 6 at the
/// flame's peak). At 3 the cost-optimal tree with `min_leaf` 1 comes within 7–20% of the
/// per-voxel limit on every frame, and the default tree is the cheapest structure on every
/// frame by the cost model (measured constants × intervals and collisions) and on the
/// shipped frames by 16–32% with timed walks too; on fire_hr its 38–48 k leaves outgrow the
/// 2 MB L2 and its timed cost ties the 4³ grid's (BENCHMARKS.md). At 1 (the value before)
/// the tree was 28–50% above the limit and tied on fire_hr as well. Renders and
/// `plume convert --kd-shot` build for the shot's own rate instead; this default serves
/// assets converted without a shot and the C ABI.
pub const DEFAULT_PEAK_COLLISIONS: f32 = 3.0;

pub(crate) const LEAF: u32 = 3;
pub(crate) const EMPTY_LEAF: u32 = (1 << 30) - 1;

/// One node: an interior node (axis 0–2, split plane, right child; the left child follows
/// it) or a leaf (its bounds index, or `EMPTY_LEAF`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct KdNode {
    pub(crate) split: f32,
    /// Bits 0–1: axis or `LEAF`; bits 2–31: right child or leaf index.
    pub(crate) meta: u32,
}

impl KdNode {
    pub(crate) fn axis(self) -> u32 {
        self.meta & 3
    }
    pub(crate) fn payload(self) -> u32 {
        self.meta >> 2
    }
}

/// The kd-tree over the occupied box.
#[derive(Debug, Clone, PartialEq)]
pub struct KdTree {
    pub(crate) extent: CellBox,
    pub(crate) nodes: Vec<KdNode>,
    pub(crate) leaves: Vec<Bounds>,
    pub(crate) leaf_boxes: Vec<CellBox>,
    pub(crate) params: KdParams,
    pub(crate) sigma: f32,
    /// The walk's face links, derived from the nodes.
    pub(crate) ropes: Box<Ropes>,
}

struct Builder<'a> {
    cells: &'a CellBounds,
    /// The resolved σ of [`KdParams::sigma`].
    sigma: f32,
    /// Mixed majorant per cell over `cells.cells()`.
    m: Vec<f32>,
    /// The camera's weight per cell (empty without a camera): a region's collision term is
    /// its majorant times the sum of its cells' weights, so splitting never raises it and
    /// the pruning stays consistent across levels.
    w: Vec<f32>,
    p: KdParams,
    nodes: Vec<KdNode>,
    leaves: Vec<Bounds>,
    leaf_boxes: Vec<CellBox>,
}

fn area(b: &CellBox) -> f32 {
    let d = b.dims().as_vec3();
    2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
}

impl Builder<'_> {
    /// `weight` is the number of cells, or with a camera the sum of their weights.
    fn leaf_cost(&self, b: &CellBox, mu: f32, weight: f32) -> f32 {
        self.p.cost_traverse * area(b) + self.p.cost_collision * self.sigma * 4.0 * mu * weight
    }

    /// Per-slab maxima of the mixed majorant and per-slab weight sums along each axis of
    /// `b`, in one pass.
    fn slabs(&self, b: &CellBox) -> ([Vec<f32>; 3], [Vec<f32>; 3]) {
        let d = b.dims();
        let zeros = || {
            [
                vec![0.0f32; d.x as usize],
                vec![0.0f32; d.y as usize],
                vec![0.0f32; d.z as usize],
            ]
        };
        let (mut s, mut ws) = (zeros(), zeros());
        let all = self.cells.cells();
        let ad = all.dims();
        for x in 0..d.x {
            for y in 0..d.y {
                let row = (((b.min.x + x - all.min.x) * ad.y + (b.min.y + y - all.min.y)) * ad.z
                    + (b.min.z - all.min.z)) as usize;
                let mut mx = 0.0f32;
                for (z, &v) in self.m[row..row + d.z as usize].iter().enumerate() {
                    mx = mx.max(v);
                    if v > s[2][z] {
                        s[2][z] = v;
                    }
                }
                s[0][x as usize] = s[0][x as usize].max(mx);
                s[1][y as usize] = s[1][y as usize].max(mx);
                let mut wsum = 0.0f32;
                if self.w.is_empty() {
                    wsum = d.z as f32;
                    ws[2].iter_mut().for_each(|v| *v += 1.0);
                } else {
                    for (z, &v) in self.w[row..row + d.z as usize].iter().enumerate() {
                        wsum += v;
                        ws[2][z] += v;
                    }
                }
                ws[0][x as usize] += wsum;
                ws[1][y as usize] += wsum;
            }
        }
        (s, ws)
    }

    /// Builds the subtree of `b`; returns its root's index and its expected cost.
    ///
    /// Every node is split at its best candidate plane as long as some plane lowers the
    /// majorant on one side, down to `min_leaf`; on the way back up a subtree is collapsed
    /// into a leaf wherever the leaf is cheaper. This finds the cheapest pruning of the split
    /// hierarchy, where stopping at the first split that does not pay at once would miss
    /// splits that pay only after further ones (e.g. carving empty space off a corner).
    fn build(&mut self, b: CellBox, depth: u32) -> (u32, f32) {
        let index = self.nodes.len() as u32;
        let (leaves_before, boxes_before) = (self.leaves.len(), self.leaf_boxes.len());
        let (slabs, weights) = self.slabs(&b);
        let mu = slabs[0].iter().copied().fold(0.0f32, f32::max);
        let total: f32 = weights[0].iter().sum();
        let leaf_cost = self.leaf_cost(&b, mu, total);
        let mut best: Option<(f32, usize, i32)> = None;
        if mu > 0.0 && depth < self.p.max_depth {
            let k_min = self.p.min_leaf.max(1);
            for (a, slab) in slabs.iter().enumerate() {
                let n = slab.len() as i32;
                if n < 2 * k_min || slab.iter().all(|&x| x == mu) {
                    continue; // too thin, or no plane on this axis lowers either side
                }
                let mut prefix = vec![0.0f32; slab.len() + 1];
                for i in 0..slab.len() {
                    prefix[i + 1] = prefix[i].max(slab[i]);
                }
                let mut suffix = vec![0.0f32; slab.len() + 1];
                for i in (0..slab.len()).rev() {
                    suffix[i] = suffix[i + 1].max(slab[i]);
                }
                let mut wl = 0.0f32;
                for k in 1..k_min {
                    wl += weights[a][k as usize - 1];
                }
                for k in k_min..=n - k_min {
                    wl += weights[a][k as usize - 1];
                    let (mut l, mut r) = (b, b);
                    l.max[a] = b.min[a] + k;
                    r.min[a] = b.min[a] + k;
                    let cost = self.leaf_cost(&l, prefix[k as usize], wl)
                        + self.leaf_cost(&r, suffix[k as usize], (total - wl).max(0.0));
                    if best.is_none_or(|(c, _, _)| cost < c) {
                        best = Some((cost, a, b.min[a] + k));
                    }
                }
            }
        }
        if let Some((_, a, plane)) = best {
            self.nodes.push(KdNode {
                split: plane as f32,
                meta: a as u32,
            });
            let (mut l, mut r) = (b, b);
            l.max[a] = plane;
            r.min[a] = plane;
            let (_, cost_l) = self.build(l, depth + 1);
            let (right, cost_r) = self.build(r, depth + 1);
            if cost_l + cost_r < leaf_cost * 0.999 {
                self.nodes[index as usize].meta = a as u32 | (right << 2);
                return (index, cost_l + cost_r);
            }
            // The leaf is cheaper: drop the subtree (it is the tail of every array).
            self.nodes.truncate(index as usize);
            self.leaves.truncate(leaves_before);
            self.leaf_boxes.truncate(boxes_before);
        }
        // Empty only if every channel is zero: the query mix may weigh a channel that the
        // mix the topology was optimised for ignores.
        let bounds = self.cells.reduce_stored(b);
        let payload = if bounds.iter().any(|c| c.max > 0.0) {
            self.leaves.push(bounds);
            self.leaf_boxes.push(b);
            self.leaves.len() as u32 - 1
        } else {
            EMPTY_LEAF
        };
        self.nodes.push(KdNode {
            split: 0.0,
            meta: LEAF | (payload << 2),
        });
        (index, leaf_cost)
    }
}

impl KdTree {
    /// Calls `f(index, node, box)` for every node reachable from the root, depth first, left
    /// child first, with the box of cells it covers within `extent`.
    pub(crate) fn visit_node_boxes(
        extent: CellBox,
        nodes: &[KdNode],
        mut f: impl FnMut(usize, &KdNode, CellBox),
    ) {
        let mut stack = vec![(0usize, extent)];
        while let Some((n, b)) = stack.pop() {
            let Some(node) = nodes.get(n) else { continue };
            f(n, node, b);
            if node.axis() == LEAF {
                continue;
            }
            let a = node.axis() as usize;
            let plane = node.split as i32;
            let (mut l, mut r) = (b, b);
            l.max[a] = plane.clamp(b.min[a], b.max[a]);
            r.min[a] = plane.clamp(b.min[a], b.max[a]);
            stack.push((node.payload() as usize, r));
            stack.push((n + 1, l));
        }
    }

    /// The boxes of the non-empty leaves, in leaf order, from the nodes and the extent (the
    /// asset stores only the nodes).
    pub(crate) fn derive_leaf_boxes(
        extent: CellBox,
        nodes: &[KdNode],
        leaf_count: usize,
    ) -> Vec<CellBox> {
        let mut boxes = vec![
            CellBox {
                min: extent.min,
                max: extent.min
            };
            leaf_count
        ];
        KdTree::visit_node_boxes(extent, nodes, |_, node, b| {
            if node.axis() == LEAF {
                if let Some(slot) = boxes.get_mut(node.payload() as usize) {
                    *slot = b;
                }
            }
        });
        boxes
    }

    /// Builds the tree over the occupied box of `cells`.
    pub fn build(cells: &CellBounds, mut params: KdParams) -> KdTree {
        // The asset format reads at most 60 levels.
        params.max_depth = params.max_depth.min(60);
        let extent = cells.tight_box(Mix::SUM);
        let m = cells.mixed_max(params.mix);
        let peak = m.iter().copied().fold(0.0f32, f32::max);
        let sigma = params.sigma.unwrap_or(if peak > 0.0 {
            DEFAULT_PEAK_COLLISIONS / peak
        } else {
            1.0
        });
        let w = match params.camera {
            Some(cam) => {
                let all = cells.cells();
                let d = all.dims();
                let mut w = Vec::with_capacity(all.cell_count() as usize);
                for x in 0..d.x {
                    for y in 0..d.y {
                        for z in 0..d.z {
                            let c = all.min + glam::IVec3::new(x, y, z);
                            w.push(cam.weight(&CellBox {
                                min: c,
                                max: c + glam::IVec3::ONE,
                            }));
                        }
                    }
                }
                w
            }
            None => Vec::new(),
        };
        let mut b = Builder {
            cells,
            sigma,
            m,
            w,
            p: params,
            nodes: Vec::new(),
            leaves: Vec::new(),
            leaf_boxes: Vec::new(),
        };
        if !extent.is_empty() {
            b.build(extent, 0);
        }
        KdTree::from_parts(extent, b.nodes, b.leaves, b.leaf_boxes, params, sigma)
    }

    /// The tree of built or decoded parts, with its walk's links derived.
    pub(crate) fn from_parts(
        extent: CellBox,
        nodes: Vec<KdNode>,
        leaves: Vec<Bounds>,
        leaf_boxes: Vec<CellBox>,
        params: KdParams,
        sigma: f32,
    ) -> KdTree {
        let ropes = Box::new(Ropes::new(extent, &nodes, &leaves));
        KdTree {
            extent,
            nodes,
            leaves,
            leaf_boxes,
            params,
            sigma,
            ropes,
        }
    }

    /// Non-empty leaves.
    pub fn leaf_count(&self) -> usize {
        self.leaves.len()
    }

    /// All nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Boxes and bounds of the non-empty leaves.
    pub fn leaves(&self) -> impl Iterator<Item = (&CellBox, &Bounds)> {
        self.leaf_boxes.iter().zip(&self.leaves)
    }

    /// The settings it was built with.
    pub fn params(&self) -> &KdParams {
        &self.params
    }

    /// The σ the tree was built for (resolved when [`KdParams::sigma`] was `None`).
    pub fn sigma(&self) -> f32 {
        self.sigma
    }
}
