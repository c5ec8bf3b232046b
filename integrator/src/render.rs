//! The renderer: a hero-wavelength spectral volume path tracer \[WND*14\] over any majorant
//! walk. Free flights by delta tracking (or regular tracking over the voxel walk; grey
//! extinction: every wavelength shares one flight), next-event estimation towards the sun
//! with ratio-tracking (or exact) transmittance, the environment reached by escaping paths,
//! Russian roulette. Rayon over image rows; each
//! pixel's samples draw from their own PCG32 stream, so images do not depend on threads.

use rayon::prelude::*;
use volume_core::walk::{MajorantWalk, VoxelGrid};
use volume_core::Volume;

use crate::camera::Camera;
use crate::emitters::EmissionSampler;
use crate::envmap::EnvMap;
use crate::film::Film;
use crate::holdout::Holdout;
use crate::light::{Environment, PointLight, Sun};
use crate::light_groups::LightGroups;
use crate::motion::Motion;
use crate::path::trace;
use crate::rng::Pcg32;
use crate::spectrum::{Wavelengths, XyzWeights};
use crate::track::{EventProbabilities, Transmittance};

pub use crate::medium::{Coefficient, Emission, EmissionWeight, Medium, Temperature};

/// Which estimators a path uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tracking {
    /// Delta tracking for flights, ratio tracking for shadow rays, over the majorant walk.
    DeltaRatio,
    /// Regular tracking for flights and exact transmittance for shadow rays, over the voxel
    /// walk (no majorant, no null collisions).
    Regular,
}

/// One volume in the scene: its field (placed in the world by its channels' transforms),
/// its majorant walk, its voxel walk (for regular tracking) and its medium. Instances may
/// overlap: their walks merge front to back with summed majorants.
pub struct Instance<'a, W> {
    pub volume: &'a Volume,
    pub walk: &'a W,
    /// The voxel walk, for [`Tracking::Regular`].
    pub voxels: Option<&'a VoxelGrid>,
    pub medium: Medium,
    /// Where its emission is, for the next-event estimators of emission (`None`: nothing
    /// to sample, as `EmissionSampler::build` says when nothing emits; the next-event
    /// estimators then add nothing for this instance).
    pub emitter: Option<&'a EmissionSampler>,
    /// Motion blur at each path's shutter time (one instance; its structure and voxel walk
    /// must bound the field over the shutter and its emitter cover where the emission
    /// moves): Eulerian (delta and spectral tracking), or time-resolved channels (every
    /// tracker).
    pub motion: Option<Motion<'a>>,
}

/// How emission reaches the camera (the fire issue's estimators).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EmissionEstimator {
    /// Delta tracking: emission gathered at every tentative collision (with the emission
    /// sampling rate), on every segment.
    Collision,
    /// Delta tracking: gathered at tentative collisions on camera rays; from every
    /// scattering vertex, a point sampled in proportion to emitted power and connected
    /// (next-event estimation) where it lies beyond the emission's near field, and within
    /// it gathered at the tentative collisions of a short walk along the next flight
    /// (binary MIS weights: delta tracking has no PDF for a balance heuristic).
    Nee,
    /// Regular tracking: emission integrated along each free flight up to its collision
    /// (the track-length line estimator, one stratified point per cell).
    Line,
    /// [`EmissionEstimator::Line`] and next-event estimation, combined by the balance
    /// heuristic (regular tracking gives the PDF of reaching the point).
    LineNee,
    /// [`EmissionEstimator::Line`] and forward next-event estimation \[SHZD17\]: the sampled
    /// point gives a direction, along which emission is line-integrated up to a
    /// distance-sampled collision; MIS with the phase-sampled line over directions.
    LineFnee,
    /// Delta tracking and forward next-event estimation \[SHZD17\]: emission gathered at the
    /// tentative collisions of every flight, as [`EmissionEstimator::Collision`] does; from
    /// every scattering vertex, a point drawn in proportion to emitted power gives a
    /// direction along which a flight of its own gathers it too. The two directions are
    /// combined by the balance heuristic over directions, whose densities (the phase
    /// function's, the emitter's per steradian) need no PDF of the flights.
    Fnee,
}

