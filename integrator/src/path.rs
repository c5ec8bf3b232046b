//! One path: a hero-wavelength spectral volume path [WND*14]. Free flights by delta tracking
//! over the majorant walk, or by regular tracking over the voxel walk; next-event estimation
//! towards the sun, the point and sphere lights and the environment map with ratio-tracked
//! (or exact) transmittance; the environment reached by escaping paths; Russian roulette.
//!
//! Grey extinction: every wavelength shares the hero's flight and only the albedo differs.
//! Chromatic extinction, hero-wavelength MIS: the flight is sampled for the hero and the
//! path evaluated for all `N`, combined by the balance heuristic over the wavelengths (the
//! course's slide 6; Wilkie et al. 2014, eq. 9; pbrt-v4's rescaled path PDFs): each
//! wavelength `j` carries its throughput over the hero's PDF, `β_j = f_j / p_h`, and the ratio
//! `r_j = p_j / p_h`; a light's contribution is `β_j · L_j / mean_k r_k = f_j L_j / mean_k p_k`.
//! Under regular tracking the PDFs are the exact free-flight densities; under delta tracking
//! they are the null-scattering path PDFs of the flight's tentative collisions (Miller,
//! Georgiev & Jarosz 2019), [`crate::track::Flight::rescaled_log_pdf`]. Or, under delta
//! tracking, spectral tracking [KHLN17] weighs every wavelength within one flight.
//!
//! Several volume instances: null-collision trackers run through their merged walks
//! ([`crate::track::MergedRay`]); a real collision belongs to instance `k` with probability
//! `μ_k / Σ μ`, whose albedo and phase function then apply (a mixture of media).

use std::cell::Cell;

use glam::DVec3;
use volume_core::walk::{Interval, MajorantWalk};
use volume_core::{ChannelKind, Mix, WorldRay};

use crate::equiangular::EquiAngular;
use crate::medium::{Emission, EmissionWeight};
use crate::motion::{EulerianRay, Motion, Probe};
use crate::render::{
    Absorption, ChromaticFlights, EmissionEstimator, Instance, Scene, Settings, Stats, Tracking,
};
use crate::rng::Pcg32;
use crate::spectrum::{PlanckAt, Spectrum, Wavelengths};
use crate::track::ray_medium::{Merge, Scaled};
use crate::track::{
    decomposition_tracking_in, delta_tracking_in, drop_wavelengths, hero_ratio_tracking_in,
    optical_depth, regular_tracking, regular_tracking_pieces, spectral_decomposition_tracking,
    spectral_event, spectral_ratio_tracking, Extinction, Flight, MergedRay, RayMedium, SingleRay,
    SpectralEvent, TentativeCollisions,
};

/// The scene's volumes along one world ray: one walk, or several merged.
enum Rays<'a, W> {
    One(SingleRay<'a, W>),
    Many(MergedRay<'a, W>),
    /// One volume under Eulerian blur, at the path's time (time-resolved volumes are
    /// `One`: their extinction reads the curves).
    Eulerian(EulerianRay<'a, W>, SingleRay<'a, W>),
}

/// [`Rays`]' intervals.
enum RaysIter<A, B, C> {
    One(A),
    Many(B),
    Eulerian(C),
}

impl<A, B, C> Iterator for RaysIter<A, B, C>
where
    A: Iterator<Item = Interval>,
    B: Iterator<Item = Interval>,
    C: Iterator<Item = Interval>,
{
    type Item = Interval;
    #[inline]
    fn next(&mut self) -> Option<Interval> {
        match self {
            RaysIter::One(a) => a.next(),
            RaysIter::Many(b) => b.next(),
            RaysIter::Eulerian(c) => c.next(),
        }
    }
}

impl<W: MajorantWalk> RayMedium for Rays<'_, W> {
    type Intervals<'b>
        = RaysIter<
        Scaled<W::Walk<'b>>,
        Merge<Scaled<W::Walk<'b>>>,
        Scaled<std::option::IntoIter<Interval>>,
    >
    where
        Self: 'b;
    #[inline]
    fn intervals(&self, t_min: f32, t_max: f32) -> Self::Intervals<'_> {
        match self {
            Rays::One(r) => RaysIter::One(r.intervals(t_min, t_max)),
            Rays::Many(m) => RaysIter::Many(m.intervals(t_min, t_max)),
            Rays::Eulerian(e, _) => RaysIter::Eulerian(e.intervals(t_min, t_max)),
        }
    }
    #[inline]
    fn mu(&self, t: f32) -> f32 {
        match self {
            Rays::One(r) => r.mu(t),
            Rays::Many(m) => m.mu(t),
            Rays::Eulerian(e, _) => e.mu(t),
        }
    }
}

impl<'a, W> Rays<'a, W> {
    /// The instances' walks of `ray`, each with the extinction `ext(k, instance)`.
    fn new(
        instances: &[Instance<'a, W>],
        ray: &WorldRay,
        time: f32,
        ext: impl Fn(usize, &Instance<'a, W>) -> Extinction<'a>,
    ) -> Option<Rays<'a, W>> {
        let mut parts = instances.iter().enumerate().filter_map(|(k, i)| {
            Some(SingleRay {
                walk: i.walk,
                ext: ext(k, i),
                ray: i.volume.walk_ray(ray)?,
            })
        });
        if instances.len() == 1 {
            return Some(Rays::single(&instances[0], parts.next()?, ray, time));
        }
        let parts: Vec<_> = parts.collect();
        (parts.len() == instances.len()).then_some(Rays::Many(MergedRay { parts }))
    }

    /// One instance's walk `one` of world ray `world`, at the path's `time` when it moves.
    fn single(
        instance: &Instance<'a, W>,
        one: SingleRay<'a, W>,
        world: &WorldRay,
        time: f32,
    ) -> Rays<'a, W> {
        match instance.motion {
            Some(Motion::Eulerian(motion)) => Rays::Eulerian(
                EulerianRay {
                    motion,
                    single: SingleRay::new(one.walk, &one.ext, &one.ray),
                    world: *world,
                    dt: time,
                },
                one,
            ),
            _ => Rays::One(one),
        }
    }

    /// Each instance's walk of the ray.
    fn parts(&self) -> &[SingleRay<'a, W>] {
        match self {
            Rays::One(r) | Rays::Eulerian(_, r) => std::slice::from_ref(r),
            Rays::Many(m) => &m.parts,
        }
    }
}

/// The rays a flight that gathers emission runs along: the world ray, what its tentative
/// collisions are drawn against (`sampling`: extinction plus the emission-sampling rate,
/// [`PathMedia::sampling_rays`]) and the real extinction they are tested against.
struct EmissiveRays<'r, 'a, W> {
    world: &'r WorldRay,
    sampling: &'r Rays<'a, W>,
    real: &'r Rays<'a, W>,
}

/// Where gathered emission goes: the path's throughput, wavelengths and radiance. Under
/// hero-wavelength MIS with delta tracking `beta` is `β_j = f_j / p_h` and `ratio` holds the
/// path's PDF ratios `r_j = p_j / p_h`, which every tentative collision's emission weight
/// extends by the flight's own ([`delta_tracking_emissive`]); otherwise `beta` is the
/// throughput that multiplies emission and `ratio` is `None`.
struct Gather<'a, const N: usize> {
    beta: Spectrum<N>,
    ratio: Option<Spectrum<N>>,
    l: &'a mut Spectrum<N>,
    /// How the flight's direction shares emission with forward next-event estimation.
    mis: DirectionMis,
}

/// How the emission a delta-tracking flight gathers is weighted against forward
/// next-event estimation's directions ([`EmissionEstimator::Fnee`]): the balance heuristic
/// over directions, whose densities per steradian both strategies know — the phase
/// function's and the emitter's `p_k(ω) = ∫ p_V(x + sω) s² ds` — whatever the flight's
/// distance sampling, since each flight's gathering is an unbiased estimate of `∫ T ε ds`
/// along its direction.
#[derive(Debug, Clone, Copy, PartialEq)]
enum DirectionMis {
    /// Weight 1: camera rays, and the estimators without FNEE.
    None,
    /// A phase-sampled direction of density `p_phase`: instance `k`'s emission weighted by
    /// `p_phase / (p_phase + p_k(ω))`.
    Phase(f32),
    /// The direction of a point drawn from instance `k`'s emitter: that instance's emission
    /// only (its weight `f / (p_k + p_phase)` is in the flight's `beta`).
    Only(usize),
}

/// [`DirectionMis`]'s weight of each instance's emission along one flight, its emitter's
/// direction density found (one walk of its block grid) the first time the instance's
/// emission is non-zero on the flight.
struct DirectionWeights {
    mis: DirectionMis,
    /// The first instances' weights once found (NaN before).
    found: [f32; 4],
}

impl DirectionWeights {
    fn new(mis: DirectionMis) -> Self {
        DirectionWeights {
            mis,
            found: [f32::NAN; 4],
        }
    }

    /// Whether the flight gathers instance `k`'s emission at all.
    fn gathers(&self, k: usize) -> bool {
        !matches!(self.mis, DirectionMis::Only(j) if j != k)
    }

