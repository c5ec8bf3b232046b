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

mod flight;
mod forced;
mod gather;
mod line;
mod media;
mod mis;
mod nee;
mod rays;
mod vertex;

use std::cell::Cell;

use glam::DVec3;
use volume_core::walk::{MajorantWalk, VoxelGrid};
use volume_core::WorldRay;

use crate::colour::{BlackbodyAt, XyzProxy};
use crate::deep::DeepPath;
use crate::envmap::EnvMap;
use crate::light_groups::{LightGroups, MAX_LIGHT_GROUPS};
use crate::render::{ChromaticFlights, Scene, Settings, Stats, Tracking};
use crate::rng::Pcg32;
use crate::spectrum::{d65_xyz, PlanckAt, Spectrum, Wavelengths, XyzWeights};
use crate::track::EventProbabilities;

use self::media::{near_field, Coefficients, PathMedia};

/// `k · e` added to `l` at every wavelength.
#[inline]
fn add<const N: usize>(l: &mut Spectrum<N>, k: &Spectrum<N>, e: &Spectrum<N>) {
    for ((a, k), e) in l.iter_mut().zip(k).zip(e) {
        *a += k * e;
    }
}

/// One path's radiance at `N` wavelengths: the whole, the emitted part of the volumes in no
/// light group, the part each light group gave (the scene's
/// [`LightGroups`](crate::light_groups::LightGroups), in their order: its lights' light, and
/// its volumes' emission; the whole is their sum plus that emitted part), the parts that
/// scattered once (direct) and more than once (indirect) on their way to the eye
/// ([`Scattered`]), and its camera ray's transmittance estimate (the first flight's escape,
/// weighted).
pub(crate) struct Radiance<const N: usize> {
    pub l: Spectrum<N>,
    pub le: Spectrum<N>,
    pub groups: [Spectrum<N>; MAX_LIGHT_GROUPS],
    pub scattered: Scattered<N>,
    pub escaped: f32,
}

/// A path's radiance by how often its light scattered on the way to the eye, the split of
/// Arnold's `volume_direct` and `volume_indirect` AOVs: `[once, twice or more]`. What is
/// left of the whole (never scattered) is the background and the emission the camera ray
/// saw through the volume. Orthogonal to the light groups: each part holds every light's
/// and every volume's emission.
pub(crate) type Scattered<const N: usize> = [Spectrum<N>; 2];

/// The part of `scattered` for light that scattered `bounces` times (none for light that
/// never scattered).
#[inline(always)]
fn scattered_part<const N: usize>(
    scattered: &mut Scattered<N>,
    bounces: u32,
) -> Option<&mut Spectrum<N>> {
    (bounces > 0).then(|| &mut scattered[(bounces.min(2) - 1) as usize])
}

/// Where a path's emission goes, volume by volume: the emitted part (`le`, the emission
/// AOV's) for a volume in no light group, or for one in group `g` the lights' part (`l`)
/// and group `g`'s ([`LightGroups::volume`]).
pub(super) struct Emitted<'a, const N: usize> {
    l: &'a mut Spectrum<N>,
    le: &'a mut Spectrum<N>,
    groups: &'a mut [Spectrum<N>; MAX_LIGHT_GROUPS],
    /// And to the part of light that scattered `bounces` times ([`scattered_part`]).
    scattered: &'a mut Scattered<N>,
    bounces: u32,
    of: &'a LightGroups,
    /// And to the deep slab where it leaves the camera ray ([`DeepPath::gathered`]).
    deep: Option<&'a mut DeepPath<N>>,
}

