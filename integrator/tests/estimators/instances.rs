//! Several volume instances: overlapping instances render like one volume holding the sum of
//! their densities, and a collision picks the instance in proportion to its extinction (a
//! mixture of media).

use crate::common;

use common::{assert_xyz_agree, camera, grey, mean_xyz, scene, settings, tiles};
use glam::DVec3;
use integrator::camera::Camera;
use integrator::render::{render, Instance, Scene};
use volume_core::bounds::CellBounds;
use volume_core::walk::{KdParams, KdTree};
use volume_core::{ChannelKind, Lookup, Volume, VoxelCenter};

/// A slab of 8³-voxel tiles of voxel size 1/64, tiles `x0 ..< x1` along x (8 per unit) and
/// `0 ..< 8` along y and z, with density `value(tile x)`.
fn slab(x0: i32, x1: i32, value: impl Fn(i32) -> f32) -> Volume {
    let density = tiles(ChannelKind::Density, x0..x1, 0..8, 0..8, |t| {
        [value(t[0]), 0.0, 0.0]
    });
    Volume::new(vec![density], Lookup::Nearest, VoxelCenter::Cell).expect("volume")
}

/// Two instances, `x` and `y`, of σ_t 3 and g 0.3 with albedos `ax` and `ay`, sky 0.2.
fn two<'a>(
    x: &'a Volume,
    kx: &'a KdTree,
    y: &'a Volume,
    ky: &'a KdTree,
    (ax, ay): (f32, f32),
    camera: Camera,
) -> Scene<'a, KdTree> {
    let mut s = scene(x, kx, grey(3.0, ax, 0.3), camera, 0.2);
    s.instances.push(Instance {
        volume: y,
        walk: ky,
        voxels: None,
        medium: grey(3.0, ay, 0.3),
        emitter: None,
        motion: None,
    });
    s
}

fn kd(v: &Volume) -> KdTree {
    KdTree::build(&CellBounds::new(v), KdParams::default())
}

/// `s` with forced first scattering on its camera rays.
fn forced(s: Scene<'_, KdTree>) -> Scene<'_, KdTree> {
    Scene {
        forced_first: true,
        ..s
    }
}

#[test]
fn overlapping_instances_render_like_their_summed_density() {
    // A: x ∈ [0, 1) density 1, albedo 0.9; B: x ∈ [0.5, 1.5) density 1, albedo 0.5. Their
    // sum: 1 / 2 / 1 over [0, ½), [½, 1), [1, 1.5), and where they overlap a collision is
    // A's or B's with equal odds, so the albedo there is 0.7.
    let a = slab(0, 8, |_| 1.0);
    let b = slab(4, 12, |_| 1.0);
    let sum = slab(0, 12, |x| if (4..8).contains(&x) { 2.0 } else { 1.0 });
    // The summed volume's albedo varies in space, which one grey medium cannot say; so
    // compare with albedo 0.7 everywhere against instances of albedo 0.9 and 0.5 only where
    // the mixture makes them equal: both instances span the same region, [0.5, 1).
    let a2 = slab(4, 8, |_| 1.0);
    let b2 = slab(4, 8, |_| 1.0);
    let sum2 = slab(4, 8, |_| 2.0);
    let (ka, kb, ks, ka2, kb2, ks2) = (kd(&a), kd(&b), kd(&sum), kd(&a2), kd(&b2), kd(&sum2));
    let camera = camera([0.75, -2.0, 0.5], [0.75, 0.5, 0.5], 40.0, 8, 8);
    let sun = integrator::light::Sun::new(DVec3::new(0.5, -0.4, 1.0), 5800.0, 2.0);
    let image = |s: Scene<'_, KdTree>, seed: u64| {
        let s = Scene { sun, ..s };
        render::<_, 4>(&s, &settings(8, 8, 512, seed, 0), &|| {})
            .expect("render")
            .0
    };
    for (what, merged, forced, single) in [
        (
            "partly overlapping, same albedo",
            two(&a, &ka, &b, &kb, (0.8, 0.8), camera),
            forced(two(&a, &ka, &b, &kb, (0.8, 0.8), camera)),
            scene(&sum, &ks, grey(3.0, 0.8, 0.3), camera, 0.2),
        ),
        (
            "coincident, albedo 0.9 and 0.5",
            two(&a2, &ka2, &b2, &kb2, (0.9, 0.5), camera),
            forced(two(&a2, &ka2, &b2, &kb2, (0.9, 0.5), camera)),
            scene(&sum2, &ks2, grey(3.0, 0.7, 0.3), camera, 0.2),
        ),
    ] {
        let one = mean_xyz(&image(single, 2));
        assert_xyz_agree(
            &mean_xyz(&image(merged, 1)),
            &one,
            &format!("{what}: instances vs one volume"),
        );
        // Forced first scattering draws the instance of its vertex as delta tracking does.
        assert_xyz_agree(
            &mean_xyz(&image(forced, 3)),
            &one,
            &format!("{what}: instances, forced first scattering, vs one volume"),
        );
        assert!(one.0[1] > 0.01, "{what}: the image is dark ({:?})", one.0);
    }
}