    /// Instance `k`'s weight; `pdf` gives its emitter's direction density.
    fn of(&mut self, k: usize, pdf: impl FnOnce() -> f32) -> f32 {
        let DirectionMis::Phase(pp) = self.mis else {
            return 1.0;
        };
        if let Some(w) = self.found.get(k).filter(|w| !w.is_nan()) {
            return *w;
        }
        let sum = pp + pdf();
        let w = if sum > 0.0 { pp / sum } else { 0.0 };
        if let Some(slot) = self.found.get_mut(k) {
            *slot = w;
        }
        w
    }
}

/// A path's hero-wavelength MIS state at the origin of a flight along which a line
/// estimator gathers emission: `β_j = f_j / p_h` and `r_j = p_j / p_h` (see [`trace`]).
struct PathWeights<const N: usize> {
    beta: Spectrum<N>,
    ratio: Spectrum<N>,
    /// `mean_k r_k`.
    mean_ratio: f32,
    /// [`throughput`]: `β_j / mean_k r_k`, what a light (and, in a grey medium, every line
    /// point) multiplies.
    thr: Spectrum<N>,
}

/// What a line estimator's point at density integral `depth` along the flight carries.
struct Reach<const N: usize> {
    /// `β_j T_j / mean_k r_k T_k`: wavelength `j`'s throughput to the point over the
    /// balance heuristic's density of reaching it, summed over the wavelengths that could
    /// have been the hero (the track-length estimator reaches a point with probability
    /// `T_k`). Grey extinction: `β_j / mean_k r_k`.
    thr: Spectrum<N>,
    /// `−ln max_k T_k`: the smallest extinction's optical depth to the point.
    tau: f32,
    /// `mean_k r_k T_k / max_k T_k`.
    mean: f32,
}

impl<const N: usize> PathWeights<N> {
    fn new(beta: Spectrum<N>, ratio: Spectrum<N>) -> Self {
        let mean_ratio = ratio.iter().sum::<f32>() / N as f32;
        PathWeights {
            beta,
            ratio,
            mean_ratio,
            thr: throughput(&beta, &ratio),
        }
    }

    /// The same path with every throughput times `k` (a direction's sampling weight).
    fn scaled(&self, k: f32) -> Self {
        PathWeights {
            beta: self.beta.map(|b| b * k),
            thr: self.thr.map(|b| b * k),
            ..*self
        }
    }

    /// [`Reach`] at density integral `depth` along the flight, for the first instance's
    /// coefficients `c` whose smallest extinction is `low`. Transmittances are taken
    /// relative to the largest, so none overflows where the hero's has underflowed.
    fn reaching(&self, c: &Coefficients<N>, low: f32, depth: f32) -> Reach<N> {
        let tau = low * depth;
        if !c.chromatic {
            return Reach {
                thr: self.thr,
                tau,
                mean: self.mean_ratio,
            };
        }
        let rel = c.sigma_t.map(|s| (-(s - low) * depth).exp());
        let mean = self.ratio.iter().zip(&rel).map(|(r, t)| r * t).sum::<f32>() / N as f32;
        let thr = std::array::from_fn(|j| {
            if mean > 0.0 {
                self.beta[j] * rel[j] / mean
            } else {
                0.0
            }
        });
        Reach { thr, tau, mean }
    }
}

impl<const N: usize> Reach<N> {
    /// Line emission's balance-heuristic weight at a point a distance `t` from the vertex
    /// against NEE's: the line reaches it from a direction of density `phase_pdf` with
    /// probability `T_k` for each wavelength `k` the path could have followed, NEE draws it
    /// with volume density `pv`, `pv · t²` in the line's measure, whatever the wavelength:
    /// `mean_k r_k T_k p_phase / (mean_k r_k T_k p_phase + mean_k r_k pv t²)`.
    fn against_nee(&self, path: &PathWeights<N>, phase_pdf: f32, pv: f32, t: f32) -> f32 {
        let tr = (-self.tau).exp();
        if tr > 0.0 && self.mean > 0.0 {
            let line = self.mean * phase_pdf;
            line / (line + path.mean_ratio * pv * t * t / tr)
        } else {
            0.0
        }
    }
}

/// How far a flight that gathers emission runs.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Span {
    /// To its collision.
    Whole,
    /// Within the largest near field, each instance's emission gathered within its own
    /// only (what point NEE leaves out).
    NearField,
    /// To its collision or distance `t`, whichever comes first (past `t` nothing it
    /// gathers emits).
    Until(f32),
}

impl Span {
    /// The flight's farthest distance, for instances `coeff`.
    fn t_max<const N: usize>(self, coeff: &[Coefficients<N>]) -> f32 {
        match self {
            Span::Whole => f32::INFINITY,
            Span::NearField => coeff.iter().map(|c| c.near_field).fold(0.0, f32::max),
            Span::Until(t) => t,
        }
    }
}

/// Forced first scattering's state along a camera ray ([`delta_tracking_emissive`] given
/// one): the ray is ratio-tracked through — `w_j` is the product of `1 − μ_j/μ̄` over the
/// tentative collisions so far at wavelength `j`, the transmittance estimate once the walk
/// ends — and one tentative collision `x_i` is kept in proportion to `m_i = max_j a_ij`, where
/// `a_ij = w_ij μ_j(x_i)/μ̄(x_i)` (weighted reservoir sampling), the path's next vertex, with
/// weight `a_cj · Σ_i m_i / m_c` for the one kept, `c`. Then
/// `E[a_cj Σ_i m_i / m_c · L_j(x_c)] = Σ_i a_ij L_j(x_i)`, whose expectation is
/// `∫ T_j μ_j L_j dt`, and the background takes `w_j`: every camera sample both scatters and
/// sees through, where delta tracking draws one or the other. In a grey medium `a_cj = m_c`
/// and the weight `Σ_i m_i` telescopes to `1 − w` (before Russian roulette). In a chromatic
/// one (a single instance) the tentative collisions come at the common majorant of every
/// wavelength, as spectral tracking's [KHLN17]; the walk's sampling does not depend on the
/// wavelength, so hero-wavelength MIS's PDF ratios stay 1 over it.
struct Forced<const N: usize> {
    w: Spectrum<N>,
    /// `μ_j / μ` for the walk's extinction `μ` (all 1 in a grey medium).
    scale: Spectrum<N>,
    weight: f32,
    /// The vertex kept: its `t` and `a_cj / m_c`.
    chosen: Option<(f32, Spectrum<N>)>,
}

impl<const N: usize> Forced<N> {
    /// The ratio-tracking weight below which Russian roulette plays (unbiased: kept with
    /// probability `max_j w_j / FLOOR`, every `w_j` scaled so that the largest is `FLOOR`).
    const FLOOR: f32 = 0.05;

    fn new(scale: Spectrum<N>) -> Self {
        Forced {
            w: [1.0; N],
            scale,
            weight: 0.0,
            chosen: None,
        }
    }

    /// A tentative collision at `t` where the walk's extinction is `mu` under rate `mu_bar`;
    /// `false` once the walk may stop (its weights rouletted to 0).
    fn collide(&mut self, t: f32, mu: f32, mu_bar: f32, rng: &mut Pcg32) -> bool {
        let a: Spectrum<N> =
            std::array::from_fn(|j| self.w[j] * (mu * self.scale[j] / mu_bar).clamp(0.0, 1.0));
        let m = a.iter().fold(0.0f32, |m, &v| m.max(v));
        self.weight += m;
        if m > 0.0 && rng.next_f32() * self.weight < m {
            self.chosen = Some((t, a.map(|v| v / m)));
        }
        for (w, a) in self.w.iter_mut().zip(a) {
            *w -= a;
        }
        let top = self.w.iter().fold(0.0f32, |m, &v| m.max(v));
        if top < Self::FLOOR {
            if rng.next_f32() * Self::FLOOR < top {
                let k = Self::FLOOR / top;
                self.w = self.w.map(|w| if w == top { Self::FLOOR } else { w * k });
            } else {
                self.w = [0.0; N];
                return false;
            }
        }
        true
    }
}