impl<const N: usize> Emitted<'_, N> {
    /// The same sink, for a shorter borrow (a flight of its own).
    #[inline]
    pub(super) fn reborrow(&mut self) -> Emitted<'_, N> {
        Emitted {
            l: &mut *self.l,
            le: &mut *self.le,
            groups: &mut *self.groups,
            scattered: &mut *self.scattered,
            bounces: self.bounces,
            of: self.of,
            deep: self.deep.as_deref_mut(),
        }
    }

    /// Whether the render keeps deep slabs (so that a walk works out their opacity).
    #[inline(always)]
    pub(super) fn keeps_deep(&self) -> bool {
        self.deep.is_some()
    }

    /// The camera ray's opacity `o` at `t` (a forced camera ray's drop of its ratio-tracking
    /// weight there), for the deep slabs.
    #[inline(always)]
    pub(super) fn opaque(&mut self, t: f32, o: f32) {
        if let Some(d) = self.deep.as_deref_mut() {
            d.opaque(t, o);
        }
    }

    /// Volume `k`'s emission `e`, gathered at `t` along the flight.
    #[inline(always)]
    pub(super) fn add(&mut self, k: usize, e: &Spectrum<N>, t: f32) {
        if let Some(d) = self.deep.as_deref_mut() {
            d.gathered(t, e);
        }
        let sum = |to: &mut Spectrum<N>| {
            for (a, v) in to.iter_mut().zip(e) {
                *a += v;
            }
        };
        match self.of.volume(k) {
            None => sum(self.le),
            Some(g) => {
                sum(&mut self.groups[g]);
                sum(self.l);
            }
        }
        if let Some(part) = scattered_part(self.scattered, self.bounces) {
            sum(part);
        }
    }
}

/// A path between its vertices: its weights and what it has gathered so far.
struct PathState<'d, const N: usize> {
    /// `β_j = f_j / p_h`.
    beta: Spectrum<N>,
    /// `r_j = p_j / p_h`; with grey extinction it stays 1.
    ratio: Spectrum<N>,
    /// The radiance gathered from the lights and the background, and from the emission of
    /// volumes in a light group.
    l: Spectrum<N>,
    /// The emission of volumes in no light group, kept apart for the emission AOV.
    le: Spectrum<N>,
    /// `l` by the light group it came from (the scene's
    /// [`LightGroups`](crate::light_groups::LightGroups)).
    groups: [Spectrum<N>; MAX_LIGHT_GROUPS],
    /// The whole (`l` and `le`) by how often its light scattered ([`Scattered`]).
    scattered: Scattered<N>,
    /// How often the light added now has scattered on its way to the eye: the segment's
    /// depth for what its flight gathers or escapes to, one more for what a vertex on it
    /// (a collision, an equi-angular point) sends on. Set before each step.
    bounces: u32,
    /// The camera ray's transmittance estimate: its flight's weight when it escapes (1 for
    /// unweighted flights; spectral tracking's mean weight over the wavelengths).
    escaped_first: f32,
    /// The density of the direction the path now follows, when the phase function drew it.
    phase_pdf: Option<f32>,
    /// Scattering events so far.
    depth: u32,
    /// Its light and opacity by deep slab, when the render keeps them.
    deep: Option<&'d mut DeepPath<N>>,
}

impl<const N: usize> PathState<'_, N> {
    /// `k · e` of light from light group `group` added to the radiance (and to the
    /// group's part).
    #[inline]
    fn light(&mut self, group: usize, k: &Spectrum<N>, e: &Spectrum<N>) {
        add(&mut self.l, k, e);
        add(&mut self.groups[group], k, e);
        if let Some(part) = scattered_part(&mut self.scattered, self.bounces) {
            add(part, k, e);
        }
        if let Some(d) = self.deep.as_deref_mut() {
            d.light(k, e);
        }
    }

    /// Where the emission the path gathers goes, by the volumes' light groups `of`.
    #[inline]
    fn emitted<'a>(&'a mut self, of: &'a LightGroups) -> Emitted<'a, N> {
        Emitted {
            l: &mut self.l,
            le: &mut self.le,
            groups: &mut self.groups,
            scattered: &mut self.scattered,
            bounces: self.bounces,
            of,
            deep: self.deep.as_deref_mut(),
        }
    }

    /// The lights' light added from now on leaves the camera ray at `t` (an equi-angular
    /// point on it), for the deep slabs; `None`: it is the background.
    #[inline]
    fn deep_at(&mut self, t: Option<f32>) {
        if let Some(d) = self.deep.as_deref_mut() {
            d.set_at(t);
        }
    }
}

