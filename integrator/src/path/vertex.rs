//! A real collision made a scattering vertex: which instance it belongs to, the albedo (or
//! an absorption event), and next-event estimation of every light and of emission from it.

use glam::{DVec3, Vec3};
use volume_core::walk::MajorantWalk;

use super::flight::Segment;
use super::mis::{throughput, PathWeights};
use super::nee::{emission_nee, fnee_flights, Vertex};
use super::rays::Rays;
use super::{PathState, Tracer};
use crate::phase::HenyeyGreenstein;
use crate::render::{Absorption, EmissionEstimator, Stats};
use crate::rng::Pcg32;
use crate::spectrum::Spectrum;
use crate::track::{drop_wavelengths, RayMedium};

impl<W: MajorantWalk, const N: usize> Tracer<'_, '_, '_, W, N> {
    /// The instance a real collision at `t` along `rays` belongs to, drawn in proportion to
    /// its extinction there, with its albedo applied to `path` (spectral tracking's flights
    /// put it into β already; a forced camera ray does not). `None` when an absorption event
    /// ends the path (`render.absorption = "event"`: Russian roulette on the albedo,
    /// surviving with `q = Σ α_j T_j / Σ T_j` and weighing `1/q`). Under spectral tracking,
    /// wavelength roulette then plays, before the vertex's shadow rays and the next flight,
    /// which run at the majorant of the wavelengths still carried.
    pub(super) fn scatter(
        &self,
        rays: &Rays<'_, W>,
        t: f32,
        forced: bool,
        path: &mut PathState<'_, N>,
        rng: &mut Pcg32,
        st: &mut Stats,
    ) -> Option<usize> {
        let media = &self.media;
        let k = match rays {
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
        if self.spectral.is_none() || forced {
            let albedo = media.coeff[k].albedo;
            let mut survive = 1.0f32;
            if self.settings.absorption == Absorption::Event {
                let thr = throughput(&path.beta, &path.ratio);
                let total: f32 = thr.iter().sum();
                let kept: f32 = thr.iter().zip(&albedo).map(|(t, a)| t * a).sum();
                survive = if total > 0.0 {
                    (kept / total).min(1.0)
                } else {
                    0.0
                };
                if rng.next_f32() >= survive {
                    return None;
                }
            }
            for (b, a) in path.beta.iter_mut().zip(albedo) {
                *b *= a / survive;
            }
        } else if self.roulette {
            let mut carried = media.carried.get();
            st.wavelengths_dropped += u64::from(drop_wavelengths(
                &media.coeff[0].sigma_t,
                &mut path.beta,
                &mut carried,
                rng,
            ));
            media.carried.set(carried);
        }
        Some(k)
    }

    /// Next-event estimation from the vertex at `p`, a distance `t` along the segment `seg`
    /// whose flight had density integral `flight_depth`, arrived at along `wi`, scattering by
    /// `phase`: the sun, each point and sphere light (balance-weighted against equi-angular
    /// sampling where it ran), the environment map (against phase sampling), and emission
    /// by the scene's estimator. Returns the throughput that multiplies a light,
    /// `β_j / mean r`, for Russian roulette.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn light_vertex(
        &self,
        seg: &Segment<N>,
        p: DVec3,
        wi: Vec3,
        phase: HenyeyGreenstein,
        t: f32,
        flight_depth: f32,
        path: &mut PathState<'_, N>,
        rng: &mut Pcg32,
        st: &mut Stats,
    ) -> Spectrum<N> {
        let (s, media) = (self.s, &self.media);
        let (beta, ratio) = (path.beta, path.ratio);
        let thr = throughput(&beta, &ratio);
        if let (Some(sun), Some(irr)) = (&s.sun, &self.sun_irradiance) {
            let d = sun.sample(rng.next_f32(), rng.next_f32());
            let lt = media.lit(&beta, &ratio, p, d, f32::INFINITY, rng, st);
            let f = phase.eval(wi, d.as_vec3());
            path.light(s.light_groups.sun(), &lt.map(|v| v * f), irr);
        }
        // With equi-angular sampling, this vertex's share of the balance heuristic.
        let rho_here = if seg.samplers.iter().any(Option::is_some) {
            st.lookups += 1;
            media.ext(0).field_at(seg.wr.at(t))
        } else {
            0.0
        };
        let c0 = &media.coeff[0];
        for ((light, spectrum), i) in s.lights.iter().zip(&self.light_spectra).zip(0..) {
            if let Some(ls) = light.sample(p, rng.next_f32(), rng.next_f32()) {
                let lt = media.lit(&beta, &ratio, p, ls.dir, ls.distance as f32, rng, st);
                let mut f = phase.eval(wi, ls.dir.as_vec3()) * ls.weight;
                if let Some(Some(ea)) = seg.samplers.get(i) {
                    let a = c0.flight_pdf(&seg.prefix_ratio, rho_here, flight_depth);
                    let b = seg.mean_prefix * ea.pdf(f64::from(t)) as f32;
                    if a + b > 0.0 {
                        f *= a / (a + b);
                    }
                }
                path.light(s.light_groups.light(i), &lt.map(|v| v * f), spectrum);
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
                path.light(
                    s.light_groups.sky(),
                    &lt.map(|v| v * k),
                    &self.map_radiance(map, dir_l),
                );
            }
        }
        if self.emits
            && matches!(
                s.emission,
                EmissionEstimator::Nee | EmissionEstimator::LineNee | EmissionEstimator::LineFnee
            )
        {
            let weights = PathWeights::new(beta, ratio);
            let le = &mut path.emitted(&s.light_groups);
            emission_nee(s, media, self.voxels, p, wi, phase, &weights, le, rng, st);
        }
        if self.emits && s.emission == EmissionEstimator::Fnee {
            let vertex = Vertex { p, wi, phase };
            let le = &mut path.emitted(&s.light_groups);
            fnee_flights(media, &vertex, &beta, &ratio, le, rng, st);
        }
        thr
    }
}