/// Delta tracking that also gathers emission: tentative collisions at rate
/// `μ̄ = majorant(sigma·mix + sampling_rate·flame)` summed over the instances (≥ the real
/// extinction), each adding `beta · ε(x) / μ̄` to `l` before the real-or-null choice. The sum
/// over the tentative collisions a path reaches is an unbiased estimate of `∫ T ε dt` up to
/// its collision (or the end of `span`): a tentative collision at `t` occurs at rate μ̄ and
/// is reached with probability `T(t)`.
///
/// Under hero-wavelength MIS (a chromatic medium, `path.ratio` set) the flight is the
/// hero's, and its sampling majorant is `s_j` times wavelength `j`'s (the emission-sampling
/// rate scales with the extinction, [`PathMedia::sampling_rays`]), so the emission gathered at
/// the `n`-th tentative collision, after majorant depth `D`, is one sample of the balance
/// heuristic over the wavelengths of the null-scattering path that ends there (Miller,
/// Georgiev & Jarosz 2019, §4): with `q_j = s_j^n exp(−(s_j − 1) D)` it adds
/// `β_j q_j ε_j / (s_j μ̄) / mean_k r_k q_k` — `f_j / mean_k p_k`, where the path's `f_j`
/// counts its null collisions and `p_k` every tentative one.
///
/// With `forced` (a camera ray), the walk is forced first scattering's instead
/// ([`Forced`]): emission is gathered with the ratio-tracking weights `w_j`, and no
/// collision ends it. In a chromatic medium `path.ratio` is then `None`, and `rays` track the
/// common majorant ([`PathMedia::forced_rays`]).
///
/// Returns the flight: the real collision's `t` (or `None`), its null collisions and
/// majorant depth, for the path's PDF ratios; its lookups are already counted in `st`.
fn delta_tracking_emissive<W: MajorantWalk, const N: usize>(
    media: &PathMedia<'_, '_, W, N>,
    rays: &EmissiveRays<'_, '_, W>,
    path: Gather<'_, N>,
    span: Span,
    mut forced: Option<&mut Forced<N>>,
    rng: &mut Pcg32,
    st: &mut Stats,
) -> Flight {
    let EmissiveRays {
        world,
        sampling,
        real,
    } = *rays;
    let Gather {
        beta,
        ratio,
        l,
        mis,
    } = path;
    let mut weights = DirectionWeights::new(mis);
    let (s, coeff, time) = (media.s, &media.coeff, media.time);
    let t_max = span.t_max(coeff);
    let mut flight = Flight::START;
    let mut tc = TentativeCollisions::new(sampling.intervals(0.0, t_max), |iv| iv.majorant);
    while let Some((t, mu_bar)) = tc.next(rng) {
        // The last emitting instance's probe: a volume under Eulerian blur (always alone) reads its
        // extinction there too instead of back-advecting the point again.
        let mut probe = None;
        for (k, ((inst, part), c)) in s.instances.iter().zip(real.parts()).zip(coeff).enumerate() {
            let Some(em) = &inst.medium.emission else {
                continue;
            };
            if (span == Span::NearField && t >= c.near_field) || !weights.gathers(k) {
                continue;
            }
            let p = Probe::along(inst.volume, inst.motion, &part.ray, world, t, time);
            let e = emission_at(inst, em, c, &p, st);
            if e.iter().any(|&v| v != 0.0) {
                // Each wavelength's share of this collision's emission: 1/μ̄, or under hero
                // MIS q_j / (s_j μ̄ mean_k r_k q_k), this collision ending the flight so far.
                let share = match &ratio {
                    None => [1.0 / mu_bar; N],
                    Some(r) => {
                        let ended = Flight {
                            t: Some(t),
                            majorant_depth: tc.majorant_depth(),
                            ..flight
                        };
                        c.balance_share(r, &ended, mu_bar)
                    }
                };
                let wk = weights.of(k, || media.direction_pdf(k, world));
                let wk = forced.as_ref().map_or([wk; N], |f| f.w.map(|w| wk * w));
                for j in 0..N {
                    l[j] += beta[j] * e[j] * share[j] * wk[j];
                }
            }
            probe = Some(p);
        }
        st.lookups += 1;
        let mu = match (real, &probe) {
            (Rays::Eulerian(m, _), Some(p)) => m.mu_at(p),
            _ => real.mu(t),
        };
        if let Some(f) = forced.as_deref_mut() {
            // Every tentative collision but the vertex kept is a null one of the walk's
            // (counted once the walk ends).
            flight.null_collisions += 1;
            if !f.collide(t, mu, mu_bar, rng) {
                break;
            }
            continue;
        }
        if rng.next_f32() * mu_bar < mu {
            flight.t = Some(t);
            break;
        }
        st.null_collisions += 1;
        flight.null_collisions += 1;
    }
    flight.majorant_depth = tc.majorant_depth();
    flight
}

/// Spectral tracking [KHLN17] that also gathers emission, for a chromatic medium (one
/// instance): tentative collisions at the sampling majorant `μ̄` (the largest wavelength's
/// extinction plus the emission-sampling rate on the flame, so `μ̄ ≥ μ_t(λ)` at every
/// wavelength), each adding `β_j ε_j / μ̄` to `l` — the emission term of the RTE's
/// null-collision integral form, evaluated at every collision as the grey collision
/// estimator does — before its event is chosen from `μ_a(λ)`, `μ_s(λ)` and
/// `μ_n(λ) = μ̄ − μ_t(λ)` with `choice`'s probabilities and `β` weighted by
/// `μ_e(λ) / (μ̄ P_e)` in place (Alg. 2). An absorption ends the path with nothing more to
/// add. `real` is the medium scaled by `sigma_max`. It runs as far as `span` says.
fn spectral_tracking_emissive<W: MajorantWalk, const N: usize>(
    media: &PathMedia<'_, '_, W, N>,
    rays: &EmissiveRays<'_, '_, W>,
    choice: crate::track::EventProbabilities,
    path: Gather<'_, N>,
    span: Span,
    rng: &mut Pcg32,
    st: &mut Stats,
) -> (SpectralEvent, Spectrum<N>) {
    let EmissiveRays {
        world,
        sampling,
        real,
    } = *rays;
    let Gather {
        mut beta, l, mis, ..
    } = path;
    let mut weights = DirectionWeights::new(mis);
    let (inst, c) = (&media.s.instances[0], &media.coeff[0]);
    let t_max = span.t_max(std::slice::from_ref(c));
    let sigma_max = media.sigma_max();
    let mut tc = TentativeCollisions::new(sampling.intervals(0.0, t_max), |iv| iv.majorant);
    while let Some((t, mu_bar)) = tc.next(rng) {
        if let Some(em) = &inst.medium.emission {
            let p = Probe::along(
                inst.volume,
                inst.motion,
                &real.parts()[0].ray,
                world,
                t,
                media.time,
            );
            let e = emission_at(inst, em, c, &p, st);
            if e.iter().any(|&v| v != 0.0) {
                let wk = weights.of(0, || media.direction_pdf(0, world)) / mu_bar;
                for ((a, v), b) in l.iter_mut().zip(e).zip(&beta) {
                    *a += b * v * wk;
                }
            }
        }
        st.lookups += 1;
        let rho = real.mu(t) / sigma_max;
        let mu_t = c.sigma_t.map(|s| s * rho);
        match spectral_event(mu_bar, &mu_t, &c.albedo, choice, &mut beta, rng) {
            Some(true) => return (SpectralEvent::Scatter(t), beta),
            Some(false) => return (SpectralEvent::Absorb, beta),
            None => st.null_collisions += 1,
        }
    }
    (SpectralEvent::Escape, beta)
}

/// Instance `inst`'s emission `ε` at probe `p` (a point of a path at the path's shutter
/// time: flame and temperature move with the smoke).
#[inline]
fn emission_at<W, const N: usize>(
    inst: &Instance<'_, W>,
    em: &Emission,
    c: &Coefficients<N>,
    p: &Probe<'_>,
    st: &mut Stats,
) -> Spectrum<N> {
    let flame = p.value(ChannelKind::Flame);
    st.lookups += 1;
    let heat = if em.needs_temperature() {
        st.lookups += 1;
        p.value(ChannelKind::Temperature)
    } else {
        0.0
    };
    let sigma_a = match em.weight {
        EmissionWeight::Flame => [0.0; N],
        EmissionWeight::Absorption => {
            st.lookups += 1;
            let rho = p.extinction(inst.medium.mix);
            std::array::from_fn(|j| (1.0 - c.albedo[j]) * c.sigma_t[j] * rho)
        }
    };
    // `planck` is set exactly for the instances that emit, so `None` is unreachable here.
    c.planck.as_ref().map_or([0.0; N], |planck| {
        em.radiance(flame, heat, &sigma_a, planck)
    })
}

/// The MIS weight of line emission along one flight: 1 on camera rays and without a
/// next-event estimator; against NEE, per point, `p_phase / (p_phase + p_V(y) s² / T(s))`
/// (both in volume measure: the line reaches `y` at distance `s` with probability `T(s)`
/// from a direction of density `p_phase`); against FNEE, per direction,
/// `p_phase / (p_phase + p_dir)`.
enum LineWeight {
    One,
    PerPoint { phase_pdf: f32 },
    PerDirection(f32),
}

impl LineWeight {
    fn new<W: MajorantWalk, const N: usize>(
        s: &Scene<'_, W>,
        media: &PathMedia<'_, '_, W, N>,
        depth: u32,
        phase_pdf: Option<f32>,
        world: &WorldRay,
    ) -> LineWeight {
        let Some(pp) = phase_pdf.filter(|_| depth > 0) else {
            return LineWeight::One;
        };
        match s.emission {
            EmissionEstimator::LineNee => LineWeight::PerPoint { phase_pdf: pp },
            EmissionEstimator::LineFnee => {
                let pd = media.direction_pdf(0, world);
                LineWeight::PerDirection(pp / (pp + pd))
            }
            _ => LineWeight::One,
        }
    }
}

