//! The renderer: a hero-wavelength spectral volume path tracer [WND*14] over any majorant
//! walk. Free flights by delta tracking (or regular tracking over the voxel walk; grey
//! extinction: every wavelength shares one flight), next-event estimation towards the sun
//! with ratio-tracking (or exact) transmittance, the environment reached by escaping paths,
//! Russian roulette. Rayon over image rows; each
//! pixel's samples draw from their own PCG32 stream, so images do not depend on threads.

use glam::DVec3;
use rayon::prelude::*;
use volume_core::walk::{MajorantWalk, VoxelGrid};
use volume_core::{Mix, Volume, WorldRay};

use crate::camera::Camera;
use crate::envmap::EnvMap;
use crate::film::Film;
use crate::light::{Environment, PointLight, Sun};
use crate::phase::HenyeyGreenstein;
use crate::rng::Pcg32;
use crate::spectrum::{to_xyz, Spectrum, Wavelengths};
use crate::track::{
    delta_tracking, exact_transmittance, ratio_tracking, regular_tracking, Extinction,
    TentativeCollisions,
};

/// Grey scattering medium: `σ_t = sigma_t · Σ mix · channel` per world unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Medium {
    /// Extinction per world unit per density unit.
    pub sigma_t: f32,
    /// Single-scattering albedo σ_s / σ_t.
    pub albedo: f32,
    pub phase: HenyeyGreenstein,
    /// How channels make up the density.
    pub mix: Mix,
    /// Fire: blackbody emission from the flame channel.
    pub emission: Option<Emission>,
}

/// Blackbody emission driven by the flame channel, in Blender's form (Cycles' Principled
/// Volume does not weigh blackbody emission by absorption): emitted radiance per unit length
/// `ε(x, λ) = flame(x) · intensity · B(λ, T(x)) / Y(B(T_max))`, with
/// `T = t_min + flame · (t_max − t_min)`: Planck's law normalised so that the hottest flame
/// emits luminance `intensity` per unit length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Emission {
    pub intensity: f32,
    pub t_min: f32,
    pub t_max: f32,
    /// Extra tentative-collision rate per flame unit (per world unit), so that flames in
    /// thin or empty smoke are sampled: any rate at or above the real extinction keeps delta
    /// tracking unbiased, the excess being null collisions.
    pub sampling_rate: f32,
    norm: f32,
}

impl Emission {
    /// Emission with flame mapped to `t_min … t_max` kelvin.
    pub fn new(intensity: f32, t_min: f32, t_max: f32, sampling_rate: f32) -> Emission {
        let peak = crate::spectrum::Blackbody::new(t_max.max(1.0), 1.0);
        // Blackbody::new(T, 1) scales Planck to Y = 1; `norm` is that scale at T_max.
        let norm = peak.at(555.0) / crate::spectrum::planck(555.0, t_max.max(1.0));
        Emission {
            intensity,
            t_min,
            t_max,
            sampling_rate,
            norm,
        }
    }

    /// `ε(x, λ)` for flame value `flame`.
    fn radiance<const N: usize>(&self, flame: f32, w: &Wavelengths<N>) -> Spectrum<N> {
        if flame <= 0.0 {
            return [0.0; N];
        }
        let t = self.t_min + flame.min(1.0) * (self.t_max - self.t_min);
        w.nm.map(|l| flame * self.intensity * self.norm * crate::spectrum::planck(l, t))
    }
}

/// Which estimators a path uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tracking {
    /// Delta tracking for flights, ratio tracking for shadow rays, over the majorant walk.
    DeltaRatio,
    /// Regular tracking for flights and exact transmittance for shadow rays, over the voxel
    /// walk (no majorant, no null collisions).
    Regular,
}

/// What is rendered.
pub struct Scene<'a, W> {
    pub volume: &'a Volume,
    pub walk: &'a W,
    /// The voxel walk, for [`Tracking::Regular`].
    pub voxels: Option<&'a VoxelGrid>,
    pub tracking: Tracking,
    pub medium: Medium,
    pub camera: Camera,
    pub environment: Environment,
    pub sun: Option<Sun>,
    /// Point and spherical lights.
    pub lights: Vec<PointLight>,
    /// A lat-long environment map, added to `environment`: sampled by next-event
    /// estimation and by the phase function, combined by the balance heuristic.
    pub env_map: Option<&'a EnvMap>,
}

