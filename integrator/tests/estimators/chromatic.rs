//! Chromatic extinction: hero-wavelength MIS (under regular and delta tracking) and spectral
//! tracking against per-wavelength analytic transmittance through a slab, single-wavelength
//! renders and regular tracking's exact shadow rays; emission in chromatic media by the line
//! estimators against per-wavelength analytic radiance and single-wavelength paths; and the
//! scenes they refuse.

use crate::common;

use common::{
    along_x, assert_xyz_agree, assert_xyz_near, camera, cube, grey, mean_xyz, scene, settings,
    walks, with_voxels,
};
use glam::DVec3;
use integrator::render::{render, Coefficient, Medium, Scene, Tracking};
use integrator::spectrum::{cmf, d65};
use volume_core::{ChannelKind, Lookup, VoxelCenter};

/// XYZ of a D65 sky of luminance 1 seen through a purely absorbing unit chord of density 1
/// and extinction `sigma(λ)`: `∫ D65 e^{−σ} x̄ȳz̄ dλ / ∫ ȳ dλ`.
fn slab_truth(sigma: &Coefficient) -> [f64; 3] {
    let (mut truth, mut y_int) = ([0.0f64; 3], 0.0f64);
    for i in 0..=4700 {
        let nm = 360.0 + 0.1 * i as f32;
        let l = f64::from(d65(nm, 1.0)) * (-f64::from(sigma.at(nm))).exp();
        let c = cmf(nm);
        for a in 0..3 {
            truth[a] += l * f64::from(c[a]);
        }
        y_int += f64::from(c[1]);
    }
    truth.map(|t| t / y_int)
}

/// Extinction per density unit rising from 0.5 at 400 nm to 3 at 700 nm: red is absorbed
/// most, so light through the slab turns blue.
fn chromatic() -> Coefficient {
    Coefficient::table(&[400.0, 700.0], &[0.5, 3.0]).expect("table")
}

#[test]
fn light_through_a_chromatic_absorbing_slab_matches_each_wavelengths_transmittance() {
    // Purely absorbing cube of density 1, chord 1, under a constant D65 sky of luminance 1:
    // L(λ) = D65(λ) · exp(−σ_t(λ)), so XYZ = ∫ L x̄ȳz̄ dλ / ∫ ȳ dλ.
    let v = cube(1.0, 1.0);
    let (kd, voxels) = walks(&v);
    let sigma = chromatic();
    let truth = slab_truth(&sigma);
    for n in [1, 4, 8] {
        let scene = with_voxels(
            Scene {
                tracking: Tracking::Regular,
                ..scene(
                    &v,
                    &kd,
                    Medium {
                        sigma_t: sigma.clone(),
                        ..grey(1.0, 0.0, 0.0)
                    },
                    along_x(),
                    1.0,
                )
            },
            &voxels,
        );
        let s = settings(4, 4, 4096, 11, 0);
        let film = match n {
            1 => render::<_, 1>(&scene, &s, &|| {}),
            4 => render::<_, 4>(&scene, &s, &|| {}),
            _ => render::<_, 8>(&scene, &s, &|| {}),
        }
        .expect("render")
        .0;
        assert_xyz_near(&mean_xyz(&film), &truth, &format!("N {n} vs analytic"));
    }
    // Blue: X (red-weighted) transmitted less than Z.
    assert!(truth[0] < 0.8 * truth[2], "{truth:?}");
}