/// A regular-tracking flight of the first instance along `wr` that adds the line
/// integral of emission up to its collision to `le` (one uniform point per cell crossed:
/// `E[∫₀^t ε ds] = ∫ T ε ds`, the track-length line estimator), weighted by `weight`.
#[allow(clippy::too_many_arguments)]
fn line_flight<W: MajorantWalk, const N: usize>(
    s: &Scene<'_, W>,
    media: &PathMedia<'_, '_, W, N>,
    g: &volume_core::walk::VoxelGrid,
    world: &WorldRay,
    wr: &volume_core::WalkRay,
    weight: &LineWeight,
    path: &PathWeights<N>,
    le: &mut Spectrum<N>,
    rng: &mut Pcg32,
    st: &mut Stats,
) -> crate::track::Flight {
    let inst = &s.instances[0];
    let Some(em) = &inst.medium.emission else {
        return regular_tracking(g, &media.ext(0), wr, 0.0, f32::INFINITY, rng);
    };
    let ext = media.ext(0);
    let c0 = &media.coeff[0];
    let low = c0.sigma_t.iter().fold(f32::INFINITY, |m, &v| m.min(v));
    // Flames may burn where the extinction is 0: the walk visits the flame's cells too.
    let cover = Mix {
        weights: [
            0.0,
            if em.weight == EmissionWeight::Flame {
                1.0
            } else {
                0.0
            },
        ],
    };
    let sampler = inst.emitter;
    // Each piece: one uniform point, while the flight is walked (no buffer).
    let f = regular_tracking_pieces(
        g,
        &ext,
        wr,
        0.0,
        f32::INFINITY,
        cover,
        rng,
        |seg, t0, t1, depth, rng| {
            if t1 <= t0 {
                return;
            }
            let t = t0 + (t1 - t0) * rng.next_f32();
            let p = Probe::along(inst.volume, inst.motion, wr, world, t, media.time);
            let e = emission_at(inst, em, c0, &p, st);
            if e.iter().all(|&v| v == 0.0) {
                return;
            }
            // The density integral to t exactly: the depth to the segment plus its cubic's
            // integral to t.
            let reach = path.reaching(c0, low, depth + seg.integral_to(t - seg.t0));
            let wt = match weight {
                LineWeight::One => 1.0,
                LineWeight::PerDirection(x) => *x,
                LineWeight::PerPoint { phase_pdf } => {
                    let pv = sampler.map_or(0.0, |e| e.pdf_at(wr.at(t)));
                    reach.against_nee(path, *phase_pdf, pv, t)
                }
            };
            let k = (t1 - t0) * wt;
            for ((a, b), v) in le.iter_mut().zip(reach.thr).zip(e) {
                *a += b * k * v;
            }
        },
    );
    st.lookups += u64::from(f.lookups);
    f
}

/// Next-event estimation of emission from vertex `p` (incoming direction `wi`): a point
/// drawn from each emissive instance's emitter in proportion to emitted power. `Nee`: the
/// point connected (no MIS). `LineNee`: the same, balance-weighted against the line's
/// density of reaching it. `LineFnee`: the point's direction only; emission line-integrated
/// along it up to a distance-sampled collision, balance-weighted against phase sampling of
/// that direction.
#[allow(clippy::too_many_arguments)]
fn emission_nee<W: MajorantWalk, const N: usize>(
    s: &Scene<'_, W>,
    media: &PathMedia<'_, '_, W, N>,
    voxels: Option<&volume_core::walk::VoxelGrid>,
    p: DVec3,
    wi: glam::Vec3,
    phase: crate::phase::HenyeyGreenstein,
    path: &PathWeights<N>,
    le: &mut Spectrum<N>,
    rng: &mut Pcg32,
    st: &mut Stats,
) {
    let thr = &path.thr;
    for (k, inst) in s.instances.iter().enumerate() {
        let (Some(em), Some(sampler)) = (&inst.medium.emission, inst.emitter) else {
            continue;
        };
        let Some(EmitterDraw { world, wr, r, pv }) = EmitterDraw::new(inst, sampler, p, rng) else {
            continue;
        };
        let dir = world.dir;
        let f = phase.eval(wi, dir.as_vec3());
        match (s.emission, voxels) {
            (EmissionEstimator::LineFnee, Some(g)) => {
                let pd = sampler.direction_pdf(&wr);
                if pd <= 0.0 {
                    continue;
                }
                let wt = pd / (pd + f);
                line_flight(
                    s,
                    media,
                    g,
                    &world,
                    &wr,
                    &LineWeight::One,
                    &path.scaled(f * wt / pd),
                    le,
                    rng,
                    st,
                );
            }
            _ => {
                let r32 = r as f32;
                if s.emission == EmissionEstimator::Nee && r32 < media.coeff[k].near_field {
                    continue; // the near field is gathered along the next flight
                }
                let at = Probe::along(inst.volume, inst.motion, &wr, &world, r32, media.time);
                let e = emission_at(inst, em, &media.coeff[k], &at, st);
                if e.iter().all(|&x| x == 0.0) {
                    continue;
                }
                let tr = media.shadow(p, dir, r32, rng, st);
                let mut wt = 1.0;
                if s.emission == EmissionEstimator::LineNee {
                    // The line's density of reaching y over every wavelength the path could
                    // have followed, `f · mean_k r_k T_k / r²`, against NEE's `mean_k r_k pv`
                    // (grey extinction: `f T / r²` against `pv`).
                    let reach =
                        path.ratio.iter().zip(&tr).map(|(r, t)| r * t).sum::<f32>() / N as f32;
                    let p_line = f * reach / (r32 * r32);
                    let p_nee = path.mean_ratio * pv;
                    wt = p_nee / (p_nee + p_line);
                }
                let kf = f * wt / (pv * r32 * r32);
                for j in 0..N {
                    le[j] += thr[j] * kf * tr[j] * e[j];
                }
            }
        }
    }
}

/// A point drawn from an instance's emitter in proportion to emitted power, seen from a
/// vertex: the world ray towards it, that ray in the instance's walk space, its distance
/// and its density per unit world volume.
struct EmitterDraw {
    world: WorldRay,
    wr: volume_core::WalkRay,
    r: f64,
    pv: f32,
}

impl EmitterDraw {
    /// A draw from `sampler`, instance `inst`'s emitter, seen from `p`; `None` where it
    /// gives no direction (the vertex on the point, a point outside the walk).
    fn new<W>(
        inst: &Instance<'_, W>,
        sampler: &crate::emitters::EmissionSampler,
        p: DVec3,
        rng: &mut Pcg32,
    ) -> Option<Self> {
        let (u, v) = (
            rng.next_f32(),
            [rng.next_f32(), rng.next_f32(), rng.next_f32()],
        );
        let (h, pv) = sampler.sample(u, v);
        let d = inst.volume.walk_to_world(h)? - p;
        let r = d.length();
        if r.is_nan() || r <= 1e-9 || pv.is_nan() || pv <= 0.0 {
            return None;
        }
        let world = WorldRay {
            origin: p,
            dir: d / r,
        };
        let wr = inst.volume.walk_ray(&world)?;
        Some(EmitterDraw { world, wr, r, pv })
    }
}

/// A scattering vertex: where, the direction the path arrived along, and its phase function.
struct Vertex {
    p: DVec3,
    wi: glam::Vec3,
    phase: crate::phase::HenyeyGreenstein,
}

/// Forward next-event estimation of emission under delta tracking ([`EmissionEstimator::Fnee`],
/// after Simon et al. 2017 [SHZD17], whose line integral along the direction this replaces
/// with the collision estimator): for each emissive instance `k`, a point drawn in proportion
/// to its emitted power gives a direction `ω` of density `p_k(ω)` per steradian, along which
/// a delta-tracking (or, in a chromatic medium, spectral-tracking) flight of its own gathers
/// `k`'s emission at its tentative collisions up to its collision, weighted by
/// `f(ω) / (p_k(ω) + p_phase(ω))` — `f / p_k` times the balance heuristic against the
/// phase-sampled flight ([`DirectionMis`]). The flight's collision is not used. `beta` and
/// `ratio` are the path's after the vertex's albedo (and spectral weights).
fn fnee_flights<W: MajorantWalk, const N: usize>(
    media: &PathMedia<'_, '_, W, N>,
    v: &Vertex,
    beta: &Spectrum<N>,
    ratio: &Spectrum<N>,
    le: &mut Spectrum<N>,
    rng: &mut Pcg32,
    st: &mut Stats,
) {
    for (k, inst) in media.s.instances.iter().enumerate() {
        let (Some(_), Some(sampler)) = (&inst.medium.emission, inst.emitter) else {
            continue;
        };
        let Some(EmitterDraw { world, wr, .. }) = EmitterDraw::new(inst, sampler, v.p, rng) else {
            continue;
        };
        // Past `reach` the instance emits nothing along the direction: the flight stops there.
        let (pd, reach) = sampler.direction_pdf_reach(&wr);
        let f = v.phase.eval(v.wi, world.dir.as_vec3());
        if pd.is_nan() || pd <= 0.0 || f.is_nan() {
            continue;
        }
        let scale = f / (pd + f);
        let Some(rays) = media.rays(&world) else {
            continue;
        };
        let mut gather = media.gather(beta, ratio, le, DirectionMis::Only(k));
        gather.beta = gather.beta.map(|b| b * scale);
        gathering_walk(media, &world, &rays, gather, Span::Until(reach), rng, st);
    }
}