/// How it is rendered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub seed: u64,
    /// Bounces after which paths stop (0: no limit; Russian roulette ends them).
    pub max_depth: u32,
    /// Bounces before Russian roulette starts.
    pub rr_depth: u32,
    /// The pixel filter.
    pub filter: Filter,
    /// Shutter open and close times: each path gets a time drawn uniformly between them
    /// (static volumes ignore it). Equal times: every path at that instant.
    pub shutter: (f32, f32),
}

/// The pixel filter, importance-sampled: each sample's film position is drawn from the
/// filter around the pixel centre and weighs 1, so a pixel is the filter-weighted mean.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Filter {
    /// Uniform over the pixel.
    Box,
    /// A Gaussian of standard deviation `sigma` pixels, truncated at 3σ.
    Gaussian { sigma: f32 },
}

impl Filter {
    /// An offset from the pixel centre, in pixels.
    fn sample(&self, rng: &mut Pcg32) -> (f32, f32) {
        match *self {
            Filter::Box => (rng.next_f32() - 0.5, rng.next_f32() - 0.5),
            Filter::Gaussian { sigma } => loop {
                // Box–Muller, rejecting the tail beyond 3σ.
                let r = (-2.0 * (1.0 - rng.next_f32()).ln()).sqrt();
                let phi = std::f32::consts::TAU * rng.next_f32();
                let (dx, dy) = (r * phi.cos(), r * phi.sin());
                if dx.abs() <= 3.0 && dy.abs() <= 3.0 {
                    return (sigma * dx, sigma * dy);
                }
            },
        }
    }
}

/// What the render cost.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stats {
    pub paths: u64,
    pub lookups: u64,
    pub null_collisions: u64,
    /// Samples dropped because they were not finite (should stay 0).
    pub non_finite: u64,
}

impl Stats {
    /// Adds another render's counts.
    pub fn add(&mut self, o: &Stats) {
        self.paths += o.paths;
        self.lookups += o.lookups;
        self.null_collisions += o.null_collisions;
        self.non_finite += o.non_finite;
    }
}

/// Where gathered emission goes: the path's throughput, wavelengths and radiance.
struct Gather<'a, const N: usize> {
    beta: f32,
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
            for (a, v) in l.iter_mut().zip(e) {
                *a += beta * v / mu_bar;
            }
        }
        if rng.next_f32() * mu_bar < ext.at(h) {
            return Some(t);
        }
        st.null_collisions += 1;
    }
    None
}

/// Transmittance from `p` along unit `dir` up to `t_max`: ratio tracking (with roulette) over
/// the structure, or exact over the voxel walk under regular tracking.
fn shadow_transmittance<W: MajorantWalk>(
    s: &Scene<'_, W>,
    ext: &Extinction<'_>,
    p: DVec3,
    dir: DVec3,
    t_max: f32,
    rng: &mut Pcg32,
    st: &mut Stats,
) -> f32 {
    let Some(sr) = s.volume.walk_ray(&WorldRay { origin: p, dir }) else {
        return 1.0;
    };
    match (s.tracking, s.voxels) {
        (Tracking::Regular, Some(g)) => exact_transmittance(g, ext, &sr, 0.0, t_max),
        _ => {
            let e = ratio_tracking(s.walk, ext, &sr, 0.0, t_max, rng);
            st.lookups += u64::from(e.lookups);
            e.value
        }
    }
}

