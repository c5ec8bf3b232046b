//! The scene as one path sees it: each instance's coefficients at the path's wavelengths,
//! the rays its flights and shadow rays track, and the lights' transmittance.

use std::cell::Cell;

use glam::DVec3;
use volume_core::walk::MajorantWalk;
use volume_core::{Mix, WorldRay};

use crate::colour::BlackbodyAt;
use crate::motion::Motion;
use crate::render::{Instance, Scene, Stats, Tracking};
use crate::rng::Pcg32;
use crate::spectrum::Spectrum;
use crate::track::{
    hero_ratio_tracking_in, optical_depth, spectral_ratio_tracking, Extinction, Flight, SingleRay,
};

use super::forced::Forced;
use super::gather::Gather;
use super::mis::{throughput, DirectionMis};
use super::rays::Rays;
use super::Emitted;

/// The distance (world units) within which `Nee` leaves a vertex's emission from `inst` to
/// gathering along the next flight: the emission's `near_field` in voxel edges of the
/// instance's grid (0 for an instance that does not emit). A point drawn from an emitter a
/// distance `r` away contributes `∝ 1 / r²`, so where the vertex lies inside the emission
/// the estimator's second moment, `∫ r⁻⁴ r² dr`, diverges at `r → 0`: NEE alone has
/// infinite variance there (fireflies that no sample count averages out). Splitting the
/// emission integral at `r = near` — NEE beyond, collision gathering within: binary weights,
/// a partition of unity in the sense of Veach's multiple importance sampling — keeps it
/// unbiased with finite variance.
pub(super) fn near_field<W>(inst: &Instance<'_, W>) -> f32 {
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
pub(super) struct Coefficients<const N: usize> {
    /// σ_t per world unit per density unit, at each wavelength; the hero's is `sigma_t[0]`.
    pub(super) sigma_t: Spectrum<N>,
    pub(super) albedo: Spectrum<N>,
    pub(super) chromatic: bool,
    /// [`near_field`] of the instance.
    pub(super) near_field: f32,
    /// Planck's law at the path's wavelengths, for an instance that emits (computed once a
    /// path, not at every collision in a flame; `None` for the others).
    pub(super) planck: Option<BlackbodyAt<N>>,
}

impl<const N: usize> Coefficients<N> {
    /// `exp(−(σ_j − σ_h) · depth)`: wavelength `j`'s transmittance over the hero's along a
    /// stretch of density integral `depth`.
    pub(super) fn relative_transmittance(&self, depth: f32) -> Spectrum<N> {
        let h = self.sigma_t[0];
        self.sigma_t.map(|s| (-(s - h) * depth).exp())
    }

    /// `mean_k r_k p_k(t)`: the wavelengths' free-flight densities of a collision at density
    /// `rho` after density integral `depth`, `p_k = σ_k ρ exp(−σ_k · depth)`, weighted by the
    /// path's PDF ratios `r` (the hero's flight sampled it; the balance heuristic over
    /// wavelengths counts every wavelength's).
    pub(super) fn flight_pdf(&self, ratio: &Spectrum<N>, rho: f32, depth: f32) -> f32 {
        let mut sum = 0.0;
        for (r, s) in ratio.iter().zip(self.sigma_t) {
            sum += r * s * rho * (-s * depth).exp();
        }
        sum / N as f32
    }

    /// Every wavelength's null-scattering path PDF of the hero's delta-tracking flight `f`
    /// over the hero's, `p_j / p_h`, up to one factor common to all (which the estimator's
    /// `β_j / mean_k r_k` cancels).
    pub(super) fn null_scattering_ratio(&self, f: &Flight) -> Spectrum<N> {
        let mut q = [0.0; N];
        f.rescaled_pdf_ratios(&self.sigma_t.map(|s| s / self.sigma_t[0]), &mut q);
        q
    }

    /// Each wavelength's weight of an emission gathered where the hero's delta-tracking flight `f`
    /// has its tentative collision at rate `mu_bar` (`f.t`, counted as one of its events), for a
    /// path of PDF ratios `ratio`: `q_j / (s_j μ̄ mean_k r_k q_k)`, with `q` the flight's
    /// [`Coefficients::null_scattering_ratio`] (see
    /// [`delta_tracking_emissive`](super::gather::delta_tracking_emissive)).
    pub(super) fn balance_share(
        &self,
        ratio: &Spectrum<N>,
        f: &Flight,
        mu_bar: f32,
    ) -> Spectrum<N> {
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
    pub(super) fn after_hero_flight(
        &self,
        f: &Flight,
        beta: &mut Spectrum<N>,
        ratio: &mut Spectrum<N>,
    ) {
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
pub(super) struct PathMedia<'s, 'a, W, const N: usize> {
    pub(super) s: &'s Scene<'a, W>,
    pub(super) coeff: Vec<Coefficients<N>>,
    /// The path's time in the shutter (frames from the cached frame).
    pub(super) time: f32,
    /// Hero-wavelength MIS under delta tracking (a chromatic medium): shadow rays are
    /// tracked for the hero and weighted into the path's PDFs ([`PathMedia::lit`]).
    pub(super) hero: bool,
    /// Spectral tracking's event probabilities, for a chromatic medium under delta tracking
    /// that uses it (`None` otherwise).
    pub(super) spectral: Option<crate::track::EventProbabilities>,
    /// The wavelengths spectral tracking still carries
    /// ([`drop_wavelengths`](crate::track::drop_wavelengths)): its common majorant is over these.
    pub(super) carried: Cell<[bool; N]>,
}

impl<'a, W: MajorantWalk, const N: usize> PathMedia<'_, 'a, W, N> {
    /// Instance `k`'s extinction at the hero wavelength, which flights sample with.
    pub(super) fn ext(&self, k: usize) -> Extinction<'a> {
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
    pub(super) fn gather<'g>(
        &self,
        beta: &Spectrum<N>,
        ratio: &Spectrum<N>,
        l: Emitted<'g, N>,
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
    pub(super) fn sigma_max(&self) -> f32 {
        let carried = self.carried.get();
        self.coeff[0]
            .sigma_t
            .iter()
            .zip(carried)
            .filter(|(_, c)| *c)
            .fold(0.0f32, |m, (&v, _)| m.max(v))
    }

    /// The first instance's walk of world ray `world` (walk ray `wr`) up to `far`, scaled by
    /// [`PathMedia::sigma_max`], at the path's time when it moves.
    pub(super) fn max_ray(
        &self,
        world: &WorldRay,
        wr: volume_core::WalkRay,
        far: f32,
    ) -> Rays<'a, W> {
        let i = &self.s.instances[0];
        let one = SingleRay {
            walk: i.walk,
            ext: Extinction {
                sigma: self.sigma_max(),
                ..self.ext(0)
            },
            ray: wr,
            far,
        };
        Rays::single(i, one, world, self.time)
    }

    /// A forced camera ray's [`Forced`] state, its extinction when not the instances'
    /// `rays` (a chromatic medium's at the common majorant of every wavelength, spectral
    /// tracking's, whatever the path's spectral mode; each wavelength's `μ_j` is then
    /// `σ_j / σ_max` of it) and, when the scene emits, the rays its tentative collisions come
    /// along; all of them up to `far`.
    pub(super) fn forced_rays(
        &self,
        world: &WorldRay,
        wr: volume_core::WalkRay,
        far: f32,
        emits: bool,
    ) -> (Forced<N>, Option<Rays<'a, W>>, Option<Rays<'a, W>>) {
        let c = &self.coeff[0];
        // (Only a chromatic instance's sampling rays depend on `hero`.)
        let sampling = emits
            .then(|| self.sampling_rays_for(world, far, false))
            .flatten();
        if c.chromatic {
            let sigma_max = self.sigma_max();
            let scale = c.sigma_t.map(|s| s / sigma_max);
            (
                Forced::new(scale),
                Some(self.max_ray(world, wr, far)),
                sampling,
            )
        } else {
            (Forced::new([1.0; N]), None, sampling)
        }
    }

    /// FNEE's direction density of `world`'s direction from its origin, for instance `k`'s
    /// emitter (0 without one).
    pub(super) fn direction_pdf(&self, k: usize, world: &WorldRay) -> f32 {
        let i = &self.s.instances[k];
        match (i.emitter, i.volume.walk_ray(world)) {
            (Some(e), Some(wr)) => e.direction_pdf(&wr),
            _ => 0.0,
        }
    }

    /// The instances' extinction along `ray` up to `far` (a camera ray's holdout;
    /// infinite otherwise).
    pub(super) fn rays(&self, ray: &WorldRay, far: f32) -> Option<Rays<'a, W>> {
        Rays::new(&self.s.instances, ray, far, self.time, |k, _| self.ext(k))
    }

    /// What emission sampling tracks along `ray`: each instance's extinction (a chromatic one's
    /// largest over the wavelengths, spectral tracking's common majorant) plus its
    /// emission-sampling rate on the flame channel. Under hero-wavelength MIS a chromatic
    /// instance's is the hero's extinction plus the rate times `σ_h / mean_k σ_k`: every
    /// wavelength's sampling majorant is then its extinction's scale times one field, as the PDF
    /// ratios of [`delta_tracking_emissive`](super::gather::delta_tracking_emissive) need (the mean
    /// over the path's wavelengths does not depend on which is the hero).
    /// They end at `far`.
    pub(super) fn sampling_rays(&self, ray: &WorldRay, far: f32) -> Option<Rays<'a, W>> {
        self.sampling_rays_for(ray, far, self.hero)
    }

    /// [`PathMedia::sampling_rays`] for the hero's flights (`hero`) or at the common
    /// majorant of every wavelength.
    pub(super) fn sampling_rays_for(
        &self,
        ray: &WorldRay,
        far: f32,
        hero: bool,
    ) -> Option<Rays<'a, W>> {
        Rays::new(&self.s.instances, ray, far, self.time, |k, i| {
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

    /// The light a path of throughput `beta` and PDF ratios `ratio` (see [`trace`](super::trace))
    /// carries from `p` along unit `dir` up to `t_max`, per unit of the light's radiance:
    /// `β_j / mean_k r_k · T_j` with [`PathMedia::shadow`]'s transmittance; under hero-wavelength
    /// MIS with delta tracking the shadow ray's tentative collisions are part of the path:
    /// `β_j Π(1 − μ/μ̄) q_j / mean_k r_k q_k` with `q` their PDF ratios
    /// ([`hero_ratio_tracking_in`]).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn lit(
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
        let Some(rays) = self.rays(&WorldRay { origin: p, dir }, f32::INFINITY) else {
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
    pub(super) fn shadow(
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
                &self.max_ray(&ray, wr, f32::INFINITY),
                self.sigma_max(),
                &self.coeff[0].sigma_t,
                &self.carried.get(),
                t_max,
                rng,
            );
            st.lookups += u64::from(lookups);
            return tr;
        }
        let Some(r) = self.rays(&ray, f32::INFINITY) else {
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