/// A flight along `world` (the instances' extinction along it: `rays`) that gathers
/// emission into `gather` as far as `span` says, and whose collision is not used: the
/// near-field walk of `Nee`, the flights of `Fnee`. Spectral tracking in a chromatic
/// medium that uses it, delta tracking otherwise.
fn gathering_walk<W: MajorantWalk, const N: usize>(
    media: &PathMedia<'_, '_, W, N>,
    world: &WorldRay,
    rays: &Rays<'_, W>,
    gather: Gather<'_, N>,
    span: Span,
    rng: &mut Pcg32,
    st: &mut Stats,
) {
    let Some(sampling) = media.sampling_rays(world) else {
        return;
    };
    match media.spectral {
        Some(choice) => {
            // A chromatic medium is the scene's one instance.
            let real = media.max_ray(world, rays.parts()[0].ray);
            let along = EmissiveRays {
                world,
                sampling: &sampling,
                real: &real,
            };
            spectral_tracking_emissive(media, &along, choice, gather, span, rng, st);
        }
        None => {
            let along = EmissiveRays {
                world,
                sampling: &sampling,
                real: rays,
            };
            delta_tracking_emissive(media, &along, gather, span, None, rng, st);
        }
    }
}

/// The distance (world units) within which `Nee` leaves a vertex's emission from `inst` to
/// gathering along the next flight: the emission's `near_field` in voxel edges of the
/// instance's grid (0 for an instance that does not emit). A point drawn from an emitter a
/// distance `r` away contributes `∝ 1 / r²`, so where the vertex lies inside the emission
/// the estimator's second moment, `∫ r⁻⁴ r² dr`, diverges at `r → 0`: NEE alone has
/// infinite variance there (fireflies that no sample count averages out). Splitting the
/// emission integral at `r = near` — NEE beyond, collision gathering within: binary weights,
/// a partition of unity in the sense of Veach's multiple importance sampling — keeps it
/// unbiased with finite variance.
fn near_field<W>(inst: &Instance<'_, W>) -> f32 {
    let (Some(em), Some(c)) = (&inst.medium.emission, inst.volume.reference()) else {
        return 0.0;
    };
    let r = em.near_field * c.transform().min_voxel_edge() as f32;
    if r.is_finite() && r > 0.0 {
        r
    } else {
        0.0
    }
}

/// One instance's cross sections at a path's wavelengths.
struct Coefficients<const N: usize> {
    /// σ_t per world unit per density unit, at each wavelength; the hero's is `sigma_t[0]`.
    sigma_t: Spectrum<N>,
    albedo: Spectrum<N>,
    chromatic: bool,
    /// [`near_field`] of the instance.
    near_field: f32,
    /// Planck's law at the path's wavelengths, for an instance that emits (computed once a
    /// path, not at every collision in a flame; `None` for the others).
    planck: Option<PlanckAt<N>>,
}

impl<const N: usize> Coefficients<N> {
    /// `exp(−(σ_j − σ_h) · depth)`: wavelength `j`'s transmittance over the hero's along a
    /// stretch of density integral `depth`.
    fn relative_transmittance(&self, depth: f32) -> Spectrum<N> {
        let h = self.sigma_t[0];
        self.sigma_t.map(|s| (-(s - h) * depth).exp())
    }

    /// `mean_k r_k p_k(t)`: the wavelengths' free-flight densities of a collision at density
    /// `rho` after density integral `depth`, `p_k = σ_k ρ exp(−σ_k · depth)`, weighted by the
    /// path's PDF ratios `r` (the hero's flight sampled it; the balance heuristic over
    /// wavelengths counts every wavelength's).
    fn flight_pdf(&self, ratio: &Spectrum<N>, rho: f32, depth: f32) -> f32 {
        let mut sum = 0.0;
        for (r, s) in ratio.iter().zip(self.sigma_t) {
            sum += r * s * rho * (-s * depth).exp();
        }
        sum / N as f32
    }

    /// Every wavelength's null-scattering path PDF of the hero's delta-tracking flight `f`
    /// over the hero's, `p_j / p_h`, up to one factor common to all (which the estimator's
    /// `β_j / mean_k r_k` cancels).
    fn null_scattering_ratio(&self, f: &Flight) -> Spectrum<N> {
        let mut q = [0.0; N];
        f.rescaled_pdf_ratios(&self.sigma_t.map(|s| s / self.sigma_t[0]), &mut q);
        q
    }

    /// Each wavelength's weight of an emission gathered where the hero's delta-tracking
    /// flight `f` has its tentative collision at rate `mu_bar` (`f.t`, counted as one of its
    /// events), for a path of PDF ratios `ratio`: `q_j / (s_j μ̄ mean_k r_k q_k)`, with `q`
    /// the flight's [`Coefficients::null_scattering_ratio`] (see [`delta_tracking_emissive`]).
    fn balance_share(&self, ratio: &Spectrum<N>, f: &Flight, mu_bar: f32) -> Spectrum<N> {
        let q = self.null_scattering_ratio(f);
        let mean = ratio.iter().zip(&q).map(|(r, q)| r * q).sum::<f32>() / N as f32;
        if mean.is_nan() || mean <= 0.0 {
            return [0.0; N];
        }
        let h = self.sigma_t[0];
        std::array::from_fn(|j| q[j] * h / (self.sigma_t[j] * mu_bar * mean))
    }

    /// A path's `β_j` and `r_j` after the hero's delta-tracking flight `f`: both times
    /// [`Coefficients::null_scattering_ratio`] (the flight's factors are the same for the
    /// throughput and the PDF; the albedo comes at the vertex), then relative to the largest
    /// ratio, so that neither underflows over many bounces.
    fn after_hero_flight(&self, f: &Flight, beta: &mut Spectrum<N>, ratio: &mut Spectrum<N>) {
        let k = self.null_scattering_ratio(f);
        for j in 0..N {
            beta[j] *= k[j];
            ratio[j] *= k[j];
        }
        let top = ratio.iter().fold(0.0f32, |m, &v| m.max(v));
        if top > 0.0 {
            for j in 0..N {
                beta[j] /= top;
                ratio[j] /= top;
            }
        }
    }
}

/// The scene as one path sees it: every instance's coefficients at its wavelengths.
struct PathMedia<'s, 'a, W, const N: usize> {
    s: &'s Scene<'a, W>,
    coeff: Vec<Coefficients<N>>,
    /// The path's time in the shutter (frames from the cached frame).
    time: f32,
    /// Hero-wavelength MIS under delta tracking (a chromatic medium): shadow rays are
    /// tracked for the hero and weighted into the path's PDFs ([`PathMedia::lit`]).
    hero: bool,
    /// Spectral tracking's event probabilities, for a chromatic medium under delta tracking
    /// that uses it (`None` otherwise).
    spectral: Option<crate::track::EventProbabilities>,
    /// The wavelengths spectral tracking still carries ([`drop_wavelengths`]): its common
    /// majorant is over these.
    carried: Cell<[bool; N]>,
}

