//! Points in an emissive volume drawn in proportion to emitted power, for next-event
//! estimation of emission (the fire issue's estimator c; Simon et al. 2017 §4 sample the
//! emission the same way before FNEE uses the point's direction).
//!
//! Power is tabulated over blocks of 8³ walk-space cells: every active voxel adds its
//! emitted luminance to the blocks of the cells whose field it touches (one cell under
//! nearest lookups, the 8 around it under trilinear), so every point where `ε > 0` lies in
//! a block of positive probability and the estimator stays unbiased. A block is drawn from
//! the CDF of its power, a point uniformly inside it.

use glam::{DVec3, IVec3, Vec3};
use volume_core::{ChannelKind, Lookup, Volume};

use crate::medium::{Emission, EmissionWeight, Medium};
use crate::motion::Motion;
use crate::spectrum::{cmf, planck};

/// Block edge, in cells.
const BLOCK: i32 = 8;

/// A power-proportional distribution over one volume's emissive blocks.
#[derive(Debug, Clone)]
pub struct EmissionSampler {
    /// Each block's first walk-space cell.
    blocks: Vec<IVec3>,
    /// Cumulative probabilities, `cdf[i]` = P(block ≤ i); the last is 1.
    cdf: Vec<f64>,
    /// World volume of one walk-space cell.
    cell_volume: f64,
    /// Dense density per unit world volume over the blocks' box, for `pdf_at`.
    grid: Vec<f32>,
    /// The box's first block (in blocks) and its size in blocks.
    grid_origin: IVec3,
    grid_dims: IVec3,
}

/// The luminance `Y(B(T))` of Planck's law at `kelvin` (CIE ȳ, 5 nm steps).
fn planck_luminance(kelvin: f32) -> f32 {
    (0..=94)
        .map(|i| {
            let nm = 360.0 + 5.0 * i as f32;
            planck(nm, kelvin) * cmf(nm)[1] * 5.0
        })
        .sum()
}

impl EmissionSampler {
    /// The distribution of `volume`'s emission under `medium` (whose `emission` it uses),
    /// or `None` when nothing emits.
    pub fn build(volume: &Volume, medium: &Medium) -> Option<EmissionSampler> {
        EmissionSampler::build_reaching(volume, medium, 0)
    }

    /// [`EmissionSampler::build`] for `volume` moving by `motion`: covering every place its
    /// emission reaches over the shutter — from the curves' per-voxel maxima for
    /// time-resolved channels, spread by the largest displacement under Eulerian blur.
    pub fn build_moving(
        volume: &Volume,
        medium: &Medium,
        motion: Option<Motion<'_>>,
    ) -> Result<Option<EmissionSampler>, volume_core::VolumeError> {
        Ok(match motion {
            None => EmissionSampler::build(volume, medium),
            Some(Motion::Resolved(set)) => {
                let (max, _) = set.bounds_volumes(volume)?;
                EmissionSampler::build(&max, medium)
            }
            Some(Motion::Eulerian(m)) => {
                EmissionSampler::build_reaching(volume, medium, m.reach_cells)
            }
        })
    }

