//! One path: a hero-wavelength spectral volume path [WND*14]. Free flights by delta tracking
//! over the majorant walk, or by regular tracking over the voxel walk; next-event estimation
//! towards the sun, the point and sphere lights and the environment map with ratio-tracked
//! (or exact) transmittance; the environment reached by escaping paths; Russian roulette.
//!
//! Grey extinction: every wavelength shares the hero's flight and only the albedo differs.
//! Chromatic extinction (regular tracking only): the flight is sampled for the hero and the
//! path evaluated for all `N`, combined by the balance heuristic over the wavelengths (the
//! course's slide 6; Wilkie et al. 2014, eq. 9; pbrt-v4's rescaled path PDFs): each
//! wavelength `j` carries its throughput over the hero's PDF, `β_j = f_j / p_h`, and the ratio
//! `r_j = p_j / p_h`; a light's contribution is `β_j · L_j / mean_k r_k = f_j L_j / mean_k p_k`.

use glam::DVec3;
use volume_core::walk::MajorantWalk;
use volume_core::{Mix, WorldRay};

use crate::equiangular::EquiAngular;
use crate::medium::Emission;
use crate::render::{Scene, Settings, Stats, Tracking};
use crate::rng::Pcg32;
use crate::spectrum::{Spectrum, Wavelengths};
use crate::track::{
    delta_tracking, optical_depth, regular_tracking, Extinction, TentativeCollisions,
};

/// Where gathered emission goes: the path's throughput, wavelengths and radiance.
struct Gather<'a, const N: usize> {
    beta: Spectrum<N>,
    w: &'a Wavelengths<N>,
    l: &'a mut Spectrum<N>,
}

/// Delta tracking that also gathers emission: tentative collisions at rate
/// `μ̄ = majorant(sigma·mix + sampling_rate·flame)` (≥ the real extinction), each adding
/// `beta · ε(x) / μ̄` to `l` before the real-or-null choice. The sum over the tentative
/// collisions a path reaches is an unbiased estimate of `∫ T ε dt` up to its collision:
/// a tentative collision at `t` occurs at rate μ̄ and is reached with probability `T(t)`.
fn delta_tracking_emissive<W: MajorantWalk, const N: usize>(
    s: &Scene<'_, W>,
    ext: &Extinction<'_>,
    em: &Emission,
    ray: &volume_core::WalkRay,
    path: Gather<'_, N>,
    rng: &mut Pcg32,
    st: &mut Stats,
) -> Option<f32> {
    let Gather { beta, w, l } = path;
    let flame = s.volume.channel(volume_core::ChannelKind::Flame);
    let sampling = Mix {
        weights: [
            ext.sigma * ext.mix.weights[0],
            ext.sigma * ext.mix.weights[1] + em.sampling_rate,
        ],
    };
    let mut tc = TentativeCollisions::new(s.walk.walk(ray, 0.0, f32::INFINITY, sampling), |iv| {
        iv.majorant
    });
    while let Some((t, mu_bar)) = tc.next(rng) {
        let h = ray.at(t);
        st.lookups += 1;
        if let Some(fc) = flame {
            let e = em.radiance(fc.sample_walk(h, s.volume.lookup(), 0), w);
            for ((a, v), b) in l.iter_mut().zip(e).zip(beta) {
                *a += b * v / mu_bar;
            }
        }
        if rng.next_f32() * mu_bar < ext.at(h) {
            return Some(t);
        }
        st.null_collisions += 1;
    }
    None
}

/// The wavelengths' cross sections along a path, and the hero's extinction that flights
/// and ratio tracking sample with.
struct Coefficients<'a, const N: usize> {
    ext: Extinction<'a>,
    /// σ_t per world unit per density unit, at each wavelength; the hero's is `sigma_t[0]`.
    sigma_t: Spectrum<N>,
    albedo: Spectrum<N>,
    chromatic: bool,
}

impl<const N: usize> Coefficients<'_, N> {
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

    /// `exp(−(σ_j − σ_h) · depth)`: wavelength `j`'s transmittance over the hero's along a
    /// stretch of density integral `depth`.
    fn relative_transmittance(&self, depth: f32) -> Spectrum<N> {
        let h = self.sigma_t[0];
        self.sigma_t.map(|s| (-(s - h) * depth).exp())
    }
}