impl<'a, W: MajorantWalk, const N: usize> PathMedia<'_, 'a, W, N> {
    /// Instance `k`'s extinction at the hero wavelength, which flights sample with.
    fn ext(&self, k: usize) -> Extinction<'a> {
        let i = &self.s.instances[k];
        Extinction {
            volume: i.volume,
            mix: i.medium.mix,
            sigma: self.coeff[k].sigma_t[0],
            // Time-resolved channels at the path's time.
            temporal: match i.motion {
                Some(Motion::Resolved(set)) => Some((set, self.time)),
                _ => None,
            },
        }
    }

    /// What a delta-tracking flight that gathers emission adds it with, for a path of
    /// throughput `beta` and PDF ratios `ratio` ([`Gather`]).
    fn gather<'g>(
        &self,
        beta: &Spectrum<N>,
        ratio: &Spectrum<N>,
        l: &'g mut Spectrum<N>,
        mis: DirectionMis,
    ) -> Gather<'g, N> {
        let (beta, ratio) = if self.hero {
            (*beta, Some(*ratio))
        } else {
            (throughput(beta, ratio), None)
        };
        Gather {
            beta,
            ratio,
            l,
            mis,
        }
    }

    /// The largest extinction of the first instance over the wavelengths the path carries:
    /// spectral tracking's common majorant scale.
    fn sigma_max(&self) -> f32 {
        let carried = self.carried.get();
        self.coeff[0]
            .sigma_t
            .iter()
            .zip(carried)
            .filter(|(_, c)| *c)
            .fold(0.0f32, |m, (&v, _)| m.max(v))
    }

    /// The first instance's walk of world ray `world` (walk ray `wr`) scaled by
    /// [`PathMedia::sigma_max`], at the path's time when it moves.
    fn max_ray(&self, world: &WorldRay, wr: volume_core::WalkRay) -> Rays<'a, W> {
        let i = &self.s.instances[0];
        let one = SingleRay {
            walk: i.walk,
            ext: Extinction {
                sigma: self.sigma_max(),
                ..self.ext(0)
            },
            ray: wr,
        };
        Rays::single(i, one, world, self.time)
    }

    /// A forced camera ray's [`Forced`] state, its extinction when not the instances'
    /// `rays` (a chromatic medium's at the common majorant of every wavelength, spectral
    /// tracking's, whatever the path's spectral mode; each wavelength's `μ_j` is then
    /// `σ_j / σ_max` of it) and, when the scene emits, the rays its tentative collisions come
    /// along.
    fn forced_rays(
        &self,
        world: &WorldRay,
        wr: volume_core::WalkRay,
        emits: bool,
    ) -> (Forced<N>, Option<Rays<'a, W>>, Option<Rays<'a, W>>) {
        let c = &self.coeff[0];
        // (Only a chromatic instance's sampling rays depend on `hero`.)
        let sampling = emits
            .then(|| self.sampling_rays_for(world, false))
            .flatten();
        if c.chromatic {
            let sigma_max = self.sigma_max();
            let scale = c.sigma_t.map(|s| s / sigma_max);
            (Forced::new(scale), Some(self.max_ray(world, wr)), sampling)
        } else {
            (Forced::new([1.0; N]), None, sampling)
        }
    }

    /// FNEE's direction density of `world`'s direction from its origin, for instance `k`'s
    /// emitter (0 without one).
    fn direction_pdf(&self, k: usize, world: &WorldRay) -> f32 {
        let i = &self.s.instances[k];
        match (i.emitter, i.volume.walk_ray(world)) {
            (Some(e), Some(wr)) => e.direction_pdf(&wr),
            _ => 0.0,
        }
    }

    /// The instances' extinction along `ray`.
    fn rays(&self, ray: &WorldRay) -> Option<Rays<'a, W>> {
        Rays::new(&self.s.instances, ray, self.time, |k, _| self.ext(k))
    }

    /// What emission sampling tracks along `ray`: each instance's extinction (a chromatic
    /// one's largest over the wavelengths, spectral tracking's common majorant) plus its
    /// emission-sampling rate on the flame channel. Under hero-wavelength MIS a chromatic
    /// instance's is the hero's extinction plus the rate times `σ_h / mean_k σ_k`: every
    /// wavelength's sampling majorant is then its extinction's scale times one field, as the
    /// PDF ratios of [`delta_tracking_emissive`] need (the mean over the path's wavelengths
    /// does not depend on which is the hero).
    fn sampling_rays(&self, ray: &WorldRay) -> Option<Rays<'a, W>> {
        self.sampling_rays_for(ray, self.hero)
    }

    /// [`PathMedia::sampling_rays`] for the hero's flights (`hero`) or at the common
    /// majorant of every wavelength.
    fn sampling_rays_for(&self, ray: &WorldRay, hero: bool) -> Option<Rays<'a, W>> {
        Rays::new(&self.s.instances, ray, self.time, |k, i| {
            let mut e = self.ext(k);
            let c = &self.coeff[k];
            let mut rate = i
                .medium
                .emission
                .as_ref()
                .map_or(0.0, |em| em.sampling_rate);
            if c.chromatic && hero {
                rate *= c.sigma_t[0] * N as f32 / c.sigma_t.iter().sum::<f32>();
            } else if c.chromatic {
                e.sigma = self.sigma_max();
            }
            Extinction {
                sigma: 1.0,
                mix: Mix {
                    weights: [
                        e.sigma * e.mix.weights[0],
                        e.sigma * e.mix.weights[1] + rate,
                    ],
                },
                ..e
            }
        })
    }

    /// The light a path of throughput `beta` and PDF ratios `ratio` (see [`trace`]) carries
    /// from `p` along unit `dir` up to `t_max`, per unit of the light's radiance:
    /// `β_j / mean_k r_k · T_j` with [`PathMedia::shadow`]'s transmittance; under
    /// hero-wavelength MIS with delta tracking the shadow ray's tentative collisions are
    /// part of the path: `β_j Π(1 − μ/μ̄) q_j / mean_k r_k q_k` with `q` their PDF ratios
    /// ([`hero_ratio_tracking_in`]).
    #[allow(clippy::too_many_arguments)]
    fn lit(
        &self,
        beta: &Spectrum<N>,
        ratio: &Spectrum<N>,
        p: DVec3,
        dir: DVec3,
        t_max: f32,
        rng: &mut Pcg32,
        st: &mut Stats,
    ) -> Spectrum<N> {
        if !self.hero {
            let tr = self.shadow(p, dir, t_max, rng, st);
            let thr = throughput(beta, ratio);
            return std::array::from_fn(|j| thr[j] * tr[j]);
        }
        let Some(rays) = self.rays(&WorldRay { origin: p, dir }) else {
            return throughput(beta, ratio);
        };
        let (product, f) = hero_ratio_tracking_in(&rays, 0.0, t_max, rng);
        st.lookups += u64::from(f.lookups);
        if product == 0.0 {
            return [0.0; N];
        }
        let q = self.coeff[0].null_scattering_ratio(&f);
        let mean = ratio.iter().zip(&q).map(|(r, q)| r * q).sum::<f32>() / N as f32;
        if mean.is_nan() || mean <= 0.0 {
            return [0.0; N];
        }
        std::array::from_fn(|j| beta[j] * product * q[j] / mean)
    }

    /// Transmittance at every wavelength from `p` along unit `dir` up to `t_max`: the
    /// scene's estimator through the instances' merged walks for grey extinction (ratio
    /// tracking by default), or exact over the voxel walk under regular tracking.
    fn shadow(
        &self,
        p: DVec3,
        dir: DVec3,
        t_max: f32,
        rng: &mut Pcg32,
        st: &mut Stats,
    ) -> Spectrum<N> {
        let ray = WorldRay { origin: p, dir };
        if let (Tracking::Regular, Some(g)) = (self.s.tracking, self.s.instances[0].voxels) {
            let i = &self.s.instances[0];
            let Some(sr) = i.volume.walk_ray(&ray) else {
                return [1.0; N];
            };
            let d = optical_depth(
                g,
                i.volume,
                &sr,
                0.0,
                t_max,
                i.medium.mix,
                self.ext(0).temporal,
            );
            return self.coeff[0]
                .sigma_t
                .map(|sig| (-f64::from(sig) * d).exp() as f32);
        }
        if self.coeff[0].chromatic {
            // Spectral tracking's shadow rays: every wavelength's ratio tracking through one
            // set of tentative collisions of the common majorant.
            let Some(wr) = self.s.instances[0].volume.walk_ray(&ray) else {
                return [1.0; N];
            };
            let (tr, lookups) = spectral_ratio_tracking(
                &self.max_ray(&ray, wr),
                self.sigma_max(),
                &self.coeff[0].sigma_t,
                &self.carried.get(),
                t_max,
                rng,
            );
            st.lookups += u64::from(lookups);
            return tr;
        }
        let Some(r) = self.rays(&ray) else {
            return [1.0; N];
        };
        // One volume's walk monomorphised on its own: no dispatch per interval.
        let est = self.s.transmittance;
        let e = match &r {
            Rays::One(one) => est.estimate(one, 0.0, t_max, rng),
            Rays::Many(many) => est.estimate(many, 0.0, t_max, rng),
            Rays::Eulerian(moving, _) => est.estimate(moving, 0.0, t_max, rng),
        };
        st.lookups += u64::from(e.lookups);
        [e.value; N]
    }
}

/// The throughput that multiplies a light: `β_j / mean r` (hero-wavelength MIS's balance
/// heuristic over the wavelengths; `r` is all 1 for grey media).
fn throughput<const N: usize>(beta: &Spectrum<N>, ratio: &Spectrum<N>) -> Spectrum<N> {
    let mean = ratio.iter().sum::<f32>() / N as f32;
    beta.map(|b| if mean > 0.0 { b / mean } else { 0.0 })
}

/// `k · e` added to `l` at every wavelength.
#[inline]
fn add<const N: usize>(l: &mut Spectrum<N>, k: &Spectrum<N>, e: &Spectrum<N>) {
    for ((a, k), e) in l.iter_mut().zip(k).zip(e) {
        *a += k * e;
    }
}

