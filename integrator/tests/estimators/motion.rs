//! Motion blur: a cube moving at constant velocity renders to the analytic time-averaged
//! transmittance, by Eulerian blur and by time-resolved voxels; a static shutter renders the
//! static image, and a time-resolved volume with one sample per voxel renders exactly the
//! static image.

use crate::common;

use common::{camera, grey, scene, settings, tiles, tiles_sized};
use integrator::camera::Camera;
use integrator::motion::{EulerianMotion, Motion};
use integrator::render::render;
use volume_core::bounds::CellBounds;
use volume_core::temporal::{
    advect_channel, advect_channels, AdvectSettings, TemporalChannel, TemporalSet, Tolerance,
};
use volume_core::walk::{KdParams, KdTree};
use volume_core::{ChannelKind, Lookup, Volume, VoxelCenter};

#[test]
fn a_cube_at_constant_velocity_averages_its_transmittance_over_the_shutter() {
    // Unit cube of density 1 (σ_t 1.5), velocity 32 voxels per time unit along +y over a
    // margin around it, one time unit per frame: the cube moves 0.5 per frame. Over a
    // shutter of [−0.5, 0.5] frames it sits at y ∈ [s, 1 + s], s = 0.5 dt. A ray along x at
    // y = 0.1 crosses it while s ≤ 0.1, 70% of the shutter: T = 0.7 e^{−1.5} + 0.3.
    let v = moving_cube();
    let kd = KdTree::build(&CellBounds::new(&v), KdParams::default());
    let motion = EulerianMotion::new(&v, 0.5, 1.0 / 64.0).expect("velocity");
    let camera = camera([-1000.0, 0.1, 0.5], [0.5, 0.1, 0.5], 1e-6, 4, 4);
    let alpha = |shutter: (f32, f32), moving: bool| {
        let mut s = scene(&v, &kd, grey(1.5, 0.5, 0.0), camera, 1.0);
        if moving {
            s.instances[0].motion = Some(Motion::Eulerian(&motion));
        }
        let settings = integrator::render::Settings {
            shutter,
            ..settings(4, 4, 4096, 3, 0)
        };
        let film = render::<_, 4>(&s, &settings, &|| {}).expect("render").0;
        let n: f64 = film.samples.iter().map(|&x| f64::from(x)).sum();
        film.transmittance.iter().sum::<f64>() / n
    };
    let n = 4.0 * 4.0 * 4096.0;
    let check = |got: f64, want: f64, what: &str| {
        let se = (want * (1.0 - want) / n).sqrt();
        assert!(
            (got - want).abs() < 4.0 * se + 1e-3,
            "{what}: T {got} vs {want} (σ̂ {se})"
        );
    };
    let t_in = (-1.5f64).exp();
    check(alpha((-0.5, 0.5), true), 0.7 * t_in + 0.3, "blurred");
    // A closed shutter at the cached frame, or no motion: the static cube.
    check(alpha((0.0, 0.0), true), t_in, "shutter closed");
    check(alpha((-0.5, 0.5), false), t_in, "static volume");
    // Eulerian blur's back-advected field has no exact per-cell integral: regular tracking
    // is refused.
    let grid = volume_core::walk::VoxelGrid::build(&CellBounds::new(&v));
    let mut s = common::with_voxels(scene(&v, &kd, grey(1.5, 0.5, 0.0), camera, 1.0), &grid);
    s.tracking = integrator::render::Tracking::Regular;
    s.instances[0].motion = Some(Motion::Eulerian(&motion));
    assert_eq!(
        s.check(),
        Err(integrator::render::SceneError::MotionBlurUnsupported)
    );
}

/// The moving cube of the Eulerian test.
fn moving_cube() -> Volume {
    Volume::new(
        vec![
            tiles(ChannelKind::Density, 0..8, 0..8, 0..8, |_| [1.0, 0.0, 0.0]),
            tiles(ChannelKind::Velocity, -2..10, -4..12, -2..10, |_| {
                [0.0, 32.0, 0.0]
            }),
        ],
        Lookup::Nearest,
        VoxelCenter::Cell,
    )
    .expect("volume")
}