/// How delta tracking serves a chromatic medium (extinction varying with wavelength).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChromaticFlights {
    /// Spectral tracking \[KHLN17\]: one flight against the largest wavelength's majorant,
    /// events chosen with `events`' probabilities, per-wavelength weights. With `roulette`,
    /// wavelength-wise Russian roulette at each vertex drops the wavelength that sets the
    /// majorant once its weight is small beside the path's largest, and later flights and
    /// shadow rays run at the largest extinction of the wavelengths still carried.
    Spectral {
        events: EventProbabilities,
        roulette: bool,
    },
    /// The hero wavelength's delta-tracking flight; every other wavelength weighted by its
    /// null-scattering path PDF relative to the hero's (Miller, Georgiev & Jarosz 2019) and
    /// the wavelengths combined by the balance heuristic, as regular tracking's hero MIS
    /// does with its exact PDFs: the path costs one wavelength's flights and carries `N`.
    HeroMis,
}

impl ChromaticFlights {
    /// Spectral tracking with `events`' probabilities and wavelength-wise Russian roulette
    /// (the default: [`ChromaticFlights::Spectral`]).
    pub const fn spectral(events: EventProbabilities) -> ChromaticFlights {
        ChromaticFlights::Spectral {
            events,
            roulette: true,
        }
    }
}

/// What is rendered.
pub struct Scene<'a, W> {
    /// The volumes (at least one).
    pub instances: Vec<Instance<'a, W>>,
    pub tracking: Tracking,
    /// The shadow rays' transmittance estimator under [`Tracking::DeltaRatio`].
    pub transmittance: Transmittance,
    /// How emission is estimated (when an instance emits).
    pub emission: EmissionEstimator,
    /// Free flights by decomposition tracking \[KHLN17\] instead of delta tracking, under
    /// [`Tracking::DeltaRatio`] without emission gathering; with a chromatic medium, combined
    /// with spectral tracking.
    pub decomposition: bool,
    /// How a chromatic medium is tracked under delta tracking.
    pub chromatic: ChromaticFlights,
    /// Forced first scattering on camera rays under delta tracking: each camera ray is
    /// ratio-tracked through (a chromatic medium's at the common majorant of every
    /// wavelength), the background weighted by its transmittance estimate, and the path's
    /// first vertex drawn among its tentative collisions in proportion to their weight, so
    /// that every sample both sees through and scatters.
    pub forced_first: bool,
    pub camera: Camera,
    pub environment: Environment,
    /// Whether camera rays that escape see the environment and its map (as a backdrop).
    /// Without, the film holds the volume's light alone over a transparent background,
    /// premultiplied by its alpha (1 − the camera ray's transmittance), ready to composite
    /// over a plate: `rgb + (1 − alpha) · plate`. The environment still lights the volume.
    pub camera_sees_environment: bool,
    /// Exact colour in grey media ([`crate::colour`]): where every instance's extinction and
    /// albedo are grey, each light's and flame's spectrum is integrated exactly against the
    /// colour-matching functions instead of estimated from the path's wavelengths (with
    /// `N` ≥ 4; one wavelength keeps the spectral estimate). No effect on chromatic media.
    pub exact_colour: bool,
    pub sun: Option<Sun>,
    /// Point and spherical lights.
    pub lights: Vec<PointLight>,
    /// Equi-angular sampling towards the point and sphere lights (Kulla & Fajardo 2012),
    /// MIS-combined with distance sampling: needs regular tracking, which has the PDF.
    pub equiangular: bool,
    /// A lat-long environment map, added to `environment`: sampled by next-event
    /// estimation and by the phase function, combined by the balance heuristic.
    pub env_map: Option<&'a EnvMap>,
    /// The depth of the CG the volume is composited into: camera rays end there
    /// ([`crate::holdout`]). Needs `camera_sees_environment` false (the plate is the
    /// background).
    pub holdout: Option<&'a Holdout>,
    /// The light group of the environment, the sun and each point and sphere light, for
    /// the light-group AOVs ([`Settings::light_groups`] keeps them).
    pub light_groups: LightGroups,
}