#[test]
fn hero_mis_agrees_with_single_wavelength_paths_in_a_scattering_chromatic_medium() {
    // Multiple scattering under a sun and sky: N = 4 and 8 (one flight per path, sampled for
    // the hero, MIS over the wavelengths) against N = 1 (every wavelength its own flight).
    let v = cube(1.0, 1.0);
    let (kd, voxels) = walks(&v);
    let camera = camera([0.5, -1.5, 0.5], [0.5, 0.5, 0.5], 40.0, 8, 8);
    let image = |n: usize, seed: u64| {
        let scene = with_voxels(
            Scene {
                tracking: Tracking::Regular,
                sun: integrator::light::Sun::new(DVec3::new(0.3, -0.5, 1.0), 5800.0, 2.0),
                ..scene(
                    &v,
                    &kd,
                    Medium {
                        sigma_t: Coefficient::table(&[400.0, 700.0], &[1.0, 6.0]).expect("table"),
                        albedo: Coefficient::reflectance([0.9, 0.7, 0.5]),
                        ..grey(1.0, 0.0, 0.3)
                    },
                    camera,
                    0.3,
                )
            },
            &voxels,
        );
        let s = settings(8, 8, 1024, seed, 0);
        match n {
            1 => render::<_, 1>(&scene, &s, &|| {}),
            4 => render::<_, 4>(&scene, &s, &|| {}),
            _ => render::<_, 8>(&scene, &s, &|| {}),
        }
        .expect("render")
        .0
    };
    let one = mean_xyz(&image(1, 1));
    for n in [4, 8] {
        assert_xyz_agree(&mean_xyz(&image(n, 2)), &one, &format!("N {n} vs N 1"));
    }
}

#[test]
fn spectral_tracking_matches_the_slab_and_hero_mis_in_a_chromatic_medium() {
    // Delta tracking with spectral tracking (both event-probability choices) and with
    // hero-wavelength MIS over null-scattering PDFs: the absorbing slab's per-wavelength
    // truth, and the scattering cube under a sun against regular tracking with
    // hero-wavelength MIS.
    use integrator::render::ChromaticFlights::{self, HeroMis, Spectral};
    use integrator::track::EventProbabilities as P;
    let v = cube(1.0, 1.0);
    let (kd, voxels) = walks(&v);
    let sigma = chromatic();
    // Spectral tracking as the paper gives it: every flight at all the wavelengths' majorant.
    let paper = Spectral {
        events: P::History,
        roulette: false,
    };
    // Also combined with decomposition tracking: in this homogeneous cube the control
    // carries nearly all of the extinction, so its lookup-free events are what is tested.
    // Forced camera rays ratio-track every wavelength through at the common majorant (the
    // sky then takes each wavelength's weight). Through a thick slab (transmittance e^−4 in
    // the blue to e^−12 in the red) their Russian roulette plays once the largest weight
    // falls below its floor, and must keep the wavelengths' weights in proportion.
    let thick = Coefficient::table(&[400.0, 700.0], &[4.0, 12.0]).expect("table");
    for (sigma, choice, decompose, forced) in [
        (&sigma, ChromaticFlights::spectral(P::Max), false, false),
        (&sigma, ChromaticFlights::spectral(P::History), false, false),
        (&sigma, paper, false, false),
        (&sigma, ChromaticFlights::spectral(P::History), true, false),
        (&sigma, ChromaticFlights::spectral(P::Max), true, false),
        (&sigma, HeroMis, false, false),
        (&sigma, HeroMis, true, false),
        (&sigma, ChromaticFlights::spectral(P::History), false, true),
        (&sigma, HeroMis, false, true),
        (&thick, ChromaticFlights::spectral(P::History), false, true),
        (&thick, HeroMis, false, true),
    ] {
        let mut s = scene(
            &v,
            &kd,
            Medium {
                sigma_t: sigma.clone(),
                ..grey(1.0, 0.0, 0.0)
            },
            along_x(),
            1.0,
        );
        s.chromatic = choice;
        s.decomposition = decompose;
        s.forced_first = forced;
        let film = render::<_, 4>(&s, &settings(4, 4, 4096, 11, 0), &|| {})
            .expect("render")
            .0;
        let thick = std::ptr::eq(sigma, &thick);
        assert_xyz_near(
            &mean_xyz(&film),
            &slab_truth(sigma),
            &format!(
                "{choice:?}, decomposition {decompose}, forced {forced}, thick {thick} vs analytic"
            ),
        );
    }
    let camera = camera([0.5, -1.5, 0.5], [0.5, 0.5, 0.5], 40.0, 8, 8);
    let medium = Medium {
        sigma_t: Coefficient::table(&[400.0, 700.0], &[1.0, 6.0]).expect("table"),
        albedo: Coefficient::reflectance([0.9, 0.7, 0.5]),
        ..grey(1.0, 0.0, 0.3)
    };
    let sun = integrator::light::Sun::new(DVec3::new(0.3, -0.5, 1.0), 5800.0, 2.0);
    let render_stats = |s: Scene<'_, volume_core::walk::KdTree>, seed| {
        let s = Scene { sun, ..s };
        render::<_, 4>(&s, &settings(8, 8, 1024, seed, 0), &|| {}).expect("render")
    };
    let image = |s, seed| render_stats(s, seed).0;
    let hero = mean_xyz(&image(
        with_voxels(
            Scene {
                tracking: Tracking::Regular,
                ..scene(&v, &kd, medium.clone(), camera, 0.3)
            },
            &voxels,
        ),
        1,
    ));
    // Forced camera rays: the first vertex is drawn in proportion to the largest
    // wavelength's collision weight, and every wavelength's weight relative to it goes into
    // the path.
    for (choice, decompose, forced) in [
        (ChromaticFlights::spectral(P::Max), false, false),
        (ChromaticFlights::spectral(P::History), false, false),
        (paper, false, false),
        (ChromaticFlights::spectral(P::History), true, false),
        (HeroMis, false, false),
        (HeroMis, true, false),
        (ChromaticFlights::spectral(P::History), false, true),
        (HeroMis, false, true),
    ] {
        let mut s = scene(&v, &kd, medium.clone(), camera, 0.3);
        s.chromatic = choice;
        s.decomposition = decompose;
        s.forced_first = forced;
        let (film, stats) = render_stats(s, 2);
        assert_xyz_agree(
            &mean_xyz(&film),
            &hero,
            &format!("{choice:?}, decomposition {decompose}, forced {forced} vs hero MIS"),
        );
        // The wavelength roulette is what these renders test: red (σ 6, albedo 0.5) loses
        // weight at every scattering and is dropped from many paths.
        let roulette = matches!(choice, Spectral { roulette: true, .. });
        let dropped = stats.wavelengths_dropped as f64 / stats.paths as f64;
        assert_eq!(
            roulette,
            dropped > 0.05,
            "{choice:?}: {dropped} dropped a path"
        );
    }
}

