//! Encoding and validated decoding of each section.

use glam::{IVec3, Vec3};
use half::f16;

use super::wire::{In, Out};
use super::{tag_str, Asset, AssetErrorKind};
use crate::bounds::{mean_from_byte, quantize_mean, Bound, Bounds};
use crate::brick::{BrickMeta, Values};
use crate::channel::{Channel, ChannelKind, EMPTY_SLOT};
use crate::space::{CellBox, IndexTransform, Lookup, VoxelCenter};
use crate::temporal::{TemporalChannel, TemporalSet};
use crate::volume::{Mix, Volume};
use crate::walk::kdtree::{KdNode, EMPTY_LEAF, LEAF};
use crate::walk::{CameraFocus, GlobalBound, KdParams, KdTree, Structure, SuperVoxelGrid};

type R<T> = Result<T, AssetErrorKind>;

fn bad(what: impl Into<String>) -> AssetErrorKind {
    AssetErrorKind::Malformed(what.into())
}

fn put_box(o: &mut Out, b: &CellBox) {
    o.ivec3(b.min);
    o.ivec3(b.max);
}

fn get_box(i: &mut In<'_>, what: &str) -> R<CellBox> {
    Ok(CellBox {
        min: i.ivec3(what)?,
        max: i.ivec3(what)?,
    })
}

/// Bounds arrays: a mask of the channels stored (absent ones are zero), an encoding
/// (0: f32, 1: f16, used when every number is exactly a half, which structures ensure
/// with [`crate::bounds::stored`]), then per element min, max and the mean's byte
/// ([`quantize_mean`]) of each stored channel.
fn put_bounds_array(o: &mut Out, items: &[Bounds]) {
    let mut mask = 0u32;
    for b in items {
        for (k, c) in b.iter().enumerate() {
            if c.min != 0.0 || c.max != 0.0 {
                mask |= 1 << k;
            }
        }
    }
    let half_exact = |x: f32| f16::from_f32(x).to_f32() == x;
    let f16_ok = items
        .iter()
        .all(|b| b.iter().all(|c| half_exact(c.min) && half_exact(c.max)));
    o.u32(mask);
    o.u32(u32::from(f16_ok));
    o.array(items, |o, b| {
        for (k, c) in b.iter().enumerate() {
            if mask & (1 << k) != 0 {
                for x in [c.min, c.max] {
                    if f16_ok {
                        o.buf
                            .extend_from_slice(&f16::from_f32(x).to_bits().to_le_bytes());
                    } else {
                        o.f32(x);
                    }
                }
                o.buf.push(quantize_mean(c.min, c.max, c.mean).0);
            }
        }
    });
}

fn get_bounds_array(i: &mut In<'_>, what: &str) -> R<Vec<Bounds>> {
    let mask = i.u32(what)?;
    let enc = i.u32(what)?;
    if mask > 3 || enc > 1 {
        return Err(bad(format!(
            "{what}: bad channel mask {mask} or encoding {enc}"
        )));
    }
    let per = (mask.count_ones() * (1 + 2 * if enc == 1 { 2 } else { 4 })) as usize;
    i.array(what, per.max(1), |i| {
        let mut b = [Bound::default(); 2];
        for (k, c) in b.iter_mut().enumerate() {
            if mask & (1 << k) == 0 {
                continue;
            }
            let mut num = || -> R<f32> {
                if enc == 1 {
                    Ok(f16::from_bits(i.u16(what)?).to_f32())
                } else {
                    i.f32(what)
                }
            };
            c.min = num()?;
            c.max = num()?;
            if !(c.min.is_finite() && c.max.is_finite() && c.min <= c.max) {
                return Err(bad(format!(
                    "{what}: bound [{}, {}] is not a finite range",
                    c.min, c.max
                )));
            }
            c.mean = mean_from_byte(c.min, c.max, i.u8(what)?);
        }
        Ok(b)
    })
}

fn kind_code(k: ChannelKind) -> u32 {
    ChannelKind::ALL.iter().position(|&x| x == k).unwrap_or(0) as u32
}

