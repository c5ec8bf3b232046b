//! `plume bench render` and `plume bench resolution`: rendering at equal error, and cost
//! against resolution.

use std::process::ExitCode;

use super::super::CmdError;

/// The shot at `path` with `sets` applied (`plume bench … --set`), its image `width`
/// pixels wide with the shot's aspect kept, whole and sampled uniformly (a bench measures
/// the full frame, whatever crop or adaptive sampling the shot sets; `bench adaptive`'s rows
/// set their own).
pub(super) fn load_resized(
    path: &std::path::Path,
    sets: &[plume_cli::overrides::Override],
    width: u32,
) -> Result<plume_cli::shot::Shot, CmdError> {
    let mut shot = plume_cli::shot::Shot::load_with(path, sets)?;
    let (w0, h0) = (shot.camera.width, shot.camera.height);
    shot.camera.width = width.max(1);
    shot.camera.height = ((u64::from(width) * u64::from(h0)) / u64::from(w0.max(1))).max(1) as u32;
    shot.camera.crop = None;
    shot.render.noise_threshold = 0.0;
    Ok(shot)
}

pub(super) fn render_efficiency(
    path: &std::path::Path,
    sets: &[plume_cli::overrides::Override],
    spp: u32,
    reference_spp: u32,
    width: u32,
) -> Result<ExitCode, CmdError> {
    use crate::cmd::render::render_film;
    let shot = load_resized(path, sets, width)?;
    // `forced`: delta tracking over the structure with forced first scattering on camera
    // rays; every other row's camera rays analog, whatever the shot sets.
    let with = |tracking: &str, structure: &str, spp: u32, seed: u64| {
        let mut s = shot.clone();
        let forced = tracking == "forced";
        s.render.tracking = if forced { "delta" } else { tracking }.into();
        s.render.camera_rays = if forced { "forced" } else { "analog" }.into();
        s.volume.structure = structure.into();
        s.render.spp = spp;
        s.render.seed = seed;
        s
    };
    let reference = super::reference(
        path,
        &with("delta", "kdtree", reference_spp, 0),
        reference_spp,
    )?;
    println!(
        "{}: {}x{}, {spp} spp against a {reference_spp}-spp reference (delta, kd-tree; {:.1} s; its own RMSE {:.5}); {} threads",
        path.display(),
        shot.camera.width,
        shot.camera.height,
        reference.secs,
        reference.noise_mse.sqrt(),
        rayon::current_num_threads()
    );
    println!(
        "  {:<8} {:<11} {:>8} {:>10} {:>9} {:>10} {:>12} {:>10}",
        "tracking", "structure", "seconds", "M paths/s", "lookups", "RMSE", "RMSE·√s", "efficiency"
    );
    let mut base = None;
    let emissive = shot.emission.is_some();
    for (tracking, structure) in [
        ("delta", "global"),
        ("delta", "supervoxel"),
        ("delta", "kdtree"),
        ("forced", "kdtree"),
        ("regular", "kdtree"),
    ] {
        if emissive && tracking == "regular" {
            // The shot's emission estimator belongs to delta tracking (collision, nee);
            // `bench emission` compares the line estimators of regular tracking.
            continue;
        }
        let r = render_film(path, &with(tracking, structure, spp, 1), false)?;
        let raw = reference.mse(&super::film_rgb(&r.film));
        // Efficiency from the MSE against the truth (less the reference's own) times time.
        let score = reference.less_noise(raw) * r.secs;
        let b = *base.get_or_insert(score);
        let paths = r.stats.paths.max(1) as f64;
        println!(
            "  {:<8} {:<11} {:>8.2} {:>10.2} {:>9.1} {:>10.4} {:>12.5} {:>9.2}x",
            tracking,
            structure,
            r.secs,
            paths / r.secs / 1e6,
            r.stats.lookups as f64 / paths,
            raw.sqrt(),
            raw.sqrt() * r.secs.sqrt(),
            b / score
        );
    }
    println!(
        "  (RMSE: against the reference. efficiency: the first row's MSE·s over the row's, \
         both MSEs less the reference's own; higher is better)"
    );
    Ok(ExitCode::SUCCESS)
}