/// What every segment of one path shares: the scene as the path sees it, and the estimators
/// the scene's settings choose for it.
struct Tracer<'m, 's, 'a, W, const N: usize> {
    s: &'s Scene<'a, W>,
    settings: &'m Settings,
    w: &'m Wavelengths<N>,
    media: PathMedia<'s, 'a, W, N>,
    /// Regular tracking's voxel walk of the first instance (regular tracking, chromatic media
    /// and equi-angular sampling serve one instance, `Scene::check`); `None` under delta
    /// tracking.
    voxels: Option<&'a VoxelGrid>,
    /// Spectral tracking's event probabilities in a chromatic medium under delta tracking.
    spectral: Option<EventProbabilities>,
    /// Hero-wavelength MIS under delta tracking: the hero's flights weighted by their
    /// null-scattering PDFs.
    hero_nulls: bool,
    /// Spectral tracking's wavelength roulette.
    roulette: bool,
    emits: bool,
    /// Equi-angular sampling towards the point and sphere lights, MIS-combined with the
    /// distance sampling of regular tracking (which has the PDF).
    equiangular: Option<&'a VoxelGrid>,
    /// Exact colour in a grey scene: the proxy every light's and flame's spectrum becomes.
    exact: Option<XyzProxy<N>>,
    /// The lights' spectra at this path's wavelengths, evaluated once (Planck's exp is dear).
    env: Spectrum<N>,
    sun_irradiance: Option<Spectrum<N>>,
    light_spectra: Vec<Spectrum<N>>,
}

impl<'m, 's, 'a, W: MajorantWalk, const N: usize> Tracer<'m, 's, 'a, W, N> {
    fn new(
        s: &'s Scene<'a, W>,
        settings: &'m Settings,
        time: f32,
        w: &'m Wavelengths<N>,
        xyz: &XyzWeights<N>,
    ) -> Self {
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
        // Exact colour: every instance grey (its extinction and albedo alike at every
        // wavelength), so nothing the path samples depends on them.
        let grey = s
            .instances
            .iter()
            .all(|i| i.medium.sigma_t.is_constant() && i.medium.albedo.is_constant());
        let exact = (s.exact_colour && grey)
            .then(|| XyzProxy::new(xyz))
            .flatten();
        let blackbody = match exact {
            Some(x) => BlackbodyAt::Exact(x),
            None => BlackbodyAt::Sampled(PlanckAt::new(&w.nm)),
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
                    planck: i.medium.emission.as_ref().map(|_| blackbody),
                })
                .collect(),
            time,
            hero: hero_nulls,
            spectral,
            carried: Cell::new([true; N]),
        };
        let emits = s.instances.iter().any(|i| i.medium.emission.is_some());
        Tracer {
            s,
            settings,
            w,
            media,
            voxels,
            spectral,
            hero_nulls,
            roulette,
            emits,
            equiangular: voxels.filter(|_| s.equiangular && !emits),
            exact,
            env: match exact {
                Some(x) => x.of(d65_xyz(s.environment.intensity)),
                None => s.environment.radiance(w),
            },
            sun_irradiance: s.sun.map(|sun| match exact {
                Some(x) => x.of(sun.spectrum.xyz()),
                None => sun.irradiance(w),
            }),
            light_spectra: s
                .lights
                .iter()
                .map(|li| match exact {
                    Some(x) => x.of(li.spectrum.xyz()),
                    None => li.spectrum(w),
                })
                .collect(),
        }
    }

    /// The environment map's radiance towards `dir` at the path's wavelengths (or its
    /// proxy).
    fn map_radiance(&self, map: &EnvMap, dir: DVec3) -> Spectrum<N> {
        match self.exact {
            Some(x) => x.of(map.xyz(dir)),
            None => map.radiance(dir, self.w),
        }
    }
}

