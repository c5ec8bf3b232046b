//! Transmittance estimators.

use volume_core::space::WalkRay;
use volume_core::temporal::TemporalSet;
use volume_core::walk::{MajorantWalk, VoxelGrid};
use volume_core::{Mix, Volume};

use super::free_flight::{Flight, TentativeCollisions};
use super::ray_medium::{RayMedium, SingleRay};
use crate::rng::{Pcg32, Random};

/// The extinction a tracker sees: `μ = sigma · Σ mix_c · channel_c`, per unit of `t`.
#[derive(Debug, Clone, Copy)]
pub struct Extinction<'a> {
    pub volume: &'a Volume,
    pub mix: Mix,
    /// Extinction per unit `t` per density unit (σ_t times the world length of the ray's
    /// direction).
    pub sigma: f32,
    /// The volume's time-resolved channels and the path's time: those channels are read on
    /// their curves (the structures must bound them over the shutter).
    pub temporal: Option<(&'a TemporalSet, f32)>,
}

impl<'a> Extinction<'a> {
    /// The extinction of `volume` under `mix` and `sigma`, static.
    pub fn new(volume: &'a Volume, mix: Mix, sigma: f32) -> Extinction<'a> {
        Extinction {
            volume,
            mix,
            sigma,
            temporal: None,
        }
    }

    /// μ at walk-space point `h`.
    #[inline]
    pub fn at(&self, h: glam::Vec3) -> f32 {
        self.sigma * self.field_at(h)
    }

    /// The mixed field (density units, without `sigma`) at walk-space point `h`.
    #[inline]
    pub fn field_at(&self, h: glam::Vec3) -> f32 {
        match self.temporal {
            Some((set, time)) => set.extinction_walk(self.volume, h, self.mix, time),
            None => self.volume.extinction_walk(h, self.mix),
        }
    }
}

/// One transmittance estimate and its cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The estimated transmittance.
    pub value: f32,
    /// Field lookups made.
    pub lookups: u32,
    /// Majorant intervals visited.
    pub intervals: u32,
}

/// Ratio tracking (Cramer 1978; Novák, Selle & Jarosz 2014, eq. 5): tentative collisions
/// at rate `μ̄ = sigma · majorant` in each interval, each multiplying the estimate by the
/// null-collision weight `1 − μ(x)/μ̄`. Unbiased for any positive rate; a majorant that
/// bounds the field keeps every weight in [0, 1]. It is residual ratio tracking with no
/// control.
pub fn ratio_tracking<W: MajorantWalk>(
    walk: &W,
    ext: &Extinction<'_>,
    ray: &WalkRay,
    t_min: f32,
    t_max: f32,
    rng: &mut Pcg32,
) -> Estimate {
    residual_ratio_tracking(walk, ext, Control::Zero, ray, t_min, t_max, rng)
}

/// Which control extinction residual ratio tracking subtracts in each interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// No control: plain ratio tracking.
    Zero,
    /// The interval's minorant: the residual is never negative (what decomposition tracking
    /// needs), but the control is 0 wherever an interval touches empty space.
    Minorant,
    /// The field's mean over the interval's region: Novák et al. find lower variance with a
    /// control near the mean; the residual may then be negative, which ratio tracking allows.
    Mean,
}

/// Residual ratio tracking (Novák, Selle & Jarosz 2014, eq. 9): the control extinction
/// `μ_c` of each interval is integrated analytically, `exp(−μ_c · (t1 − t0))`, and ratio
/// tracking estimates the residual `μ − μ_c` against the residual majorant `μ̄ − μ_c`.
/// Unbiased for any control.
pub fn residual_ratio_tracking<W: MajorantWalk>(
    walk: &W,
    ext: &Extinction<'_>,
    control: Control,
    ray: &WalkRay,
    t_min: f32,
    t_max: f32,
    rng: &mut Pcg32,
) -> Estimate {
    residual_ratio_tracking_in(&SingleRay::new(walk, ext, ray), control, t_min, t_max, rng)
}

/// [`residual_ratio_tracking`] through any [`RayMedium`] (one volume, or several merged).
pub fn residual_ratio_tracking_in<M: RayMedium, R: Random + ?Sized>(
    m: &M,
    control: Control,
    t_min: f32,
    t_max: f32,
    rng: &mut R,
) -> Estimate {
    let mut e = Estimate {
        value: 1.0,
        lookups: 0,
        intervals: 0,
    };
    for iv in m.intervals(t_min, t_max) {
        e.intervals += 1;
        let mu_c = match control {
            Control::Zero => 0.0,
            Control::Minorant => iv.minorant,
            Control::Mean => iv.mean,
        };
        if mu_c != 0.0 {
            e.value *= (-mu_c * (iv.t1 - iv.t0)).exp();
        }
        let mu_r = iv.majorant - mu_c;
        if mu_r <= 0.0 {
            continue; // homogeneous interval: the control is exact
        }
        let mut t = iv.t0;
        loop {
            t -= (1.0 - rng.next_f32()).ln() / mu_r;
            if t >= iv.t1 {
                break;
            }
            e.lookups += 1;
            e.value *= 1.0 - (m.mu(t) - mu_c) / mu_r;
            if e.value.abs() < ROULETTE_BELOW {
                // Russian roulette on a small estimate: stop with probability ½, else double
                // it. Unbiased, and a shadow ray through a dense cloud costs O(1), not
                // O(optical depth).
                if rng.next_f32() < 0.5 {
                    e.value = 0.0;
                    return e;
                }
                e.value *= 2.0;
            }
        }
    }
    e
}