/// A scene the renderer cannot render as asked.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SceneError {
    #[error("the scene has no volume")]
    NoVolume,
    #[error(
        "motion blur renders one volume instance; Eulerian blur with delta tracking only \
         (its back-advected field has no exact per-cell integral), time-resolved voxels with \
         every tracker"
    )]
    MotionBlurUnsupported,
    #[error(
        "the extinction varies with wavelength (chromatic medium): spectral tracking and \
         hero-wavelength MIS render one volume instance"
    )]
    ChromaticManyInstances,
    #[error(
        "hero-wavelength MIS under delta tracking weighs each wavelength by its extinction \
         over the hero's: sigma_t must be > 0 at every wavelength (360-830 nm); use spectral \
         tracking (render.spectral = history) or regular tracking"
    )]
    HeroMisZeroExtinction,
    #[error("regular tracking needs the voxel walk (Instance::voxels)")]
    NoVoxelWalk,
    #[error(
        "regular tracking (and so chromatic media and equi-angular sampling) renders one \
         volume instance; several overlapping instances need delta tracking"
    )]
    RegularManyInstances,
    #[error(
        "equi-angular sampling is MIS-combined with distance sampling, whose PDF only regular \
         tracking has: use tracking = regular (and no emission)"
    )]
    EquiAngularNeedsRegular,
    #[error(
        "the collision, nee and fnee emission estimators gather emission by delta tracking: \
         use tracking = delta, or a line estimator (line, line_nee, line_fnee) with regular \
         tracking"
    )]
    EmissionNeedsDelta,
    #[error(
        "the line emission estimators integrate along regular tracking's flights: use \
         tracking = regular (one volume instance)"
    )]
    LineEmissionNeedsRegular,
    #[error(
        "a holdout composites the volume into a CG plate, which is the background: set \
         environment.visible_to_camera = false (the environment still lights the volume)"
    )]
    HoldoutSeesEnvironment,
    #[error("the light groups name {groups} point and sphere lights; the scene has {lights}")]
    LightGroupCount { groups: usize, lights: usize },
}

impl<W> Scene<'_, W> {
    /// Whether the renderer can render this scene unbiased as asked.
    pub fn check(&self) -> Result<(), SceneError> {
        let first = self.instances.first().ok_or(SceneError::NoVolume)?;
        let emits = self.instances.iter().any(|i| i.medium.emission.is_some());
        // Eulerian blur's back-advected field is not trilinear per cell: no regular tracking.
        let eulerian = self
            .instances
            .iter()
            .any(|i| matches!(i.motion, Some(Motion::Eulerian(_))));
        if self.instances.iter().any(|i| i.motion.is_some())
            && (self.instances.len() > 1 || (eulerian && self.tracking != Tracking::DeltaRatio))
        {
            return Err(SceneError::MotionBlurUnsupported);
        }
        if self.tracking == Tracking::Regular {
            if self.instances.len() > 1 {
                return Err(SceneError::RegularManyInstances);
            }
            if first.voxels.is_none() {
                return Err(SceneError::NoVoxelWalk);
            }
        }
        if emits {
            use EmissionEstimator::*;
            let regular = self.tracking == Tracking::Regular;
            match self.emission {
                Collision | Nee | Fnee if regular => return Err(SceneError::EmissionNeedsDelta),
                Line | LineNee | LineFnee if !regular => {
                    return Err(SceneError::LineEmissionNeedsRegular)
                }
                _ => {}
            }
        }
        if self.light_groups.lights() != self.lights.len() {
            return Err(SceneError::LightGroupCount {
                groups: self.light_groups.lights(),
                lights: self.lights.len(),
            });
        }
        if self.holdout.is_some() && self.camera_sees_environment {
            return Err(SceneError::HoldoutSeesEnvironment);
        }
        if self.equiangular && (self.tracking != Tracking::Regular || emits) {
            return Err(SceneError::EquiAngularNeedsRegular);
        }
        for i in &self.instances {
            if i.medium.chromatic() {
                if self.instances.len() > 1 {
                    return Err(SceneError::ChromaticManyInstances);
                }
                if self.chromatic == ChromaticFlights::HeroMis
                    && self.tracking == Tracking::DeltaRatio
                    && i.medium.sigma_t.range().0 <= 0.0
                {
                    return Err(SceneError::HeroMisZeroExtinction);
                }
            }
        }
        Ok(())
    }
}