/// One path's [`Radiance`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn trace<W: MajorantWalk, const N: usize>(
    s: &Scene<'_, W>,
    settings: &Settings,
    ray: WorldRay,
    // Where the camera ray ends: the distance along it to a holdout (infinite: none).
    far: f32,
    // The path's time in the shutter (frames from the cached frame): moving volumes are
    // read at it, static ones do not depend on it.
    time: f32,
    w: &Wavelengths<N>,
    // The film's XYZ weights of the path's wavelengths (exact colour's proxy needs them).
    xyz: &XyzWeights<N>,
    // The path's deep slabs, begun on `ray`, when the render keeps them.
    deep: Option<&mut DeepPath<N>>,
    rng: &mut Pcg32,
    st: &mut Stats,
) -> Radiance<N> {
    let tr = Tracer::new(s, settings, time, w, xyz);
    let mut path = PathState {
        beta: [1.0; N],
        ratio: [1.0; N],
        l: [0.0; N],
        le: [0.0; N],
        groups: [[0.0; N]; MAX_LIGHT_GROUPS],
        scattered: [[0.0; N]; 2],
        bounces: 0,
        escaped_first: 0.0,
        phase_pdf: None,
        depth: 0,
        deep,
    };
    let (mut origin, mut dir) = (ray.origin, ray.dir);
    loop {
        let world = WorldRay { origin, dir };
        // Only the camera ray meets the holdout (a matte: no shadows, no reflections).
        let far = if path.depth == 0 { far } else { f32::INFINITY };
        let Some(rays) = tr.media.rays(&world, far) else {
            break;
        };
        let seg = tr.segment(&world, &rays, far, &path);
        // A path cut at `max_depth` scattering events ends with this segment when it has
        // had them: its flight's light (the emission it gathers, the sky it escapes to,
        // each MIS-weighted against the last vertex's next-event estimation) scattered that
        // often, and what a point on it sends on would scatter once more.
        let last = settings.max_depth > 0 && path.depth >= settings.max_depth;
        // Equi-angular points scatter the lights' light once more; the flight gathers and
        // escapes to light that scattered at the vertices before it.
        path.bounces = path.depth + 1;
        if !last {
            tr.equiangular_lights(&seg, &mut path, rng, st);
        }
        path.bounces = path.depth;
        tr.near_field(&world, &rays, &mut path, rng, st);
        // (Regular tracking has its own camera flights.)
        let forced = s.forced_first && path.depth == 0 && tr.voxels.is_none();
        let Some((hit, flight_depth)) = tr.fly(&world, &rays, &seg, forced, &mut path, rng, st)
        else {
            break;
        };
        tr.regular_chromatic_weights(hit.is_some(), flight_depth, &mut path);
        let Some(t) = hit else {
            tr.escape(dir, &mut path);
            break;
        };
        if path.depth == 0 {
            if let Some(d) = path.deep.as_deref_mut() {
                d.first_vertex(t);
            }
        }
        let Some(k) = tr.scatter(&rays, t, forced, &mut path, rng, st) else {
            break;
        };
        if last {
            break;
        }
        let phase = s.instances[k].medium.phase;
        let p = origin + f64::from(t) * dir;
        let wi = dir.as_vec3();
        // What the vertex sends on scatters here once more.
        path.bounces = path.depth + 1;
        let thr = tr.light_vertex(&seg, p, wi, phase, t, flight_depth, &mut path, rng, st);
        path.depth += 1;
        if path.depth >= settings.rr_depth {
            // The largest wavelength's throughput, or under hero-wavelength MIS with delta
            // tracking the mean: there a deep path's one live wavelength carries up to N
            // times its weight, and the largest kept such paths alive for 18% more lookups
            // and 4% lower error per sample, no gain at equal time (BENCHMARKS.md).
            let q = if tr.hero_nulls {
                thr.iter().sum::<f32>() / N as f32
            } else {
                thr.iter().fold(0.0f32, |m, &v| m.max(v))
            }
            .clamp(0.05, 0.95);
            if rng.next_f32() >= q {
                break;
            }
            for b in &mut path.beta {
                *b /= q;
            }
        }
        let wo = phase.sample(wi, rng.next_f32(), rng.next_f32());
        path.phase_pdf = Some(phase.eval(wi, wo));
        origin = p;
        dir = DVec3::new(f64::from(wo.x), f64::from(wo.y), f64::from(wo.z));
    }
    let PathState {
        mut l,
        le,
        groups,
        scattered,
        escaped_first,
        deep,
        ..
    } = path;
    if let Some(d) = deep {
        d.finish(escaped_first);
    }
    for (a, e) in l.iter_mut().zip(le) {
        *a += e;
    }
    Radiance {
        l,
        le,
        groups,
        scattered,
        escaped: escaped_first,
    }
}