/// Ratio tracking at the hero wavelength's majorant for hero-wavelength MIS under delta
/// tracking (Miller, Georgiev & Jarosz 2019, §5; pbrt-v4's shadow rays in chromatic
/// media): the shadow ray's tentative collisions are drawn at the hero's rate, and for
/// wavelength `λ` with extinction `s` times the hero's, its throughput over the hero's
/// PDF of them is `Π (1 − μ/μ̄) · p_λ / p_h`: one product shared by every wavelength, times
/// the PDF ratio that [`Flight::rescaled_log_pdf`] gives of the returned tentative
/// collisions (their count and `∫ μ̄`; none is real). The caller divides by the balance
/// heuristic's mean PDF over the wavelengths. Returns the product (with ratio tracking's
/// Russian roulette on small products) and the collisions, whose `lookups` it counts.
pub fn hero_ratio_tracking_in<M: RayMedium, R: Random + ?Sized>(
    m: &M,
    t_min: f32,
    t_max: f32,
    rng: &mut R,
) -> (f32, Flight) {
    let mut f = Flight::START;
    let mut product = 1.0f32;
    let mut tc = TentativeCollisions::new(m.intervals(t_min, t_max), |iv| iv.majorant);
    while let Some((t, mu_bar)) = tc.next(rng) {
        f.lookups += 1;
        f.null_collisions += 1;
        product *= 1.0 - m.mu(t) / mu_bar;
        if product < ROULETTE_BELOW {
            if rng.next_f32() < 0.5 {
                return (0.0, f);
            }
            product *= 2.0;
        }
    }
    f.majorant_depth = tc.majorant_depth();
    (product, f)
}

/// Track-length transmittance (the course's "track-length estimator") through any
/// [`RayMedium`]: 1 when a delta-tracked free flight passes `t_max`, else 0. Unbiased and
/// cheap per ray (it stops at the first real collision) but binary, so its variance is
/// `T (1 − T)`.
pub fn track_length_in<M: RayMedium, R: Random + ?Sized>(
    m: &M,
    t_min: f32,
    t_max: f32,
    rng: &mut R,
) -> Estimate {
    let f = super::free_flight::delta_tracking_in(m, t_min, t_max, rng);
    Estimate {
        value: if f.t.is_none() { 1.0 } else { 0.0 },
        lookups: f.lookups,
        intervals: 0,
    }
}

/// A transmittance estimator over a majorant walk, as a scene chooses it for shadow rays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transmittance {
    /// Ratio tracking, or residual ratio tracking with a control other than zero.
    ResidualRatio(Control),
    TrackLength,
}

impl Transmittance {
    /// One estimate through `m` over `[t_min, t_max]`.
    pub fn estimate<M: RayMedium, R: Random + ?Sized>(
        self,
        m: &M,
        t_min: f32,
        t_max: f32,
        rng: &mut R,
    ) -> Estimate {
        match self {
            Transmittance::ResidualRatio(c) => residual_ratio_tracking_in(m, c, t_min, t_max, rng),
            Transmittance::TrackLength => track_length_in(m, t_min, t_max, rng),
        }
    }
}

/// Below this estimate, ratio tracking plays Russian roulette.
const ROULETTE_BELOW: f32 = 0.05;

/// Exact transmittance `exp(−sigma · ∫ field dt)` by the voxel walk (closed-form optical
/// depth per cell: constant under nearest lookups, cubic under trilinear).
pub fn exact_transmittance(
    grid: &VoxelGrid,
    ext: &Extinction<'_>,
    ray: &WalkRay,
    t_min: f32,
    t_max: f32,
) -> f32 {
    let depth = optical_depth(grid, ext.volume, ray, t_min, t_max, ext.mix, ext.temporal);
    (-f64::from(ext.sigma) * depth).exp() as f32
}

/// `∫ field dt` over `[t_min, t_max]` by the voxel walk, in density units × `t` (with the
/// channels of `temporal` at its time).
pub fn optical_depth(
    grid: &VoxelGrid,
    volume: &Volume,
    ray: &WalkRay,
    t_min: f32,
    t_max: f32,
    mix: Mix,
    temporal: Option<(&TemporalSet, f32)>,
) -> f64 {
    grid.walk(volume, ray, t_min, t_max, mix)
        .at_time(temporal)
        .map(|s| f64::from(s.optical_depth()))
        .sum()
}