/// Mean transmittance over a 4×4 film of rays along x at height `y` (4096 spp).
fn film_alpha(
    s: &integrator::render::Scene<'_, KdTree>,
    shutter: (f32, f32),
) -> (f64, integrator::film::Film) {
    let settings = integrator::render::Settings {
        shutter,
        ..settings(4, 4, 4096, 3, 0)
    };
    let film = render::<_, 4>(s, &settings, &|| {}).expect("render").0;
    let n: f64 = film.samples.iter().map(|&x| f64::from(x)).sum();
    (film.transmittance.iter().sum::<f64>() / n, film)
}

fn side_camera(y: f64) -> Camera {
    camera([-1000.0, y, 0.5], [0.5, y, 0.5], 1e-6, 4, 4)
}

#[test]
fn time_resolved_voxels_of_a_cube_at_constant_velocity_average_its_transmittance() {
    // As above with voxels of 1/16, the density advected into per-voxel curves over the
    // shutter (17 sub-frames) and the kd-tree built from their maxima and minima. Nearest
    // lookups: the ray at y = 0.09375 (voxel 1's centre) crosses the cube while s ≤ 0.09375,
    // 68.75% of the shutter. The switch falls on sub-frame 11, and the voxels' curves ramp
    // linearly from 1 there to 0 at sub-frame 12: T(t) = exp(−1.5 ρ(t)) with ρ the curve of
    // the line's voxels (all alike), averaged over the shutter by quadrature — about
    // f e^{−1.5} + 1 − f with f = 0.6875 + 0.03125 (the ramp as half a sub-frame of cover).
    // Delta tracking over the kd-tree, and regular tracking over the voxel walk of the
    // curves at each path's time (exact per path: its spread is the shutter's alone).
    let (v, settings) = (small_cube(&[ChannelKind::Density]), cube_shutter());
    let (tc, report) = advect_channel(&v, ChannelKind::Density, &settings).expect("advect");
    assert!(report.kept_samples < report.raw_samples / 4, "{report:?}");
    let quadrature = 100_000;
    let want = (0..quadrature)
        .map(|k| {
            let t = -0.5 + (k as f32 + 0.5) / quadrature as f32;
            (-1.5 * f64::from(tc.voxel_at(glam::IVec3::new(5, 1, 8), t))).exp()
        })
        .sum::<f64>()
        / f64::from(quadrature);
    let f = 0.6875 + 0.5 / 16.0;
    assert!(
        (want - (f * (-1.5f64).exp() + 1.0 - f)).abs() < 0.02,
        "{want}"
    );
    let set = TemporalSet::from(tc);
    let kd = temporal_kd(&v, &set);
    let voxels = temporal_voxels(&v, &set);
    let n = 4.0 * 4.0 * 4096.0;
    for regular in [false, true] {
        let mut s = scene(&v, &kd, grey(1.5, 0.5, 0.0), side_camera(0.09375), 1.0);
        s.instances[0].motion = Some(Motion::Resolved(&set));
        if regular {
            s = common::with_voxels(s, &voxels);
            s.tracking = integrator::render::Tracking::Regular;
        }
        let (got, _) = film_alpha(&s, (-0.5, 0.5));
        let se = (want * (1.0 - want) / n).sqrt();
        assert!(
            (got - want).abs() < 4.0 * se + 1e-3,
            "regular {regular}: T {got} vs {want} (σ̂ {se})"
        );
    }
}

#[test]
fn a_time_resolved_volume_with_one_sample_per_voxel_renders_the_static_image() {
    let v = moving_cube();
    let kd = KdTree::build(&CellBounds::new(&v), KdParams::default());
    let density = v.channel(ChannelKind::Density).expect("density");
    let tc = TemporalChannel::constant(density, [-0.5, 0.5]).expect("temporal");
    let set = TemporalSet::from(tc);
    let mut s = scene(&v, &kd, grey(1.5, 0.8, 0.3), side_camera(0.3), 1.0);
    let (_, still) = film_alpha(&s, (-0.5, 0.5));
    s.instances[0].motion = Some(Motion::Resolved(&set));
    let (_, resolved) = film_alpha(&s, (-0.5, 0.5));
    assert_eq!(still.transmittance, resolved.transmittance);
    assert_eq!(still.xyz, resolved.xyz);
}