/// How it is rendered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub seed: u64,
    /// The most scattering events a path's light may have had (0: no limit; Russian
    /// roulette ends paths): a path stops at its collision past them, after the flight
    /// that gathers the light of that many (what Mitsuba's `max_depth` one higher gives,
    /// the camera vertex counted). Until 2026-12-21 it stopped at the last vertex, which
    /// left out that vertex's phase-sampled half of the light MIS weighs against its
    /// next-event estimation (the map, the flames) and the constant sky's single
    /// scattering, which only escapes reach.
    pub max_depth: u32,
    /// Bounces before Russian roulette starts.
    pub rr_depth: u32,
    /// What a real collision does with the medium's absorption (delta tracking's grey and
    /// hero-MIS paths, and regular tracking; spectral tracking samples its own events).
    pub absorption: Absorption,
    /// The pixel filter.
    pub filter: Filter,
    /// Shutter open and close times: each path gets a time drawn uniformly between them
    /// (static volumes ignore it). Equal times: every path at that instant.
    pub shutter: (f32, f32),
    /// Render only the pixels `[x0, y0, x1, y1)` of the `width × height` frame (`None`: all
    /// of them). Every pixel draws from its own streams, so a crop's pixels are the full
    /// render's, bit for bit.
    pub crop: Option<[u32; 4]>,
    /// Keep each light group's part of the radiance on the film (the scene's
    /// [`LightGroups`]), for the light-group AOVs.
    pub light_groups: bool,
    /// Keep the parts of the radiance that scattered once (`direct`) and more than once
    /// (`indirect`) on the film, for the scattering AOVs ([`SCATTERING_AOVS`]).
    pub scattering: bool,
    /// Deep output: the film keeps each pixel's light and opacity in this many slabs of
    /// camera depth over the volumes ([`crate::deep`]; 0: none, at most
    /// [`DeepSlabs::MAX`](crate::deep::DeepSlabs::MAX)).
    pub deep: u32,
}

/// The names of the scattering AOVs ([`Settings::scattering`]): light that scattered once
/// on its way to the eye, and light that scattered more often.
pub const SCATTERING_AOVS: [&str; 2] = ["direct", "indirect"];

/// The scattering AOVs a render writes: [`SCATTERING_AOVS`] when `kept`, else none.
pub fn scattering_aovs(kept: bool) -> &'static [&'static str] {
    if kept {
        &SCATTERING_AOVS
    } else {
        &[]
    }
}

/// The deep slabs of a render of `scene` with `count` of them: over the camera depths of the
/// instances' grids (each grid's box of active bricks, a voxel wider on every side; density moved
/// beyond it by motion blur goes to the last or first slab).
pub fn deep_slabs<W>(scene: &Scene<'_, W>, count: u32) -> crate::deep::DeepSlabs {
    let bounds: Vec<(glam::DVec3, glam::DVec3)> = scene
        .instances
        .iter()
        .filter_map(|inst| {
            let c = inst.volume.reference()?;
            let (lo, hi) = c.voxel_bounds()?;
            let (lo, hi) = (lo.as_dvec3() - 1.0, hi.as_dvec3() + 1.0);
            let (mut a, mut b) = (glam::DVec3::INFINITY, glam::DVec3::NEG_INFINITY);
            for p in crate::deep::corners(lo, hi) {
                let w = c.transform().index_to_world(p);
                a = a.min(w);
                b = b.max(w);
            }
            Some((a, b))
        })
        .collect();
    crate::deep::DeepSlabs::over(&scene.camera, &bounds, count)
}

impl Settings {
    /// The window rendered: the crop, or the whole frame.
    pub fn window(&self) -> [u32; 4] {
        self.crop.unwrap_or([0, 0, self.width, self.height])
    }
}

