//! Free-flight sampling.

use volume_core::space::WalkRay;
use volume_core::walk::{Interval, MajorantWalk, VoxelGrid};

use super::ray_medium::{RayMedium, SingleRay};
use super::Extinction;
use crate::rng::{Pcg32, Random};

/// A sampled collision and what it cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flight {
    /// The real collision's `t`, or `None` when the ray left the medium.
    pub t: Option<f32>,
    pub lookups: u32,
    pub null_collisions: u32,
    /// Regular tracking: `∫ field dt` (density units × t) from the start to the collision,
    /// or over the whole range when the ray left; what every other wavelength's
    /// transmittance along the flight follows from. 0 from null-collision trackers.
    pub depth: f32,
    /// Null-collision trackers: `∫ μ̄ dt`, the majorant's optical depth from the start to the
    /// collision, or over the whole range when the ray left. With the tentative collisions
    /// drawn (`null_collisions`, plus one at a real collision) it is what the flight's PDF
    /// under another extinction scale follows from ([`Flight::rescaled_log_pdf`]).
    pub majorant_depth: f32,
}

impl Flight {
    /// A flight that has not collided and cost nothing yet.
    pub const START: Flight = Flight {
        t: None,
        lookups: 0,
        null_collisions: 0,
        depth: 0.0,
        majorant_depth: 0.0,
    };

    /// `ln(p_s / p)`: the log-ratio of this null-collision flight's PDF had its medium's
    /// extinction and majorant been `s` times what it sampled with, to its PDF as sampled —
    /// the null-scattering path PDF of Miller, Georgiev & Jarosz 2019 (§4, eq. 13):
    /// every tentative collision (null or real) has density `μ̄_λ T̄_λ` times its event
    /// probability, and the event's coefficient (`μ_n = μ̄ − μ`, or `μ`) scales with the
    /// majorant, so each contributes `ln s`, and `T̄_s / T̄ = exp(−(s − 1) ∫ μ̄)`. A
    /// chromatic medium whose extinction is a density times `σ_t(λ)` samples the hero's
    /// flight and weighs wavelength `λ` by `s = σ_t(λ) / σ_t(hero)`. Decomposition tracking's
    /// flights have the same ratio: its control and residual majorants sum to `μ̄` and its
    /// control collision is one more tentative collision.
    pub fn rescaled_log_pdf(&self, s: f32) -> f32 {
        let events = self.null_collisions + u32::from(self.t.is_some());
        let collisions = if events > 0 {
            events as f32 * s.ln()
        } else {
            0.0
        };
        collisions - (s - 1.0) * self.majorant_depth
    }

    /// [`Flight::rescaled_log_pdf`] as PDF ratios for extinction scales `scales` (each
    /// wavelength's σ_t over the one sampled with), written to `out` (as many as both hold),
    /// up to one factor common to all (which a balance heuristic over them cancels): the
    /// largest is 1, so nothing overflows.
    pub fn rescaled_pdf_ratios(&self, scales: &[f32], out: &mut [f32]) {
        for (o, &s) in out.iter_mut().zip(scales) {
            *o = self.rescaled_log_pdf(s);
        }
        let top = out.iter().fold(f32::NEG_INFINITY, |m, &v| m.max(v));
        for o in out.iter_mut() {
            *o = (*o - top).exp();
        }
    }
}

/// Tentative collisions along a ray: a Poisson process of rate `μ̄` piecewise constant
/// over a walk's intervals, `μ̄ = rate(interval)`, front to back. Shared by every
/// null-collision free-flight sampler.
pub struct TentativeCollisions<I, F> {
    intervals: I,
    rate: F,
    current: Option<(Interval, f32, f32)>,
    /// `∫ μ̄ dt` over the intervals left behind.
    done: f32,
}

impl<I: Iterator<Item = Interval>, F: Fn(&Interval) -> f32> TentativeCollisions<I, F> {
    /// The process over `intervals` with `rate` per unit `t`.
    pub fn new(intervals: I, rate: F) -> Self {
        TentativeCollisions {
            intervals,
            rate,
            current: None,
            done: 0.0,
        }
    }

    /// `∫ μ̄ dt` from the start up to the last collision drawn, or over every interval
    /// once [`TentativeCollisions::next`] has returned `None`.
    #[inline]
    pub fn majorant_depth(&self) -> f32 {
        match &self.current {
            Some((iv, mu_bar, t)) => self.done + mu_bar * (t - iv.t0),
            None => self.done,
        }
    }

    /// The next tentative collision's `t` and the rate it was drawn at, or `None` past the
    /// last interval.
    #[inline]
    pub fn next<R: Random + ?Sized>(&mut self, rng: &mut R) -> Option<(f32, f32)> {
        loop {
            if let Some((iv, mu_bar, t)) = &mut self.current {
                *t -= (1.0 - rng.next_f32()).ln() / *mu_bar;
                if *t < iv.t1 {
                    return Some((*t, *mu_bar));
                }
                self.done += *mu_bar * (iv.t1 - iv.t0);
                self.current = None;
            }
            let iv = self.intervals.next()?;
            let mu_bar = (self.rate)(&iv);
            if mu_bar > 0.0 {
                self.current = Some((iv, mu_bar, iv.t0));
            }
        }
    }
}