/// One path's radiance at `N` wavelengths, its emitted part, and its camera ray's
/// transmittance estimate (the first flight's escape, weighted).
pub(crate) fn trace<W: MajorantWalk, const N: usize>(
    s: &Scene<'_, W>,
    settings: &Settings,
    ray: WorldRay,
    // The path's time in the shutter (frames from the cached frame): moving volumes are
    // read at it, static ones do not depend on it.
    time: f32,
    w: &Wavelengths<N>,
    rng: &mut Pcg32,
    st: &mut Stats,
) -> (Spectrum<N>, Spectrum<N>, f32) {
    // Regular tracking, chromatic media and equi-angular sampling serve one instance
    // (Scene::check): its voxel walk.
    let voxels = match s.tracking {
        Tracking::Regular => s.instances[0].voxels,
        Tracking::DeltaRatio => None,
    };
    // A chromatic medium under delta tracking (one instance): spectral tracking, or the
    // hero's flights weighted by their null-scattering PDFs.
    let (spectral, hero_nulls, roulette) = match s.chromatic {
        _ if !s.instances[0].medium.chromatic() || voxels.is_some() => (None, false, false),
        ChromaticFlights::Spectral { events, roulette } => (Some(events), false, roulette),
        ChromaticFlights::HeroMis => (None, true, false),
    };
    let media = PathMedia {
        s,
        coeff: s
            .instances
            .iter()
            .map(|i| Coefficients {
                sigma_t: i.medium.sigma_t.eval(w),
                albedo: i.medium.albedo.eval(w),
                chromatic: i.medium.chromatic(),
                near_field: near_field(i),
                planck: i.medium.emission.as_ref().map(|_| PlanckAt::new(&w.nm)),
            })
            .collect(),
        time,
        hero: hero_nulls,
        spectral,
        carried: Cell::new([true; N]),
    };
    let emits = s.instances.iter().any(|i| i.medium.emission.is_some());
    let mut l = [0.0f32; N];
    // The emitted part of the radiance, kept apart for the emission AOV.
    let mut le = [0.0f32; N];
    // The lights' spectra at this path's wavelengths, evaluated once (Planck's exp is dear).
    let env = s.environment.radiance(w);
    let sun_irradiance = s.sun.map(|sun| sun.irradiance(w));
    let light_spectra: Vec<Spectrum<N>> = s.lights.iter().map(|li| li.spectrum(w)).collect();
    // β_j = f_j / p_h and r_j = p_j / p_h; with grey extinction r stays 1.
    let mut beta = [1.0f32; N];
    let mut ratio = [1.0f32; N];
    let (mut origin, mut dir) = (ray.origin, ray.dir);
    // The camera ray's transmittance estimate: its flight's weight when it escapes (1 for
    // unweighted flights; spectral tracking's mean weight over the wavelengths).
    let mut escaped_first = 0.0f32;
    // The density of the direction the path now follows, when the phase function drew it.
    let mut phase_pdf: Option<f32> = None;
    let mut depth = 0u32;
    // Equi-angular sampling towards the point and sphere lights, MIS-combined with the
    // distance sampling of regular tracking (which has the PDF).
    let equiangular = voxels.filter(|_| s.equiangular && !emits);
    loop {
        let world = WorldRay { origin, dir };
        let Some(rays) = media.rays(&world) else {
            break;
        };
        // The segment's equi-angular samplers, one per light, and the path's PDF ratios
        // before it (both MIS weights need them).
        let prefix_ratio = ratio;
        let mean_prefix = prefix_ratio.iter().sum::<f32>() / N as f32;
        let first = &s.instances[0];
        let wr = rays.parts()[0].ray;
        let c0 = &media.coeff[0];
        let range = equiangular.and_then(|g| g.clip(&wr, 0.0, f32::INFINITY));
        let samplers: Vec<Option<EquiAngular>> = match range {
            Some((a, b)) => s
                .lights
                .iter()
                .map(|li| EquiAngular::new(origin, dir, f64::from(a), f64::from(b), li.position))
                .collect(),
            None => Vec::new(),
        };
        if let Some(g) = equiangular {
            for ((light, spectrum), ea) in s.lights.iter().zip(&light_spectra).zip(&samplers) {
                let Some(ea) = ea else { continue };
                let (u, u1, u2) = (rng.next_f32(), rng.next_f32(), rng.next_f32());
                let te = ea.sample(u);
                let h = wr.at(te as f32);
                st.lookups += 1;
                let ext = media.ext(0);
                let rho = ext.field_at(h);
                if rho <= 0.0 {
                    continue;
                }
                let pe = ea.pdf(te) as f32;
                let de = optical_depth(g, first.volume, &wr, 0.0, te as f32, ext.mix, ext.temporal)
                    as f32;
                let xe = origin + te * dir;
                let Some(ls) = light.sample(xe, u1, u2) else {
                    continue;
                };
                let tr = media.shadow(xe, ls.dir, ls.distance as f32, rng, st);
                let f = first.medium.phase.eval(dir.as_vec3(), ls.dir.as_vec3()) * ls.weight;
                // f_j / (mean_k r_k p_k + mean r · p_ea): the balance heuristic over
                // equi-angular and every wavelength's distance sampling.
                let denom = c0.flight_pdf(&prefix_ratio, rho, de) + mean_prefix * pe;
                if denom.is_nan() || denom <= 0.0 {
                    continue;
                }
                let k: Spectrum<N> = std::array::from_fn(|j| {
                    let sig = c0.sigma_t[j];
                    beta[j] * c0.albedo[j] * sig * rho * (-sig * de).exp() * f * tr[j] / denom
                });
                add(&mut l, &k, spectrum);
            }
        }
        if emits
            && s.emission == EmissionEstimator::Nee
            && depth > 0
            && media.coeff.iter().any(|c| c.near_field > 0.0)
        {
            // The near field of the last vertex's emission, which its NEE leaves out:
            // gathered along this (phase-sampled) direction up to `near` by a walk of its
            // own, whose collision is not used.
            let gather = media.gather(&beta, &ratio, &mut le, DirectionMis::None);
            gathering_walk(&media, &world, &rays, gather, Span::NearField, rng, st);
        }
        let gathers = emits
            && match s.emission {
                EmissionEstimator::Collision | EmissionEstimator::Fnee => true,
                EmissionEstimator::Nee => depth == 0,
                _ => false,
            };
        // Under FNEE a phase-sampled flight's emission is balance-weighted over directions.
        let mis = match (s.emission, phase_pdf) {
            (EmissionEstimator::Fnee, Some(pp)) if depth > 0 => DirectionMis::Phase(pp),
            _ => DirectionMis::None,
        };
        let line = emits && voxels.is_some();
        // (Regular tracking has its own camera flights.)
        let forced = s.forced_first && depth == 0 && voxels.is_none();
        let (hit, flight_depth) = if forced {
            // Forced first scattering: the camera ray ratio-tracked through (gathering its
            // emission), the background weighted by the transmittance estimate, and the
            // path's first vertex drawn among the tentative collisions.
            let (mut f, max_ray, sampling) = media.forced_rays(&world, wr, emits);
            let real = max_ray.as_ref().unwrap_or(&rays);
            // At the camera β is 1 and the PDF ratios are 1 (no MIS weights to carry).
            let gather = Gather {
                beta,
                ratio: None,
                l: &mut le,
                mis: DirectionMis::None,
            };
            let along = EmissiveRays {
                world: &world,
                sampling: sampling.as_ref().unwrap_or(real),
                real,
            };
            let walk =
                delta_tracking_emissive(&media, &along, gather, Span::Whole, Some(&mut f), rng, st);
            st.null_collisions += u64::from(walk.null_collisions - u32::from(f.chosen.is_some()));
            escaped_first = f.w.iter().sum::<f32>() / N as f32;
            let seen: Spectrum<N> = std::array::from_fn(|j| beta[j] * f.w[j]);
            add(&mut l, &seen, &env);
            if let Some(map) = s.env_map {
                add(&mut l, &seen, &map.radiance(dir, w));
            }
            let Some((t, share)) = f.chosen else {
                break;
            };
            for (b, a) in beta.iter_mut().zip(share) {
                *b *= f.weight * a;
            }
            (Some(t), 0.0)
        } else if let (true, Some(choice)) = (gathers, spectral) {
            // Chromatic medium, delta tracking: one spectral-tracking flight that gathers
            // emission at its tentative collisions; its weights go into β.
            let gather = Gather {
                beta,
                ratio: None,
                l: &mut le,
                mis,
            };
            let real = media.max_ray(&world, wr);
            let (event, weighted) = match media.sampling_rays(&world) {
                Some(sr) => {
                    let along = EmissiveRays {
                        world: &world,
                        sampling: &sr,
                        real: &real,
                    };
                    spectral_tracking_emissive(&media, &along, choice, gather, Span::Whole, rng, st)
                }
                None => (SpectralEvent::Escape, beta),
            };
            beta = weighted;
            match event {
                SpectralEvent::Absorb => break,
                SpectralEvent::Scatter(t) => (Some(t), 0.0),
                SpectralEvent::Escape => (None, 0.0),
            }
        } else if gathers {
            let gather = media.gather(&beta, &ratio, &mut le, mis);
            let f = media.sampling_rays(&world).map(|sr| {
                let along = EmissiveRays {
                    world: &world,
                    sampling: &sr,
                    real: &rays,
                };
                delta_tracking_emissive(&media, &along, gather, Span::Whole, None, rng, st)
            });
            if let (true, Some(f)) = (hero_nulls, &f) {
                c0.after_hero_flight(f, &mut beta, &mut ratio);
            }
            (f.and_then(|f| f.t), 0.0)
        } else if let (true, Some(g)) = (line, voxels) {
            // Line emission along the flight, MIS-weighted against the vertex's (F)NEE.
            let path = PathWeights::new(beta, ratio);
            let weight = LineWeight::new(s, &media, depth, phase_pdf, &world);
            let f = line_flight(s, &media, g, &world, &wr, &weight, &path, &mut le, rng, st);
            (f.t, f.depth)
        } else if let Some(choice) = spectral {
            // Chromatic medium, delta tracking: one spectral-tracking flight for all
            // wavelengths; its weights (the scattering albedo included) go into β.
            let (event, lookups, nulls) = spectral_decomposition_tracking(
                &media.max_ray(&world, wr),
                media.sigma_max(),
                &c0.sigma_t,
                &c0.albedo,
                choice,
                s.decomposition,
                &mut beta,
                rng,
            );
            st.lookups += u64::from(lookups);
            st.null_collisions += u64::from(nulls);
            match event {
                SpectralEvent::Absorb => break,
                SpectralEvent::Scatter(t) => (Some(t), 0.0),
                SpectralEvent::Escape => (None, 0.0),
            }
        } else {
            let f = match voxels {
                Some(g) => regular_tracking(g, &media.ext(0), &wr, 0.0, f32::INFINITY, rng),
                None if s.decomposition => match &rays {
                    Rays::One(one) => decomposition_tracking_in(one, 0.0, f32::INFINITY, rng),
                    Rays::Many(many) => decomposition_tracking_in(many, 0.0, f32::INFINITY, rng),
                    Rays::Eulerian(m, _) => decomposition_tracking_in(m, 0.0, f32::INFINITY, rng),
                },
                None => match &rays {
                    Rays::One(one) => delta_tracking_in(one, 0.0, f32::INFINITY, rng),
                    Rays::Many(many) => delta_tracking_in(many, 0.0, f32::INFINITY, rng),
                    Rays::Eulerian(m, _) => delta_tracking_in(m, 0.0, f32::INFINITY, rng),
                },
            };
            st.lookups += u64::from(f.lookups);
            st.null_collisions += u64::from(f.null_collisions);
            if hero_nulls {
                c0.after_hero_flight(&f, &mut beta, &mut ratio);
            }
            (f.t, f.depth)
        };
        // Chromatic extinction (one instance, regular tracking): every wavelength's
        // free-flight PDF and throughput relative to the hero's (the flight's density
        // integral gives them all). At a collision p_j ∝ σ_j T_j, f_j ∝ albedo_j σ_j T_j; on
        // escape both are T_j.
        if c0.chromatic && voxels.is_some() {
            let rel = c0.relative_transmittance(flight_depth);
            for j in 0..N {
                let k = if hit.is_some() {
                    rel[j] * c0.sigma_t[j] / c0.sigma_t[0]
                } else {
                    rel[j]
                };
                beta[j] *= k;
                ratio[j] *= k;
            }
        }
        let Some(t) = hit else {
            let thr = throughput(&beta, &ratio);
            if depth == 0 {
                escaped_first = thr.iter().sum::<f32>() / N as f32;
            }
            add(&mut l, &thr, &env);
            if let Some(map) = s.env_map {
                // Balance heuristic against next-event estimation of the map; camera rays
                // were not phase-sampled and take the map whole.
                let wt = match phase_pdf {
                    Some(pp) => pp / (pp + map.pdf(dir) as f32),
                    None => 1.0,
                };
                add(&mut l, &thr.map(|b| b * wt), &map.radiance(dir, w));
            }
            break;
        };
        // Which instance the collision belongs to: in proportion to its extinction there.
        let k = match &rays {
            Rays::One(_) | Rays::Eulerian(..) => 0,
            Rays::Many(m) => {
                // One pass, no storage: weighted reservoir sampling keeps instance k with
                // probability μ_k / Σ μ.
                let (mut chosen, mut total) = (0, 0.0f32);
                for (k, p) in m.parts.iter().enumerate() {
                    let mu = p.mu(t);
                    total += mu;
                    if mu > 0.0 && rng.next_f32() * total < mu {
                        chosen = k;
                    }
                }
                chosen
            }
        };
        let phase = s.instances[k].medium.phase;
        let p = origin + f64::from(t) * dir;
        // (Spectral tracking's flights put the albedo into β; a forced camera ray does not.)
        if spectral.is_none() || forced {
            let albedo = media.coeff[k].albedo;
            // Absorption events: Russian roulette on the albedo, before the vertex's light
            // sampling, surviving with q = Σ α_j T_j / Σ T_j and weighing 1/q.
            let mut survive = 1.0f32;
            if settings.absorption == Absorption::Event {
                let thr = throughput(&beta, &ratio);
                let total: f32 = thr.iter().sum();
                let kept: f32 = thr.iter().zip(&albedo).map(|(t, a)| t * a).sum();
                survive = if total > 0.0 {
                    (kept / total).min(1.0)
                } else {
                    0.0
                };
                if rng.next_f32() >= survive {
                    break;
                }
            }
            for (b, a) in beta.iter_mut().zip(albedo) {
                *b *= a / survive;
            }
        } else if roulette {
            // Before the vertex's shadow rays and the next flight, which then run at the
            // majorant of the wavelengths still carried.
            let mut carried = media.carried.get();
            st.wavelengths_dropped += u64::from(drop_wavelengths(
                &media.coeff[0].sigma_t,
                &mut beta,
                &mut carried,
                rng,
            ));
            media.carried.set(carried);
        }
        let thr = throughput(&beta, &ratio);
        let wi = dir.as_vec3();
        if let (Some(sun), Some(irr)) = (&s.sun, &sun_irradiance) {
            let d = sun.sample(rng.next_f32(), rng.next_f32());
            let lt = media.lit(&beta, &ratio, p, d, f32::INFINITY, rng, st);
            let f = phase.eval(wi, d.as_vec3());
            add(&mut l, &lt.map(|v| v * f), irr);
        }
        // With equi-angular sampling, this vertex's share of the balance heuristic.
        let rho_here = if samplers.iter().any(Option::is_some) {
            st.lookups += 1;
            media.ext(0).field_at(wr.at(t))
        } else {
            0.0
        };
        for ((light, spectrum), i) in s.lights.iter().zip(&light_spectra).zip(0..) {
            if let Some(ls) = light.sample(p, rng.next_f32(), rng.next_f32()) {
                let lt = media.lit(&beta, &ratio, p, ls.dir, ls.distance as f32, rng, st);
                let mut f = phase.eval(wi, ls.dir.as_vec3()) * ls.weight;
                if let Some(Some(ea)) = samplers.get(i) {
                    let a = c0.flight_pdf(&prefix_ratio, rho_here, flight_depth);
                    let b = mean_prefix * ea.pdf(f64::from(t)) as f32;
                    if a + b > 0.0 {
                        f *= a / (a + b);
                    }
                }
                add(&mut l, &lt.map(|v| v * f), spectrum);
            }
        }
        if let Some(map) = s.env_map {
            let (dir_l, pdf_l) = map.sample([
                rng.next_f32(),
                rng.next_f32(),
                rng.next_f32(),
                rng.next_f32(),
            ]);
            if pdf_l > 0.0 {
                let lt = media.lit(&beta, &ratio, p, dir_l, f32::INFINITY, rng, st);
                let f = phase.eval(wi, dir_l.as_vec3());
                let wt = pdf_l as f32 / (pdf_l as f32 + f);
                let k = f * wt / pdf_l as f32;
                add(&mut l, &lt.map(|v| v * k), &map.radiance(dir_l, w));
            }
        }
        if emits
            && matches!(
                s.emission,
                EmissionEstimator::Nee | EmissionEstimator::LineNee | EmissionEstimator::LineFnee
            )
        {
            let path = PathWeights::new(beta, ratio);
            emission_nee(s, &media, voxels, p, wi, phase, &path, &mut le, rng, st);
        }
        if emits && s.emission == EmissionEstimator::Fnee {
            let vertex = Vertex { p, wi, phase };
            fnee_flights(&media, &vertex, &beta, &ratio, &mut le, rng, st);
        }
        depth += 1;
        if settings.max_depth > 0 && depth >= settings.max_depth {
            break;
        }
        if depth >= settings.rr_depth {
            // The largest wavelength's throughput, or under hero-wavelength MIS with delta
            // tracking the mean: there a deep path's one live wavelength carries up to N
            // times its weight, and the largest kept such paths alive for 18% more lookups
            // and 4% lower error per sample, no gain at equal time (BENCHMARKS.md).
            let q = if hero_nulls {
                thr.iter().sum::<f32>() / N as f32
            } else {
                thr.iter().fold(0.0f32, |m, &v| m.max(v))
            }
            .clamp(0.05, 0.95);
            if rng.next_f32() >= q {
                break;
            }
            for b in &mut beta {
                *b /= q;
            }
        }
        let wo = phase.sample(wi, rng.next_f32(), rng.next_f32());
        phase_pdf = Some(phase.eval(wi, wo));
        origin = p;
        dir = DVec3::new(f64::from(wo.x), f64::from(wo.y), f64::from(wo.z));
    }
    for (a, e) in l.iter_mut().zip(le) {
        *a += e;
    }
    (l, le, escaped_first)
}