/// What a real collision does with the albedo α = σ_s/σ_t.
///
/// Both are unbiased estimators of the same radiance. `Weight` scatters every collision
/// and multiplies the throughput by α, leaving the path's end to throughput Russian
/// roulette after `rr_depth`. `Event` plays Russian roulette on α at the collision itself,
/// before its next-event estimation: the path survives with probability
/// q = Σ_j α_j T_j / Σ_j T_j (T_j its throughput at wavelength j, MIS weights included; α for
/// a grey medium) and carries 1/q. These are the non-analog ("implicit capture") and the
/// analog treatments of absorption that Novák et al. survey ("Monte Carlo Methods for
/// Volumetric Light Transport Simulation", EG STAR 2018): the analog one ends σ_a/σ_t of
/// the real collisions, as spectral tracking's absorption event does \[KHLN17\], and
/// spends no shadow rays or flights on paths the medium absorbs. BENCHMARKS.md measures
/// where each wins.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Absorption {
    /// Scatter with α as weight.
    #[default]
    Weight,
    /// End the path with probability 1 − q before the vertex's light sampling.
    Event,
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
    /// The farthest a sample lands from its pixel's centre on either axis, in pixels.
    pub fn radius(&self) -> f32 {
        match *self {
            Filter::Box => 0.5,
            Filter::Gaussian { sigma } => 3.0 * sigma,
        }
    }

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
    /// Density lookups: flights, shadow rays and emission gathering alike.
    pub lookups: u64,
    /// Null collisions of the paths' free flights (shadow rays' tentative collisions are
    /// not counted). A forced camera ray counts every tentative collision of its walk but
    /// the vertex it keeps.
    pub null_collisions: u64,
    /// Samples dropped because they were not finite (should stay 0).
    pub non_finite: u64,
    /// Wavelengths spectral tracking's Russian roulette dropped from paths.
    pub wavelengths_dropped: u64,
}

impl Stats {
    /// Adds another render's counts.
    pub fn add(&mut self, o: &Stats) {
        self.paths += o.paths;
        self.lookups += o.lookups;
        self.null_collisions += o.null_collisions;
        self.non_finite += o.non_finite;
        self.wavelengths_dropped += o.wavelengths_dropped;
    }
}

/// Renders `scene` with `N` wavelengths per path; `progress` is called with each finished row.
pub fn render<W: MajorantWalk + Sync, const N: usize>(
    scene: &Scene<'_, W>,
    settings: &Settings,
    progress: &(dyn Fn() + Sync),
) -> Result<(Film, Stats), SceneError> {
    let go_on = || {
        progress();
        true
    };
    render_rows::<W, N>(scene, settings, &|_| true, &go_on, None)
}

/// Snapshots of a render as it goes: once `every` has passed since the render began or the
/// last snapshot, the film so far goes to `write`. A render of a fixed sample count offers
/// the rows done so far, on the thread that finished the row then (the others render on):
/// a render cut short, which a process killed outright (SIGKILL, a crash, a node lost)
/// leaves behind to be finished ([`render_rows`]). A progressive render offers its passes
/// so far between two passes ([`render_for`], [`crate::adaptive::render_adaptive`]): a
/// whole image with fewer samples.
pub struct Checkpoints<'a> {
    pub every: std::time::Duration,
    pub write: &'a (dyn Fn(Film) + Sync),
}

impl Checkpoints<'_> {
    /// Writes `film()` when a snapshot is due, `last` being when the last one was written
    /// (or the render began); the clock restarts once it is written, so that a slow write
    /// does not make the next one due at once.
    pub(crate) fn offer(&self, last: &mut std::time::Instant, film: impl FnOnce() -> Film) {
        if last.elapsed() >= self.every {
            (self.write)(film());
            *last = std::time::Instant::now();
        }
    }
}