/// A channel on disk: its slot index as an occupancy bitmask (bricks are stored in slot
/// order, x-major, so brick `i` is the `i`-th occupied slot), each brick's active mask and
/// kind, and the values. Brick coordinates and value offsets are derived on load.
fn encode_channel(c: &Channel) -> Vec<u8> {
    let mut o = Out::default();
    o.u32(kind_code(c.kind));
    o.u32(match c.values {
        Values::F32(_) => 0,
        Values::F16(_) => 1,
    });
    for x in c.transform.to_vdb_mat4() {
        o.f64(x);
    }
    o.ivec3(c.slot_origin);
    o.ivec3(c.slot_dims);
    let mut occupancy = vec![0u64; c.slots.len().div_ceil(64)];
    for (k, &s) in c.slots.iter().enumerate() {
        if s != EMPTY_SLOT {
            occupancy[k / 64] |= 1 << (k % 64);
        }
    }
    o.array(&occupancy, |o, w| o.u64(*w));
    // Brick kinds: 0 masked (its mask follows), 1 constant (a tile), 2 full (every voxel
    // active: no mask stored; the dense cores of a simulation are mostly full bricks).
    let kind_of = |b: &BrickMeta| match (b.constant, b.mask == [u64::MAX; 8]) {
        (1, _) => 1u8,
        (_, true) => 2,
        _ => 0,
    };
    o.array(&c.bricks, |o, b| o.buf.push(kind_of(b)));
    let masked: Vec<&BrickMeta> = c.bricks.iter().filter(|b| kind_of(b) == 0).collect();
    o.array(&masked, |o, b| {
        for w in b.mask {
            o.u64(w);
        }
    });
    match &c.values {
        Values::F32(v) => o.array(v, |o, x| o.f32(*x)),
        Values::F16(v) => o.array(v, |o, x| {
            o.buf.extend_from_slice(&x.to_bits().to_le_bytes())
        }),
    }
    o.buf
}

fn decode_channel(i: &mut In<'_>) -> R<Channel> {
    let kind = *ChannelKind::ALL
        .get(i.u32("channel kind")? as usize)
        .ok_or_else(|| bad("unknown channel kind"))?;
    let precision = i.u32("precision")?;
    let mut m = [0.0f64; 16];
    for x in &mut m {
        *x = i.f64("transform")?;
    }
    let transform =
        IndexTransform::from_vdb_mat4(&m).map_err(|e| bad(format!("transform: {e}")))?;
    let slot_origin = i.ivec3("slot origin")?;
    let slot_dims = i.ivec3("slot dims")?;
    if slot_dims.cmplt(IVec3::ZERO).any() || slot_dims.cmpgt(IVec3::splat(1 << 20)).any() {
        return Err(bad(format!("slot dims {slot_dims} out of range")));
    }
    let n_slots = slot_dims.x as u64 * slot_dims.y as u64 * slot_dims.z as u64;
    let occupancy = i.array("slot occupancy", 8, |i| i.u64("slot occupancy"))?;
    if occupancy.len() as u64 != n_slots.div_ceil(64) {
        return Err(bad(format!(
            "{} occupancy words for {n_slots} slots",
            occupancy.len()
        )));
    }
    let kinds = i.array("brick kinds", 1, |i| i.u32_byte("brick kind"))?;
    let stored_masks = i.array("brick masks", 64, |i| {
        let mut mask = [0u64; 8];
        for w in &mut mask {
            *w = i.u64("brick mask")?;
        }
        Ok(mask)
    })?;
    if stored_masks.len() != kinds.iter().filter(|&&k| k == 0).count() {
        return Err(bad("brick masks do not match the masked bricks"));
    }
    let mut next_mask = stored_masks.into_iter();
    let masks: Vec<[u64; 8]> = kinds
        .iter()
        .map(|&k| {
            if k == 0 {
                next_mask.next().unwrap_or([0; 8])
            } else {
                [u64::MAX; 8]
            }
        })
        .collect();
    let values = match precision {
        0 => Values::F32(i.array("values", 4, |i| i.f32("value"))?),
        1 => Values::F16(i.array("values", 2, |i| Ok(f16::from_bits(i.u16("value")?)))?),
        p => return Err(bad(format!("unknown precision code {p}"))),
    };
    let finite = match &values {
        Values::F32(v) => v.iter().all(|x| x.is_finite()),
        Values::F16(v) => v.iter().all(|x| x.is_finite()),
    };
    if !finite {
        return Err(bad("a stored value is NaN or infinite"));
    }
    let occupied: u64 = occupancy.iter().map(|w| u64::from(w.count_ones())).sum();
    if occupied != masks.len() as u64
        || occupancy
            .last()
            .is_some_and(|&w| n_slots % 64 != 0 && w >> (n_slots % 64) != 0)
    {
        return Err(bad(format!(
            "{occupied} occupied slots for {} bricks",
            masks.len()
        )));
    }
    let comps = kind.components();
    let mut slots = vec![EMPTY_SLOT; n_slots as usize];
    let mut bricks = Vec::with_capacity(masks.len());
    let mut coords = Vec::with_capacity(masks.len());
    let mut base = 0u64;
    for k in 0..n_slots as usize {
        if (occupancy[k / 64] >> (k % 64)) & 1 == 0 {
            continue;
        }
        let id = bricks.len();
        let meta = match kinds[id] {
            0 | 2 => BrickMeta::new(masks[id], base as u32),
            1 => BrickMeta::constant(base as u32),
            _ => return Err(bad("brick kind is not masked, constant or full")),
        };
        base += u64::from(meta.stored_count());
        if base > u32::MAX as u64 {
            return Err(bad("more values than 32-bit offsets reach"));
        }
        slots[k] = id as u32;
        let (dy, dz) = (slot_dims.y as usize, slot_dims.z as usize);
        coords.push(
            slot_origin
                + IVec3::new(
                    (k / (dy * dz)) as i32,
                    ((k / dz) % dy) as i32,
                    (k % dz) as i32,
                ),
        );
        bricks.push(meta);
    }
    if base * comps as u64 != values.len() as u64 {
        return Err(bad(format!(
            "bricks hold {base} voxels of {comps} values, the section {} values",
            values.len()
        )));
    }
    Ok(Channel {
        kind,
        transform,
        slot_origin,
        slot_dims,
        slots,
        bricks,
        brick_coords: coords,
        values,
    })
}

