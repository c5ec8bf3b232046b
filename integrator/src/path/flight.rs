//! One segment of a path: from a vertex (or the camera) along a direction to the next real
//! collision or out of the volumes. Its equi-angular light samples, the near field NEE leaves
//! out, and the free flight itself — forced on camera rays, spectral tracking or
//! hero-wavelength MIS in chromatic media, gathering emission, a line estimator under
//! regular tracking, or plain delta, decomposition or regular tracking.

use glam::DVec3;
use volume_core::walk::MajorantWalk;
use volume_core::{WalkRay, WorldRay};

use super::gather::{
    delta_tracking_emissive, gathering_walk, spectral_tracking_emissive, Gather, Span,
};
use super::line::{line_flight, LineWeight};
use super::mis::{throughput, DirectionMis, PathWeights};
use super::rays::{EmissiveRays, Rays};
use super::{PathState, Tracer};
use crate::equiangular::EquiAngular;
use crate::render::{EmissionEstimator, Stats};
use crate::rng::Pcg32;
use crate::spectrum::Spectrum;
use crate::track::{
    decomposition_tracking_in, delta_tracking_in, optical_depth, regular_tracking,
    spectral_decomposition_tracking, SpectralEvent,
};

/// A segment's start: where and which way, the first instance's walk ray, where the segment
/// ends at the latest (a camera ray's holdout), the path's PDF ratios before it and its
/// equi-angular samplers, one per light (both MIS weights need them).
pub(super) struct Segment<const N: usize> {
    pub(super) origin: DVec3,
    pub(super) dir: DVec3,
    pub(super) wr: WalkRay,
    pub(super) far: f32,
    pub(super) prefix_ratio: Spectrum<N>,
    pub(super) mean_prefix: f32,
    pub(super) samplers: Vec<Option<EquiAngular>>,
}