/// Renders, with `settings.spp` samples each, the pixels of the window that `todo` picks
/// (by their index in the window, rows from the top, asked as each pixel's turn comes),
/// row by row. `go_on` is called with each finished row and says whether to go on: once
/// it says no, the rows not yet begun are left out, their pixels at 0 samples. An
/// interrupt ends the render after the rows in hand, or, when `todo` says no from then on,
/// after the pixels in hand.
///
/// Every pixel draws from its own streams, so a pixel rendered here is the whole render's,
/// bit for bit: a render cut short is finished by rendering the pixels it left out, and
/// the two together are the render that was not cut.
///
/// `checkpoints`, when given, get snapshots of the film as it fills ([`Checkpoints`]).
pub fn render_rows<W: MajorantWalk + Sync, const N: usize>(
    scene: &Scene<'_, W>,
    settings: &Settings,
    todo: &(dyn Fn(usize) -> bool + Sync),
    go_on: &(dyn Fn() -> bool + Sync),
    checkpoints: Option<&Checkpoints<'_>>,
) -> Result<(Film, Stats), SceneError> {
    scene.check()?;
    let first = |i: usize| todo(i).then_some(0);
    Ok(render_pass::<W, N>(
        scene,
        settings,
        0,
        &first,
        go_on,
        checkpoints,
    ))
}

/// Renders passes of `settings.spp` samples per pixel until `limit` would be exceeded (at
/// least one pass), summing them into one film: progressive rendering for a time budget.
/// `progress` gets the seconds spent after each pass and says whether to go on: `false`
/// ends the render there (an interrupt), with the passes done. Pass `p` draws from its own
/// streams, so its samples are independent of every other pass's. `checkpoints`, when
/// given, get the passes so far between two passes as they fall due.
pub fn render_for<W: MajorantWalk + Sync, const N: usize>(
    scene: &Scene<'_, W>,
    settings: &Settings,
    limit: std::time::Duration,
    progress: &dyn Fn(f64) -> bool,
    checkpoints: Option<&Checkpoints<'_>>,
) -> Result<(Film, Stats, u32), SceneError> {
    scene.check()?;
    let start = std::time::Instant::now();
    let mut last_checkpoint = start;
    let all = |_: usize| Some(0);
    let (mut film, mut stats) = render_pass::<W, N>(scene, settings, 0, &all, &|| true, None);
    let mut passes = 1u32;
    let mut go_on = progress(start.elapsed().as_secs_f64());
    loop {
        let spent = start.elapsed();
        // The next pass would take about as long as the mean pass so far.
        if !go_on || spent + spent / passes > limit {
            break;
        }
        if let Some(c) = checkpoints {
            c.offer(&mut last_checkpoint, || film.clone());
        }
        let first = passes * settings.spp;
        let (f, s) = render_pass::<W, N>(scene, settings, passes, &|_| Some(first), &|| true, None);
        film.add(&f);
        stats.add(&s);
        passes += 1;
        go_on = progress(start.elapsed().as_secs_f64());
    }
    Ok((film, stats, passes))
}

/// The base-2 radical inverse of `n` (van der Corput): any prefix of 2^k indices is
/// stratified over [0, 1).
fn radical_inverse(n: u32) -> f32 {
    (f64::from(n.reverse_bits()) / 4_294_967_296.0) as f32
}