/// A unit cube of voxels 1/16 holding 1 in channels `kinds`, with a velocity of 32 voxels per
/// time unit along +y over a margin around it.
fn small_cube(kinds: &[ChannelKind]) -> Volume {
    let mut channels: Vec<_> = kinds
        .iter()
        .map(|&k| tiles_sized(k, 1.0 / 16.0, 0..2, 0..2, 0..2, |_| [1.0, 0.0, 0.0]))
        .collect();
    channels.push(tiles_sized(
        ChannelKind::Velocity,
        1.0 / 16.0,
        -1..3,
        -2..4,
        -1..3,
        |_| [0.0, 32.0, 0.0],
    ));
    Volume::new(channels, Lookup::Nearest, VoxelCenter::Cell).expect("volume")
}

/// The small cube's advection: shutter [−0.5, 0.5], 17 sub-frames, a frame of one time unit
/// (the cube moves 0.5 a frame), curves within 1e-4.
fn cube_shutter() -> AdvectSettings {
    AdvectSettings {
        shutter: [-0.5, 0.5],
        sub_frames: 17,
        max_step_voxels: 1.0,
        scale: 1.0 / 64.0,
        tolerance: Tolerance {
            absolute: 1e-4,
            relative: 0.0,
        },
    }
}

/// The small cube with density and flame, both resolved over [`cube_shutter`] by
/// `advect_channels`.
fn resolved_emissive_cube() -> (Volume, TemporalSet) {
    let kinds = [ChannelKind::Density, ChannelKind::Flame];
    let v = small_cube(&kinds);
    let (set, _) = advect_channels(&v, &kinds, &cube_shutter(), &|_, _| {}).expect("advect");
    (v, set)
}

/// The voxel walk covering `set`'s channels of `v` at every time (regular tracking).
fn temporal_voxels(v: &Volume, set: &TemporalSet) -> volume_core::walk::VoxelGrid {
    let (max, min) = set.bounds_volumes(v).expect("bounds");
    volume_core::walk::VoxelGrid::build(&CellBounds::over_time(&max, &min))
}

/// The kd-tree bounding `set`'s channels of `v` at every time.
fn temporal_kd(v: &Volume, set: &TemporalSet) -> KdTree {
    let (max, min) = set.bounds_volumes(v).expect("bounds");
    KdTree::build(&CellBounds::over_time(&max, &min), KdParams::default())
}

/// An absorbing, emitting medium (σ_t 1.5 per density unit): flame 1 burns at 2000 K with
/// luminance `intensity` per unit length.
fn burning(albedo: f32, intensity: f32) -> integrator::render::Medium {
    integrator::render::Medium {
        emission: Some(integrator::render::Emission::new(
            intensity, 2000.0, 2000.0, 5.0,
        )),
        ..grey(1.5, albedo, 0.0)
    }
}