/// Delta (Woodcock) tracking (Woodcock et al. 1965; the course's eq. for null-collision
/// free-path sampling): tentative collisions at rate `μ̄ = sigma · majorant` per interval,
/// each real with probability `μ(x)/μ̄`. Its real collisions are distributed as
/// `μ(t) exp(−∫₀ᵗ μ)` exactly when the majorant bounds the field.
pub fn delta_tracking<W: MajorantWalk>(
    walk: &W,
    ext: &Extinction<'_>,
    ray: &WalkRay,
    t_min: f32,
    t_max: f32,
    rng: &mut Pcg32,
) -> Flight {
    delta_tracking_in(&SingleRay::new(walk, ext, ray), t_min, t_max, rng)
}

/// [`delta_tracking`] through any [`RayMedium`] (one volume, or several merged).
pub fn delta_tracking_in<M: RayMedium, R: Random + ?Sized>(
    m: &M,
    t_min: f32,
    t_max: f32,
    rng: &mut R,
) -> Flight {
    let mut f = Flight::START;
    let mut tc = TentativeCollisions::new(m.intervals(t_min, t_max), |iv| iv.majorant);
    while let Some((t, mu_bar)) = tc.next(rng) {
        f.lookups += 1;
        if rng.next_f32() * mu_bar < m.mu(t) {
            f.t = Some(t);
            f.majorant_depth = tc.majorant_depth();
            return f;
        }
        f.null_collisions += 1;
    }
    f.majorant_depth = tc.majorant_depth();
    f
}

/// Regular tracking: the free flight by exact optical depth. Draw `τ = −ln(1 − u)`, walk the
/// voxel walk's cells subtracting each cell's optical depth (closed form: a constant under
/// nearest lookups, the integral of the cubic under trilinear), and invert the cell that
/// holds the remainder. No null collisions, no majorant; its cost is the cells it crosses.
pub fn regular_tracking(
    grid: &VoxelGrid,
    ext: &Extinction<'_>,
    ray: &WalkRay,
    t_min: f32,
    t_max: f32,
    rng: &mut Pcg32,
) -> Flight {
    let none = volume_core::Mix { weights: [0.0; 2] };
    regular_tracking_pieces(grid, ext, ray, t_min, t_max, none, rng, |_, _, _, _, _| {})
}

/// [`regular_tracking`] that also reports what the flight crosses, for line integrals along
/// it: `on_piece(segment, t0, t1, depth, rng)` for each cell's part before the collision (or the
/// whole ray when it escapes), with `depth` the density integral from the start to `t0`.
/// Cells where the field of `cover` is non-zero are visited too (flames in empty smoke).
#[allow(clippy::too_many_arguments)]
pub fn regular_tracking_pieces(
    grid: &VoxelGrid,
    ext: &Extinction<'_>,
    ray: &WalkRay,
    t_min: f32,
    t_max: f32,
    cover: volume_core::Mix,
    rng: &mut Pcg32,
    mut on_piece: impl FnMut(&volume_core::walk::CellSegment, f32, f32, f32, &mut Pcg32),
) -> Flight {
    let mut f = Flight::START;
    let drawn = -(1.0 - rng.next_f32()).ln() / ext.sigma.max(f32::MIN_POSITIVE);
    let mut tau = drawn;
    for seg in grid
        .walk_covering(ext.volume, ray, t_min, t_max, ext.mix, cover)
        .at_time(ext.temporal)
    {
        f.lookups += 1;
        let d = seg.optical_depth();
        if d >= tau {
            let t = seg.invert(tau).map(|t| t.clamp(seg.t0, seg.t1));
            if let Some(t) = t {
                on_piece(&seg, seg.t0, t, f.depth, rng);
            }
            f.t = t;
            f.depth = drawn;
            return f;
        }
        on_piece(&seg, seg.t0, seg.t1, f.depth, rng);
        tau -= d;
        f.depth += d;
    }
    f
}

/// Decomposition tracking (Kutz, Habel, Li & Novák 2017, §5, Alg. 3): the extinction split
/// per interval into a homogeneous control `μ_c` (the interval's minorant) and a residual
/// `μ − μ_c ≥ 0` bounded by `μ̄ − μ_c`. The control's collisions are drawn analytically and
/// are real without a lookup; the residual is delta-tracked against its own majorant. The
/// earlier of the two events wins; the flight's distribution is delta tracking's whenever
/// the minorant bounds the field from below. Lookups fall by the share of optical depth the
/// control carries.
pub fn decomposition_tracking_in<M: RayMedium, R: Random + ?Sized>(
    m: &M,
    t_min: f32,
    t_max: f32,
    rng: &mut R,
) -> Flight {
    let mut f = Flight::START;
    let exp = |rate: f32, rng: &mut R| {
        if rate > 0.0 {
            -(1.0 - rng.next_f32()).ln() / rate
        } else {
            f32::INFINITY
        }
    };
    for iv in m.intervals(t_min, t_max) {
        let mu_c = iv.minorant.max(0.0).min(iv.majorant);
        let mu_r = iv.majorant - mu_c;
        let tc = iv.t0 + exp(mu_c, rng);
        let mut t = iv.t0;
        loop {
            t += exp(mu_r, rng);
            if tc < t.min(iv.t1) {
                f.t = Some(tc);
                f.majorant_depth += iv.majorant * (tc - iv.t0);
                return f;
            }
            if t >= iv.t1 {
                break;
            }
            f.lookups += 1;
            if rng.next_f32() * mu_r < m.mu(t) - mu_c {
                f.t = Some(t);
                f.majorant_depth += iv.majorant * (t - iv.t0);
                return f;
            }
            f.null_collisions += 1;
        }
        f.majorant_depth += iv.majorant * (iv.t1 - iv.t0);
    }
    f
}