/// One pass: `settings.spp` samples in each pixel of the window, from the streams of pass
/// `pass`. `first(i)` is the index among its pixel's samples of window pixel `i`'s first
/// sample in this pass (its hero wavelengths continue that pixel's stratified sequence), or
/// `None` to leave the pixel out (adaptive sampling); a pass of the whole image at the same
/// point of every pixel gives `|_| Some(pass * spp)`. `go_on` is called with each finished
/// row: once it returns `false`, rows not yet begun are left out ([`render_rows`]).
/// `checkpoints`, when given, get the film of the rows done so far as they fall due.
pub(crate) fn render_pass<W: MajorantWalk + Sync, const N: usize>(
    scene: &Scene<'_, W>,
    settings: &Settings,
    pass: u32,
    first: &(dyn Fn(usize) -> Option<u32> + Sync),
    go_on: &(dyn Fn() -> bool + Sync),
    checkpoints: Option<&Checkpoints<'_>>,
) -> (Film, Stats) {
    let (wd, ht) = (settings.width, settings.height);
    let window = settings.window();
    let [x0, y0, x1, y1] = window;
    let cols = (x1 - x0) as usize;
    let seed = settings
        .seed
        .wrapping_add(u64::from(pass).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let (open, close) = settings.shutter;
    type Row = (
        Vec<[f64; 3]>,
        Vec<[f64; 3]>,
        Vec<f64>,
        Vec<f64>,
        Vec<f64>,
        Vec<u32>,
        Vec<[f64; 3]>,
        (Vec<u32>, Vec<crate::deep::DeepBin>),
        Stats,
    );
    // Each pixel's sums of its named parts, `parts` of them: the light groups' when kept,
    // then the scattering AOVs' when kept.
    let groups = if settings.light_groups {
        scene.light_groups.len()
    } else {
        0
    };
    let part_names: Vec<String> = scene.light_groups.names()[..groups]
        .iter()
        .cloned()
        .chain(
            scattering_aovs(settings.scattering)
                .iter()
                .map(|n| n.to_string()),
        )
        .collect();
    let parts = part_names.len();
    let deep = (settings.deep > 0).then(|| deep_slabs(scene, settings.deep));
    let stopped = std::sync::atomic::AtomicBool::new(false);
    // Each row's sums once it is done, so that a checkpoint sees the rows done so far.
    let rows: Vec<std::sync::OnceLock<Row>> = (y0..y1).map(|_| Default::default()).collect();
    // The rows done so far, as a film.
    let film_of_rows = || {
        // The rows done as this begins, read once: a row another thread finishes meanwhile
        // is in neither the flat sums nor the deep slabs (until 2026-12-22 the deep slabs
        // were read first, so a checkpoint could hold a row's samples without its slabs).
        let done: Vec<Option<&Row>> = rows.iter().map(std::sync::OnceLock::get).collect();
        let mut film = Film::window([wd, ht], window);
        if parts > 0 {
            film.parts = vec![[0.0; 3]; film.xyz.len() * parts];
            film.part_names = part_names.clone();
        }
        film.camera = Some(scene.camera);
        film.transparent = !scene.camera_sees_environment;
        film.deep = deep.map(|sl| crate::deep::DeepFilm::new(sl, film.xyz.len()));
        if let Some(d) = &mut film.deep {
            // Each row's slabs after those of the rows above (a row not done has none).
            for (y, row) in done.iter().enumerate() {
                let o = y * cols;
                let slabs = row.map(|r| &r.7);
                for i in 0..cols {
                    let n = slabs.map_or(0, |(counts, _)| counts[i]);
                    d.offsets[o + i + 1] = d.offsets[o + i] + n;
                }
                if let Some((_, bins)) = slabs {
                    d.bins.extend_from_slice(bins);
                }
            }
        }
        let mut stats = Stats::default();
        for (y, row) in done.iter().enumerate() {
            let Some((xyz, exyz, tr, y2, cost, taken, sums, _, st)) = row else {
                continue;
            };
            let o = y * cols;
            film.xyz[o..o + cols].copy_from_slice(xyz);
            film.emission[o..o + cols].copy_from_slice(exyz);
            film.transmittance[o..o + cols].copy_from_slice(tr);
            film.y_squared[o..o + cols].copy_from_slice(y2);
            film.lookups[o..o + cols].copy_from_slice(cost);
            film.samples[o..o + cols].copy_from_slice(taken);
            film.parts[o * parts..(o + cols) * parts].copy_from_slice(sums);
            stats.add(st);
        }
        (film, stats)
    };
    let last_checkpoint = std::sync::Mutex::new(std::time::Instant::now());
    (y0..y1).into_par_iter().for_each(|y| {
        // A row not begun before the stop is left out (its slot stays empty: 0 samples).
        if stopped.load(std::sync::atomic::Ordering::Relaxed) {
            return;
        }
        let mut xyz = vec![[0.0f64; 3]; cols];
        let mut exyz = vec![[0.0f64; 3]; cols];
        let mut tr = vec![0.0f64; cols];
        let mut y2 = vec![0.0f64; cols];
        let mut taken = vec![0u32; cols];
        let mut cost = vec![0.0f64; cols];
        let mut group_sums = vec![[0.0f64; 3]; cols * parts];
        // The row's deep slabs: each path's, each pixel's sums, and the row's.
        let mut deep_path = deep.map(|sl| crate::deep::DeepPath::<N>::new(sl, &scene.camera));
        let mut deep_pixel = deep.map(|sl| crate::deep::DeepPixel::new(&sl));
        let mut deep_row = (
            vec![0u32; if deep.is_some() { cols } else { 0 }],
            Vec::new(),
        );
        let mut st = Stats::default();
        for x in x0..x1 {
            let i = (x - x0) as usize;
            let Some(start) = first((y - y0) as usize * cols + i) else {
                continue;
            };
            taken[i] = settings.spp;
            let lookups_before = st.lookups;
            let pixel = u64::from(y) * u64::from(wd) + u64::from(x);
            let mut rng = Pcg32::new(seed, pixel);
            // The pixel's hero wavelengths are stratified over its samples, across passes
            // too: the van der Corput sequence of the sample index, rotated per pixel.
            let rotation = Pcg32::new(settings.seed, pixel).next_f32();
            for k in 0..settings.spp {
                let n = start + k;
                let w = Wavelengths::<N>::sample((radical_inverse(n) + rotation).fract());
                let (jx, jy) = settings.filter.sample(&mut rng);
                // A lens point only for a lens, so that a pinhole's streams stay as
                // they were.
                let lens = if scene.camera.has_lens() {
                    (f64::from(rng.next_f32()), f64::from(rng.next_f32()))
                } else {
                    (0.0, 0.0)
                };
                let (fx, fy) = (
                    (f64::from(x) + 0.5 + f64::from(jx)) / f64::from(wd),
                    (f64::from(y) + 0.5 + f64::from(jy)) / f64::from(ht),
                );
                let ray = scene.camera.ray_through_lens(fx, fy, lens);
                let far = scene
                    .holdout
                    .map_or(f32::INFINITY, |h| h.far(&scene.camera, fx, fy, &ray));
                // A shutter that is open for a while gives each path its own time.
                let time = if close > open {
                    open + (close - open) * rng.next_f32()
                } else {
                    open
                };
                let k = XyzWeights::new(&w);
                if let Some(d) = &mut deep_path {
                    d.begin(&ray);
                }
                let r = trace(
                    scene,
                    settings,
                    ray,
                    far,
                    time,
                    &w,
                    &k,
                    deep_path.as_mut(),
                    &mut rng,
                    &mut st,
                );
                st.paths += 1;
                let (c, ce) = (k.xyz(&r.l), k.xyz(&r.le));
                let finite = c.iter().chain(&ce).all(|v| v.is_finite());
                if let (Some(d), Some(px)) = (&deep_path, &mut deep_pixel) {
                    px.add(d, &k, finite);
                }
                if finite {
                    for a in 0..3 {
                        xyz[i][a] += f64::from(c[a]);
                        exyz[i][a] += f64::from(ce[a]);
                    }
                    y2[i] += f64::from(c[1]) * f64::from(c[1]);
                    // The parts are finite where the whole is.
                    if parts > 0 {
                        let sums = &mut group_sums[i * parts..(i + 1) * parts];
                        let scattered = r.scattered.iter().take(parts - groups);
                        for (sum, part) in sums
                            .iter_mut()
                            .zip(r.groups[..groups].iter().chain(scattered))
                        {
                            let g = k.xyz(part);
                            for a in 0..3 {
                                sum[a] += f64::from(g[a]);
                            }
                        }
                    }
                } else {
                    st.non_finite += 1;
                }
                tr[i] += f64::from(r.escaped);
            }
            cost[i] = (st.lookups - lookups_before) as f64;
            if let Some(px) = &mut deep_pixel {
                deep_row.0[i] = px.drain_into(&mut deep_row.1);
            }
        }
        if !go_on() {
            stopped.store(true, std::sync::atomic::Ordering::Relaxed);
        }
        let done = (xyz, exyz, tr, y2, cost, taken, group_sums, deep_row, st);
        // Each row is set once, by the one task that renders it.
        let _ = rows[(y - y0) as usize].set(done);
        // A checkpoint when one is due, by the first thread to find it so (the others
        // render on meanwhile).
        if let Some(c) = checkpoints {
            if let Ok(mut last) = last_checkpoint.try_lock() {
                c.offer(&mut last, || film_of_rows().0);
            }
        }
    });
    film_of_rows()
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