#[test]
fn every_chromatic_estimators_shadow_rays_agree_in_single_scattering() {
    // One bounce (max depth 1) of sunlight through a chromatic cube seen along one ray, no
    // sky: what reaches the camera is each wavelength's flight to the vertex and its shadow
    // ray to the sun, so the shadow rays' per-wavelength weights (hero-wavelength MIS over
    // null-scattering PDFs, spectral tracking's ratio tracking) are checked against regular
    // tracking's exact transmittance, on a pixel spread that is Monte Carlo noise alone.
    use integrator::render::ChromaticFlights::{self, HeroMis, Spectral};
    use integrator::track::EventProbabilities as P;
    let v = cube(1.0, 1.0);
    let (kd, voxels) = walks(&v);
    let medium = Medium {
        sigma_t: Coefficient::table(&[400.0, 700.0], &[0.5, 5.0]).expect("table"),
        albedo: Coefficient::reflectance([0.6, 0.6, 0.6]),
        ..grey(1.0, 0.0, 0.0)
    };
    let image = |s: Scene<'_, volume_core::walk::KdTree>, seed| {
        let s = Scene {
            sun: integrator::light::Sun::new(DVec3::new(0.2, 0.3, 1.0), 5800.0, 3.0),
            ..s
        };
        mean_xyz(
            &render::<_, 4>(&s, &settings(4, 4, 8192, seed, 1), &|| {})
                .expect("render")
                .0,
        )
    };
    let exact = image(
        with_voxels(
            Scene {
                tracking: Tracking::Regular,
                ..scene(&v, &kd, medium.clone(), along_x(), 0.0)
            },
            &voxels,
        ),
        1,
    );
    let paper = Spectral {
        events: P::History,
        roulette: false,
    };
    for flights in [HeroMis, ChromaticFlights::spectral(P::History), paper] {
        let mut s = scene(&v, &kd, medium.clone(), along_x(), 0.0);
        s.chromatic = flights;
        assert_xyz_agree(&image(s, 2), &exact, &format!("{flights:?} vs regular"));
    }
}