#[test]
fn regular_tracking_takes_one_instance() {
    let a = slab(0, 8, |_| 1.0);
    let ka = kd(&a);
    let grid = volume_core::walk::VoxelGrid::build(&CellBounds::new(&a));
    let camera = common::along_x();
    let mut s = common::with_voxels(scene(&a, &ka, grey(1.0, 0.5, 0.0), camera, 1.0), &grid);
    s.tracking = integrator::render::Tracking::Regular;
    s.instances.push(Instance {
        volume: &a,
        walk: &ka,
        voxels: Some(&grid),
        medium: grey(1.0, 0.5, 0.0),
        emitter: None,
        motion: None,
    });
    let r = render::<_, 4>(&s, &settings(2, 2, 1, 1, 0), &|| {});
    assert_eq!(
        r.err(),
        Some(integrator::render::SceneError::RegularManyInstances)
    );
}

#[test]
fn a_small_flame_lights_another_instance_alike_for_every_delta_tracking_estimator() {
    // Instance 0: a unit slab of density 1, σ_t 3, albedo 0.9, g 0.3, no emission. Instance
    // 1: a flame block an eighth of a unit on a side (flame 1, density 0.5) beside it at
    // x ∈ [1.125, 1.25). No other light: all the slab shows is the flame's light scattered.
    // Collision gathering and collision + FNEE (whose direction weights are per instance,
    // the flame's emitter being instance 1's) agree with point NEE pixel by pixel: mean
    // difference within 4σ̂ (measured: 5% of the image's mean for FNEE, whose phase weight
    // set to 1 reads twice the light).
    use integrator::render::{Emission, EmissionEstimator as E, Medium};
    let a = slab(0, 8, |_| 1.0);
    let block = |kind, v: f32| tiles(kind, 9..10, 3..5, 3..5, |_| [v, 0.0, 0.0]);
    let channels = vec![
        block(ChannelKind::Density, 0.5),
        block(ChannelKind::Flame, 1.0),
    ];
    let b = Volume::new(channels, Lookup::Nearest, VoxelCenter::Cell).expect("volume");
    let (ka, kb) = (kd(&a), kd(&b));
    let flame = Medium {
        emission: Some(Emission::new(20.0, 1500.0, 3000.0, 5.0)),
        ..grey(3.0, 0.5, 0.3)
    };
    let emitter = integrator::emitters::EmissionSampler::build(&b, &flame).expect("emitter");
    let camera = camera([0.5, -2.0, 0.5], [0.5, 0.5, 0.5], 20.0, 8, 8);
    // Per pixel luminance: the pixels see different depths of the slab, so the estimators
    // are compared pixel by pixel (the differences carry their noise alone).
    let image = |est: E, seed: u64| {
        let mut s = scene(&a, &ka, grey(3.0, 0.9, 0.3), camera, 0.0);
        s.instances.push(Instance {
            volume: &b,
            walk: &kb,
            voxels: None,
            medium: flame.clone(),
            emitter: Some(&emitter),
            motion: None,
        });
        s.emission = est;
        let film = render::<_, 4>(&s, &settings(8, 8, 2048, seed, 0), &|| {})
            .expect("render")
            .0;
        common::pixel_luminance(&film)
    };
    // Point NEE is the least noisy here (the flame is far from every vertex): the reference.
    let nee = image(E::Nee, 1);
    let m0 = nee.iter().sum::<f64>() / 64.0;
    assert!(m0 > 1e-3, "the slab should be lit: {m0}");
    for (est, seed) in [(E::Collision, 2), (E::Fnee, 3)] {
        common::assert_pixels_agree(&image(est, seed), &nee, &format!("{est:?} vs point NEE"));
    }
}