/// Transmittance at every wavelength from `p` along unit `dir` up to `t_max`: the scene's
/// estimator over the structure for grey extinction (ratio tracking by default), or exact
/// over the voxel walk under regular tracking.
fn shadow_transmittance<W: MajorantWalk, const N: usize>(
    s: &Scene<'_, W>,
    c: &Coefficients<'_, N>,
    p: DVec3,
    dir: DVec3,
    t_max: f32,
    rng: &mut Pcg32,
    st: &mut Stats,
) -> Spectrum<N> {
    let Some(sr) = s.volume.walk_ray(&WorldRay { origin: p, dir }) else {
        return [1.0; N];
    };
    match (s.tracking, s.voxels) {
        (Tracking::Regular, Some(g)) => {
            let d = optical_depth(g, s.volume, &sr, 0.0, t_max, c.ext.mix);
            c.sigma_t.map(|sig| (-f64::from(sig) * d).exp() as f32)
        }
        _ => {
            let e = s
                .transmittance
                .estimate(s.walk, &c.ext, &sr, 0.0, t_max, rng);
            st.lookups += u64::from(e.lookups);
            [e.value; N]
        }
    }
}

/// `k · e` added to `l` at every wavelength.
#[inline]
fn add<const N: usize>(l: &mut Spectrum<N>, k: &Spectrum<N>, e: &Spectrum<N>) {
    for ((a, k), e) in l.iter_mut().zip(k).zip(e) {
        *a += k * e;
    }
}