    /// [`EmissionSampler::build`] for emission that may move up to `reach` walk-space cells
    /// from where `volume` has it (Eulerian motion blur): each block's power is spread
    /// evenly over the blocks within that reach, so every point the moving emission can
    /// occupy keeps a positive density.
    pub fn build_reaching(volume: &Volume, medium: &Medium, reach: i32) -> Option<EmissionSampler> {
        let em: &Emission = medium.emission.as_ref()?;
        let source = match em.weight {
            EmissionWeight::Flame => volume.channel(ChannelKind::Flame)?,
            EmissionWeight::Absorption => volume.reference()?,
        };
        let temperature = volume.channel(ChannelKind::Temperature);
        // Y(B(T)), a 95-wavelength integral, memoised on T rounded down to 12 mantissa
        // bits (within 0.025%, so within about 6/T in Y: 0.8% at 800 K). A frame's voxels
        // take a few thousand distinct temperatures at that precision, against millions of
        // voxels at fire_hr's scale. The sampler needs only a density that is positive
        // wherever emission is; any such density keeps the estimators unbiased.
        let mut luminance: std::collections::HashMap<u32, f32> = std::collections::HashMap::new();
        let mut lum_of = |t: f32| {
            let key = t.to_bits() & !((1 << 11) - 1);
            *luminance
                .entry(key)
                .or_insert_with(|| planck_luminance(f32::from_bits(key)))
        };
        // Over the wavelengths' mean: positive wherever a chromatic medium absorbs at all.
        let grey_absorption = 1.0 - medium.albedo.mean();
        let sigma = medium.sigma_t.mean();
        let shift = volume_core::space::walk_shift(volume.lookup(), volume.center());
        let mut power: std::collections::HashMap<IVec3, f64> = std::collections::HashMap::new();
        for (v, vals) in source.active_voxels_iter() {
            let value = vals[0];
            if value <= 0.0 {
                continue;
            }
            let heat = match temperature {
                Some(tc) if em.needs_temperature() => {
                    let p = source
                        .transform()
                        .index_to_world(v.as_dvec3() + DVec3::splat(volume.center().offset()));
                    tc.sample_world(p, Lookup::Nearest, volume.center(), 0)
                }
                _ => 0.0,
            };
            let flame = if em.weight == EmissionWeight::Flame {
                value
            } else {
                volume
                    .channel(ChannelKind::Flame)
                    .map_or(0.0, |f| f.voxel(v))
            };
            let Some(t) = em.kelvin(flame, heat) else {
                continue;
            };
            let weight = match em.weight {
                EmissionWeight::Flame => value,
                EmissionWeight::Absorption => {
                    grey_absorption.max(1e-3) * sigma * value * medium.mix.weights[0]
                }
            };
            let p = f64::from(weight * lum_of(t));
            if !(p > 0.0 && p.is_finite()) {
                continue;
            }
            // The cells whose field this voxel touches: walk = index + shift; under
            // trilinear lookups voxel v is a corner of cells v − 1 … v.
            let cell = (v.as_dvec3() + DVec3::splat(shift)).floor().as_ivec3();
            let reach = if volume.lookup() == Lookup::Trilinear {
                1
            } else {
                0
            };
            let n = ((reach + 1) * (reach + 1) * (reach + 1)) as f64;
            for dx in 0..=reach {
                for dy in 0..=reach {
                    for dz in 0..=reach {
                        let c = cell - IVec3::new(dx, dy, dz);
                        let b = c.div_euclid(IVec3::splat(BLOCK)) * BLOCK;
                        *power.entry(b).or_insert(0.0) += p / n;
                    }
                }
            }
        }
        if power.is_empty() {
            return None;
        }
        let spread = (reach.max(0) + BLOCK - 1) / BLOCK;
        if spread > 0 {
            let n = f64::from((2 * spread + 1).pow(3));
            let mut wide = std::collections::HashMap::new();
            for (b, p) in &power {
                for dx in -spread..=spread {
                    for dy in -spread..=spread {
                        for dz in -spread..=spread {
                            let c = *b + IVec3::new(dx, dy, dz) * BLOCK;
                            *wide.entry(c).or_insert(0.0) += p / n;
                        }
                    }
                }
            }
            power = wide;
        }
        let mut blocks: Vec<(IVec3, f64)> = power.into_iter().collect();
        blocks.sort_by_key(|(b, _)| (b.x, b.y, b.z));
        let total: f64 = blocks.iter().map(|(_, p)| p).sum();
        let mut acc = 0.0;
        let cdf = blocks
            .iter()
            .map(|(_, p)| {
                acc += p / total;
                acc
            })
            .collect::<Vec<f64>>();
        let mut cdf = cdf;
        if let Some(last) = cdf.last_mut() {
            *last = 1.0;
        }
        let cell_volume = source.transform().linear().determinant().abs();
        let block_volume = cell_volume * f64::from(BLOCK * BLOCK * BLOCK);
        let lo = blocks
            .iter()
            .fold(IVec3::MAX, |m, (b, _)| m.min(*b / BLOCK));
        let hi = blocks
            .iter()
            .fold(IVec3::MIN, |m, (b, _)| m.max(*b / BLOCK));
        let dims = hi - lo + IVec3::ONE;
        let mut grid = vec![0.0f32; (dims.x * dims.y * dims.z) as usize];
        for (b, p) in &blocks {
            let c = *b / BLOCK - lo;
            grid[((c.x * dims.y + c.y) * dims.z + c.z) as usize] =
                (p / total / block_volume) as f32;
        }
        Some(EmissionSampler {
            blocks: blocks.into_iter().map(|(b, _)| b).collect(),
            cdf,
            cell_volume,
            grid,
            grid_origin: lo,
            grid_dims: dims,
        })
    }

