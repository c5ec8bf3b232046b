//! A depth holdout ends camera rays at the plate's depth, for every tracker: against the
//! slab's analytic opacity and the white furnace (a camera that does not see the sky then
//! sees `L (1 − T)`, and the alpha is `1 − T`, both to the holdout), against a cube cut where
//! the holdout stands, and for emission against the analytic radiance of the chord before it.

use integrator::holdout::{DepthMeasure, Holdout};
use integrator::render::{render, ChromaticFlights, Coefficient, Medium, Scene, Tracking};
use integrator::track::EventProbabilities;
use volume_core::walk::KdTree;
use volume_core::{ChannelKind, Lookup, Volume, VoxelCenter};

use crate::common::{self, along_x, camera, grey, scene, settings, tiles, with_voxels};

const SIZE: u32 = 16;

/// A 16 × 16 depth map: +∞ in the left half, planar depth `z` in the right.
fn right_half_at(z: f32) -> Holdout {
    let depth = (0..SIZE * SIZE)
        .map(|i| {
            if i % SIZE < SIZE / 2 {
                f32::INFINITY
            } else {
                z
            }
        })
        .collect();
    Holdout::new(SIZE, SIZE, depth, DepthMeasure::Planar).expect("holdout")
}

/// The unit cube of density 1 cut to its first `tiles_y` tiles along y (of 8).
fn cube_to(tiles_y: i32) -> Volume {
    Volume::new(
        vec![tiles(ChannelKind::Density, 0..8, 0..tiles_y, 0..8, |_| {
            [1.0, 0.0, 0.0]
        })],
        Lookup::Nearest,
        VoxelCenter::Cell,
    )
    .expect("volume")
}

/// Per pixel: luminance and alpha over its samples.
fn pixels(film: &integrator::film::Film) -> Vec<(f64, f64)> {
    (0..film.xyz.len())
        .map(|i| {
            let n = f64::from(film.samples[i]);
            (film.xyz[i][1] / n, 1.0 - film.transmittance[i] / n)
        })
        .collect()
}

/// Mean and standard error of `f` over the right half's pixels.
fn right_mean(px: &[(f64, f64)], f: impl Fn(&(f64, f64)) -> f64) -> (f64, f64) {
    let v: Vec<f64> = px
        .iter()
        .enumerate()
        .filter(|(i, _)| *i as u32 % SIZE >= SIZE / 2)
        .map(|(_, p)| f(p))
        .collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

#[test]
fn a_holdout_ends_camera_rays_for_every_tracker() {
    // The camera looks along +y at the unit cube of density 1 (σ_t 4, albedo 1) under a sky
    // of luminance 1 it does not see, with a 10° field: every ray enters at planar depth 1.5
    // and leaves at 2.5 through the back face. The right half is held out at planar depth 2:
    // its rays cross half the cube.
    let full = cube_to(8);
    let half = cube_to(4);
    let (kd_full, grid_full) = common::walks(&full);
    let (kd_half, grid_half) = common::walks(&half);
    let holdout = right_half_at(2.0);
    let cam = camera([0.5, -1.5, 0.5], [0.5, 0.5, 0.5], 10.0, SIZE, SIZE);
    let chromatic = Coefficient::table(&[400.0, 700.0], &[8.0, 2.0]).expect("table");
    let spectral = ChromaticFlights::spectral(EventProbabilities::History);
    let grey4 = Coefficient::Constant(4.0);
    let cases = [
        (
            "delta",
            Tracking::DeltaRatio,
            grey4.clone(),
            spectral,
            false,
            false,
        ),
        (
            "delta, forced camera rays",
            Tracking::DeltaRatio,
            grey4.clone(),
            spectral,
            true,
            false,
        ),
        (
            "decomposition",
            Tracking::DeltaRatio,
            grey4.clone(),
            spectral,
            false,
            true,
        ),
        (
            "regular",
            Tracking::Regular,
            grey4.clone(),
            spectral,
            false,
            false,
        ),
        (
            "spectral tracking",
            Tracking::DeltaRatio,
            chromatic.clone(),
            spectral,
            false,
            false,
        ),
        (
            "spectral tracking, forced",
            Tracking::DeltaRatio,
            chromatic.clone(),
            spectral,
            true,
            false,
        ),
        (
            "hero MIS, delta",
            Tracking::DeltaRatio,
            chromatic.clone(),
            ChromaticFlights::HeroMis,
            false,
            false,
        ),
        (
            "hero MIS, regular",
            Tracking::Regular,
            chromatic.clone(),
            spectral,
            false,
            false,
        ),
    ];
    for (what, tracking, sigma_t, flights, forced, decomposition) in cases {
        let make = |volume, kd, grid, holdout| -> Scene<'_, KdTree> {
            with_voxels(
                Scene {
                    tracking,
                    chromatic: flights,
                    forced_first: forced,
                    decomposition,
                    camera_sees_environment: false,
                    holdout,
                    ..scene(
                        volume,
                        kd,
                        Medium {
                            sigma_t: sigma_t.clone(),
                            ..grey(4.0, 1.0, 0.3)
                        },
                        cam,
                        1.0,
                    )
                },
                grid,
            )
        };
        let held = make(&full, &kd_full, &grid_full, Some(&holdout));
        let whole = make(&full, &kd_full, &grid_full, None);
        let cut = make(&half, &kd_half, &grid_half, None);
        let st = settings(SIZE, SIZE, 64, 3, 0);
        let film = |s: &Scene<'_, KdTree>| render::<_, 4>(s, &st, &|| {}).expect("render").0;
        let (a, b) = (film(&held), film(&whole));
        // The left half, where nothing is held out, renders the same samples as without a
        // holdout.
        for i in 0..a.xyz.len() {
            if (i as u32 % SIZE) < SIZE / 2 {
                assert_eq!(a.xyz[i], b.xyz[i], "{what}: pixel {i} changed");
                assert_eq!(a.transmittance[i], b.transmittance[i], "{what}: pixel {i}");
            }
        }
        let (pa, pc) = (pixels(&a), pixels(&film(&cut)));
        for (q, f) in [
            (
                "luminance",
                (|p: &(f64, f64)| p.0) as fn(&(f64, f64)) -> f64,
            ),
            ("alpha", |p: &(f64, f64)| p.1),
        ] {
            let (ma, sa) = right_mean(&pa, f);
            let (mc, sc) = right_mean(&pc, f);
            assert!(
                (ma - mc).abs() < 4.0 * (sa * sa + sc * sc).sqrt() + 1e-3,
                "{what}: the held-out half's {q} {ma} ± {sa} vs the cut cube's {mc} ± {sc}"
            );
        }
        if sigma_t == grey4 {
            // Grey: the alpha is 1 − exp(−4 · 0.5 / cos θ) at each pixel, and the furnace's
            // luminance the same; the held-out half is far from its unclipped 1 − e^{−4}.
            let truth: Vec<f64> = (0..SIZE * SIZE)
                .filter(|i| i % SIZE >= SIZE / 2)
                .map(|i| {
                    let (x, y) = (i % SIZE, i / SIZE);
                    let ray = cam.ray(
                        (f64::from(x) + 0.5) / f64::from(SIZE),
                        (f64::from(y) + 0.5) / f64::from(SIZE),
                    );
                    1.0 - (-2.0 / ray.dir.dot(cam.forward())).exp()
                })
                .collect();
            let truth = truth.iter().sum::<f64>() / truth.len() as f64;
            for (q, f) in [
                (
                    "luminance",
                    (|p: &(f64, f64)| p.0) as fn(&(f64, f64)) -> f64,
                ),
                ("alpha", |p: &(f64, f64)| p.1),
            ] {
                let (m, se) = right_mean(&pa, f);
                assert!(
                    (m - truth).abs() < 4.0 * se + 1e-3,
                    "{what}: the held-out half's {q} {m} ± {se} vs 1 − T = {truth}"
                );
            }
        }
    }
}