#[test]
fn hero_mis_under_delta_tracking_refuses_an_extinction_that_vanishes_at_some_wavelength() {
    // Its hero's flight would not see the medium another wavelength collides in: refused
    // with its own error, while spectral tracking renders the same medium.
    use integrator::render::{ChromaticFlights, SceneError};
    let v = cube(1.0, 1.0);
    let (kd, _) = walks(&v);
    let medium = Medium {
        sigma_t: Coefficient::table(&[400.0, 700.0], &[0.0, 3.0]).expect("table"),
        ..grey(1.0, 0.5, 0.0)
    };
    let mut s = scene(&v, &kd, medium, along_x(), 1.0);
    s.chromatic = ChromaticFlights::HeroMis;
    let r = render::<_, 4>(&s, &settings(2, 2, 1, 1, 0), &|| {});
    assert_eq!(r.err(), Some(SceneError::HeroMisZeroExtinction));
    s.chromatic = ChromaticFlights::spectral(integrator::track::EventProbabilities::History);
    assert!(render::<_, 4>(&s, &settings(2, 2, 1, 1, 0), &|| {}).is_ok());
}

#[test]
fn emission_through_a_chromatic_absorbing_cube_matches_each_wavelengths_radiance() {
    // Albedo 0, extinction σ(λ) (0.5 at 400 nm to 3 at 700 nm), a constant D65 sky of
    // luminance 0.2, a 2000 K blackbody B̂ of luminance 1, along a chord of 1:
    //  flame weight (ε = flame · I · B̂):  L = (0.5 I B̂ / σ)(1 − e^{−σ}) + sky e^{−σ};
    //  physical (ε = σ_a I B̂):            L = I B̂ (1 − e^{−σ}) + sky e^{−σ}.
    // Each line estimator under regular tracking with hero-wavelength MIS; the collision
    // and NEE estimators under delta tracking with spectral tracking (both probability
    // choices: each collision's emission weighted by the flight's weights so far) and with
    // hero-wavelength MIS (each collision's emission weighted over every wavelength's
    // null-scattering PDF of reaching it).
    use integrator::render::ChromaticFlights;
    use integrator::render::{Emission, EmissionEstimator as E};
    use integrator::spectrum::Blackbody;
    use integrator::track::EventProbabilities as P;
    let v = common::burning_cube(volume_core::Lookup::Nearest);
    let (kd, grid) = walks(&v);
    let (intensity, sky) = (3.0f32, 0.2f32);
    let sigma = chromatic();
    let physical = common::physical_emission(intensity);
    let flame = Emission::new(intensity, 2000.0, 2000.0, 5.0);
    let bb = Blackbody::new(2000.0, 1.0);
    let truth = |physical: bool| {
        let (mut xyz, mut y_int) = ([0.0f64; 3], 0.0f64);
        for i in 0..=4700 {
            let nm = 360.0 + 0.1 * i as f32;
            let s = f64::from(sigma.at(nm));
            let b = f64::from(intensity * bb.at(nm));
            let glow = if physical { b } else { 0.5 * b / s };
            let l = glow * (1.0 - (-s).exp()) + f64::from(d65(nm, sky)) * (-s).exp();
            let c = cmf(nm);
            for a in 0..3 {
                xyz[a] += l * f64::from(c[a]);
            }
            y_int += f64::from(c[1]);
        }
        xyz.map(|t| t / y_int)
    };
    for (what, emission, phys) in [("flame", flame, false), ("physical", physical, true)] {
        let truth = truth(phys);
        // `forced`: forced camera rays, emission gathered with each wavelength's ratio
        // weight.
        for (est, flights, forced) in [
            (E::Line, None, false),
            (E::LineNee, None, false),
            (E::LineFnee, None, false),
            (
                E::Collision,
                Some(ChromaticFlights::spectral(P::History)),
                false,
            ),
            (E::Nee, Some(ChromaticFlights::spectral(P::History)), false),
            (
                E::Collision,
                Some(ChromaticFlights::spectral(P::Max)),
                false,
            ),
            (E::Collision, Some(ChromaticFlights::HeroMis), false),
            (E::Nee, Some(ChromaticFlights::HeroMis), false),
            (
                E::Collision,
                Some(ChromaticFlights::spectral(P::History)),
                true,
            ),
            (E::Collision, Some(ChromaticFlights::HeroMis), true),
        ] {
            let medium = Medium {
                sigma_t: sigma.clone(),
                emission: Some(emission),
                ..grey(1.0, 0.0, 0.0)
            };
            let emitter = integrator::emitters::EmissionSampler::build(&v, &medium);
            let mut s = scene(&v, &kd, medium, along_x(), sky);
            match flights {
                Some(f) => s.chromatic = f,
                None => {
                    s = with_voxels(s, &grid);
                    s.tracking = Tracking::Regular;
                }
            }
            s.emission = est;
            s.forced_first = forced;
            s.instances[0].emitter = emitter.as_ref();
            // N 8 twice: the wavelength count only sizes the same sums.
            let counts: &[usize] = if matches!(est, E::LineNee | E::Nee) {
                &[4, 8]
            } else {
                &[4]
            };
            for &n in counts {
                let st = settings(4, 4, 2048, 21, 0);
                let film = match n {
                    4 => render::<_, 4>(&s, &st, &|| {}),
                    _ => render::<_, 8>(&s, &st, &|| {}),
                }
                .expect("render")
                .0;
                assert_xyz_near(
                    &mean_xyz(&film),
                    &truth,
                    &format!("{what}, {est:?}, {flights:?}, forced {forced}, N {n} vs analytic"),
                );
            }
        }
        // The glow reddens where the red is absorbed most: X over Z above the sky's.
        assert!(truth[0] > 1.5 * truth[2], "{what}: {truth:?}");
    }
}

