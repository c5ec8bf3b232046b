//! Per-cell bounds of the extinction channels in walk space: the finest majorant and
//! minorant any voxel-aligned structure can have, and what every structure is reduced from.
//!
//! A walk-space cell's field lies between the minimum and maximum of the voxels it reads:
//! one voxel with nearest lookups, the 8 corner voxels with trilinear lookups (trilinear
//! interpolation is a convex combination of the corners). Inactive voxels count as 0.

use glam::IVec3;

use crate::space::{CellBox, Lookup};
use crate::volume::{Mix, Volume};

/// Bounds of one channel over a region, in density units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Bound {
    /// Lower bound: the control of decomposition tracking (residual ≥ 0).
    pub min: f32,
    /// Upper bound: the majorant.
    pub max: f32,
    /// The field's mean over the region (quantised to 1/255 of `[min, max]`): the control
    /// residual ratio tracking works best with \[NSJ14\].
    pub mean: f32,
}

/// Bounds of both extinction channels.
pub type Bounds = [Bound; 2];

/// `mean` as stored: `min + (max − min) · q / 255` for the byte `q` nearest to it.
pub fn quantize_mean(min: f32, max: f32, mean: f32) -> (u8, f32) {
    if max <= min {
        return (0, min);
    }
    let q = ((mean - min) / (max - min) * 255.0)
        .round()
        .clamp(0.0, 255.0) as u8;
    (q, mean_from_byte(min, max, q))
}

/// The mean a stored byte stands for (see [`quantize_mean`]).
pub fn mean_from_byte(min: f32, max: f32, q: u8) -> f32 {
    if max <= min {
        return min;
    }
    min + (max - min) * (f32::from(q) / 255.0)
}

/// The bound as structures store it: min and max widened outward to the nearest IEEE half
/// floats (min rounded down, max up), so that 2 bytes a number still bound the field, and
/// the mean quantised by [`quantize_mean`]. Values beyond half's range keep f32 min and max.
pub fn stored(b: Bound) -> Bound {
    use half::f16;
    let (min, max) = if b.max.abs() <= 65504.0 && b.min.abs() <= 65504.0 {
        let step = |x: f32, up: bool| -> f32 {
            let h = f16::from_f32(x);
            let v = h.to_f32();
            if (up && v >= x) || (!up && v <= x) {
                return v;
            }
            // One ulp further out: for finite halves the bit pattern is monotone per sign.
            let bits = h.to_bits();
            let next = if (x >= 0.0) == up {
                bits.wrapping_add(1)
            } else if bits & 0x7fff == 0 {
                0x8001
            } else {
                bits - 1
            };
            f16::from_bits(next).to_f32()
        };
        (step(b.min, false), step(b.max, true))
    } else {
        (b.min, b.max)
    };
    Bound {
        min,
        max,
        mean: quantize_mean(min, max, b.mean).1,
    }
}

/// The per-channel values `v` (density, flame) combined under `mix`.
#[inline(always)]
pub fn weighted(v: [f32; 2], mix: Mix) -> f32 {
    mix.weights[0] * v[0] + mix.weights[1] * v[1]
}

/// Combined (majorant, minorant) of `b` under `mix`.
#[inline(always)]
pub fn mixed(b: &Bounds, mix: Mix) -> (f32, f32) {
    (
        weighted([b[0].max, b[1].max], mix),
        weighted([b[0].min, b[1].min], mix),
    )
}

/// Combined mean of `b` under `mix`.
#[inline(always)]
pub fn mixed_mean(b: &Bounds, mix: Mix) -> f32 {
    weighted([b[0].mean, b[1].mean], mix)
}

/// One channel's per-cell arrays.
struct CellArrays {
    min: Vec<f32>,
    max: Vec<f32>,
    /// The mean of the field over the cell: the voxel (nearest) or the average of the 8
    /// corners, which is the exact mean of a trilinear cell.
    mean: Vec<f32>,
}

/// Dense per-cell bounds over the box of cells where the field can be non-zero.
pub struct CellBounds {
    cells: CellBox,
    /// Per extinction channel: min, max and mean per cell, x-major; `None` when absent.
    channels: [Option<CellArrays>; 2],
}