/// One path's radiance at `N` wavelengths, its emitted part, and whether its first flight
/// escaped.
pub(crate) fn trace<W: MajorantWalk, const N: usize>(
    s: &Scene<'_, W>,
    settings: &Settings,
    ray: WorldRay,
    // The path's time in the shutter: static volumes do not depend on it.
    _time: f32,
    w: &Wavelengths<N>,
    rng: &mut Pcg32,
    st: &mut Stats,
) -> (Spectrum<N>, Spectrum<N>, bool) {
    let sigma_t = s.medium.sigma_t.eval(w);
    let c = Coefficients {
        // Flights are sampled with the hero's extinction.
        ext: Extinction {
            volume: s.volume,
            mix: s.medium.mix,
            sigma: sigma_t[0],
        },
        sigma_t,
        albedo: s.medium.albedo.eval(w),
        chromatic: s.medium.chromatic(),
    };
    let ext = c.ext;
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
    let mut escaped_first = false;
    // The density of the direction the path now follows, when the phase function drew it.
    let mut phase_pdf: Option<f32> = None;
    let mut depth = 0u32;
    // Equi-angular sampling towards the point and sphere lights, MIS-combined with the
    // distance sampling of regular tracking (which has the PDF).
    let equiangular = match (s.equiangular, s.tracking, s.voxels) {
        (true, Tracking::Regular, Some(g)) if s.medium.emission.is_none() => Some(g),
        _ => None,
    };
    let wi_of = |d: DVec3| d.as_vec3();
    while let Some(wr) = s.volume.walk_ray(&WorldRay { origin, dir }) {
        // The throughput that multiplies a light: β_j / mean r.
        let throughput = |beta: &Spectrum<N>, ratio: &Spectrum<N>| {
            let mean = ratio.iter().sum::<f32>() / N as f32;
            beta.map(|b| if mean > 0.0 { b / mean } else { 0.0 })
        };
        // The segment's equi-angular samplers, one per light, and the path's PDF ratios
        // before it (both MIS weights need them).
        let prefix_ratio = ratio;
        let mean_prefix = prefix_ratio.iter().sum::<f32>() / N as f32;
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
                let rho = s.volume.extinction_walk(h, c.ext.mix);
                if rho <= 0.0 {
                    continue;
                }
                let pe = ea.pdf(te) as f32;
                let de = optical_depth(g, s.volume, &wr, 0.0, te as f32, c.ext.mix) as f32;
                let xe = origin + te * dir;
                let Some(ls) = light.sample(xe, u1, u2) else {
                    continue;
                };
                let tr = shadow_transmittance(s, &c, xe, ls.dir, ls.distance as f32, rng, st);
                let f = s.medium.phase.eval(wi_of(dir), ls.dir.as_vec3()) * ls.weight;
                // f_j / (mean_k r_k p_k + mean r · p_ea): the balance heuristic over
                // equi-angular and every wavelength's distance sampling.
                let denom = c.flight_pdf(&prefix_ratio, rho, de) + mean_prefix * pe;
                if denom.is_nan() || denom <= 0.0 {
                    continue;
                }
                let k: Spectrum<N> = std::array::from_fn(|j| {
                    let sig = c.sigma_t[j];
                    beta[j] * c.albedo[j] * sig * rho * (-sig * de).exp() * f * tr[j] / denom
                });
                add(&mut l, &k, spectrum);
            }
        }
        let (hit, flight_depth) = if let Some(em) = &s.medium.emission {
            let gather = Gather {
                beta: throughput(&beta, &ratio),
                w,
                l: &mut le,
            };
            (
                delta_tracking_emissive(s, &ext, em, &wr, gather, rng, st),
                0.0,
            )
        } else {
            let f = match (s.tracking, s.voxels) {
                (Tracking::Regular, Some(g)) => {
                    regular_tracking(g, &ext, &wr, 0.0, f32::INFINITY, rng)
                }
                _ => delta_tracking(s.walk, &ext, &wr, 0.0, f32::INFINITY, rng),
            };
            st.lookups += u64::from(f.lookups);
            st.null_collisions += u64::from(f.null_collisions);
            (f.t, f.depth)
        };
        // Chromatic extinction: every wavelength's free-flight PDF and throughput relative
        // to the hero's (regular tracking: the flight's density integral gives them all).
        // At a collision p_j ∝ σ_j T_j, f_j ∝ albedo_j σ_j T_j; on escape both are T_j.
        if c.chromatic {
            let rel = c.relative_transmittance(flight_depth);
            for j in 0..N {
                let k = if hit.is_some() {
                    rel[j] * c.sigma_t[j] / c.sigma_t[0]
                } else {
                    rel[j]
                };
                beta[j] *= k;
                ratio[j] *= k;
            }
        }
        let Some(t) = hit else {
            escaped_first |= depth == 0;
            let thr = throughput(&beta, &ratio);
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
        let p = origin + f64::from(t) * dir;
        for (b, a) in beta.iter_mut().zip(c.albedo) {
            *b *= a;
        }
        let thr = throughput(&beta, &ratio);
        let wi = dir.as_vec3();
        if let (Some(sun), Some(irr)) = (&s.sun, &sun_irradiance) {
            let d = sun.sample(rng.next_f32(), rng.next_f32());
            let tr = shadow_transmittance(s, &c, p, d, f32::INFINITY, rng, st);
            let f = s.medium.phase.eval(wi, d.as_vec3());
            add(&mut l, &std::array::from_fn(|j| thr[j] * f * tr[j]), irr);
        }
        // With equi-angular sampling, this vertex's share of the balance heuristic.
        let rho_here = if samplers.iter().any(Option::is_some) {
            st.lookups += 1;
            s.volume.extinction_walk(wr.at(t), c.ext.mix)
        } else {
            0.0
        };
        for ((light, spectrum), i) in s.lights.iter().zip(&light_spectra).zip(0..) {
            if let Some(ls) = light.sample(p, rng.next_f32(), rng.next_f32()) {
                let tr = shadow_transmittance(s, &c, p, ls.dir, ls.distance as f32, rng, st);
                let mut f = s.medium.phase.eval(wi, ls.dir.as_vec3()) * ls.weight;
                if let Some(Some(ea)) = samplers.get(i) {
                    let a = c.flight_pdf(&prefix_ratio, rho_here, flight_depth);
                    let b = mean_prefix * ea.pdf(f64::from(t)) as f32;
                    if a + b > 0.0 {
                        f *= a / (a + b);
                    }
                }
                add(
                    &mut l,
                    &std::array::from_fn(|j| thr[j] * f * tr[j]),
                    spectrum,
                );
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
                let tr = shadow_transmittance(s, &c, p, dir_l, f32::INFINITY, rng, st);
                let f = s.medium.phase.eval(wi, dir_l.as_vec3());
                let wt = pdf_l as f32 / (pdf_l as f32 + f);
                let k = f * wt / pdf_l as f32;
                add(
                    &mut l,
                    &std::array::from_fn(|j| thr[j] * k * tr[j]),
                    &map.radiance(dir_l, w),
                );
            }
        }
        depth += 1;
        if settings.max_depth > 0 && depth >= settings.max_depth {
            break;
        }
        if depth >= settings.rr_depth {
            let q = thr.iter().fold(0.0f32, |m, &v| m.max(v)).clamp(0.05, 0.95);
            if rng.next_f32() >= q {
                break;
            }
            for b in &mut beta {
                *b /= q;
            }
        }
        let wo = s.medium.phase.sample(wi, rng.next_f32(), rng.next_f32());
        phase_pdf = Some(s.medium.phase.eval(wi, wo));
        origin = p;
        dir = DVec3::new(f64::from(wo.x), f64::from(wo.y), f64::from(wo.z));
    }
    for (a, e) in l.iter_mut().zip(le) {
        *a += e;
    }
    (l, le, escaped_first)
}
