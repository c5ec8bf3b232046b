//! Eulerian motion blur: a cube moving at constant velocity renders to the analytic
//! time-averaged transmittance, and a static shutter renders the static image.

mod common;

use common::{grey, scene, settings, tiles};
use glam::DVec3;
use integrator::camera::Camera;
use integrator::motion::EulerianMotion;
use integrator::render::render;
use volume_core::bounds::CellBounds;
use volume_core::walk::{KdParams, KdTree};
use volume_core::{ChannelKind, Lookup, Volume, VoxelCenter};

#[test]
fn a_cube_at_constant_velocity_averages_its_transmittance_over_the_shutter() {
    // Unit cube of density 1 (σ_t 1.5), velocity 32 voxels per time unit along +y over a
    // margin around it, one time unit per frame: the cube moves 0.5 per frame. Over a
    // shutter of [−0.5, 0.5] frames it sits at y ∈ [s, 1 + s], s = 0.5 dt. A ray along x at
    // y = 0.1 crosses it while s ≤ 0.1, 70% of the shutter: T = 0.7 e^{−1.5} + 0.3.
    let v = Volume::new(
        vec![
            tiles(ChannelKind::Density, 0..8, 0..8, 0..8, |_| [1.0, 0.0, 0.0]),
            tiles(ChannelKind::Velocity, -2..10, -4..12, -2..10, |_| {
                [0.0, 32.0, 0.0]
            }),
        ],
        Lookup::Nearest,
        VoxelCenter::Cell,
    )
    .expect("volume");
    let kd = KdTree::build(&CellBounds::new(&v), KdParams::default());
    let motion = EulerianMotion::new(&v, 0.5, 1.0 / 64.0).expect("velocity");
    let camera = Camera::look_at(
        DVec3::new(-1000.0, 0.1, 0.5),
        DVec3::new(0.5, 0.1, 0.5),
        DVec3::Z,
        1e-6,
        4,
        4,
    )
    .expect("camera");
    let alpha = |shutter: (f32, f32), moving: bool| {
        let mut s = scene(&v, &kd, grey(1.5, 0.5, 0.0), camera, 1.0);
        if moving {
            s.instances[0].motion = Some(&motion);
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