    /// The sampling density (per unit world volume) at walk-space point `h`.
    pub fn pdf_at(&self, h: Vec3) -> f32 {
        let c = (h / BLOCK as f32).floor().as_ivec3() - self.grid_origin;
        if c.cmplt(IVec3::ZERO).any() || c.cmpge(self.grid_dims).any() {
            return 0.0;
        }
        self.grid[((c.x * self.grid_dims.y + c.y) * self.grid_dims.z + c.z) as usize]
    }

    /// The density of the direction of `ray` (unit world direction from its origin) that
    /// sampling a point and looking at it gives, per steradian: `∫ pdf(x + s ω) s² ds`
    /// over the blocks the ray crosses (exact: the density is constant per block).
    pub fn direction_pdf(&self, ray: &volume_core::WalkRay) -> f32 {
        self.direction_pdf_reach(ray).0
    }

    /// [`EmissionSampler::direction_pdf`] and the distance along `ray` past which it meets
    /// no block of positive density — where the emission ends along it (0 where it meets
    /// none).
    pub fn direction_pdf_reach(&self, ray: &volume_core::WalkRay) -> (f32, f32) {
        let dda = volume_core::walk::GridDda::new(
            self.grid_origin * BLOCK,
            BLOCK,
            self.grid_dims,
            ray,
            0.0,
            f32::INFINITY,
        );
        let (mut sum, mut reach) = (0.0f64, 0.0f32);
        for (c, t0, t1) in dda {
            let p = self.grid[((c.x * self.grid_dims.y + c.y) * self.grid_dims.z + c.z) as usize];
            if p > 0.0 {
                let (a, b) = (f64::from(t0.max(0.0)), f64::from(t1.max(0.0)));
                sum += f64::from(p) * (b * b * b - a * a * a) / 3.0;
                reach = reach.max(t1);
            }
        }
        (sum as f32, reach)
    }

    /// Blocks with emission.
    pub fn blocks(&self) -> usize {
        self.blocks.len()
    }

    /// Probability of block `i`.
    pub fn block_probability(&self, i: usize) -> f64 {
        self.cdf[i] - if i == 0 { 0.0 } else { self.cdf[i - 1] }
    }

    /// Block `i`'s first walk-space cell.
    pub fn block_origin(&self, i: usize) -> IVec3 {
        self.blocks[i]
    }