pub(super) fn resolution(
    path: &std::path::Path,
    sets: &[plume_cli::overrides::Override],
    spp: u32,
    width: u32,
) -> Result<ExitCode, CmdError> {
    use crate::cmd::render::render_film_with;
    use volume_core::{ChannelKind, Volume};
    let mut shot = load_resized(path, sets, width)?;
    shot.render.spp = spp;
    let (base, _) = plume_cli::frame::load_frame(
        &shot.volume.file,
        &crate::cmd::render::frame_settings(&shot.volume),
    )?;
    println!(
        "{}: {}x{}, {spp} spp; extinction channels resampled, 1 = the cache's own grid",
        path.display(),
        shot.camera.width,
        shot.camera.height
    );
    println!(
        "  {:<6} {:>12} {:<8} {:>8} {:>10} {:>12}",
        "scale", "voxels", "tracking", "seconds", "M paths/s", "lookups/path"
    );
    for scale in [0.5, 1.0, 2.0, 4.0] {
        let channels = base
            .channels()
            .iter()
            .filter(|c| matches!(c.kind(), ChannelKind::Density | ChannelKind::Flame))
            .map(|c| {
                if scale == 1.0 {
                    c.clone()
                } else {
                    c.resampled(scale, base.center())
                }
            })
            .collect();
        let v = Volume::new(channels, base.lookup(), base.center())?;
        let voxels = v.active_voxels();
        for tracking in ["delta", "regular"] {
            if tracking == "regular" && shot.emission.is_some() {
                continue;
            }
            let mut s = shot.clone();
            s.render.tracking = tracking.into();
            s.volume.structure = "kdtree".into();
            let r = render_film_with(path, &s, false, Some(v.clone()))?;
            let paths = r.stats.paths.max(1) as f64;
            println!(
                "  {:<6} {:>12} {:<8} {:>8.2} {:>10.2} {:>12.1}",
                scale,
                voxels,
                tracking,
                r.secs,
                paths / r.secs / 1e6,
                r.stats.lookups as f64 / paths
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

pub(super) fn wavelengths(
    path: &std::path::Path,
    sets: &[plume_cli::overrides::Override],
    spp: u32,
    reference_spp: u32,
    width: u32,
    repeat: u32,
) -> Result<ExitCode, CmdError> {
    use crate::cmd::render::render_film;
    let shot = load_resized(path, sets, width)?;
    let with = |n: u32, exact: bool, spp: u32, seed: u64| {
        let mut s = shot.clone();
        s.render.wavelengths = n;
        s.render.exact_colour = exact;
        s.render.spp = spp;
        s.render.seed = seed;
        s
    };
    let reference = super::reference(path, &with(8, true, reference_spp, 0), reference_spp)?;
    println!(
        "{}: {}x{}, {spp} spp against a {reference_spp}-spp reference (N = 8, exact colour; its own RMSE {:.5}); {} threads, fastest of {repeat} interleaved",
        path.display(),
        shot.camera.width,
        shot.camera.height,
        reference.noise_mse.sqrt(),
        rayon::current_num_threads()
    );
    println!(
        "  {:<3} {:<8} {:>9} {:>10} {:>10} {:>12} {:>13} {:>12}",
        "N", "colour", "CPU s", "vs N = 1", "RMSE", "colour RMSE", "RMSE·√CPU s", "efficiency"
    );
    // Efficiency, 1 / (MSE · CPU s), relative to N = 4 with the spectral estimate of colour
    // (the default before exact colour).
    let mut base = None;
    let mut rows = Vec::new();
    let configs = [(1u32, false), (4, false), (4, true), (8, false), (8, true)];
    // The repetitions interleave the configurations, so that a slow spell of the machine
    // does not fall on one row.
    let mut best: Vec<Option<crate::cmd::render::Rendered>> =
        configs.iter().map(|_| None).collect();
    for _ in 0..repeat {
        for ((n, exact), kept) in configs.iter().zip(&mut best) {
            let r = render_film(path, &with(*n, *exact, spp, 1), false)?;
            if kept.as_ref().is_none_or(|b| r.cpu_secs < b.cpu_secs) {
                *kept = Some(r);
            }
        }
    }
    for ((n, exact), r) in configs.into_iter().zip(best) {
        let r = r.ok_or("no render")?;
        let img = super::film_rgb(&r.film);
        let b = *base.get_or_insert(r.cpu_secs);
        let e = super::rmse(&img, &reference.rgb);
        let c = super::colour_rmse(&img, &reference.rgb);
        rows.push((n, exact, r.cpu_secs, r.cpu_secs / b, e, c));
    }
    let eff = |e: f64, secs: f64| 1.0 / (e * e * secs);
    let base_eff = rows
        .iter()
        .find(|r| r.0 == 4 && !r.1)
        .map_or(1.0, |r| eff(r.4, r.2));
    for (n, exact, secs, vs, e, c) in rows {
        println!(
            "  {:<3} {:<8} {:>9.2} {:>9.3}x {:>10.5} {:>12.5} {:>13.5} {:>11.2}x",
            n,
            if exact { "exact" } else { "sampled" },
            secs,
            vs,
            e,
            c,
            e * secs.sqrt(),
            eff(e, secs) / base_eff
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// How many interleaved slices an equal-time comparison renders each configuration in.
const EQUAL_TIME_ROUNDS: u32 = 4;

/// The jackknife standard error (Efron & Stein 1981) of a statistic of `n` independent
/// rounds, from its values `leave_out(k)` over all rounds but round `k`:
/// `√((n − 1)/n · Σ_k (θ_(k) − θ̄)²)`. For a ratio of MSEs such as an equal-time gain,
/// whose heavy-tailed noise no closed form captures.
fn jackknife_gain_se(n: usize, leave_out: impl Fn(usize) -> f64) -> f64 {
    if n < 2 {
        return f64::NAN;
    }
    let theta: Vec<f64> = (0..n).map(leave_out).collect();
    let mean = theta.iter().sum::<f64>() / n as f64;
    let ss: f64 = theta.iter().map(|t| (t - mean).powi(2)).sum();
    ((n - 1) as f64 / n as f64 * ss).sqrt()
}

/// The seed of round `round` of an equal-time comparison of a shot whose seed is
/// `shot_seed`: rounds 1, 2, 3, 4 for seed 1 (the shots' default), the next four for seed
/// 2, and so on, so `--set render.seed=N` repeats a comparison on other random streams.
/// Always in the bottom half of the seed range, below the reference's seeds
/// ([`super::REFERENCE_SEEDS`]).
fn round_seed(shot_seed: u64, round: u32) -> u64 {
    shot_seed
        .saturating_sub(1)
        .wrapping_mul(u64::from(EQUAL_TIME_ROUNDS))
        .wrapping_add(1 + u64::from(round))
        & (u64::MAX >> 1)
}

/// A named edit of a shot: one configuration of an equal-time comparison.
type Config<'a> = (&'a str, &'a dyn Fn(&mut plume_cli::shot::Shot));

/// Renders `shot` progressively for `seconds` under each configuration (a name and an
/// edit of the shot), in [`EQUAL_TIME_ROUNDS`] interleaved slices, and prints its RMSE
/// against the reference (rendered from `reference_of`) with firefly statistics, and its
/// MSE gain at equal time over the first configuration: MSEs less the reference's own,
/// with the gain's jackknife standard error over the slices.
fn equal_time(
    path: &std::path::Path,
    shot: &plume_cli::shot::Shot,
    seconds: f64,
    reference_spp: u32,
    reference_of: &dyn Fn(&mut plume_cli::shot::Shot),
    configs: &[Config<'_>],
) -> Result<(), CmdError> {
    use crate::cmd::render::render_film;
    let mut r = shot.clone();
    reference_of(&mut r);
    let reference = super::reference(path, &r, reference_spp)?;
    println!(
        "{}: {}x{}, {seconds} s each against a {reference_spp}-spp reference ({:.1} s; its own RMSE {:.5}); {} threads",
        path.display(),
        shot.camera.width,
        shot.camera.height,
        reference.secs,
        reference.noise_mse.sqrt(),
        rayon::current_num_threads()
    );
    println!(
        "  {:<32} {:>8} {:>6} {:>10} {:>12} {:>7} {:>12} {:>7} {:>11} {:>7} {:>10} {:>10} {:>12}",
        "configuration",
        "seconds",
        "spp",
        "RMSE",
        "MSE gain",
        "± se",
        "relMSE gain",
        "± se",
        "sRGB gain",
        "± se",
        "p99.9/mean",
        "max/mean",
        "lookups/path"
    );
    let lum = |p: &[f32; 3]| f64::from(0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]);
    // Each configuration renders in interleaved slices, so that the shared machine's slow
    // spells hit every row alike; the slices' films add up. Round k has the same seed in
    // every row, so rows are paired within a round and the rounds are independent.
    let mut rounds: Vec<Vec<integrator::film::Film>> = vec![Vec::new(); configs.len()];
    let mut totals = vec![(0.0f64, integrator::render::Stats::default()); configs.len()];
    for round in 0..EQUAL_TIME_ROUNDS {
        for (((_, edit), films), (secs, stats)) in configs.iter().zip(&mut rounds).zip(&mut totals)
        {
            let mut s = shot.clone();
            edit(&mut s);
            s.render.time_limit = Some(seconds / f64::from(EQUAL_TIME_ROUNDS));
            s.render.spp = 1;
            s.render.seed = round_seed(shot.render.seed, round);
            let r = render_film(path, &s, false)?;
            films.push(r.film);
            *secs += r.secs;
            stats.add(&r.stats);
        }
    }
    // The films of a row's rounds summed, leaving out round `skip` (none: all of them).
    let summed = |films: &[integrator::film::Film], skip: Option<usize>| {
        let mut kept = films
            .iter()
            .enumerate()
            .filter(|(k, _)| Some(*k) != skip)
            .map(|(_, f)| f);
        let mut sum = kept.next().cloned();
        if let Some(s) = sum.as_mut() {
            kept.for_each(|f| s.add(f));
        }
        sum
    };
    use super::Metric;
    let error =
        |m: Metric, film: &integrator::film::Film| reference.error(m, &super::film_rgb(film));
    // A row's error against the truth: against the reference, less the reference's own.
    let true_error = |m: Metric, film: Option<integrator::film::Film>| {
        film.map_or(f64::NAN, |f| reference.less_noise_of(m, error(m, &f)))
    };
    let Some(base) = rounds.first().and_then(|f| summed(f, None)) else {
        return Ok(());
    };
    let base_raw = error(Metric::Mse, &base);
    // Per metric: the baseline's error, and without each round (every row's jackknife).
    let metrics = [Metric::Mse, Metric::RelMse, Metric::SrgbMse];
    let base_error = metrics.map(|m| true_error(m, Some(base.clone())));
    let base_left_out = metrics.map(|m| {
        (0..rounds[0].len())
            .map(|k| true_error(m, summed(&rounds[0], Some(k))))
            .collect::<Vec<f64>>()
    });
    let share = reference.noise_mse / base_raw.max(1e-30);
    if share > 0.5 {
        println!(
            "  warning: the reference's own MSE is {:.0}% of the baseline's; the gains are \
             unreliable: raise --reference-spp",
            100.0 * share
        );
    }
    for (((name, _), films), (secs, stats)) in configs.iter().zip(&rounds).zip(&totals) {
        let Some(film) = summed(films, None) else {
            continue;
        };
        let img = super::film_rgb(&film);
        let raw = error(Metric::Mse, &film);
        // Each metric's gain at equal time over the baseline, and its standard error.
        let gain = |i: usize| {
            let m = metrics[i];
            let se = jackknife_gain_se(base_left_out[i].len(), |k| {
                base_left_out[i][k] / true_error(m, summed(films, Some(k)))
            });
            (base_error[i] / true_error(m, Some(film.clone())), se)
        };
        let ((mse_gain, se), (rel_gain, rel_se), (srgb_gain, srgb_se)) =
            (gain(0), gain(1), gain(2));
        let mut l: Vec<f64> = img.iter().map(lum).collect();
        let mean = l.iter().sum::<f64>() / l.len() as f64;
        l.sort_by(f64::total_cmp);
        let p999 = l[((l.len() as f64 * 0.999) as usize).min(l.len() - 1)];
        println!(
            "  {:<32} {:>8.2} {:>6.0} {:>10.5} {:>11.2}x {:>7.2} {:>11.2}x {:>7.2} {:>10.2}x {:>7.2} {:>10.2} {:>10.2} {:>12.1}",
            name,
            secs,
            // Samples per pixel: the mean, which adaptive sampling varies over the image.
            stats.paths as f64 / film.samples.len().max(1) as f64,
            raw.sqrt(),
            mse_gain,
            se,
            rel_gain,
            rel_se,
            srgb_gain,
            srgb_se,
            p999 / mean,
            l[l.len() - 1] / mean,
            stats.lookups as f64 / stats.paths.max(1) as f64
        );
    }
    println!(
        "  (RMSE: against the reference. MSE gain: the first row's MSE over the row's, at equal \
         time, both less the reference's own; higher is better. relMSE gain: the same for the \
         relative MSE (x − r)² / (r² + 0.01), which weighs dim regions as the bright. sRGB \
         gain: the same for the MSE of the sRGB-encoded values (to first order), what the \
         preview shows. spp: the mean over the pixels. ± se: \
         each gain's jackknife standard error over the {EQUAL_TIME_ROUNDS} rounds)"
    );
    Ok(())
}

/// `base`'s edit of the shot, with forced first scattering on its camera rays.
fn forced_camera(base: &dyn Fn(&mut plume_cli::shot::Shot), s: &mut plume_cli::shot::Shot) {
    base(s);
    s.render.camera_rays = "forced".into();
}

/// `base`'s edit of the shot, with absorption as an event at real collisions (Russian
/// roulette on the albedo) rather than a weight.
fn absorption_events(base: &dyn Fn(&mut plume_cli::shot::Shot), s: &mut plume_cli::shot::Shot) {
    base(s);
    s.render.absorption = "event".into();
}

pub(super) fn emission(
    a: &super::EqualTimeArgs,
    sets: &[plume_cli::overrides::Override],
) -> Result<ExitCode, CmdError> {
    let (path, seconds, reference_spp) = (a.shot.as_path(), a.seconds, a.reference_spp);
    let shot = load_resized(path, sets, a.width)?;
    if shot.emission.is_none() {
        return Err(format!("{}: the shot has no [emission]", path.display()).into());
    }
    // Every row's camera rays analog (what the shot sets aside) but the forced rows'.
    let with = |tracking: &'static str, estimator: &'static str, near: f32| {
        move |s: &mut plume_cli::shot::Shot| {
            s.render.tracking = tracking.into();
            s.render.camera_rays = "analog".into();
            if let Some(e) = &mut s.emission {
                e.estimator = estimator.into();
                e.near_field = near;
            }
        }
    };
    let (nee, nee_near, col, col_fnee, line, line_nee, fnee) = (
        with("delta", "nee", 0.0),
        with("delta", "nee", 1.0),
        with("delta", "collision", 1.0),
        with("delta", "fnee", 1.0),
        with("regular", "line", 1.0),
        with("regular", "line_nee", 1.0),
        with("regular", "line_fnee", 1.0),
    );
    let col_forced = |s: &mut plume_cli::shot::Shot| forced_camera(&col, s);
    let fnee_forced = |s: &mut plume_cli::shot::Shot| forced_camera(&col_fnee, s);
    let fnee_events = |s: &mut plume_cli::shot::Shot| absorption_events(&fnee_forced, s);
    // The shipped estimator first, with analog camera rays: every gain is over it.
    let mut rows: Vec<Config<'_>> = vec![
        ("collision", &col),
        ("collision, forced camera", &col_forced),
        ("collision + FNEE", &col_fnee),
        ("collision + FNEE, forced", &fnee_forced),
        ("FNEE, forced, absorption events", &fnee_events),
        ("point + NEE", &nee),
        ("NEE, near field 1", &nee_near),
    ];
    // Eulerian blur and several volume instances work under delta tracking only: no line
    // estimators, and the reference is collision gathering.
    let delta_only = !shot.instances.is_empty()
        || shot
            .motion_blur
            .as_ref()
            .is_some_and(|mb| mb.mode == "eulerian");
    if !delta_only {
        let regular: [Config<'_>; 3] = [
            ("line", &line),
            ("line + NEE", &line_nee),
            ("line + FNEE", &fnee),
        ];
        rows.extend(regular);
    }
    let reference: &dyn Fn(&mut plume_cli::shot::Shot) = if delta_only { &col } else { &fnee };
    equal_time(path, &shot, seconds, reference_spp, reference, &rows)?;
    Ok(ExitCode::SUCCESS)
}

pub(super) fn adaptive(
    a: &super::EqualTimeArgs,
    sets: &[plume_cli::overrides::Override],
) -> Result<ExitCode, CmdError> {
    let (path, seconds, reference_spp) = (a.shot.as_path(), a.seconds, a.reference_spp);
    let shot = load_resized(path, sets, a.width)?;
    let with = |threshold: f32, min_spp: u32| {
        move |s: &mut plume_cli::shot::Shot| {
            s.render.noise_threshold = threshold;
            s.render.min_spp = min_spp;
        }
    };
    let (uniform, min8, min16, min32, low16) = (
        with(0.0, 16),
        with(0.02, 8),
        with(0.02, 16),
        with(0.02, 32),
        with(0.005, 16),
    );
    let rows: [Config<'_>; 5] = [
        ("uniform", &uniform),
        ("adaptive, min 8 spp", &min8),
        ("adaptive, min 16 spp", &min16),
        ("adaptive, min 32 spp", &min32),
        ("adaptive, min 16, from 0.005", &low16),
    ];
    equal_time(path, &shot, seconds, reference_spp, &uniform, &rows)?;
    Ok(ExitCode::SUCCESS)
}

pub(super) fn chromatic(
    a: &super::EqualTimeArgs,
    sets: &[plume_cli::overrides::Override],
) -> Result<ExitCode, CmdError> {
    let (path, seconds, reference_spp) = (a.shot.as_path(), a.seconds, a.reference_spp);
    let shot = load_resized(path, sets, a.width)?;
    // Analog camera rays on every row but the two forced ones, whatever the shot sets: the
    // rows differ in their tracking alone.
    let with = |tracking: &'static str, spectral: &'static str, n: u32, flight: &'static str| {
        move |s: &mut plume_cli::shot::Shot| {
            s.render.tracking = tracking.into();
            s.render.camera_rays = "analog".into();
            s.render.spectral = spectral.into();
            s.render.wavelengths = n;
            s.render.free_flight = flight.into();
            // Emission under regular tracking is gathered along the flights (the delta
            // tracking estimators collision and nee do not apply there).
            if let Some(e) = s.emission.as_mut().filter(|_| tracking == "regular") {
                e.estimator = "line_nee".into();
            }
        }
    };
    let (single, single_dec, history, history_dec, max) = (
        with("delta", "history", 1, "delta"),
        with("delta", "history", 1, "decomposition"),
        with("delta", "history", 4, "delta"),
        with("delta", "history", 4, "decomposition"),
        with("delta", "max", 4, "delta"),
    );
    // Spectral tracking as the paper gives it: every flight at the majorant of all the
    // path's wavelengths.
    let no_roulette = |s: &mut plume_cli::shot::Shot| {
        history(s);
        s.render.wavelength_roulette = false;
    };
    let history_forced = |s: &mut plume_cli::shot::Shot| forced_camera(&history, s);
    let (hero_delta, hero_dec, hero) = (
        with("delta", "hero", 4, "delta"),
        with("delta", "hero", 4, "decomposition"),
        with("regular", "history", 4, "delta"),
    );
    let hero_forced = |s: &mut plume_cli::shot::Shot| forced_camera(&hero_delta, s);
    let hero_events = |s: &mut plume_cli::shot::Shot| absorption_events(&hero_delta, s);
    let rows: Vec<Config<'_>> = vec![
        // The baseline first: delta tracking with hero wavelengths.
        ("hero MIS, delta tracking", &hero_delta),
        ("hero MIS, decomposition", &hero_dec),
        ("hero MIS, absorption events", &hero_events),
        ("spectral tracking, history", &history),
        ("spectral, no wavelength RR", &no_roulette),
        ("spectral + decomposition", &history_dec),
        ("spectral tracking, max", &max),
        ("delta, one wavelength a path", &single),
        ("decomposition, one wavelength", &single_dec),
        ("hero MIS, regular tracking", &hero),
        ("hero MIS, forced camera", &hero_forced),
        ("spectral, forced camera", &history_forced),
    ];
    equal_time(
        path,
        &shot,
        seconds,
        reference_spp,
        &with("regular", "history", 8, "delta"),
        &rows,
    )?;
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::jackknife_gain_se;

    #[test]
    fn jackknife_of_the_mean_is_the_standard_error() {
        // For the mean the jackknife is exact: s / √n with s the sample standard deviation.
        let x = [0.7f64, 1.9, 1.1, 3.4, 0.2];
        let n = x.len();
        let sum: f64 = x.iter().sum();
        let mean = sum / n as f64;
        let s2 = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        let se = jackknife_gain_se(n, |k| (sum - x[k]) / (n - 1) as f64);
        assert!((se - (s2 / n as f64).sqrt()).abs() < 1e-12, "{se}");
        assert!(jackknife_gain_se(1, |_| 1.0).is_nan());
    }

    #[test]
    fn round_seeds_keep_seed_one_and_never_repeat_across_shot_seeds() {
        use super::{round_seed, EQUAL_TIME_ROUNDS};
        assert_eq!(
            (0..4).map(|r| round_seed(1, r)).collect::<Vec<_>>(),
            [1, 2, 3, 4]
        );
        let mut seen = std::collections::HashSet::new();
        for shot in 1..=5 {
            for r in 0..EQUAL_TIME_ROUNDS {
                assert!(seen.insert(round_seed(shot, r)), "seed {shot}, round {r}");
            }
        }
    }

    #[test]
    fn round_seeds_never_meet_the_references_seeds() {
        use super::super::REFERENCE_SEEDS;
        use super::{round_seed, EQUAL_TIME_ROUNDS};
        // 250 and 251 gave rounds 997-1004, which met the reference's old seeds 1000 and 1001.
        let ends = [0, 1, 250, 251, 1 << 61, 1 << 62, (1 << 63) + 1, u64::MAX];
        for shot in ends.into_iter().chain(1000..1100) {
            for r in 0..EQUAL_TIME_ROUNDS {
                let s = round_seed(shot, r);
                assert!(
                    !REFERENCE_SEEDS.contains(&s),
                    "shot seed {shot}, round {r}: {s}"
                );
            }
        }
    }
}