fn encode_kdtree(k: &KdTree) -> Vec<u8> {
    let mut o = Out::default();
    put_box(&mut o, &k.extent);
    let p = &k.params;
    o.i32(p.min_leaf);
    o.f32(p.cost_traverse);
    o.f32(p.cost_collision);
    o.f32(p.sigma.unwrap_or(-1.0));
    o.f32(p.mix.weights[0]);
    o.f32(p.mix.weights[1]);
    o.u32(p.max_depth);
    o.f32(k.sigma);
    o.u32(u32::from(p.camera.is_some()));
    let c = p.camera.unwrap_or(CameraFocus {
        eye: Vec3::ZERO,
        forward: Vec3::Z,
        tan_half_fov: 0.0,
        falloff: 0.0,
        outside: 0.0,
    });
    for x in [
        c.eye.x,
        c.eye.y,
        c.eye.z,
        c.forward.x,
        c.forward.y,
        c.forward.z,
        c.tan_half_fov,
        c.falloff,
        c.outside,
    ] {
        o.f32(x);
    }
    // The nodes in depth-first order as one byte each (0–2: the split axis, 3: a leaf with
    // bounds, 4: an empty leaf), then the split planes of the interior nodes as u16
    // offsets from the extent's minimum. Children and leaf indices follow from the order
    // and are rebuilt on load: the left child follows its parent, the right child follows
    // the left subtree, and leaves with bounds are numbered in order.
    o.array(&k.nodes, |o, n| {
        o.buf.push(match (n.meta & 3, n.meta >> 2) {
            (LEAF, EMPTY_LEAF) => 4,
            (LEAF, _) => 3,
            (a, _) => a as u8,
        })
    });
    let interior: Vec<u16> = k
        .nodes
        .iter()
        .filter(|n| n.meta & 3 != LEAF)
        .map(|n| {
            let a = (n.meta & 3) as usize;
            (n.split as i32 - k.extent.min[a]).clamp(0, 65535) as u16
        })
        .collect();
    o.array(&interior, |o, x| o.buf.extend_from_slice(&x.to_le_bytes()));
    put_bounds_array(&mut o, &k.leaves);
    o.buf
}