    /// A walk-space point and its density per unit world volume.
    pub fn sample(&self, u: f32, v: [f32; 3]) -> (Vec3, f32) {
        let i = self
            .cdf
            .partition_point(|&c| c <= f64::from(u))
            .min(self.cdf.len() - 1);
        let h = self.blocks[i].as_vec3() + Vec3::from(v) * BLOCK as f32;
        let block_volume = self.cell_volume * f64::from(BLOCK * BLOCK * BLOCK);
        (h, (self.block_probability(i) / block_volume) as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::medium::Emission;
    use volume_core::{ChannelBuilder, IndexTransform, LeafInput, NonFinitePolicy, VoxelCenter};

    #[test]
    fn blocks_are_drawn_in_proportion_to_emitted_power() {
        // Flame 0.2 … 1.0 over four leaves; χ² of 40 000 draws against the tabulated
        // probabilities, which follow flame · Y(B(T(flame))).
        let mut b = ChannelBuilder::new(
            ChannelKind::Flame,
            IndexTransform::uniform(0.1),
            NonFinitePolicy::Reject,
        );
        for (i, f) in [0.2f32, 0.5, 0.8, 1.0].into_iter().enumerate() {
            let mut values = [0.0f32; 512];
            values[0] = f;
            let mut mask = [0u64; 8];
            mask[0] = 1;
            b.add_leaf(&LeafInput {
                origin: [16 * i as i32, 0, 0],
                values: &values,
                mask: &mask,
            })
            .expect("leaf");
        }
        let v = Volume::new(
            vec![b.finish().expect("build").0],
            Lookup::Nearest,
            VoxelCenter::Cell,
        )
        .expect("volume");
        let medium = Medium {
            emission: Some(Emission::new(1.0, 1000.0, 3000.0, 10.0)),
            ..Medium::grey(1.0, 0.5, 0.0, volume_core::Mix::DENSITY)
        };
        let s = EmissionSampler::build(&v, &medium).expect("sampler");
        assert_eq!(s.blocks(), 4);
        let power: Vec<f64> = [0.2f32, 0.5, 0.8, 1.0]
            .iter()
            .map(|&f| f64::from(f * planck_luminance(1000.0 + f * 2000.0)))
            .collect();
        let total: f64 = power.iter().sum();
        for (i, p) in power.iter().enumerate() {
            assert!((s.block_probability(i) - p / total).abs() < 1e-9);
        }
        let n = 40_000;
        let mut counts = [0u32; 4];
        let mut rng = crate::rng::Pcg32::new(3, 4);
        for _ in 0..n {
            let (h, pdf) = s.sample(
                rng.next_f32(),
                [rng.next_f32(), rng.next_f32(), rng.next_f32()],
            );
            let i = (h.x / 16.0) as usize;
            counts[i] += 1;
            let want = s.block_probability(i) / (512.0 * 0.001);
            assert!((f64::from(pdf) - want).abs() < 1e-3 * want);
        }
        let chi2: f64 = (0..4)
            .map(|i| {
                let e = s.block_probability(i) * n as f64;
                (f64::from(counts[i]) - e).powi(2) / e
            })
            .sum();
        // 3 degrees of freedom: P(χ² > 16.3) = 0.001.
        assert!(chi2 < 16.3, "χ² {chi2}, counts {counts:?}");
        // pdf_at matches the sampled density, and the direction density integrates to 1
        // over the sphere (midpoint rule in cos θ and φ) from a point outside the blocks.
        let (h, pdf) = s.sample(0.5, [0.3, 0.6, 0.2]);
        assert!((s.pdf_at(h) - pdf).abs() < 1e-6 * pdf);
        let o = Vec3::new(-20.0, 3.0, 5.0);
        let (nc, np) = (400, 2000);
        let mut total = 0.0f64;
        for i in 0..nc {
            let cz = -1.0 + 2.0 * (i as f64 + 0.5) / nc as f64;
            let sz = (1.0 - cz * cz).sqrt();
            for j in 0..np {
                let phi = std::f64::consts::TAU * (j as f64 + 0.5) / np as f64;
                // World directions: walk space is index space × 10 (voxel 0.1), so a unit
                // world direction is 10 walk units long.
                // The pole along z, so the blocks (along +x) lie near the equator, where the
                // grid resolves them.
                let d = Vec3::new((sz * phi.cos()) as f32, (sz * phi.sin()) as f32, cz as f32);
                let r = volume_core::WalkRay {
                    origin: o,
                    dir: d * 10.0,
                };
                total += f64::from(s.direction_pdf(&r))
                    * (2.0 / nc as f64)
                    * (std::f64::consts::TAU / np as f64);
            }
        }
        assert!((total - 1.0).abs() < 0.02, "∫ direction pdf = {total}");
    }
}
