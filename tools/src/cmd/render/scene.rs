//! A shot made into the integrator's scene and settings, and rendered to a film: one pass,
//! progressive passes under a time limit, or adaptive sampling.

use std::time::Instant;

use glam::DVec3;
use integrator::adaptive::AdaptiveReport;
use integrator::camera::Camera;
use integrator::emitters::EmissionSampler;
use integrator::film::Film;
use integrator::light::{Environment, PointLight, Sun};
use integrator::motion::Motion;
use integrator::phase::HenyeyGreenstein;
use integrator::render::Coefficient;
use integrator::render::{
    render_for, render_rows, Absorption, Checkpoints, ChromaticFlights, Emission,
    EmissionEstimator, EmissionWeight, Filter, Instance, Medium, Scene, Settings, Stats,
    Temperature, Tracking,
};
use integrator::track::{Control, EventProbabilities, Transmittance};
use volume_core::walk::{Structure, VoxelGrid, MAX_COLLISIONS_PER_VOXEL};
use volume_core::{ChannelKind, Mix, Volume};

use super::motion::{cells_over_time, motion_scale, resolve_motion, stored_motion, velocity_of};
use super::volumes::{build_structure, place, volume_of};
use super::CmdError;
use plume_cli::shot::{Shot, VolumeSection};

use super::{bar_or_hidden, cpu_seconds};

/// The shot's emission model.
fn emission_of(e: &plume_cli::shot::EmissionSection) -> Emission {
    let model = if e.model == "physical" {
        Emission::with(
            EmissionWeight::Absorption,
            Temperature::Channel {
                offset: e.temperature_offset,
                scale: e.temperature_scale,
                cutoff: e.temperature_cutoff,
            },
            e.intensity,
            (e.normalize_at > 0.0).then_some(e.normalize_at),
            e.sampling_rate,
        )
    } else {
        Emission::with(
            EmissionWeight::Flame,
            Temperature::FromFlame {
                t_min: e.temperature_min,
                t_max: e.temperature_max,
                cutoff: e.flame_cutoff,
            },
            e.intensity,
            Some(e.temperature_max),
            e.sampling_rate,
        )
    };
    model.with_near_field(e.near_field)
}

/// Refuses an `[emission]` none of whose volumes has the grid it emits from (the flame for
/// Blender's form, the temperature for pbrt's), which would render no fire without a word.
fn emission_channel_of(
    shot_path: &std::path::Path,
    shot: &Shot,
    e: &plume_cli::shot::EmissionSection,
    loaded: &[(Volume, Structure)],
) -> Result<(), CmdError> {
    let kind = if e.model == "physical" {
        ChannelKind::Temperature
    } else {
        ChannelKind::Flame
    };
    if loaded.iter().any(|(v, _)| v.channel(kind).is_some()) {
        return Ok(());
    }
    let files: Vec<String> = std::iter::once(&shot.volume)
        .chain(&shot.instances)
        .zip(loaded)
        .map(|(sec, (v, _))| {
            let have: Vec<&str> = v.channels().iter().map(|c| c.kind().name()).collect();
            format!("{} has {}", sec.file.display(), have.join(", "))
        })
        .collect();
    Err(format!(
        "{}: [emission] (model {}) emits from the {} channel, and no volume has one ({})",
        shot_path.display(),
        e.model,
        kind.name(),
        files.join("; ")
    )
    .into())
}

/// A finished render: the film, its cost, seconds rendering and loading, the structure used.
pub struct Rendered {
    pub film: integrator::film::Film,
    pub stats: Stats,
    pub secs: f64,
    /// CPU seconds of the render, all threads.
    pub cpu_secs: f64,
    pub load: f64,
    pub structure: &'static str,
    /// What adaptive sampling did, when the shot asked for it.
    pub adaptive: Option<integrator::adaptive::AdaptiveReport>,
}