fn decode_kdtree(i: &mut In<'_>) -> R<KdTree> {
    let extent = get_box(i, "kd-tree extent")?;
    let min_leaf = i.i32("kd-tree parameters")?;
    let cost_traverse = i.f32("kd-tree parameters")?;
    let cost_collision = i.f32("kd-tree parameters")?;
    let sigma = i.f32("kd-tree parameters")?;
    let mix = Mix {
        weights: [i.f32("kd-tree mix")?, i.f32("kd-tree mix")?],
    };
    let max_depth = i.u32("kd-tree parameters")?;
    let resolved = i.f32("kd-tree sigma")?;
    let has_camera = i.u32("kd-tree camera")?;
    let mut c = [0.0f32; 9];
    for x in &mut c {
        *x = i.f32("kd-tree camera")?;
    }
    let camera = match has_camera {
        0 => None,
        1 => Some(CameraFocus {
            eye: Vec3::new(c[0], c[1], c[2]),
            forward: Vec3::new(c[3], c[4], c[5]),
            tan_half_fov: c[6],
            falloff: c[7],
            outside: c[8],
        }),
        x => return Err(bad(format!("kd-tree camera flag {x}"))),
    };
    let params = KdParams {
        min_leaf,
        cost_traverse,
        cost_collision,
        sigma: (sigma >= 0.0).then_some(sigma),
        mix,
        max_depth,
        camera,
    };
    let kinds = i.array("kd-tree nodes", 1, |i| i.u8("kd-tree node"))?;
    let splits = i.array("kd-tree splits", 2, |i| i.u16("kd-tree split"))?;
    let leaves = get_bounds_array(i, "kd-tree leaves")?;
    let nodes = rebuild_nodes(&kinds, &splits, extent, leaves.len())?;
    let leaf_boxes = KdTree::derive_leaf_boxes(extent, &nodes, leaves.len());
    Ok(KdTree::from_parts(
        extent, nodes, leaves, leaf_boxes, params, resolved,
    ))
}

/// The kd-tree's nodes from their depth-first kinds and split offsets: every node's right
/// child and every leaf's index, checking that the bytes describe exactly one tree of at
/// most 60 levels whose leaves with bounds are exactly `leaf_count`.
fn rebuild_nodes(
    kinds: &[u8],
    splits: &[u16],
    extent: CellBox,
    leaf_count: usize,
) -> R<Vec<KdNode>> {
    let mut nodes = Vec::with_capacity(kinds.len());
    let (mut next_split, mut next_leaf) = (0usize, 0u32);
    // Interior nodes whose left subtree is being read.
    let mut open: Vec<usize> = Vec::new();
    let mut done = kinds.is_empty();
    for (n, &k) in kinds.iter().enumerate() {
        if done {
            return Err(bad(format!(
                "kd-tree: {} nodes after the tree ended",
                kinds.len() - n
            )));
        }
        match k {
            0..=2 => {
                let off = *splits
                    .get(next_split)
                    .ok_or_else(|| bad("kd-tree: fewer splits than interior nodes"))?;
                next_split += 1;
                let a = usize::from(k);
                nodes.push(KdNode {
                    split: (extent.min[a] + i32::from(off)) as f32,
                    meta: u32::from(k),
                });
                open.push(n);
                if open.len() > 60 {
                    return Err(bad("kd-tree is deeper than 60 levels"));
                }
                continue;
            }
            3 => {
                nodes.push(KdNode {
                    split: 0.0,
                    meta: LEAF | (next_leaf << 2),
                });
                next_leaf += 1;
            }
            4 => nodes.push(KdNode {
                split: 0.0,
                meta: LEAF | (EMPTY_LEAF << 2),
            }),
            other => return Err(bad(format!("kd-tree: node kind {other}"))),
        }
        // A subtree ended at node n: the next node is the right child of the deepest open
        // node still waiting for one; nodes whose right subtree ended close.
        loop {
            match open.last().copied() {
                None => {
                    done = true;
                    break;
                }
                Some(p) if nodes[p].meta >> 2 == 0 => {
                    nodes[p].meta |= ((n + 1) as u32) << 2;
                    break;
                }
                Some(_) => {
                    open.pop();
                }
            }
        }
    }
    if !done || !open.is_empty() {
        return Err(bad("kd-tree: the nodes end inside the tree"));
    }
    if next_split != splits.len() || next_leaf as usize != leaf_count {
        return Err(bad(format!(
            "kd-tree: {} splits for {next_split} interior nodes, {leaf_count} leaf bounds for {next_leaf} leaves",
            splits.len()
        )));
    }
    Ok(nodes)
}

