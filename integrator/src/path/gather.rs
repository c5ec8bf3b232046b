//! Flights that gather emission at their tentative collisions (the collision estimator of
//! `∫ T ε ds`): delta tracking, under hero-wavelength MIS weighted over the wavelengths'
//! null-scattering path PDFs, and spectral tracking [KHLN17] in a chromatic medium.

use volume_core::walk::MajorantWalk;
use volume_core::{ChannelKind, WorldRay};

use crate::medium::{Emission, EmissionWeight};
use crate::motion::Probe;
use crate::render::{Instance, Stats};
use crate::rng::Pcg32;
use crate::spectrum::Spectrum;
use crate::track::{spectral_event, Flight, RayMedium, SpectralEvent, TentativeCollisions};

use super::forced::Forced;
use super::media::{Coefficients, PathMedia};
use super::mis::{DirectionMis, DirectionWeights};
use super::rays::{EmissiveRays, Rays};
use super::Emitted;

/// Where gathered emission goes: the path's throughput, wavelengths and radiance. Under
/// hero-wavelength MIS with delta tracking `beta` is `β_j = f_j / p_h` and `ratio` holds the
/// path's PDF ratios `r_j = p_j / p_h`, which every tentative collision's emission weight
/// extends by the flight's own ([`delta_tracking_emissive`]); otherwise `beta` is the
/// throughput that multiplies emission and `ratio` is `None`.
pub(super) struct Gather<'a, const N: usize> {
    pub(super) beta: Spectrum<N>,
    pub(super) ratio: Option<Spectrum<N>>,
    pub(super) l: Emitted<'a, N>,
    /// How the flight's direction shares emission with forward next-event estimation.
    pub(super) mis: DirectionMis,
}

/// How far a flight that gathers emission runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Span {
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
    pub(super) fn t_max<const N: usize>(self, coeff: &[Coefficients<N>]) -> f32 {
        match self {
            Span::Whole => f32::INFINITY,
            Span::NearField => coeff.iter().map(|c| c.near_field).fold(0.0, f32::max),
            Span::Until(t) => t,
        }
    }
}

/// Delta tracking that also gathers emission: tentative collisions at rate
/// `μ̄ = majorant(sigma·mix + sampling_rate·flame)` summed over the instances (≥ the real
/// extinction), each adding `beta · ε(x) / μ̄` to `l` before the real-or-null choice. The sum
/// over the tentative collisions a path reaches is an unbiased estimate of `∫ T ε dt` up to
/// its collision (or the end of `span`): a tentative collision at `t` occurs at rate μ̄ and
/// is reached with probability `T(t)`.
///
/// Under hero-wavelength MIS (a chromatic medium, `path.ratio` set) the flight is the hero's, and
/// its sampling majorant is `s_j` times wavelength `j`'s (the emission-sampling rate scales with
/// the extinction, [`PathMedia::sampling_rays`](super::media::PathMedia::sampling_rays)), so the
/// emission gathered at the `n`-th tentative collision, after majorant depth `D`, is one sample of
/// the balance heuristic over the wavelengths of the null-scattering path that ends there (Miller,
/// Georgiev & Jarosz 2019, §4): with `q_j = s_j^n exp(−(s_j − 1) D)` it adds
/// `β_j q_j ε_j / (s_j μ̄) / mean_k r_k q_k` — `f_j / mean_k p_k`, where the path's `f_j` counts
/// its null collisions and `p_k` every tentative one.
///
/// With `forced` (a camera ray), the walk is forced first scattering's instead
/// ([`Forced`]): emission is gathered with the ratio-tracking weights `w_j`, and no
/// collision ends it. In a chromatic medium `path.ratio` is then `None`, and `rays` track the
/// common majorant ([`PathMedia::forced_rays`]).
///
/// Returns the flight: the real collision's `t` (or `None`), its null collisions and
/// majorant depth, for the path's PDF ratios; its lookups are already counted in `st`.
pub(super) fn delta_tracking_emissive<W: MajorantWalk, const N: usize>(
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
        mut l,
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
                l.add(
                    k,
                    &std::array::from_fn(|j| beta[j] * e[j] * share[j] * wk[j]),
                    t,
                );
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
            // The drop of the camera ray's transmittance estimate is its opacity here (for
            // the deep slabs, when the render keeps them).
            let before = l.keeps_deep().then(|| f.transmittance());
            let going = f.collide(t, mu, mu_bar, rng);
            if let Some(before) = before {
                l.opaque(t, before - f.transmittance());
            }
            if !going {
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
pub(super) fn spectral_tracking_emissive<W: MajorantWalk, const N: usize>(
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
        mut beta,
        mut l,
        mis,
        ..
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
                l.add(0, &std::array::from_fn(|j| beta[j] * e[j] * wk), t);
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
pub(super) fn emission_at<W, const N: usize>(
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

/// A flight along `world` (the instances' extinction along it: `rays`) that gathers
/// emission into `gather` as far as `span` says, and whose collision is not used: the
/// near-field walk of `Nee`, the flights of `Fnee`. Spectral tracking in a chromatic
/// medium that uses it, delta tracking otherwise.
pub(super) fn gathering_walk<W: MajorantWalk, const N: usize>(
    media: &PathMedia<'_, '_, W, N>,
    world: &WorldRay,
    rays: &Rays<'_, W>,
    gather: Gather<'_, N>,
    span: Span,
    rng: &mut Pcg32,
    st: &mut Stats,
) {
    let Some(sampling) = media.sampling_rays(world, f32::INFINITY) else {
        return;
    };
    match media.spectral {
        Some(choice) => {
            // A chromatic medium is the scene's one instance.
            let real = media.max_ray(world, rays.parts()[0].ray, f32::INFINITY);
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