/// Loads the shot's volume and renders it (no files written).
pub fn render_film(
    shot_path: &std::path::Path,
    shot: &Shot,
    progress_bar: bool,
) -> Result<Rendered, CmdError> {
    render_film_with(shot_path, shot, progress_bar, None)
}

/// [`render_film`], with the shot's volume replaced by `volume` when given.
pub fn render_film_with(
    shot_path: &std::path::Path,
    shot: &Shot,
    progress_bar: bool,
    volume: Option<Volume>,
) -> Result<Rendered, CmdError> {
    render_film_of(shot_path, shot, progress_bar, volume, &Rows::default())
}

/// How a render goes: the window's pixels a render of a fixed sample count leaves out
/// (`done`: an earlier render cut short holds them, [`plume_cli::resume`]; a progressive
/// render renders every pixel), and the snapshots it writes as it goes (the rows done so
/// far, or a progressive render's passes so far).
#[derive(Default)]
pub struct Rows<'a> {
    pub done: Option<&'a [bool]>,
    pub checkpoints: Option<Checkpoints<'a>>,
}

/// [`render_film`], as `rows` says.
pub fn render_film_rows(
    shot_path: &std::path::Path,
    shot: &Shot,
    progress_bar: bool,
    rows: &Rows<'_>,
) -> Result<Rendered, CmdError> {
    render_film_of(shot_path, shot, progress_bar, None, rows)
}

fn render_film_of(
    shot_path: &std::path::Path,
    shot: &Shot,
    progress_bar: bool,
    volume: Option<Volume>,
    rows: &Rows<'_>,
) -> Result<Rendered, CmdError> {
    with_scene(shot_path, shot, volume, |scene, settings, loaded| {
        let t = Instant::now();
        let cpu0 = cpu_seconds();
        let (film, stats, adaptive) = render_scene(scene, settings, shot, progress_bar, rows)?;
        Ok(Rendered {
            film,
            stats,
            secs: t.elapsed().as_secs_f64(),
            cpu_secs: cpu_seconds() - cpu0,
            load: loaded.seconds,
            structure: loaded.structure,
            adaptive,
        })
    })
}

/// What loading a shot's scene took.
pub struct Loaded {
    /// Seconds to read the volumes and build their structures.
    pub seconds: f64,
    /// The first volume's majorant structure.
    pub structure: &'static str,
    /// How many volumes.
    pub volumes: usize,
    /// About the most memory the film holds: [`Shot::flat_film_bytes`] and the deep slabs
    /// the volumes can fill ([`integrator::deep::reach`]).
    pub film_bytes: u64,
}

/// Loads the shot's scene, checks it as a render does, and hands it to `then`: every
/// error a render meets before its first sample, without rendering
/// (`plume render --check`), or the render itself ([`render_film`]).
pub fn check_scene(shot_path: &std::path::Path, shot: &Shot) -> Result<Loaded, CmdError> {
    with_scene(shot_path, shot, None, |_, _, loaded| Ok(loaded))
}