#[test]
fn a_moving_flame_emits_its_time_averaged_radiance() {
    // Density ρ(t) = flame φ(t) along the whole ray through the cube (every voxel on the
    // line has the same curve: the motion is along y): a slab of optical depth 1.5 ρ(t)
    // emitting I φ(t) per unit length gives L(t) = I/1.5 · (1 − e^{−1.5 ρ(t)}) with no sky
    // and albedo 0. The film averages it over the shutter; the truth integrates the voxel's
    // curve over the shutter by quadrature. Flame and density are both read at the path's
    // time: a static flame would shine 1.37× brighter over the time the smoke has left.
    // Every estimator: collision gathering under delta tracking, the line estimators under
    // regular tracking (on the curves at the path's time; with albedo 0 the NEE variants
    // check their camera-ray part).
    use integrator::render::{EmissionEstimator as E, Tracking};
    let (v, set) = resolved_emissive_cube();
    let kd = temporal_kd(&v, &set);
    let voxels = temporal_voxels(&v, &set);
    let intensity = 3.0f32;
    let medium = burning(0.0, intensity);
    let moving = Some(Motion::Resolved(&set));
    let emitter =
        integrator::emitters::EmissionSampler::build_moving(&v, &medium, moving).expect("bounds");
    let density = set.get(ChannelKind::Density).expect("density");
    let voxel = glam::IVec3::new(5, 1, 8);
    let n = 100_000;
    let truth = (0..n)
        .map(|k| {
            let t = -0.5 + (k as f32 + 0.5) / n as f32;
            let rho = f64::from(density.voxel_at(voxel, t));
            f64::from(intensity) / 1.5 * (1.0 - (-1.5 * rho).exp())
        })
        .sum::<f64>()
        / f64::from(n);
    for est in [E::Collision, E::Line, E::LineNee, E::LineFnee] {
        let mut s = scene(&v, &kd, medium.clone(), side_camera(0.09375), 0.0);
        s.instances[0].motion = moving;
        s.instances[0].emitter = emitter.as_ref();
        s.emission = est;
        if est != E::Collision {
            s = common::with_voxels(s, &voxels);
            s.tracking = Tracking::Regular;
        }
        let settings = integrator::render::Settings {
            shutter: (-0.5, 0.5),
            crop: None,
            ..settings(4, 4, 4096, 3, 0)
        };
        let film = render::<_, 4>(&s, &settings, &|| {}).expect("render").0;
        let (mean, sd) = common::luminance(&film);
        // Every pixel sees the same line (a 1e-6 field of view): their spread is the noise.
        assert!(
            (mean - truth).abs() < 4.0 * sd / 4.0 + 2e-3 * truth,
            "{est:?}: Y {mean} vs {truth} (pixel σ {sd})"
        );
    }
    assert!(truth > 0.2 && truth < 0.9 * f64::from(intensity) / 1.5 * (1.0 - (-1.5f64).exp()));
}

#[test]
fn next_event_estimation_of_a_moving_flame_agrees_with_collision_gathering() {
    // A scattering, emitting cube moving half its size over the shutter, no sky: emission
    // reaches the camera directly and through scattering. The collision estimator gathers
    // it where paths go; NEE draws points from the emitter, which must cover everywhere the
    // flame goes over the shutter (built from the curves' maxima for time-resolved voxels,
    // spread by the largest displacement for Eulerian blur). Two independent estimators of
    // one image agree within their noise, for both kinds of blur. The camera's line at
    // y = 1.1 lies above the cube as cached: only the moving flame lights it, so an emitter
    // of the static flame alone misses much of what NEE should draw (measured: 20% low).
    use integrator::emitters::EmissionSampler;
    use integrator::render::EmissionEstimator;
    let estimate = |s: &mut integrator::render::Scene<'_, KdTree>, e| {
        s.emission = e;
        let settings = integrator::render::Settings {
            shutter: (-0.5, 0.5),
            crop: None,
            ..settings(4, 4, 8192, 11, 8)
        };
        let film = render::<_, 4>(s, &settings, &|| {}).expect("render").0;
        common::mean_xyz(&film)
    };
    // NEE, collision + FNEE and collision gathering with forced first scattering against
    // collision gathering.
    let all_agree = |s: &mut integrator::render::Scene<'_, KdTree>, what: &str| {
        let collision = estimate(s, EmissionEstimator::Collision);
        for (e, forced, how) in [
            (EmissionEstimator::Nee, false, "NEE"),
            (EmissionEstimator::Fnee, false, "FNEE"),
            (
                EmissionEstimator::Collision,
                true,
                "forced first scattering",
            ),
        ] {
            s.forced_first = forced;
            let other = estimate(s, e);
            s.forced_first = false;
            common::assert_xyz_agree(&collision, &other, &format!("{what}, {how}"));
        }
    };
    let medium = burning(0.8, 3.0);
    // Time-resolved voxels.
    let (v, set) = resolved_emissive_cube();
    let kd = temporal_kd(&v, &set);
    let moving = Some(Motion::Resolved(&set));
    let emitter = EmissionSampler::build_moving(&v, &medium, moving)
        .expect("bounds")
        .expect("emitter");
    let mut s = scene(&v, &kd, medium.clone(), side_camera(1.1), 0.0);
    s.instances[0].motion = moving;
    s.instances[0].emitter = Some(&emitter);
    all_agree(&mut s, "time-resolved voxels");
    // Eulerian blur of the same cube, flame included.
    let mut channels = vec![common::filled(ChannelKind::Flame, 1.0)];
    channels.extend(moving_cube().channels().iter().cloned());
    let v = Volume::new(channels, Lookup::Nearest, VoxelCenter::Cell).expect("volume");
    let kd = KdTree::build(&CellBounds::new(&v), KdParams::default());
    let motion = EulerianMotion::new(&v, 0.5, 1.0 / 64.0).expect("velocity");
    let moving = Some(Motion::Eulerian(&motion));
    let emitter = EmissionSampler::build_moving(&v, &medium, moving)
        .expect("bounds")
        .expect("emitter");
    let mut s = scene(&v, &kd, medium, side_camera(1.1), 0.0);
    s.instances[0].motion = moving;
    s.instances[0].emitter = Some(&emitter);
    all_agree(&mut s, "Eulerian blur");
}