impl CellBounds {
    /// Computes the cell bounds of `volume`'s extinction channels.
    pub fn new(volume: &Volume) -> CellBounds {
        let ext = volume.extinction_channels();
        // Voxel box over both channels (they share a grid).
        let mut lo = IVec3::MAX;
        let mut hi = IVec3::MIN;
        for c in ext.iter().flatten() {
            if let Some((a, b)) = c.voxel_bounds() {
                lo = lo.min(a);
                hi = hi.max(b);
            }
        }
        if lo.x > hi.x {
            return CellBounds {
                cells: CellBox {
                    min: IVec3::ZERO,
                    max: IVec3::ZERO,
                },
                channels: [None, None],
            };
        }
        // Cells reading voxels in [lo, hi): nearest cell c reads voxel c; trilinear cell c
        // reads voxels c … c+1, so cells from lo−1 read the lowest voxels.
        let cells = match volume.lookup() {
            Lookup::Nearest => CellBox { min: lo, max: hi },
            Lookup::Trilinear => CellBox {
                min: lo - IVec3::ONE,
                max: hi,
            },
        };
        let channels = ext.map(|c| c.map(|c| cell_bounds_of(c, cells, volume.lookup())));
        CellBounds { cells, channels }
    }

    /// The bounds of a time-resolved volume: `max`'s maxima and means with the minima of
    /// `min` (a volume holding each voxel's minimum over the shutter on the same voxels).
    /// Where the two cover different cells the minorant falls back to 0, which is always
    /// valid.
    pub fn over_time(max: &Volume, min: &Volume) -> CellBounds {
        let mut b = CellBounds::new(max);
        let lo = CellBounds::new(min);
        for (k, ch) in b.channels.iter_mut().enumerate() {
            let Some(a) = ch else { continue };
            match &lo.channels[k] {
                Some(l) if lo.cells == b.cells => a.min.clone_from(&l.min),
                _ => a.min.iter_mut().for_each(|m| *m = 0.0),
            }
        }
        b
    }

    /// The box of cells covered.
    pub fn cells(&self) -> CellBox {
        self.cells
    }

    #[inline]
    fn index(&self, c: IVec3) -> usize {
        let d = self.cells.dims();
        let l = c - self.cells.min;
        ((l.x * d.y + l.y) * d.z + l.z) as usize
    }

    /// Bounds of one cell (zero outside the covered box).
    pub fn cell(&self, c: IVec3) -> Bounds {
        if c.cmplt(self.cells.min).any() || c.cmpge(self.cells.max).any() {
            return [Bound::default(); 2];
        }
        let i = self.index(c);
        self.channels.each_ref().map(|ch| match ch {
            Some(a) => Bound {
                min: a.min[i],
                max: a.max[i],
                mean: a.mean[i],
            },
            None => Bound::default(),
        })
    }

    /// Bounds over every cell of `b` (cells outside the covered box count as zero); the
    /// mean is over all cells of `b`.
    pub fn reduce(&self, b: CellBox) -> Bounds {
        let inner = CellBox {
            min: b.min.max(self.cells.min),
            max: b.max.min(self.cells.max),
        };
        // Part of the box lies where the field is 0.
        let outside_zero = inner != b || inner.is_empty();
        let mut out = [Bound::default(); 2];
        let d = self.cells.dims();
        let total = b.cell_count().max(1) as f64;
        for (k, ch) in self.channels.iter().enumerate() {
            let Some(a) = ch else { continue };
            if inner.is_empty() {
                continue;
            }
            let (mut lo, mut hi, mut sum) = (f32::INFINITY, f32::NEG_INFINITY, 0.0f64);
            if outside_zero {
                (lo, hi) = (0.0, 0.0);
            }
            for x in inner.min.x..inner.max.x {
                for y in inner.min.y..inner.max.y {
                    let row =
                        (((x - self.cells.min.x) * d.y + (y - self.cells.min.y)) * d.z) as usize;
                    let (z0, z1) = (
                        (inner.min.z - self.cells.min.z) as usize,
                        (inner.max.z - self.cells.min.z) as usize,
                    );
                    for i in row + z0..row + z1 {
                        lo = lo.min(a.min[i]);
                        hi = hi.max(a.max[i]);
                        sum += f64::from(a.mean[i]);
                    }
                }
            }
            out[k] = Bound {
                min: lo,
                max: hi,
                mean: ((sum / total) as f32).clamp(lo, hi),
            };
        }
        out
    }

    /// [`CellBounds::reduce`] as structures store it ([`stored`]).
    pub fn reduce_stored(&self, b: CellBox) -> Bounds {
        self.reduce(b).map(stored)
    }

    /// The mixed majorant of every cell, x-major over [`CellBounds::cells`].
    pub fn mixed_max(&self, mix: Mix) -> Vec<f32> {
        let n = self.cells.cell_count() as usize;
        let mut out = vec![0.0f32; n];
        for (ch, w) in self.channels.iter().zip(mix.weights) {
            if let (Some(a), true) = (ch, w != 0.0) {
                for (o, m) in out.iter_mut().zip(&a.max) {
                    *o += w * m;
                }
            }
        }
        out
    }