/// Loads the shot's scene (the shot's volume replaced by `volume` when given), makes every
/// check a render makes before it samples, and hands the scene to `then`.
fn with_scene<R>(
    shot_path: &std::path::Path,
    shot: &Shot,
    volume: Option<Volume>,
    then: impl FnOnce(&Scene<'_, Structure>, &Settings, Loaded) -> Result<R, CmdError>,
) -> Result<R, CmdError> {
    let t_load = Instant::now();
    let (first, stored) = match volume {
        Some(v) => {
            let v = place(v, &shot.volume, &shot.volume.file)?;
            let kd = shot.kd_params(&shot.volume, &v);
            let s = build_structure(&v, &shot.volume.structure, kd);
            ((v, s), None)
        }
        None => {
            let (v, s, t) = volume_of(shot, &shot.volume)?;
            ((v, s), t)
        }
    };
    let mut loaded = vec![first];
    for i in &shot.instances {
        let (v, s, t) = volume_of(shot, i)?;
        if t.is_some() {
            return Err(format!(
                "{}: {}: only the first volume may be time-resolved",
                shot_path.display(),
                i.file.display()
            )
            .into());
        }
        loaded.push((v, s));
    }
    if let Some(e) = &shot.emission {
        emission_channel_of(shot_path, shot, e, &loaded)?;
    }
    let resolved = match stored {
        Some(tc) => Some(stored_motion(shot_path, shot, tc)?),
        None => resolve_motion(shot_path, shot, &mut loaded[0])?,
    };
    let load = t_load.elapsed().as_secs_f64();
    let c = &shot.camera;
    let camera = Camera::look_at(
        DVec3::from(c.eye),
        DVec3::from(c.look_at),
        DVec3::from(c.up),
        c.fov,
        c.width,
        c.height,
    )
    .and_then(|cam| cam.with_lens(c.aperture_radius, c.focus_distance))
    .and_then(|cam| cam.with_aperture(c.aperture_blades, c.aperture_rotation))
    .and_then(|cam| cam.with_shift(c.shift[0], c.shift[1]))
    .ok_or_else(|| {
        format!(
            "{}: camera: eye equals look_at, or up is parallel to the view",
            shot_path.display()
        )
    })?;
    let sun = match &shot.sun {
        Some(s) => Some(
            Sun::new(DVec3::from(s.direction), s.temperature, s.intensity)
                .ok_or_else(|| format!("{}: sun.direction is zero", shot_path.display()))?
                .with_angular_radius(s.angular_radius.to_radians()),
        ),
        None => None,
    };
    let m = &shot.medium;
    let (sigma_t, albedo) = m
        .coefficients()
        .ok_or_else(|| format!("{}: medium: bad coefficients", shot_path.display()))?;
    let env_map = env_map(shot_path, shot)?;
    let holdout = holdout_of(shot)?;
    let tracking = if shot.render.tracking == "regular" {
        Tracking::Regular
    } else {
        Tracking::DeltaRatio
    };
    // Regular tracking's voxel walk; a time-resolved volume's covers it over the shutter.
    let voxels: Vec<Option<VoxelGrid>> = loaded
        .iter()
        .enumerate()
        .map(|(k, (v, _))| {
            if tracking != Tracking::Regular {
                return Ok(None);
            }
            let set = resolved.as_ref().filter(|_| k == 0);
            Ok(Some(VoxelGrid::build(&cells_over_time(v, set)?)))
        })
        .collect::<Result<_, volume_core::VolumeError>>()
        .map_err(|e| format!("{}: motion_blur: {e}", shot_path.display()))?;
    let media = media_of(shot, sigma_t, albedo);
    let estimator = estimator_of(shot);
    // Eulerian motion blur of the (one) volume over the camera's shutter.
    let motion = match &shot.motion_blur {
        Some(mb) if mb.mode == "eulerian" => {
            let v = &loaded[0].0;
            let vel = velocity_of(shot_path, shot, v)?;
            let reach = c.shutter[0].abs().max(c.shutter[1].abs());
            integrator::motion::EulerianMotion::new(v, reach, motion_scale(vel, mb.time_per_frame))
        }
        _ => None,
    };
    // Only the first volume moves (Scene::check refuses more).
    let first_motion = match (&resolved, &motion) {
        (Some(tc), _) => Some(Motion::Resolved(tc)),
        (None, Some(m)) => Some(Motion::Eulerian(m)),
        (None, None) => None,
    };
    let motion_of = |k: usize| if k == 0 { first_motion } else { None };
    // Where each instance emits, for the next-event estimators (a moving volume's emitter
    // covers where its emission goes over the shutter).
    let emitters: Vec<Option<EmissionSampler>> = loaded
        .iter()
        .zip(&media)
        .enumerate()
        .map(|(k, ((v, _), med))| {
            if matches!(
                estimator,
                EmissionEstimator::Collision | EmissionEstimator::Line
            ) {
                return Ok(None);
            }
            EmissionSampler::build_moving(v, med, motion_of(k))
                .map_err(|e| format!("{}: motion_blur: {e}", shot_path.display()))
        })
        .collect::<Result<_, String>>()?;
    let instances = loaded
        .iter()
        .zip(&voxels)
        .zip(media)
        .zip(&emitters)
        .enumerate()
        .map(
            |(k, ((((volume, structure), voxels), medium), emitter))| Instance {
                volume,
                walk: structure,
                voxels: voxels.as_ref(),
                medium,
                emitter: emitter.as_ref(),
                motion: motion_of(k),
            },
        )
        .collect::<Vec<_>>();
    let scene = Scene {
        instances,
        tracking,
        emission: estimator,
        decomposition: shot.render.free_flight == "decomposition",
        forced_first: shot.render.camera_rays == "forced",
        chromatic: chromatic_of(shot),
        transmittance: transmittance_of(shot),
        camera,
        environment: Environment {
            intensity: shot.environment.intensity,
        },
        camera_sees_environment: shot.environment.visible_to_camera,
        exact_colour: shot.render.exact_colour,
        sun,
        env_map: env_map.as_ref(),
        holdout: holdout.as_ref(),
        light_groups: {
            let g = shot.light_groups();
            // Without the groups' AOVs every volume's emission stays in the emission AOV.
            let volumes = if shot.output.light_groups {
                g.volumes
            } else {
                Vec::new()
            };
            integrator::light_groups::LightGroups::new(g.names, g.sky, g.sun, g.lights)
                .and_then(|l| l.with_volumes(volumes))
                .map_err(|e| format!("{}: {e}", shot_path.display()))?
        },
        equiangular: shot.render.light_sampling == "equiangular",
        lights: shot
            .light
            .iter()
            .map(|l| {
                PointLight::new(
                    DVec3::from(l.position),
                    l.radius,
                    l.temperature,
                    l.intensity,
                )
            })
            .collect(),
    };
    check_collisions(shot_path, shot, &scene, &loaded)?;
    let settings = settings_of(shot);
    scene
        .check()
        .map_err(|e| format!("{}: {e}", shot_path.display()))?;
    let r = &shot.render;
    if r.noise_threshold > 0.0 && r.time_limit.is_none() && r.min_spp > r.spp {
        return Err(format!(
            "{}: render.min_spp ({}) must be at most render.spp ({}), each pixel's most under adaptive sampling",
            shot_path.display(),
            r.min_spp,
            r.spp
        )
        .into());
    }
    // The deep slabs the volumes can fill, now that they are read: a tighter bound than
    // every slab of every pixel, which the check before the load left out.
    let film_bytes = shot.flat_film_bytes()
        + match settings.deep {
            0 => 0,
            _ => {
                let [x0, y0, x1, y1] = settings.window();
                let pixels = u64::from(x1 - x0) * u64::from(y1 - y0);
                let bins = integrator::deep::reach::reach(&scene, &settings);
                integrator::deep::DeepFilm::bytes_for(pixels, bins)
            }
        };
    // (Without deep output the check before the load was this one.)
    if settings.deep > 0 {
        super::check_film_memory(shot_path, shot, film_bytes)?;
    }
    let structure = loaded[0].1.kind();
    let volumes = loaded.len();
    then(
        &scene,
        &settings,
        Loaded {
            seconds: load,
            structure,
            volumes,
            film_bytes,
        },
    )
}

/// Refuses a shot whose extinction (`medium.sigma_t` by the densities, `volume.density_scale`
/// and the smoke and flame weights), or whose emission sampling rate by the flame, makes
/// more than [`MAX_COLLISIONS_PER_VOXEL`] (tentative) collisions a voxel at a volume's
/// peak under delta tracking, whose cost grows with them: such a render would not end.
/// The error gives the figures and the keys.
fn check_collisions(
    shot_path: &std::path::Path,
    shot: &Shot,
    scene: &Scene<'_, Structure>,
    loaded: &[(Volume, Structure)],
) -> Result<(), CmdError> {
    // Regular tracking steps voxel by voxel whatever the extinction.
    if scene.tracking == Tracking::Regular {
        return Ok(());
    }
    let sections = std::iter::once(&shot.volume).chain(&shot.instances);
    for ((sec, instance), (v, s)) in sections.zip(&scene.instances).zip(loaded) {
        let Some(voxel) = v
            .reference()
            .map(|c| c.transform().voxel_size().max_element())
        else {
            continue;
        };
        let m = &instance.medium;
        let extinction = f64::from(m.sigma_t.range().1) * f64::from(s.peak(m.mix)) * voxel;
        let rate = m
            .emission
            .as_ref()
            .map_or(0.0, |e| f64::from(e.sampling_rate));
        let tentative = rate * f64::from(s.peak(Mix::FLAME)) * voxel;
        let (figure, what, keys) = if extinction > tentative {
            (
                extinction,
                "collisions",
                "lower medium.sigma_t, volume.density_scale or medium.smoke_density and \
                 flame_density",
            )
        } else {
            (
                tentative,
                "tentative collisions (emission.sampling_rate by the flame)",
                "lower emission.sampling_rate",
            )
        };
        if figure > MAX_COLLISIONS_PER_VOXEL || figure.is_nan() {
            return Err(format!(
                "{}: {}: {figure:.3e} {what} a voxel at its peak (voxel size {voxel}): over \
                 {MAX_COLLISIONS_PER_VOXEL:e} the render would not end (dense smoke has 1–100): \
                 {keys}",
                shot_path.display(),
                sec.file.display(),
            )
            .into());
        }
    }
    Ok(())
}

/// The volumes' media: `[medium]`'s coefficients `sigma_t` and `albedo`, phase function,
/// channel weights and emission, with each `[volume]` or `[[instance]]`'s overrides (albedo,
/// g, density scale).
fn media_of(shot: &Shot, sigma_t: Coefficient, albedo: Coefficient) -> Vec<Medium> {
    let m = &shot.medium;
    let base = Medium {
        sigma_t,
        albedo,
        phase: HenyeyGreenstein { g: m.g },
        mix: Mix {
            weights: [m.smoke_density, m.flame_density],
        },
        emission: shot.emission.as_ref().map(emission_of),
    };
    let sections: Vec<&VolumeSection> = std::iter::once(&shot.volume)
        .chain(&shot.instances)
        .collect();
    let media: Vec<Medium> = sections
        .iter()
        .map(|sec| Medium {
            albedo: sec
                .albedo
                .as_ref()
                .and_then(|a| a.coefficient(true))
                .unwrap_or_else(|| base.albedo.clone()),
            phase: HenyeyGreenstein {
                g: sec.g.unwrap_or(m.g),
            },
            mix: Mix {
                weights: base.mix.weights.map(|w| w * sec.density_scale),
            },
            ..base.clone()
        })
        .collect();
    media
}

/// `emission.estimator` as the integrator's (collision without emission).
fn estimator_of(shot: &Shot) -> EmissionEstimator {
    match shot.emission.as_ref().map(|e| e.estimator.as_str()) {
        Some("nee") => EmissionEstimator::Nee,
        Some("line") => EmissionEstimator::Line,
        Some("line_nee") => EmissionEstimator::LineNee,
        Some("line_fnee") => EmissionEstimator::LineFnee,
        Some("fnee") => EmissionEstimator::Fnee,
        _ => EmissionEstimator::Collision,
    }
}

/// `render.spectral`: how a chromatic medium's flights are tracked.
fn chromatic_of(shot: &Shot) -> ChromaticFlights {
    match shot.render.spectral.as_str() {
        "hero" => ChromaticFlights::HeroMis,
        p => ChromaticFlights::Spectral {
            events: if p == "max" {
                EventProbabilities::Max
            } else {
                EventProbabilities::History
            },
            roulette: shot.render.wavelength_roulette,
        },
    }
}

/// `render.transmittance`: the shadow rays' estimator under delta tracking.
fn transmittance_of(shot: &Shot) -> Transmittance {
    match shot.render.transmittance.as_str() {
        "residual_minorant" => Transmittance::ResidualRatio(Control::Minorant),
        "residual_mean" => Transmittance::ResidualRatio(Control::Mean),
        "track_length" => Transmittance::TrackLength,
        _ => Transmittance::ResidualRatio(Control::Zero),
    }
}

/// The film's size, pixel filter, shutter and crop, and the sample counts and path settings.
fn settings_of(shot: &Shot) -> Settings {
    let c = &shot.camera;
    let filter = if c.filter == "gaussian" {
        Filter::Gaussian {
            sigma: c.filter_sigma,
        }
    } else {
        Filter::Box
    };
    Settings {
        width: c.width,
        height: c.height,
        spp: shot.render.spp,
        seed: shot.render.seed,
        max_depth: shot.render.max_depth,
        rr_depth: shot.render.rr_depth,
        absorption: if shot.render.absorption == "event" {
            Absorption::Event
        } else {
            Absorption::Weight
        },
        filter,
        shutter: (c.shutter[0], c.shutter[1]),
        crop: c.crop,
        light_groups: shot.output.light_groups,
        scattering: shot.output.scattering,
        deep: shot.deep_slabs(),
    }
}

/// The shot's `[holdout]`: its depth pass read and checked against the camera's frame.
fn holdout_of(shot: &Shot) -> Result<Option<integrator::holdout::Holdout>, CmdError> {
    use integrator::holdout::{DepthMeasure, Holdout};
    let Some(h) = &shot.holdout else {
        return Ok(None);
    };
    let name = h.depth.display();
    let pass = plume_cli::depth_pass::read_depth(&h.depth, &h.channel)
        .map_err(|why| format!("{name} (holdout.depth): {why}"))?;
    let c = &shot.camera;
    if [pass.width, pass.height] != [c.width, c.height] {
        return Err(format!(
            "{name} (holdout.depth): a {}×{} depth pass for a {}×{} frame \
             (camera.width × camera.height): render the plate's depth at the frame's size",
            pass.width, pass.height, c.width, c.height
        )
        .into());
    }
    let measure = match h.measure.as_str() {
        "distance" => DepthMeasure::Distance,
        _ => DepthMeasure::Planar,
    };
    Holdout::new(pass.width, pass.height, pass.depth, measure)
        .map(Some)
        .map_err(|e| format!("{name} (holdout.depth, channel {}): {e}", pass.channel).into())
}

/// The shot's `environment.map`, its negative components refused, or clamped with a
/// warning under `environment.map_clamp_negative`.
fn env_map(
    shot_path: &std::path::Path,
    shot: &Shot,
) -> Result<Option<integrator::envmap::EnvMap>, CmdError> {
    use integrator::envmap::{EnvMap, EnvMapError, Negatives};
    let e = &shot.environment;
    let Some(p) = &e.map else {
        return Ok(None);
    };
    let negatives = if e.map_clamp_negative {
        Negatives::Clamp
    } else {
        Negatives::Refuse
    };
    let name = p.display().to_string();
    let loaded = plume_cli::image::read_linear_rgb(p)
        .map_err(|why| EnvMapError::Read(name.clone(), why))
        .and_then(|image| {
            for note in &image.notes {
                eprintln!("plume: warning: {name}: {note}");
            }
            EnvMap::checked(
                &name,
                image.width,
                image.height,
                image.rgb,
                e.map_intensity,
                negatives,
            )
        });
    match loaded {
        Ok((map, clamped, lowest)) => {
            let map = map.rotated(e.map_rotation);
            if clamped > 0 {
                eprintln!(
                    "plume: warning: {}: clamped the environment map's {clamped} negative \
                     values (the lowest {lowest}) to 0",
                    p.display()
                );
            }
            Ok(Some(map))
        }
        Err(err @ EnvMapError::Negative(..)) => Err(format!(
            "{}: {err}; environment.map_clamp_negative = true clamps them to 0",
            shot_path.display()
        )
        .into()),
        Err(err) => Err(format!("{}: {err}", shot_path.display()).into()),
    }
}

/// Renders `scene` as the shot says: adaptive sampling, progressive passes under
/// `render.time_limit`, or one pass of `render.spp` (row by row until an interrupt, as
/// `rows` says); with a progress bar when `progress_bar`. Adaptive sampling also reports
/// what it did.
fn render_scene(
    scene: &Scene<'_, Structure>,
    settings: &Settings,
    shot: &Shot,
    progress_bar: bool,
    rows: &Rows<'_>,
) -> Result<(Film, Stats, Option<AdaptiveReport>), CmdError> {
    // The volumes are loaded: an interrupt from now on finishes what is in hand. One that
    // came during the load renders nothing: the fixed-sample branch below, whose `todo`
    // then says no to every pixel (a progressive render would render a whole first pass).
    let go = plume_cli::interrupt::begin();
    let c = rows.checkpoints.as_ref();
    Ok(if go && shot.render.noise_threshold > 0.0 {
        let adaptive = integrator::adaptive::Adaptive {
            threshold: shot.render.noise_threshold,
            min_spp: shot.render.min_spp,
        };
        let limit = shot
            .render
            .time_limit
            .map(std::time::Duration::from_secs_f64);
        // The bar counts thousandths: of the pixels converged, or of the time budget.
        let bar = bar_or_hidden(progress_bar, 1000, "render");
        let progress = |f: f64| {
            bar.set_position((f.clamp(0.0, 1.0) * 1000.0) as u64);
            !plume_cli::interrupt::requested()
        };
        use integrator::adaptive::render_adaptive;
        let (film, stats, report) = match shot.render.wavelengths {
            1 => render_adaptive::<_, 1>(scene, settings, &adaptive, limit, &progress, c),
            8 => render_adaptive::<_, 8>(scene, settings, &adaptive, limit, &progress, c),
            _ => render_adaptive::<_, 4>(scene, settings, &adaptive, limit, &progress, c),
        }?;
        bar.finish_and_clear();
        (film, stats, Some(report))
    } else if let Some(limit) = shot.render.time_limit.filter(|_| go) {
        // One sample per pixel per pass, so the budget is met closely.
        let settings = &Settings {
            spp: 1,
            ..*settings
        };
        // Progressive: the bar counts tenths of the time budget.
        let bar = bar_or_hidden(progress_bar, (limit * 10.0).ceil() as u64, "render");
        let progress = |secs: f64| {
            bar.set_position((secs * 10.0) as u64);
            !plume_cli::interrupt::requested()
        };
        let limit = std::time::Duration::from_secs_f64(limit);
        let (film, stats, _passes) = match shot.render.wavelengths {
            1 => render_for::<_, 1>(scene, settings, limit, &progress, c),
            8 => render_for::<_, 8>(scene, settings, limit, &progress, c),
            _ => render_for::<_, 4>(scene, settings, limit, &progress, c),
        }?;
        bar.finish_and_clear();
        (film, stats, None)
    } else {
        let [_, y0, _, y1] = settings.window();
        let bar = bar_or_hidden(progress_bar, u64::from(y1 - y0), "render");
        let go_on = || {
            bar.inc(1);
            !plume_cli::interrupt::requested()
        };
        // An interrupt ends the render after the pixels in hand: the rest of their rows
        // are left out too, and the rows not begun.
        let todo = |i: usize| !plume_cli::interrupt::requested() && rows.done.is_none_or(|d| !d[i]);
        let r = match shot.render.wavelengths {
            1 => render_rows::<_, 1>(scene, settings, &todo, &go_on, c),
            8 => render_rows::<_, 8>(scene, settings, &todo, &go_on, c),
            _ => render_rows::<_, 4>(scene, settings, &todo, &go_on, c),
        }?;
        bar.finish_and_clear();
        (r.0, r.1, None)
    })
}
