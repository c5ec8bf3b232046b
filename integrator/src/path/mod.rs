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

mod forced;
mod gather;
mod line;
mod media;
mod mis;
mod nee;
mod rays;

use std::cell::Cell;

use glam::DVec3;
use volume_core::walk::MajorantWalk;
use volume_core::WorldRay;

use crate::equiangular::EquiAngular;
use crate::render::{
    Absorption, ChromaticFlights, EmissionEstimator, Scene, Settings, Stats, Tracking,
};
use crate::rng::Pcg32;
use crate::spectrum::{PlanckAt, Spectrum, Wavelengths};
use crate::track::{
    decomposition_tracking_in, delta_tracking_in, drop_wavelengths, optical_depth,
    regular_tracking, spectral_decomposition_tracking, RayMedium, SpectralEvent,
};

use self::gather::{
    delta_tracking_emissive, gathering_walk, spectral_tracking_emissive, Gather, Span,
};
use self::line::{line_flight, LineWeight};
use self::media::{near_field, Coefficients, PathMedia};
use self::mis::{throughput, DirectionMis, PathWeights};
use self::nee::{emission_nee, fnee_flights, Vertex};
use self::rays::{EmissiveRays, Rays};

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