    /// The smallest box holding every cell whose mixed majorant is positive.
    pub fn tight_box(&self, mix: Mix) -> CellBox {
        let m = self.mixed_max(mix);
        let d = self.cells.dims();
        let mut lo = IVec3::MAX;
        let mut hi = IVec3::MIN;
        for x in 0..d.x {
            for y in 0..d.y {
                for z in 0..d.z {
                    if m[((x * d.y + y) * d.z + z) as usize] > 0.0 {
                        let c = IVec3::new(x, y, z);
                        lo = lo.min(c);
                        hi = hi.max(c);
                    }
                }
            }
        }
        if lo.x > hi.x {
            return CellBox {
                min: self.cells.min,
                max: self.cells.min,
            };
        }
        CellBox {
            min: self.cells.min + lo,
            max: self.cells.min + hi + IVec3::ONE,
        }
    }
}

/// Min, max and mean per cell of `cells` for one channel.
fn cell_bounds_of(c: &crate::channel::Channel, cells: CellBox, lookup: Lookup) -> CellArrays {
    // Dense voxels over the footprint: the cells' own voxels, plus one more along each
    // axis for trilinear corners.
    let extra = if lookup == Lookup::Trilinear { 1 } else { 0 };
    let vbox = CellBox {
        min: cells.min,
        max: cells.max + IVec3::splat(extra),
    };
    let vd = vbox.dims();
    let mut dense = vec![0.0f32; vbox.cell_count() as usize];
    for (v, vals) in c.active_voxels_iter() {
        let l = v - vbox.min;
        if l.cmpge(IVec3::ZERO).all() && l.cmplt(vd).all() {
            dense[((l.x * vd.y + l.y) * vd.z + l.z) as usize] = vals[0];
        }
    }
    if extra == 0 {
        return CellArrays {
            min: dense.clone(),
            max: dense.clone(),
            mean: dense,
        };
    }
    // Separable 2-wide filters along z, y, x: cell c reads voxels c … c+1.
    let cd = cells.dims();
    let filt = |src: &[f32], op: fn(f32, f32) -> f32| -> Vec<f32> {
        // along z: (vd.x, vd.y, cd.z)
        let mut a = vec![0.0f32; (vd.x * vd.y * cd.z) as usize];
        for x in 0..vd.x {
            for y in 0..vd.y {
                for z in 0..cd.z {
                    let s = ((x * vd.y + y) * vd.z + z) as usize;
                    a[((x * vd.y + y) * cd.z + z) as usize] = op(src[s], src[s + 1]);
                }
            }
        }
        // along y: (vd.x, cd.y, cd.z)
        let mut b = vec![0.0f32; (vd.x * cd.y * cd.z) as usize];
        for x in 0..vd.x {
            for y in 0..cd.y {
                for z in 0..cd.z {
                    let s = ((x * vd.y + y) * cd.z + z) as usize;
                    b[((x * cd.y + y) * cd.z + z) as usize] = op(a[s], a[s + cd.z as usize]);
                }
            }
        }
        // along x: (cd.x, cd.y, cd.z)
        let plane = (cd.y * cd.z) as usize;
        let mut out = vec![0.0f32; (cd.x * cd.y * cd.z) as usize];
        for x in 0..cd.x as usize {
            for i in 0..plane {
                out[x * plane + i] = op(b[x * plane + i], b[(x + 1) * plane + i]);
            }
        }
        out
    };
    CellArrays {
        min: filt(&dense, f32::min),
        max: filt(&dense, f32::max),
        // Three pairwise averages: the mean of the 8 corners.
        mean: filt(&dense, |a, b| 0.5 * (a + b)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stored_bounds_widen_to_halves() {
        for &(lo, hi) in &[
            (0.0f32, 0.1f32),
            (1e-7, 3.3333),
            (0.12345, 0.12346),
            (-0.3, 2.0e-5),
            (0.5, 65504.0),
        ] {
            let b = stored(Bound {
                min: lo,
                max: hi,
                mean: 0.5 * (lo + hi),
            });
            assert!(b.min <= lo && b.max >= hi, "{lo}..{hi} → {b:?}");
            assert_eq!(half::f16::from_f32(b.min).to_f32(), b.min, "min not a half");
            assert_eq!(half::f16::from_f32(b.max).to_f32(), b.max, "max not a half");
            assert!(
                b.max - hi <= hi.abs() * 1e-3 + 1e-7 && lo - b.min <= lo.abs() * 1e-3 + 1e-7,
                "{b:?} too wide"
            );
        }
        let big = Bound {
            min: 0.0,
            max: 1e6,
            mean: 0.0,
        };
        assert_eq!(stored(big), big);
        let (q, m) = quantize_mean(1.0, 2.0, 1.3);
        assert_eq!(m, mean_from_byte(1.0, 2.0, q));
        assert!((m - 1.3).abs() <= 0.5 / 255.0 + 1e-6);
    }
}