#[test]
fn every_emission_estimator_agrees_with_single_wavelength_paths_in_a_scattering_chromatic_fire() {
    // Multiple scattering of the cube's own glow (albedo 0.9/0.7/0.5, σ 1 at 400 nm to 6 at
    // 700 nm, g 0.3, trilinear, no other light): every line estimator with hero-wavelength
    // MIS (N 4: each point's weight over every wavelength's density of reaching it, against
    // NEE's) and the collision, NEE and collision + FNEE estimators with spectral tracking and with
    // hero-wavelength MIS under delta tracking, against regular tracking's line estimator
    // with N 1, where each wavelength follows its own flights and no weight spans
    // wavelengths.
    use integrator::render::ChromaticFlights;
    use integrator::render::{Emission, EmissionEstimator as E};
    use integrator::track::EventProbabilities as P;
    let v = common::burning_cube(volume_core::Lookup::Trilinear);
    let (kd, grid) = walks(&v);
    let medium = Medium {
        sigma_t: Coefficient::table(&[400.0, 700.0], &[1.0, 6.0]).expect("table"),
        albedo: Coefficient::reflectance([0.9, 0.7, 0.5]),
        emission: Some(Emission::new(2.0, 2000.0, 6000.0, 5.0)),
        ..grey(1.0, 0.0, 0.3)
    };
    let emitter = integrator::emitters::EmissionSampler::build(&v, &medium).expect("emitter");
    // Every pixel sees the same chord: the pixels' spread is Monte Carlo noise alone.
    let image = |est: E, flights: ChromaticFlights, n: usize, seed: u64, forced: bool| {
        let mut s = scene(&v, &kd, medium.clone(), along_x(), 0.0);
        if matches!(est, E::Line | E::LineNee | E::LineFnee) {
            s = with_voxels(s, &grid);
            s.tracking = Tracking::Regular;
        }
        s.chromatic = flights;
        s.forced_first = forced;
        s.emission = est;
        s.instances[0].emitter = Some(&emitter);
        // One wavelength a path is the noisier: twice the samples.
        let st = settings(4, 4, if n == 1 { 4096 } else { 2048 }, seed, 0);
        let (film, stats) = match n {
            1 => render::<_, 1>(&s, &st, &|| {}),
            _ => render::<_, 4>(&s, &st, &|| {}),
        }
        .expect("render");
        if let ChromaticFlights::Spectral { roulette: true, .. } = flights {
            // The red (σ 6, albedo 0.5) sets the common majorant and loses weight at every
            // vertex: the roulette drops it on some paths (5% with collision gathering, 16%
            // with nee at seed 2), and the flights after it gather emission at the lower
            // majorant.
            let dropped = stats.wavelengths_dropped as f64 / stats.paths as f64;
            assert!(
                dropped > 0.02,
                "{est:?}: {dropped} wavelengths dropped a path"
            );
        }
        mean_xyz(&film)
    };
    let hero = ChromaticFlights::HeroMis;
    let spectral = ChromaticFlights::spectral(P::History);
    let one = image(E::Line, hero, 1, 1, false);
    assert!(one.0[1] > 0.01, "the cube should glow: {one:?}");
    // `forced`: forced camera rays (delta tracking), with FNEE as the shipped fires use it.
    for (est, flights, forced) in [
        (E::Line, hero, false),
        (E::LineNee, hero, false),
        (E::LineFnee, hero, false),
        (E::Collision, spectral, false),
        (E::Nee, spectral, false),
        (E::Collision, hero, false),
        (E::Nee, hero, false),
        (E::Fnee, spectral, false),
        (E::Fnee, hero, false),
        (E::Fnee, spectral, true),
        (E::Fnee, hero, true),
    ] {
        assert_xyz_agree(
            &image(est, flights, 4, 2, forced),
            &one,
            &format!("{est:?}, {flights:?}, forced {forced}, N 4 vs N 1"),
        );
    }
}