/// A time-resolved channel (density, flame or temperature; one section each): the shutter, the channel of per-voxel maxima (its bricks hold
/// the curves' voxels), and per voxel slot an offset into the `(time, value)` samples. The
/// minima are derived on load.
fn encode_temporal(t: &TemporalChannel) -> Vec<u8> {
    let mut o = Out::default();
    let (shutter, max, offsets, samples, error) = t.parts();
    o.f32(shutter[0]);
    o.f32(shutter[1]);
    o.f32(error.0);
    o.f64(error.1);
    // Half precision when every sample (hence every maximum) is exact in it.
    let half = t.is_half();
    o.u32(half as u32);
    let c = if half {
        encode_channel(&max.with_precision(crate::brick::Precision::F16))
    } else {
        encode_channel(max)
    };
    o.array(&c, |o, b| o.buf.push(*b));
    o.array(offsets, |o, x| o.u32(*x));
    if half {
        o.array(samples, |o, (t, v)| {
            o.buf
                .extend_from_slice(&f16::from_f32(*t).to_bits().to_le_bytes());
            o.buf
                .extend_from_slice(&f16::from_f32(*v).to_bits().to_le_bytes());
        });
    } else {
        o.array(samples, |o, (t, v)| {
            o.f32(*t);
            o.f32(*v);
        });
    }
    o.buf
}

fn decode_temporal(i: &mut In<'_>) -> R<TemporalChannel> {
    let shutter = [i.f32("shutter open")?, i.f32("shutter close")?];
    let error = (i.f32("largest error")?, i.f64("mean error")?);
    let half = match i.u32("sample precision")? {
        0 => false,
        1 => true,
        x => return Err(bad(format!("unknown sample precision {x}"))),
    };
    let bytes = i.array("maxima", 1, |i| i.u8("byte"))?;
    let max = decode_channel(&mut In::new(&bytes))?.with_precision(crate::brick::Precision::F32);
    let offsets = i.array("offsets", 4, |i| i.u32("offset"))?;
    let samples = if half {
        let h = |i: &mut In<'_>, what: &str| Ok(f16::from_bits(i.u16(what)?).to_f32());
        i.array("samples", 4, |i| Ok((h(i, "time")?, h(i, "value")?)))?
    } else {
        i.array("samples", 8, |i| Ok((i.f32("time")?, i.f32("value")?)))?
    };
    TemporalChannel::from_parts(shutter, max, offsets, samples, error).map_err(bad)
}

/// Every section's tag, index and payload.
pub(super) fn encode(a: &Asset) -> Vec<([u8; 4], u32, Vec<u8>)> {
    let mut out = Vec::new();
    let mut meta = Out::default();
    meta.u32(match a.volume.lookup {
        Lookup::Nearest => 0,
        Lookup::Trilinear => 1,
    });
    meta.u32(match a.volume.center {
        VoxelCenter::Index => 0,
        VoxelCenter::Cell => 1,
    });
    meta.array(&a.metadata, |o, (k, v)| {
        o.string(k);
        o.string(v);
    });
    out.push((*b"META", 0, meta.buf));
    for (n, c) in a.volume.channels.iter().enumerate() {
        out.push((*b"CHAN", n as u32, encode_channel(c)));
    }
    for (n, t) in a.temporal.iter().flat_map(|s| s.channels()).enumerate() {
        out.push((*b"TDEN", n as u32, encode_temporal(t)));
    }
    for (n, s) in a.structures.iter().enumerate() {
        let mut o = Out::default();
        let tag = match s {
            Structure::Global(g) => {
                put_box(&mut o, &g.extent);
                put_bounds_array(&mut o, &[g.bounds]);
                *b"GLOB"
            }
            Structure::SuperVoxel(g) => {
                o.ivec3(g.origin);
                o.i32(g.block);
                o.ivec3(g.dims);
                put_bounds_array(&mut o, &g.bounds);
                *b"SVOX"
            }
            Structure::KdTree(k) => {
                o.buf = encode_kdtree(k);
                *b"KDTR"
            }
        };
        out.push((tag, n as u32, o.buf));
    }
    out
}