impl<W: MajorantWalk, const N: usize> Tracer<'_, '_, '_, W, N> {
    /// The segment along `world` (the instances' walks of it: `rays`, ending at `far`) for
    /// `path` as it is.
    pub(super) fn segment(
        &self,
        world: &WorldRay,
        rays: &Rays<'_, W>,
        far: f32,
        path: &PathState<'_, N>,
    ) -> Segment<N> {
        let (origin, dir) = (world.origin, world.dir);
        let prefix_ratio = path.ratio;
        let mean_prefix = prefix_ratio.iter().sum::<f32>() / N as f32;
        let wr = rays.parts()[0].ray;
        let range = self.equiangular.and_then(|g| g.clip(&wr, 0.0, far));
        let samplers = match range {
            Some((a, b)) => self
                .s
                .lights
                .iter()
                .map(|li| EquiAngular::new(origin, dir, f64::from(a), f64::from(b), li.position))
                .collect(),
            None => Vec::new(),
        };
        Segment {
            origin,
            dir,
            wr,
            far,
            prefix_ratio,
            mean_prefix,
            samplers,
        }
    }

    /// Equi-angular sampling towards each point and sphere light along the segment
    /// (regular tracking), balance-weighted against every wavelength's distance sampling.
    pub(super) fn equiangular_lights(
        &self,
        seg: &Segment<N>,
        path: &mut PathState<'_, N>,
        rng: &mut Pcg32,
        st: &mut Stats,
    ) {
        let Some(g) = self.equiangular else {
            return;
        };
        let (media, first) = (&self.media, &self.s.instances[0]);
        let c0 = &media.coeff[0];
        let (wr, origin, dir) = (&seg.wr, seg.origin, seg.dir);
        let lights = self.s.lights.iter().zip(&self.light_spectra);
        for (i, ((light, spectrum), ea)) in lights.zip(&seg.samplers).enumerate() {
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
            let de =
                optical_depth(g, first.volume, wr, 0.0, te as f32, ext.mix, ext.temporal) as f32;
            let xe = origin + te * dir;
            let Some(ls) = light.sample(xe, u1, u2) else {
                continue;
            };
            let tr = media.shadow(xe, ls.dir, ls.distance as f32, rng, st);
            let f = first.medium.phase.eval(dir.as_vec3(), ls.dir.as_vec3()) * ls.weight;
            // f_j / (mean_k r_k p_k + mean r · p_ea): the balance heuristic over
            // equi-angular and every wavelength's distance sampling.
            let denom = c0.flight_pdf(&seg.prefix_ratio, rho, de) + seg.mean_prefix * pe;
            if denom.is_nan() || denom <= 0.0 {
                continue;
            }
            let beta = &path.beta;
            let k: Spectrum<N> = std::array::from_fn(|j| {
                let sig = c0.sigma_t[j];
                beta[j] * c0.albedo[j] * sig * rho * (-sig * de).exp() * f * tr[j] / denom
            });
            path.deep_at(Some(te as f32));
            path.light(self.s.light_groups.light(i), &k, spectrum);
        }
        path.deep_at(None);
    }

    /// Under `Nee`, the near field of the last vertex's emission, which its NEE leaves out:
    /// gathered along this (phase-sampled) direction up to `near` by a walk of its own, whose
    /// collision is not used.
    pub(super) fn near_field(
        &self,
        world: &WorldRay,
        rays: &Rays<'_, W>,
        path: &mut PathState<'_, N>,
        rng: &mut Pcg32,
        st: &mut Stats,
    ) {
        let media = &self.media;
        if self.emits
            && self.s.emission == EmissionEstimator::Nee
            && path.depth > 0
            && media.coeff.iter().any(|c| c.near_field > 0.0)
        {
            let (beta, ratio) = (path.beta, path.ratio);
            let l = path.emitted(&self.s.light_groups);
            let gather = media.gather(&beta, &ratio, l, DirectionMis::None);
            gathering_walk(media, world, rays, gather, Span::NearField, rng, st);
        }
    }

    /// The segment's free flight: its real collision's distance (`None`: it escapes) and, under
    /// regular tracking, its density integral; `None` when the path ends in it (an absorption
    /// under spectral tracking, a forced camera ray that kept no vertex). The flight's weights
    /// go into `path`'s, the emission it gathers by its volumes' light groups
    /// ([`PathState::emitted`]), and a forced camera ray's background into `path.l`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn fly(
        &self,
        world: &WorldRay,
        rays: &Rays<'_, W>,
        seg: &Segment<N>,
        forced: bool,
        path: &mut PathState<'_, N>,
        rng: &mut Pcg32,
        st: &mut Stats,
    ) -> Option<(Option<f32>, f32)> {
        let (s, media) = (self.s, &self.media);
        let (emits, voxels, spectral) = (self.emits, self.voxels, self.spectral);
        let c0 = &media.coeff[0];
        let wr = seg.wr;
        let gathers = emits
            && match s.emission {
                EmissionEstimator::Collision | EmissionEstimator::Fnee => true,
                EmissionEstimator::Nee => path.depth == 0,
                _ => false,
            };
        // Under FNEE a phase-sampled flight's emission is balance-weighted over directions.
        let mis = match (s.emission, path.phase_pdf) {
            (EmissionEstimator::Fnee, Some(pp)) if path.depth > 0 => DirectionMis::Phase(pp),
            _ => DirectionMis::None,
        };
        let line = emits && voxels.is_some();
        Some(if forced {
            // Forced first scattering: the camera ray ratio-tracked through (gathering its
            // emission), the background weighted by the transmittance estimate, and the
            // path's first vertex drawn among the tentative collisions.
            let (mut f, max_ray, sampling) = media.forced_rays(world, wr, seg.far, emits);
            let real = max_ray.as_ref().unwrap_or(rays);
            // At the camera β is 1 and the PDF ratios are 1 (no MIS weights to carry).
            let gather = Gather {
                beta: path.beta,
                ratio: None,
                l: path.emitted(&s.light_groups),
                mis: DirectionMis::None,
            };
            let along = EmissiveRays {
                world,
                sampling: sampling.as_ref().unwrap_or(real),
                real,
            };
            let walk =
                delta_tracking_emissive(media, &along, gather, Span::Whole, Some(&mut f), rng, st);
            st.null_collisions += u64::from(walk.null_collisions - u32::from(f.chosen.is_some()));
            path.escaped_first = f.transmittance();
            if s.camera_sees_environment {
                let seen: Spectrum<N> = std::array::from_fn(|j| path.beta[j] * f.w[j]);
                path.light(s.light_groups.sky(), &seen, &self.env);
                if let Some(map) = s.env_map {
                    path.light(
                        s.light_groups.sky(),
                        &seen,
                        &self.map_radiance(map, world.dir),
                    );
                }
            }
            let (t, share) = f.chosen?;
            for (b, a) in path.beta.iter_mut().zip(share) {
                *b *= f.weight * a;
            }
            (Some(t), 0.0)
        } else if let (true, Some(choice)) = (gathers, spectral) {
            // Chromatic medium, delta tracking: one spectral-tracking flight that gathers
            // emission at its tentative collisions; its weights go into β.
            let gather = Gather {
                beta: path.beta,
                ratio: None,
                l: path.emitted(&s.light_groups),
                mis,
            };
            let real = media.max_ray(world, wr, seg.far);
            let (event, weighted) = match media.sampling_rays(world, seg.far) {
                Some(sr) => {
                    let along = EmissiveRays {
                        world,
                        sampling: &sr,
                        real: &real,
                    };
                    spectral_tracking_emissive(media, &along, choice, gather, Span::Whole, rng, st)
                }
                None => (SpectralEvent::Escape, path.beta),
            };
            path.beta = weighted;
            match event {
                SpectralEvent::Absorb => return None,
                SpectralEvent::Scatter(t) => (Some(t), 0.0),
                SpectralEvent::Escape => (None, 0.0),
            }
        } else if gathers {
            let (beta, ratio) = (path.beta, path.ratio);
            let gather = media.gather(&beta, &ratio, path.emitted(&s.light_groups), mis);
            let f = media.sampling_rays(world, seg.far).map(|sr| {
                let along = EmissiveRays {
                    world,
                    sampling: &sr,
                    real: rays,
                };
                delta_tracking_emissive(media, &along, gather, Span::Whole, None, rng, st)
            });
            if let (true, Some(f)) = (self.hero_nulls, &f) {
                c0.after_hero_flight(f, &mut path.beta, &mut path.ratio);
            }
            (f.and_then(|f| f.t), 0.0)
        } else if let (true, Some(g)) = (line, voxels) {
            // Line emission along the flight, MIS-weighted against the vertex's (F)NEE.
            let weights = PathWeights::new(path.beta, path.ratio);
            let weight = LineWeight::new(s, media, path.depth, path.phase_pdf, world);
            let le = &mut path.emitted(&s.light_groups);
            let f = line_flight(
                s, media, g, world, &wr, seg.far, &weight, &weights, le, rng, st,
            );
            (f.t, f.depth)
        } else if let Some(choice) = spectral {
            // Chromatic medium, delta tracking: one spectral-tracking flight for all
            // wavelengths; its weights (the scattering albedo included) go into β.
            let (event, lookups, nulls) = spectral_decomposition_tracking(
                &media.max_ray(world, wr, seg.far),
                media.sigma_max(),
                &c0.sigma_t,
                &c0.albedo,
                choice,
                s.decomposition,
                &mut path.beta,
                rng,
            );
            st.lookups += u64::from(lookups);
            st.null_collisions += u64::from(nulls);
            match event {
                SpectralEvent::Absorb => return None,
                SpectralEvent::Scatter(t) => (Some(t), 0.0),
                SpectralEvent::Escape => (None, 0.0),
            }
        } else {
            let f = match voxels {
                Some(g) => regular_tracking(g, &media.ext(0), &wr, 0.0, seg.far, rng),
                // (`rays` end at `seg.far`.)
                None if s.decomposition => match rays {
                    Rays::One(one) => decomposition_tracking_in(one, 0.0, f32::INFINITY, rng),
                    Rays::Many(many) => decomposition_tracking_in(many, 0.0, f32::INFINITY, rng),
                    Rays::Eulerian(m, _) => decomposition_tracking_in(m, 0.0, f32::INFINITY, rng),
                },
                None => match rays {
                    Rays::One(one) => delta_tracking_in(one, 0.0, f32::INFINITY, rng),
                    Rays::Many(many) => delta_tracking_in(many, 0.0, f32::INFINITY, rng),
                    Rays::Eulerian(m, _) => delta_tracking_in(m, 0.0, f32::INFINITY, rng),
                },
            };
            st.lookups += u64::from(f.lookups);
            st.null_collisions += u64::from(f.null_collisions);
            if self.hero_nulls {
                c0.after_hero_flight(&f, &mut path.beta, &mut path.ratio);
            }
            (f.t, f.depth)
        })
    }

    /// Chromatic extinction under regular tracking (one instance): every wavelength's
    /// free-flight PDF and throughput relative to the hero's, from the flight's density
    /// integral `flight_depth`. At a collision (`hit`) p_j ∝ σ_j T_j, f_j ∝ albedo_j σ_j T_j
    /// (the albedo comes at the vertex); on escape both are T_j.
    pub(super) fn regular_chromatic_weights(
        &self,
        hit: bool,
        flight_depth: f32,
        path: &mut PathState<'_, N>,
    ) {
        let c0 = &self.media.coeff[0];
        if c0.chromatic && self.voxels.is_some() {
            let rel = c0.relative_transmittance(flight_depth);
            let hero = c0.sigma_t[0];
            let weights = path.beta.iter_mut().zip(&mut path.ratio);
            for (((b, r), rel), sigma) in weights.zip(rel).zip(c0.sigma_t) {
                let k = if hit { rel * sigma / hero } else { rel };
                *b *= k;
                *r *= k;
            }
        }
    }

    /// A path that escapes along `dir`: the environment it sees (a map balance-weighted
    /// against its next-event estimation; camera rays were not phase-sampled and take it
    /// whole, unless the camera does not see the environment), and on the camera ray its
    /// transmittance estimate (to the holdout, when the ray ends on one: a holdout needs a
    /// camera that does not see the environment, `Scene::check`).
    pub(super) fn escape(&self, dir: DVec3, path: &mut PathState<'_, N>) {
        let thr = throughput(&path.beta, &path.ratio);
        if path.depth == 0 {
            path.escaped_first = thr.iter().sum::<f32>() / N as f32;
            if !self.s.camera_sees_environment {
                return;
            }
        }
        let sky = self.s.light_groups.sky();
        path.light(sky, &thr, &self.env);
        if let Some(map) = self.s.env_map {
            let wt = match path.phase_pdf {
                Some(pp) => pp / (pp + map.pdf(dir) as f32),
                None => 1.0,
            };
            path.light(sky, &thr.map(|b| b * wt), &self.map_radiance(map, dir));
        }
    }
}