#[test]
fn emission_behind_a_holdout_is_not_seen() {
    // The absorbing burning cube seen along x, held out at its middle (planar depth 1000.5
    // from the eye at x = −1000): the radiance of half its chord, scale · (1 − e^{−μ/2}),
    // for every emission estimator.
    let v = common::burning_cube(Lookup::Nearest);
    let (kd, grid) = common::walks(&v);
    let (sigma_t, intensity) = (2.0f32, 3.0f32);
    let mu = f64::from(sigma_t);
    let holdout = Holdout::new(4, 4, vec![1000.5; 16], DepthMeasure::Planar).expect("holdout");
    for (est, forced) in common::EVERY_EMISSION_ESTIMATOR {
        let medium = Medium {
            emission: Some(integrator::render::Emission::new(
                intensity, 2000.0, 2000.0, 5.0,
            )),
            ..grey(sigma_t, 0.0, 0.0)
        };
        let emitter = integrator::emitters::EmissionSampler::build(&v, &medium);
        let mut s =
            common::burning_scene(&v, &kd, &grid, medium, emitter.as_ref(), est, forced, 0.2);
        s.camera_sees_environment = false;
        s.holdout = Some(&holdout);
        let (film, _) = render::<_, 4>(&s, &settings(4, 4, 4096, 8, 0), &|| {}).expect("render");
        let (mean, sd) = common::luminance(&film);
        let truth = 0.5 * f64::from(intensity) / mu * (1.0 - (-mu * 0.5).exp());
        assert!(
            (mean - truth).abs() < 4.0 * sd / 4.0 + 2e-3 * truth,
            "{est:?}, forced {forced}: Y {mean} vs {truth} (pixel σ {sd})"
        );
        let alpha = 1.0 - film.transmittance.iter().sum::<f64>() / (16.0 * 4096.0);
        assert!(
            (alpha - (1.0 - (-mu * 0.5).exp())).abs() < 0.01,
            "{est:?}, forced {forced}: alpha {alpha}"
        );
    }
}

#[test]
fn a_holdout_refuses_a_camera_that_sees_the_sky_and_bad_depths() {
    let v = cube_to(8);
    let (kd, _) = common::walks(&v);
    let holdout = right_half_at(2.0);
    let mut s = scene(&v, &kd, grey(4.0, 1.0, 0.0), along_x(), 1.0);
    s.holdout = Some(&holdout);
    assert_eq!(
        s.check(),
        Err(integrator::render::SceneError::HoldoutSeesEnvironment)
    );
    for (depth, x, y) in [(f32::NAN, 1, 0), (-1.0, 1, 0)] {
        let mut d = vec![1.0; 8];
        d[1] = depth;
        let e = Holdout::new(4, 2, d, DepthMeasure::Distance).expect_err("bad depth");
        assert!(e.to_string().contains(&format!("pixel ({x}, {y})")), "{e}");
    }
    assert!(Holdout::new(4, 2, vec![1.0; 7], DepthMeasure::Planar).is_err());
}
