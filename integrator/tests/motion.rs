//! Motion blur: a cube moving at constant velocity renders to the analytic time-averaged
//! transmittance, by Eulerian blur and by time-resolved voxels; a static shutter renders the
//! static image, and a time-resolved volume with one sample per voxel renders exactly the
//! static image.

mod common;

use common::{camera, grey, scene, settings, tiles, tiles_sized};
use integrator::camera::Camera;
use integrator::motion::{EulerianMotion, Motion};
use integrator::render::render;
use volume_core::bounds::CellBounds;
use volume_core::temporal::{advect_channel, AdvectSettings, TemporalChannel, Tolerance};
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
    // linearly from 1 there to 0 at sub-frame 12, adding half a sub-frame (1/32) of cover:
    // f = 0.6875 + 0.03125, T = f e^{−1.5} + 1 − f.
    let v = Volume::new(
        vec![
            tiles_sized(ChannelKind::Density, 1.0 / 16.0, 0..2, 0..2, 0..2, |_| {
                [1.0, 0.0, 0.0]
            }),
            tiles_sized(
                ChannelKind::Velocity,
                1.0 / 16.0,
                -1..3,
                -2..4,
                -1..3,
                |_| [0.0, 32.0, 0.0],
            ),
        ],
        Lookup::Nearest,
        VoxelCenter::Cell,
    )
    .expect("volume");
    let settings = AdvectSettings {
        shutter: [-0.5, 0.5],
        sub_frames: 17,
        max_step_voxels: 1.0,
        scale: 1.0 / 64.0,
        tolerance: Tolerance {
            absolute: 1e-4,
            relative: 0.0,
        },
    };
    let (tc, report) = advect_channel(&v, ChannelKind::Density, &settings).expect("advect");
    assert!(report.kept_samples < report.raw_samples / 4, "{report:?}");
    let vol = |c: &volume_core::Channel| {
        Volume::new(vec![c.clone()], Lookup::Nearest, VoxelCenter::Cell).expect("volume")
    };
    let cells = CellBounds::over_time(&vol(tc.max()), &vol(tc.min()));
    let kd = KdTree::build(&cells, KdParams::default());
    let mut s = scene(&v, &kd, grey(1.5, 0.5, 0.0), side_camera(0.09375), 1.0);
    s.instances[0].motion = Some(Motion::Resolved(&tc));
    let n = 4.0 * 4.0 * 4096.0;
    let t_in = (-1.5f64).exp();
    let f = 0.6875 + 0.5 / 16.0;
    let want = f * t_in + 1.0 - f;
    let (got, _) = film_alpha(&s, (-0.5, 0.5));
    let se = (want * (1.0 - want) / n).sqrt();
    assert!(
        (got - want).abs() < 4.0 * se + 1e-3,
        "T {got} vs {want} (σ̂ {se})"
    );
}

#[test]
fn a_time_resolved_volume_with_one_sample_per_voxel_renders_the_static_image() {
    let v = moving_cube();
    let kd = KdTree::build(&CellBounds::new(&v), KdParams::default());
    let density = v.channel(ChannelKind::Density).expect("density");
    let tc = TemporalChannel::constant(density, [-0.5, 0.5]).expect("temporal");
    let mut s = scene(&v, &kd, grey(1.5, 0.8, 0.3), side_camera(0.3), 1.0);
    let (_, still) = film_alpha(&s, (-0.5, 0.5));
    s.instances[0].motion = Some(Motion::Resolved(&tc));
    let (_, resolved) = film_alpha(&s, (-0.5, 0.5));
    assert_eq!(still.transmittance, resolved.transmittance);
    assert_eq!(still.xyz, resolved.xyz);
}