/// The asset from validated sections.
pub(super) fn decode(sections: &[([u8; 4], u32, &[u8])]) -> R<Asset> {
    let mut lookup = None;
    let mut center = VoxelCenter::Index;
    let mut metadata = Vec::new();
    let mut channels = Vec::new();
    let mut structures = Vec::new();
    let mut temporal = Vec::new();
    for (tag, index, payload) in sections {
        let mut i = In::new(payload);
        let name = format!("section {}[{index}]", tag_str(tag));
        let ctx = |e: AssetErrorKind| match e {
            AssetErrorKind::Malformed(m) => AssetErrorKind::Malformed(format!("{name}: {m}")),
            other => other,
        };
        match tag {
            b"META" => {
                lookup = Some(match i.u32("lookup").map_err(ctx)? {
                    0 => Lookup::Nearest,
                    1 => Lookup::Trilinear,
                    x => return Err(ctx(bad(format!("unknown lookup code {x}")))),
                });
                center = match i.u32("voxel centre").map_err(ctx)? {
                    0 => VoxelCenter::Index,
                    1 => VoxelCenter::Cell,
                    x => return Err(ctx(bad(format!("unknown voxel-centre code {x}")))),
                };
                metadata = i
                    .array("metadata", 32, |i| {
                        Ok((i.string("key")?, i.string("value")?))
                    })
                    .map_err(ctx)?;
            }
            b"CHAN" => channels.push(decode_channel(&mut i).map_err(ctx)?),
            b"GLOB" => {
                let extent = get_box(&mut i, "extent").map_err(ctx)?;
                let bounds = get_bounds_array(&mut i, "bounds").map_err(ctx)?;
                let [bounds] = bounds[..] else {
                    return Err(ctx(bad("the global bound needs exactly one element")));
                };
                structures.push(Structure::Global(GlobalBound { extent, bounds }));
            }
            b"SVOX" => {
                let origin = i.ivec3("origin").map_err(ctx)?;
                let block = i.i32("block").map_err(ctx)?;
                let dims = i.ivec3("dims").map_err(ctx)?;
                let bounds = get_bounds_array(&mut i, "block bounds").map_err(ctx)?;
                let n = dims.x.max(0) as u64 * dims.y.max(0) as u64 * dims.z.max(0) as u64;
                if block < 1 || dims.cmplt(IVec3::ZERO).any() || n != bounds.len() as u64 {
                    return Err(ctx(bad(format!(
                        "{} bounds for {dims} blocks of {block}",
                        bounds.len()
                    ))));
                }
                structures.push(Structure::SuperVoxel(SuperVoxelGrid {
                    origin,
                    block,
                    dims,
                    bounds,
                }));
            }
            b"KDTR" => structures.push(Structure::KdTree(decode_kdtree(&mut i).map_err(ctx)?)),
            b"TDEN" => temporal.push(decode_temporal(&mut i).map_err(ctx)?),
            other => return Err(AssetErrorKind::UnknownSection(tag_str(other))),
        }
    }
    let lookup = lookup.ok_or_else(|| bad("no META section"))?;
    let volume =
        Volume::new(channels, lookup, center).map_err(|e| bad(format!("channels: {e}")))?;
    let temporal = if temporal.is_empty() {
        None
    } else {
        Some(TemporalSet::new(temporal).map_err(|e| bad(format!("time-resolved channels: {e}")))?)
    };
    Ok(Asset {
        volume,
        structures,
        temporal,
        metadata,
    })
}