#[test]
fn spectral_tracking_blurs_a_chromatic_moving_cube_like_its_two_states() {
    // The Eulerian cube of the first test with an extinction rising from 0.5 at 400 nm to
    // 3 at 700 nm, a sky of 1: spectral tracking at each path's time. The line at y = 0.1
    // crosses the cube over 70% of the shutter and misses it otherwise; absorbing only
    // (with scattering, light reaching the line would depend on where the cube sits), the
    // blurred image is 0.7 × the static cube's image + 0.3 × the bare sky's, both rendered
    // without motion (independent estimates, per XYZ component).
    use integrator::render::{Coefficient, Medium};
    let v = moving_cube();
    let kd = KdTree::build(&CellBounds::new(&v), KdParams::default());
    let motion = EulerianMotion::new(&v, 0.5, 1.0 / 64.0).expect("velocity");
    let medium = Medium {
        sigma_t: Coefficient::table(&[400.0, 700.0], &[0.5, 3.0]).expect("table"),
        ..grey(1.0, 0.0, 0.0)
    };
    let run = |y: f64, moving: bool, seed: u64| {
        let mut s = scene(
            &v,
            &kd,
            medium.clone(),
            camera([-1000.0, y, 0.5], [0.5, y, 0.5], 1e-6, 4, 4),
            1.0,
        );
        if moving {
            s.instances[0].motion = Some(Motion::Eulerian(&motion));
        }
        let settings = integrator::render::Settings {
            shutter: (-0.5, 0.5),
            crop: None,
            ..settings(4, 4, 4096, seed, 8)
        };
        common::mean_xyz(&render::<_, 4>(&s, &settings, &|| {}).expect("render").0)
    };
    let blurred = run(0.1, true, 5);
    let (on, sky) = (run(0.1, false, 6), run(3.0, false, 7));
    let mix: ([f64; 3], [f64; 3]) = (
        std::array::from_fn(|c| 0.7 * on.0[c] + 0.3 * sky.0[c]),
        std::array::from_fn(|c| ((0.7 * on.1[c]).powi(2) + (0.3 * sky.1[c]).powi(2)).sqrt()),
    );
    common::assert_xyz_agree(&blurred, &mix, "chromatic, blurred");
    // The blur is visible: the static cube alone is darker.
    assert!(on.0[1] < 0.9 * mix.0[1], "{on:?} vs {mix:?}");
}