#[test]
fn spectral_tracking_with_wavelength_roulette_keeps_a_heterogeneous_chromatic_furnace_white() {
    // The white furnace (albedo 1 at every wavelength under a constant sky: every
    // wavelength's radiance is the sky's) in a heterogeneous cube (trilinear, density
    // 0.2–0.95 by tile) whose extinction spans 12× over the spectrum (24 at 400 nm, 2 at
    // 700 nm), so that the blue wavelength, which sets spectral tracking's common majorant,
    // loses weight on the flights where the others do not and is rouletted off many paths.
    // Any bias in the roulette's weights, or a majorant that stops bounding a carried
    // wavelength, colours or dims the furnace.
    // History probabilities only: with the maximum probabilities the blue weights of this
    // medium are heavy-tailed (2048 spp pixels scatter 2–5× wider, and the rare large weights
    // that restore the mean are missing from most runs), so a 4σ̂ test of them would flake.
    use integrator::render::ChromaticFlights::{self, Spectral};
    use integrator::track::EventProbabilities as P;
    let density = common::tiles(ChannelKind::Density, 0..8, 0..8, 0..8, |t| {
        [
            0.2 + 0.25 * ((t[0] + 2 * t[1] + 3 * t[2]) % 4) as f32,
            0.0,
            0.0,
        ]
    });
    let v = volume_core::Volume::new(vec![density], Lookup::Trilinear, VoxelCenter::Cell)
        .expect("volume");
    let (kd, _) = walks(&v);
    let medium = Medium {
        sigma_t: Coefficient::table(&[400.0, 550.0, 700.0], &[24.0, 6.0, 2.0]).expect("table"),
        ..grey(1.0, 1.0, 0.5)
    };
    let camera = camera([0.5, -1.5, 0.5], [0.5, 0.5, 0.5], 40.0, 8, 8);
    // Also with forced camera rays, whose walk roulettes all the wavelengths' ratio weights
    // together once the largest is small.
    for (flights, rouletted, forced) in [
        (ChromaticFlights::spectral(P::History), true, false),
        (
            Spectral {
                events: P::History,
                roulette: false,
            },
            false,
            false,
        ),
        (ChromaticFlights::spectral(P::History), true, true),
        (ChromaticFlights::HeroMis, false, true),
    ] {
        let mut s = scene(&v, &kd, medium.clone(), camera, 1.0);
        s.chromatic = flights;
        s.forced_first = forced;
        let (film, stats) =
            render::<_, 4>(&s, &settings(8, 8, 2048, 3, 0), &|| {}).expect("render");
        let (m, se) = mean_xyz(&film);
        // Y is 1; X and Z are the sky's (D65 at Y = 1: 0.9505, 1.089).
        for (c, truth) in [0.9505f64, 1.0, 1.089].into_iter().enumerate() {
            assert!(
                (m[c] - truth).abs() < 4.0 * se[c] + 2e-3,
                "{flights:?}, forced {forced}: XYZ[{c}] {} ± {} vs {truth}",
                m[c],
                se[c]
            );
        }
        let dropped = stats.wavelengths_dropped as f64 / stats.paths as f64;
        assert_eq!(
            rouletted,
            dropped > 0.1,
            "{flights:?}: {dropped} dropped a path"
        );
    }
}
