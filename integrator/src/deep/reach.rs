//! How much of a deep film a render can fill, for its memory check: the slabs of each pixel
//! that a path through it can put something in.
//!
//! A path records light and opacity only at points of its camera ray where the volumes
//! hold something ([`super::DeepPath`] records nothing of nothing): a real collision or
//! the first vertex, a tentative collision's drop of the transmittance, emission gathered
//! where it is, an equi-angular point's light where the medium scatters it. Each lies
//! within a brick of a channel, a voxel wider (trilinear lookups reach that far). (Bricks
//! of zeros alone would count for nothing, but Mantaflow's caches have next to none.) What a
//! path leaves unplaced goes to its first vertex, or to the last slab. So a pixel's slabs
//! are among those that the bricks seen through the pixel's filter footprint span in
//! depth, and the last one. [`Camera::raster_box`] bounds where a box of bricks is seen
//! (through any point of the lens) and at which depths; the pixel filter's radius widens
//! it. Under motion blur a field moves beyond its bricks, and every slab counts.
//!
//! Bricks are taken in blocks (a 2ⁿ-brick cube per block) few enough that the boxes
//! filled stay a few times the window: each block is a bound of its bricks, so a coarser
//! block only loosens the count.

use glam::{DVec3, IVec3};
use volume_core::brick::BRICK;
use volume_core::ChannelKind;

use super::{corners, DeepSlabs};
use crate::camera::Camera;
use crate::render::{deep_slabs, Scene, Settings};

/// The most blocks a channel is taken in.
const MAX_BLOCKS: usize = 4096;

/// Each pixel of `settings`' window (rows from the top): the slabs (bit `i`: slab `i`) a
/// render of `scene` with `settings.deep` deep slabs can fill in it. Empty without slabs.
pub fn slab_masks<W>(scene: &Scene<'_, W>, settings: &Settings) -> Vec<u64> {
    let [x0, y0, x1, y1] = settings.window();
    let (cols, rows) = ((x1 - x0) as usize, (y1 - y0) as usize);
    if settings.deep == 0 {
        return Vec::new();
    }
    let slabs = deep_slabs(scene, settings.deep);
    let every = u64::MAX >> (64 - slabs.count);
    if scene.instances.iter().any(|i| i.motion.is_some()) {
        return vec![every; cols * rows];
    }
    let mut masks = vec![0u64; cols * rows];
    // Pixel x takes the samples seen within the filter's radius of its centre x + ½.
    let spread = f64::from(settings.filter.radius()) + 0.5;
    let window = [x0, y0, x1, y1].map(f64::from);
    for inst in &scene.instances {
        for c in inst.volume.channels() {
            if c.kind() == ChannelKind::Velocity {
                continue;
            }
            let to_world = |p: DVec3| c.transform().index_to_world(p);
            for (rect, mask) in seen_blocks(
                c.brick_coords(),
                &scene.camera,
                settings,
                &slabs,
                &to_world,
                spread,
                window,
                cols * rows,
            ) {
                fill(&mut masks, cols, [x0, y0], rect, mask);
            }
        }
    }
    let last = 1u64 << (slabs.count - 1);
    for m in &mut masks {
        if *m != 0 {
            *m |= last;
        }
    }
    masks
}

/// How many (pixel, slab) pairs of the window a render can fill ([`slab_masks`]).
pub fn reach<W>(scene: &Scene<'_, W>, settings: &Settings) -> u64 {
    slab_masks(scene, settings)
        .iter()
        .map(|m| u64::from(m.count_ones()))
        .sum()
}

/// The window pixels `[x0, y0, x1, y1)` (absolute) each block of `bricks` can be seen in
/// (`spread` pixels wider on each side) and the slabs it spans, in blocks as coarse as
/// [`MAX_BLOCKS`] and a fill of about eight times the window's `pixels` need.
#[allow(clippy::too_many_arguments)]
fn seen_blocks(
    bricks: &[IVec3],
    camera: &Camera,
    settings: &Settings,
    slabs: &DeepSlabs,
    to_world: &dyn Fn(DVec3) -> DVec3,
    spread: f64,
    window: [f64; 4],
    pixels: usize,
) -> Vec<([u32; 4], u64)> {
    let every = u64::MAX >> (64 - slabs.count);
    let mut shift = 0;
    loop {
        let mut blocks: Vec<IVec3> = bricks.iter().map(|&b| b >> shift).collect();
        blocks.sort_unstable_by_key(|b| (b.x, b.y, b.z));
        blocks.dedup();
        let coarsest = blocks.len() <= 1;
        if blocks.len() > MAX_BLOCKS && !coarsest {
            shift += 1;
            continue;
        }
        let side = BRICK << shift;
        let seen: Vec<([u32; 4], u64)> = blocks
            .iter()
            .map(|&b| {
                // The block's voxels, a voxel wider on every side.
                let lo = (b * side).as_dvec3() - 1.0;
                let hi = ((b + IVec3::ONE) * side).as_dvec3() + 1.0;
                let points = corners(lo, hi).map(to_world);
                match camera.raster_box(&points, settings.width, settings.height) {
                    Some(([bx0, by0, bx1, by1], (near, far))) => {
                        let clip = |v: f64, lo: f64, hi: f64| v.clamp(lo, hi) as u32;
                        let rect = [
                            clip((bx0 - spread).floor(), window[0], window[2]),
                            clip((by0 - spread).floor(), window[1], window[3]),
                            clip((bx1 + spread).ceil(), window[0], window[2]),
                            clip((by1 + spread).ceil(), window[1], window[3]),
                        ];
                        let (a, z) = (slabs.slab(near as f32), slabs.slab(far as f32));
                        let mask = (u64::MAX >> (63 - z)) & !((1u64 << a) - 1);
                        (rect, mask)
                    }
                    // At or behind the eye's plane: anywhere, at any depth.
                    None => (window.map(|v| v as u32), every),
                }
            })
            .collect();
        let area: u64 = seen
            .iter()
            .map(|([a, b, c, d], _)| u64::from(c - a) * u64::from(d - b))
            .sum();
        if area <= 8 * pixels as u64 + 1_000_000 || coarsest {
            return seen;
        }
        shift += 1;
    }
}

/// ORs `mask` into the pixels `rect` (absolute) of the window at `origin`, `cols` wide.
fn fill(masks: &mut [u64], cols: usize, origin: [u32; 2], rect: [u32; 4], mask: u64) {
    let [x0, y0, x1, y1] = rect;
    for y in y0..y1 {
        let row = (y - origin[1]) as usize * cols;
        for m in &mut masks[row + (x0 - origin[0]) as usize..row + (x1 - origin[0]) as usize] {
            *m |= mask;
        }
    }
}