/// One path's radiance at `N` wavelengths and whether its first flight escaped.
fn trace<W: MajorantWalk, const N: usize>(
    s: &Scene<'_, W>,
    settings: &Settings,
    ray: WorldRay,
    // The path's time in the shutter: static volumes do not depend on it.
    _time: f32,
    w: &Wavelengths<N>,
    rng: &mut Pcg32,
    st: &mut Stats,
) -> (Spectrum<N>, Spectrum<N>, bool) {
    let ext = Extinction {
        volume: s.volume,
        mix: s.medium.mix,
        sigma: s.medium.sigma_t,
    };
    let mut l = [0.0f32; N];
    // The emitted part of the radiance, kept apart for the emission AOV.
    let mut le = [0.0f32; N];
    // The lights' spectra at this path's wavelengths, evaluated once (Planck's exp is dear).
    let env = s.environment.radiance(w);
    let sun_irradiance = s.sun.map(|sun| sun.irradiance(w));
    let light_spectra: Vec<Spectrum<N>> = s.lights.iter().map(|li| li.spectrum(w)).collect();
    let mut beta = 1.0f32;
    let (mut origin, mut dir) = (ray.origin, ray.dir);
    let mut escaped_first = false;
    // The density of the direction the path now follows, when the phase function drew it.
    let mut phase_pdf: Option<f32> = None;
    let mut depth = 0u32;
    while let Some(wr) = s.volume.walk_ray(&WorldRay { origin, dir }) {
        let hit = if let Some(em) = &s.medium.emission {
            delta_tracking_emissive(
                s,
                &ext,
                em,
                &wr,
                Gather {
                    beta,
                    w,
                    l: &mut le,
                },
                rng,
                st,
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
            f.t
        };
        let Some(t) = hit else {
            escaped_first |= depth == 0;
            for (a, e) in l.iter_mut().zip(env) {
                *a += beta * e;
            }
            if let Some(map) = s.env_map {
                // Balance heuristic against next-event estimation of the map; camera rays
                // were not phase-sampled and take the map whole.
                let wt = match phase_pdf {
                    Some(pp) => pp / (pp + map.pdf(dir) as f32),
                    None => 1.0,
                };
                for (a, e) in l.iter_mut().zip(map.radiance(dir, w)) {
                    *a += beta * wt * e;
                }
            }
            break;
        };
        let p = origin + f64::from(t) * dir;
        beta *= s.medium.albedo;
        let wi = dir.as_vec3();
        if let Some(sun) = &s.sun {
            let d = sun.sample(rng.next_f32(), rng.next_f32());
            let tr = shadow_transmittance(s, &ext, p, d, f32::INFINITY, rng, st);
            let k = beta * s.medium.phase.eval(wi, d.as_vec3()) * tr;
            for (a, e) in l.iter_mut().zip(sun_irradiance.unwrap_or([0.0; N])) {
                *a += k * e;
            }
        }
        for (light, spectrum) in s.lights.iter().zip(&light_spectra) {
            if let Some(ls) = light.sample(p, rng.next_f32(), rng.next_f32()) {
                let tr = shadow_transmittance(s, &ext, p, ls.dir, ls.distance as f32, rng, st);
                let k = beta * s.medium.phase.eval(wi, ls.dir.as_vec3()) * tr * ls.weight;
                for (a, e) in l.iter_mut().zip(*spectrum) {
                    *a += k * e;
                }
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
                let tr = shadow_transmittance(s, &ext, p, dir_l, f32::INFINITY, rng, st);
                let f = s.medium.phase.eval(wi, dir_l.as_vec3());
                let wt = pdf_l as f32 / (pdf_l as f32 + f);
                let k = beta * f * tr * wt / pdf_l as f32;
                for (a, e) in l.iter_mut().zip(map.radiance(dir_l, w)) {
                    *a += k * e;
                }
            }
        }
        depth += 1;
        if settings.max_depth > 0 && depth >= settings.max_depth {
            break;
        }
        if depth >= settings.rr_depth {
            let q = beta.clamp(0.05, 0.95);
            if rng.next_f32() >= q {
                break;
            }
            beta /= q;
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

/// Renders `scene` with `N` wavelengths per path; `progress` is called with each finished row.
pub fn render<W: MajorantWalk + Sync, const N: usize>(
    scene: &Scene<'_, W>,
    settings: &Settings,
    progress: &(dyn Fn() + Sync),
) -> (Film, Stats) {
    render_pass::<W, N>(scene, settings, 0, progress)
}

/// Renders passes of `settings.spp` samples per pixel until `limit` would be exceeded (at
/// least one pass), summing them into one film: progressive rendering for a time budget.
/// `progress` gets the seconds spent after each pass. Pass `p` draws from its own streams,
/// so its samples are independent of every other pass's.
pub fn render_for<W: MajorantWalk + Sync, const N: usize>(
    scene: &Scene<'_, W>,
    settings: &Settings,
    limit: std::time::Duration,
    progress: &dyn Fn(f64),
) -> (Film, Stats, u32) {
    let start = std::time::Instant::now();
    let (mut film, mut stats) = render_pass::<W, N>(scene, settings, 0, &|| {});
    let mut passes = 1u32;
    progress(start.elapsed().as_secs_f64());
    loop {
        let spent = start.elapsed();
        // The next pass would take about as long as the mean pass so far.
        if spent + spent / passes > limit {
            break;
        }
        let (f, s) = render_pass::<W, N>(scene, settings, passes, &|| {});
        film.add(&f);
        stats.add(&s);
        passes += 1;
        progress(start.elapsed().as_secs_f64());
    }
    (film, stats, passes)
}

/// The base-2 radical inverse of `n` (van der Corput): any prefix of 2^k indices is
/// stratified over [0, 1).
fn radical_inverse(n: u32) -> f32 {
    (f64::from(n.reverse_bits()) / 4_294_967_296.0) as f32
}

/// One pass: `settings.spp` samples per pixel, from the streams of pass `pass`.
fn render_pass<W: MajorantWalk + Sync, const N: usize>(
    scene: &Scene<'_, W>,
    settings: &Settings,
    pass: u32,
    progress: &(dyn Fn() + Sync),
) -> (Film, Stats) {
    let (wd, ht) = (settings.width, settings.height);
    let seed = settings
        .seed
        .wrapping_add(u64::from(pass).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let (open, close) = settings.shutter;
    type Row = (Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<f64>, Stats);
    let rows: Vec<Row> = (0..ht)
        .into_par_iter()
        .map(|y| {
            let mut xyz = vec![[0.0f64; 3]; wd as usize];
            let mut exyz = vec![[0.0f64; 3]; wd as usize];
            let mut tr = vec![0.0f64; wd as usize];
            let mut st = Stats::default();
            for x in 0..wd {
                let pixel = u64::from(y) * u64::from(wd) + u64::from(x);
                let mut rng = Pcg32::new(seed, pixel);
                // The pixel's hero wavelengths are stratified over its samples, across passes
                // too: the van der Corput sequence of the sample index, rotated per pixel.
                let rotation = Pcg32::new(settings.seed, pixel).next_f32();
                for k in 0..settings.spp {
                    let n = pass * settings.spp + k;
                    let w = Wavelengths::<N>::sample((radical_inverse(n) + rotation).fract());
                    let (jx, jy) = settings.filter.sample(&mut rng);
                    let ray = scene.camera.ray(
                        (f64::from(x) + 0.5 + f64::from(jx)) / f64::from(wd),
                        (f64::from(y) + 0.5 + f64::from(jy)) / f64::from(ht),
                    );
                    // A shutter that is open for a while gives each path its own time.
                    let time = if close > open {
                        open + (close - open) * rng.next_f32()
                    } else {
                        open
                    };
                    let (l, le, escaped) = trace(scene, settings, ray, time, &w, &mut rng, &mut st);
                    st.paths += 1;
                    let c = to_xyz(&l, &w);
                    let ce = to_xyz(&le, &w);
                    if c.iter().chain(&ce).all(|v| v.is_finite()) {
                        for a in 0..3 {
                            xyz[x as usize][a] += f64::from(c[a]);
                            exyz[x as usize][a] += f64::from(ce[a]);
                        }
                    } else {
                        st.non_finite += 1;
                    }
                    tr[x as usize] += f64::from(u8::from(escaped));
                }
            }
            progress();
            (xyz, exyz, tr, st)
        })
        .collect();
    let mut film = Film::new(wd, ht);
    let mut stats = Stats::default();
    for (y, (xyz, exyz, tr, st)) in rows.into_iter().enumerate() {
        let o = y * wd as usize;
        film.xyz[o..o + wd as usize].copy_from_slice(&xyz);
        film.emission[o..o + wd as usize].copy_from_slice(&exyz);
        film.transmittance[o..o + wd as usize].copy_from_slice(&tr);
        for s in &mut film.samples[o..o + wd as usize] {
            *s = settings.spp;
        }
        stats.add(&st);
    }
    (film, stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filter_offsets_have_the_filters_spread() {
        let mut rng = Pcg32::new(5, 5);
        let n = 100_000;
        for (f, sd) in [
            (Filter::Box, (1.0f64 / 12.0).sqrt()),
            (Filter::Gaussian { sigma: 0.7 }, 0.7 * 0.9865),
        ] {
            let (mut s, mut s2) = (0.0f64, 0.0f64);
            for _ in 0..n {
                let (dx, dy) = f.sample(&mut rng);
                for d in [dx, dy] {
                    s += f64::from(d);
                    s2 += f64::from(d) * f64::from(d);
                }
            }
            let m = s / (2 * n) as f64;
            let v = s2 / (2 * n) as f64 - m * m;
            assert!(
                m.abs() < 4.0 * sd / (2.0 * n as f64).sqrt(),
                "{f:?}: mean {m}"
            );
            assert!(
                (v.sqrt() - sd).abs() < 0.01,
                "{f:?}: sd {} vs {sd}",
                v.sqrt()
            );
        }
    }
}
