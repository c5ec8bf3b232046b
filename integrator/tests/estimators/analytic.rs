//! Analytic truths: homogeneous slab transmittance for every estimator, the delta-tracking
//! distance law, the white furnace, and thread-independent images.

use crate::common;

use common::{
    along_x, camera, cube, filled, grey, luminance, mean_and_error, scene, settings, walks,
    with_voxels,
};
use glam::DVec3;
use integrator::camera::Camera;
use integrator::render::{
    render, Absorption, ChromaticFlights, Coefficient, Medium, Scene, Settings, Tracking,
};
use integrator::rng::Pcg32;
use integrator::track::{
    delta_tracking, exact_transmittance, hero_ratio_tracking_in, regular_tracking, Control,
    EventProbabilities, Extinction, Transmittance,
};
use volume_core::bounds::CellBounds;
use volume_core::walk::{GlobalBound, KdParams, KdTree, Structure, SuperVoxelGrid, VoxelGrid};
use volume_core::{ChannelKind, Lookup, Mix, Volume, VoxelCenter, WorldRay};

#[test]
fn slab_transmittance_matches_exp_for_every_estimator_and_structure() {
    let v = cube(0.5, 1.0);
    let cells = CellBounds::new(&v);
    let grid = VoxelGrid::build(&cells);
    let sigma = 3.0f32; // per world unit per density unit: μ = 1.5 in the cube
    let ext = Extinction::new(&v, Mix::DENSITY, sigma);
    // A ray along x through the middle: chord length 1, T = exp(−1.5).
    let ray = WorldRay {
        origin: DVec3::new(-1.0, 0.5, 0.5),
        dir: DVec3::X,
    };
    let wr = v.walk_ray(&ray).expect("ray");
    let truth = (-1.5f64).exp();
    let exact = f64::from(exact_transmittance(&grid, &ext, &wr, 0.0, f32::INFINITY));
    assert!(
        (exact - truth).abs() < 1e-5,
        "voxel walk {exact} vs {truth}"
    );
    let structures = [
        Structure::Global(GlobalBound::build(&cells)),
        Structure::SuperVoxel(SuperVoxelGrid::build(&cells, 8)),
        Structure::KdTree(KdTree::build(&cells, KdParams::default())),
    ];
    for s in &structures {
        for est in [
            Transmittance::ResidualRatio(Control::Zero),
            Transmittance::ResidualRatio(Control::Minorant),
            Transmittance::ResidualRatio(Control::Mean),
            Transmittance::TrackLength,
        ] {
            let mut rng = Pcg32::new(9, 2);
            let m = integrator::track::SingleRay::new(s, &ext, &wr);
            let (mean, se) = mean_and_error(40_000, || {
                f64::from(est.estimate(&m, 0.0, f32::INFINITY, &mut rng).value)
            });
            assert!(
                (mean - truth).abs() < 4.0 * se + 2e-4,
                "{} {est:?}: {mean} vs {truth} (σ̂ {se})",
                s.kind()
            );
        }
    }
}

#[test]
fn hero_ratio_tracking_weighs_every_wavelength_to_its_own_slab_transmittance() {
    // Hero-wavelength MIS's shadow rays under delta tracking: tentative collisions drawn
    // at one hero's rate (chosen uniformly among four wavelengths, as hero rotation does),
    // wavelength j's estimate `Π(1 − μ/μ̄) · q_j / mean_k q_k` with q the collisions' PDF
    // ratios (the balance heuristic over the wavelengths). Each must average to its own
    // exp(−σ_j ρ L), here ρ L = 0.5.
    let v = cube(0.5, 1.0);
    let cells = CellBounds::new(&v);
    let kd = KdTree::build(&cells, KdParams::default());
    let sigma = [1.0f32, 2.5, 5.0, 8.0];
    let ray = WorldRay {
        origin: DVec3::new(-1.0, 0.5, 0.5),
        dir: DVec3::X,
    };
    let wr = v.walk_ray(&ray).expect("ray");
    let mut rng = Pcg32::new(5, 7);
    for j in 0..4 {
        let truth = (-f64::from(sigma[j]) * 0.5).exp();
        let (mean, se) = mean_and_error(40_000, || {
            let h = ((rng.next_f32() * 4.0) as usize).min(3);
            let ext = Extinction::new(&v, Mix::DENSITY, sigma[h]);
            let m = integrator::track::SingleRay::new(&kd, &ext, &wr);
            let (product, f) = hero_ratio_tracking_in(&m, 0.0, f32::INFINITY, &mut rng);
            let mut q = [0.0f32; 4];
            f.rescaled_pdf_ratios(&sigma.map(|s| s / sigma[h]), &mut q);
            f64::from(product * q[j] / (q.iter().sum::<f32>() / 4.0))
        });
        assert!(
            (mean - truth).abs() < 4.0 * se + 2e-4,
            "wavelength {j} (σ {}): {mean} vs {truth} (σ̂ {se})",
            sigma[j]
        );
    }
}

#[test]
fn delta_tracking_distances_follow_the_exponential_law() {
    // Kolmogorov–Smirnov against F(t) = 1 − exp(−μ t) on a long homogeneous path.
    let v = cube(0.5, 1.0);
    let cells = CellBounds::new(&v);
    let kd = KdTree::build(&cells, KdParams::default());
    let ext = Extinction::new(&v, Mix::DENSITY, 3.0);
    let ray = WorldRay {
        origin: DVec3::new(-1.0, 0.5, 0.5),
        dir: DVec3::X,
    };
    let wr = v.walk_ray(&ray).expect("ray");
    let mut rng = Pcg32::new(4, 4);
    let mu = 1.5f64;
    // Distances inside the cube (t from 1 to 2), conditioned on colliding in it: delta
    // tracking, and decomposition tracking (here the control carries almost all of μ).
    let m = integrator::track::SingleRay::new(&kd, &ext, &wr);
    let norm = 1.0 - (-mu).exp();
    for (name, decompose) in [("delta", false), ("decomposition", true)] {
        let mut d: Vec<f64> = (0..20_000)
            .filter_map(|_| {
                if decompose {
                    integrator::track::decomposition_tracking_in(&m, 0.0, f32::INFINITY, &mut rng).t
                } else {
                    delta_tracking(&kd, &ext, &wr, 0.0, f32::INFINITY, &mut rng).t
                }
            })
            .map(|t| f64::from(t) - 1.0)
            .collect();
        d.sort_by(f64::total_cmp);
        let n = d.len() as f64;
        let ks = d.iter().enumerate().map(|(i, &x)| {
            let f = (1.0 - (-mu * x).exp()) / norm;
            (f - i as f64 / n).abs().max((f - (i + 1) as f64 / n).abs())
        });
        let ks = ks.fold(0.0f64, f64::max);
        // Critical value at α = 0.001: 1.95 / sqrt(n); and the collision fraction 1 − e^{−μ}.
        assert!(
            ks < 1.95 / n.sqrt(),
            "{name}: KS statistic {ks} for {n} samples"
        );
        let p = norm;
        assert!(
            (n / 20_000.0 - p).abs() < 4.0 * (p * (1.0 - p) / 20_000.0).sqrt(),
            "{name}: collided {n} of 20000, expected {p}"
        );
    }

    // Regular tracking by exact optical depth: the same law, and the same escape fraction.
    let grid = VoxelGrid::build(&cells);
    let mut d: Vec<f64> = Vec::new();
    let mut escaped = 0usize;
    for _ in 0..20_000 {
        match regular_tracking(&grid, &ext, &wr, 0.0, f32::INFINITY, &mut rng).t {
            Some(t) => d.push(f64::from(t) - 1.0),
            None => escaped += 1,
        }
    }
    d.sort_by(f64::total_cmp);
    let n = d.len() as f64;
    let ks = d
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let f = (1.0 - (-mu * x).exp()) / norm;
            (f - i as f64 / n).abs().max((f - (i + 1) as f64 / n).abs())
        })
        .fold(0.0f64, f64::max);
    assert!(ks < 1.95 / n.sqrt(), "regular tracking: KS statistic {ks}");
    let p = escaped as f64 / 20_000.0;
    let truth = (-mu).exp();
    assert!(
        (p - truth).abs() < 4.0 * (truth * (1.0 - truth) / 20_000.0).sqrt(),
        "regular tracking escapes {p} vs {truth}"
    );
}

/// The white furnace: albedo 1 in a cube under a constant sky of luminance 1, with
/// `tracking` and extinction `sigma_t` (per density unit; chromatic needs regular tracking),
/// forced first scattering on camera rays with `forced`.
fn furnace(
    g: f32,
    threads: usize,
    tracking: Tracking,
    sigma_t: Coefficient,
    shadow: Option<Transmittance>,
    chromatic: ChromaticFlights,
    forced: bool,
) -> integrator::film::Film {
    let v = cube(1.0, 1.0);
    let cells = CellBounds::new(&v);
    let kd = KdTree::build(&cells, KdParams::default());
    let voxels = VoxelGrid::build(&cells);
    // With a shadow-ray estimator, the sky is a constant map sampled by next-event
    // estimation (MIS with phase sampling), so the estimator carries the light.
    let map = integrator::envmap::EnvMap::from_rgb(16, 8, &vec![[1.0f32; 3]; 128], 1.0);
    let mut scene = with_voxels(
        Scene {
            tracking,
            ..scene(
                &v,
                &kd,
                Medium {
                    sigma_t,
                    ..grey(4.0, 1.0, g)
                },
                camera([0.5, -1.5, 0.5], [0.5, 0.5, 0.5], 40.0, 16, 16),
                1.0,
            )
        },
        &voxels,
    );
    scene.chromatic = chromatic;
    scene.forced_first = forced;
    if let Some(t) = shadow {
        scene.transmittance = t;
        scene.environment.intensity = 0.0;
        scene.env_map = Some(&map);
    }
    let settings = settings(16, 16, 64, 1, 0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    pool.install(|| render::<_, 4>(&scene, &settings, &|| {}).expect("render").0)
}

#[test]
fn white_furnace_returns_the_environment() {
    // Every tracker with grey extinction, and regular tracking with an extinction that
    // varies fourfold over wavelength (hero-wavelength MIS: any error in its weights shows
    // as a coloured or dimmed furnace).
    let chromatic = Coefficient::table(&[400.0, 700.0], &[8.0, 2.0]).expect("table");
    // And under a constant map reached by next-event estimation: every shadow-ray estimator.
    let grey4 = Coefficient::Constant(4.0);
    let cases = [
        (Tracking::DeltaRatio, grey4.clone(), None),
        (Tracking::Regular, grey4.clone(), None),
        (Tracking::Regular, chromatic.clone(), None),
        (
            Tracking::DeltaRatio,
            grey4.clone(),
            Some(Transmittance::ResidualRatio(Control::Zero)),
        ),
        (
            Tracking::DeltaRatio,
            grey4.clone(),
            Some(Transmittance::ResidualRatio(Control::Minorant)),
        ),
        (
            Tracking::DeltaRatio,
            grey4.clone(),
            Some(Transmittance::ResidualRatio(Control::Mean)),
        ),
        (
            Tracking::DeltaRatio,
            grey4.clone(),
            Some(Transmittance::TrackLength),
        ),
        (
            Tracking::Regular,
            grey4.clone(),
            Some(Transmittance::TrackLength),
        ),
        (
            Tracking::Regular,
            chromatic.clone(),
            Some(Transmittance::TrackLength),
        ),
        // Delta tracking with a chromatic medium: spectral tracking, and its shadow rays.
        (Tracking::DeltaRatio, chromatic.clone(), None),
        (
            Tracking::DeltaRatio,
            chromatic.clone(),
            Some(Transmittance::ResidualRatio(Control::Zero)),
        ),
    ];
    let spectral = ChromaticFlights::spectral(EventProbabilities::History);
    let cases = cases
        .into_iter()
        .map(|(t, s, sh)| (t, s, sh, spectral, false))
        .chain([
            // Forced first scattering on the camera rays, with the sky reached by escape
            // and by next-event estimation.
            (Tracking::DeltaRatio, grey4.clone(), None, spectral, true),
            (
                Tracking::DeltaRatio,
                grey4.clone(),
                Some(Transmittance::ResidualRatio(Control::Zero)),
                spectral,
                true,
            ),
        ])
        .chain([
            // Delta tracking with hero-wavelength MIS over null-scattering PDFs: its flights,
            // and its shadow rays towards the map.
            (
                Tracking::DeltaRatio,
                chromatic.clone(),
                None,
                ChromaticFlights::HeroMis,
                false,
            ),
            (
                Tracking::DeltaRatio,
                chromatic,
                Some(Transmittance::ResidualRatio(Control::Zero)),
                ChromaticFlights::HeroMis,
                false,
            ),
        ]);
    for (tracking, sigma_t, shadow, flights, forced) in cases {
        for g in [0.0f32, 0.7] {
            let what = format!(
                "{tracking:?} ({flights:?}), σ_t {sigma_t:?}, shadow rays {shadow:?}, g {g}, forced {forced}"
            );
            let film = furnace(g, 2, tracking, sigma_t.clone(), shadow, flights, forced);
            // Every pixel's mean luminance is 1 (sRGB white at Y = 1): check the image mean,
            // and the mean of every 4 × 4 block against the spread of pixel means (within
            // 5σ/4). Blocks, not pixels: a pixel's 64 samples can hold one path of dozens of
            // bounces worth 10–40 (track-length shadow rays in the grey cube: 12–14 pixels in
            // 40 seeds lie beyond 1.3, under either seeding of the generator), which puts a
            // pixel 8σ out, while a block of 1024 samples stays near normal.
            let lum: Vec<f64> = (0..film.xyz.len())
                .map(|i| film.xyz[i][1] / f64::from(film.samples[i]))
                .collect();
            let mean = lum.iter().sum::<f64>() / lum.len() as f64;
            let sd = (lum.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (lum.len() - 1) as f64)
                .sqrt();
            assert!(
                (mean - 1.0).abs() < 4.0 * sd / (lum.len() as f64).sqrt() + 1e-3,
                "{what}: mean Y {mean} (pixel σ {sd})"
            );
            for (by, bx) in (0..4).flat_map(|by| (0..4).map(move |bx| (by, bx))) {
                let block = (0..16)
                    .map(|k| lum[(4 * by + k / 4) * 16 + 4 * bx + k % 4])
                    .sum::<f64>()
                    / 16.0;
                assert!(
                    (block - 1.0).abs() < 5.0 * sd / 4.0 + 1e-3,
                    "{what}: block ({bx}, {by}) Y {block} (mean {mean}, pixel σ {sd})"
                );
            }
            // White: the image's mean colour.
            let n = film.xyz.len();
            let mut rgb = [0.0f32; 3];
            for i in 0..n {
                for (a, c) in rgb.iter_mut().zip(film.rgb(i)) {
                    *a += c / n as f32;
                }
            }
            assert!(
                rgb.iter().all(|c| (c - 1.0).abs() < 0.03),
                "{what}: mean rgb {rgb:?}"
            );
        }
    }
}

#[test]
fn images_do_not_depend_on_the_thread_count() {
    let a = furnace(
        0.3,
        1,
        Tracking::DeltaRatio,
        Coefficient::Constant(4.0),
        None,
        ChromaticFlights::HeroMis,
        false,
    );
    let b = furnace(
        0.3,
        2,
        Tracking::DeltaRatio,
        Coefficient::Constant(4.0),
        None,
        ChromaticFlights::HeroMis,
        false,
    );
    assert_eq!(a.xyz, b.xyz);
    assert_eq!(a.transmittance, b.transmittance);
}

#[test]
fn extreme_densities_and_grazing_rays_stay_finite() {
    let v = cube(1.0, 1.0);
    let cells = CellBounds::new(&v);
    let kd = KdTree::build(&cells, KdParams::default());
    // Grazing: the eye on the plane of the cube's face, looking along it.
    let cams = [
        Camera::look_at(
            DVec3::new(-1.0, 0.0, 0.5),
            DVec3::new(2.0, 0.0, 0.5),
            DVec3::Z,
            30.0,
            12,
            12,
        ),
        Camera::look_at(
            DVec3::new(0.5, 0.5, 0.5),
            DVec3::new(3.0, 0.5, 0.5),
            DVec3::Z,
            170.0,
            12,
            12,
        ),
    ];
    for cam in cams {
        for sigma_t in [0.0f32, 1e-6, 1e4, 1e7] {
            let scene = Scene {
                sun: integrator::light::Sun::new(DVec3::new(0.0, 0.0, 1.0), 5800.0, 3.0),
                ..scene(&v, &kd, grey(sigma_t, 0.9, 0.95), cam.expect("camera"), 1.0)
            };
            let settings = Settings {
                width: 12,
                height: 12,
                spp: 4,
                seed: 3,
                max_depth: 64,
                rr_depth: 3,
                absorption: Default::default(),
                filter: integrator::render::Filter::Gaussian { sigma: 0.7 },
                shutter: (0.0, 0.5),
                crop: None,
                light_groups: false,
                scattering: false,
                deep: 0,
            };
            let (film, stats) = render::<_, 4>(&scene, &settings, &|| {}).expect("render");
            assert_eq!(stats.non_finite, 0, "σ_t {sigma_t}: non-finite samples");
            assert!(
                film.xyz.iter().flatten().all(|c| c.is_finite()),
                "σ_t {sigma_t}: film not finite"
            );
        }
    }
}

#[test]
fn emission_through_an_absorbing_cube_matches_the_analytic_radiance() {
    // Density 1, flame 0.5 and heat 2 in the unit cube, albedo 0 (absorption only), one
    // temperature. Blender's form: along a chord of length 1,
    // L = (ε/μ)(1 − e^{−μ}) + L_env e^{−μ} with luminance Y(ε) = flame · intensity.
    // The physical form (ε = σ_a · intensity · B(T)/Y(B(T_ref)), T = 1000 K · heat = T_ref):
    // L = intensity · (1 − e^{−μ}) + L_env e^{−μ}.
    let v = common::burning_cube(Lookup::Nearest);
    let cells = CellBounds::new(&v);
    let kd = KdTree::build(&cells, KdParams::default());
    let (sigma_t, intensity, env) = (2.0f32, 3.0f32, 0.2f32);
    let mu = f64::from(sigma_t);
    let physical = common::physical_emission(intensity);
    let cases = [
        (
            "flame, rate 5",
            integrator::render::Emission::new(intensity, 2000.0, 2000.0, 5.0),
            0.5 * f64::from(intensity) / mu,
        ),
        (
            "flame, rate 50",
            integrator::render::Emission::new(intensity, 2000.0, 2000.0, 50.0),
            0.5 * f64::from(intensity) / mu,
        ),
        ("physical", physical, f64::from(intensity)),
    ];
    // Every estimator: the collision, NEE and FNEE ones under delta tracking (collision gathering
    // also with forced first scattering: emission and the sky by ratio tracking through
    // the cube), the line ones under regular tracking (the emitter is there for the NEE
    // variants; with albedo 0 no path scatters, so this checks each one's camera-ray
    // emission).
    let grid = VoxelGrid::build(&cells);
    for (what, emission, scale) in cases {
        for (est, forced) in common::EVERY_EMISSION_ESTIMATOR {
            let medium = Medium {
                emission: Some(emission),
                ..grey(sigma_t, 0.0, 0.0)
            };
            let emitter = integrator::emitters::EmissionSampler::build(&v, &medium);
            let scene =
                common::burning_scene(&v, &kd, &grid, medium, emitter.as_ref(), est, forced, env);
            let settings = settings(4, 4, 4096, 8, 0);
            let (film, _) = render::<_, 4>(&scene, &settings, &|| {}).expect("render");
            let (mean, sd) = luminance(&film);
            let truth = scale * (1.0 - (-mu).exp()) + f64::from(env) * (-mu).exp();
            assert!(
                (mean - truth).abs() < 4.0 * sd / 4.0 + 2e-3 * truth,
                "{what}, {est:?}, forced {forced}: Y {mean} vs {truth} (pixel σ {sd})"
            );
        }
    }
}

#[test]
fn single_scattering_from_a_point_or_sphere_light_matches_quadrature() {
    // Unit cube of density 1, σ_t 1.5, albedo 0.5, isotropic phase, single scattering only,
    // no sky. Camera rays run along x through y = z = 0.5; the light sits at (0.5, 0.5, z).
    // At x = (t, ½, ½): r² = (t − ½)² + (z − ½)², and the shadow ray spends
    // r · min(1, ½ / (z − ½)) inside the cube, so
    // L = ∫₀¹ e^{−μt} · albedo·μ · (1/4π) · I/r² · e^{−μ·inside} dt.
    // Outside (z = 1.5) and inside (z = 0.6, where 1/r² peaks sharply): delta tracking with
    // NEE, regular tracking with NEE, and regular tracking with equi-angular sampling
    // MIS-combined; inside, equi-angular sampling must cut the noise.
    let v = cube(1.0, 1.0);
    let (kd, voxels) = walks(&v);
    let (mu, albedo, intensity) = (1.5f64, 0.5f64, 2.0f32);
    let truth = |z: f64| {
        common::point_light_single_scattering(mu, albedo, f64::from(intensity), z, 1.0, 200_000)
    };
    // Like `along_x`, with a footprint so narrow (10⁻⁵) that even the light 0.1 from the ray
    // looks the same from every pixel: the pixels' spread is then the estimator's noise.
    let camera = camera([-1000.0, 0.5, 0.5], [0.5, 0.5, 0.5], 1e-6, 4, 4);
    for z in [1.5f64, 0.6] {
        let truth = truth(z);
        let mut spread = Vec::new();
        for (tracking, equiangular, absorption) in [
            (Tracking::DeltaRatio, false, Absorption::Weight),
            (Tracking::DeltaRatio, false, Absorption::Event),
            (Tracking::Regular, false, Absorption::Weight),
            (Tracking::Regular, true, Absorption::Weight),
        ] {
            // The truth is a point light's; a sphere is near enough to one only far away.
            let radii: &[f64] = if z > 1.0 { &[0.0, 0.05] } else { &[0.0] };
            for &radius in radii {
                let scene = with_voxels(
                    Scene {
                        lights: vec![integrator::light::PointLight::new(
                            DVec3::new(0.5, 0.5, z),
                            radius,
                            3000.0,
                            intensity,
                        )],
                        light_groups: integrator::light_groups::LightGroups::by_kind(1),
                        tracking,
                        equiangular,
                        ..scene(&v, &kd, grey(mu as f32, albedo as f32, 0.0), camera, 0.0)
                    },
                    &voxels,
                );
                let settings = Settings {
                    absorption,
                    ..settings(4, 4, 8192, 12, 1)
                };
                let (film, _) = render::<_, 4>(&scene, &settings, &|| {}).expect("render");
                let (mean, sd) = luminance(&film);
                assert!(
                    (mean - truth).abs() < 4.0 * sd / 4.0 + 3e-3 * truth,
                    "light at z {z}, radius {radius}, {tracking:?}, equi-angular {equiangular}, \
                     absorption {absorption:?}: Y {mean} vs quadrature {truth} (pixel σ {sd})"
                );
                if absorption == Absorption::Event {
                    // Half the paths end at the albedo's roulette before the light is sampled.
                    continue;
                }
                if radius == 0.0 {
                    spread.push(sd);
                }
            }
        }
        if z < 1.0 {
            assert!(
                spread[2] < 0.5 * spread[1],
                "equi-angular sampling should cut the noise of a light inside: σ {spread:?}"
            );
        }
    }
}

#[test]
fn a_constant_map_with_mis_matches_the_constant_sky_by_phase_sampling() {
    // The same scene lit by a constant sky of luminance 1 (reached only by escaping paths) and
    // by a constant lat-long map of white 1 (next-event estimation + phase sampling, balance
    // heuristic): two independent estimators of one image. Albedo 0.8, g 0.5.
    let v = cube(1.0, 1.0);
    let cells = CellBounds::new(&v);
    let kd = KdTree::build(&cells, KdParams::default());
    let map = integrator::envmap::EnvMap::from_rgb(16, 8, &vec![[1.0f32; 3]; 128], 1.0);
    let render_with = |sky: f32, map: Option<&integrator::envmap::EnvMap>, seed: u64| {
        let scene = Scene {
            env_map: map,
            ..scene(
                &v,
                &kd,
                grey(3.0, 0.8, 0.5),
                camera([0.5, -1.5, 0.5], [0.5, 0.5, 0.5], 40.0, 8, 8),
                sky,
            )
        };
        let settings = Settings {
            width: 8,
            height: 8,
            spp: 512,
            seed,
            max_depth: 0,
            rr_depth: 3,
            absorption: Default::default(),
            filter: integrator::render::Filter::Box,
            shutter: (0.0, 0.0),
            crop: None,
            light_groups: false,
            scattering: false,
            deep: 0,
        };
        render::<_, 4>(&scene, &settings, &|| {}).expect("render").0
    };
    let a = render_with(1.0, None, 1);
    let b = render_with(0.0, Some(&map), 2);
    let ya: Vec<f64> = (0..64)
        .map(|i| a.xyz[i][1] / f64::from(a.samples[i]))
        .collect();
    let yb: Vec<f64> = (0..64)
        .map(|i| b.xyz[i][1] / f64::from(b.samples[i]))
        .collect();
    let diff: Vec<f64> = ya.iter().zip(&yb).map(|(x, y)| x - y).collect();
    let md = diff.iter().sum::<f64>() / 64.0;
    let sd = (diff.iter().map(|d| (d - md).powi(2)).sum::<f64>() / 63.0).sqrt();
    let mean_a = ya.iter().sum::<f64>() / 64.0;
    assert!(
        md.abs() < 4.0 * sd / 8.0 + 2e-3 * mean_a,
        "sky {mean_a} vs map: mean difference {md} (σ of pixel differences {sd})"
    );
    assert!(mean_a > 0.3 && mean_a < 1.0, "image mean {mean_a}");
}

#[test]
fn a_small_sun_disc_lights_like_the_delta_sun_and_a_wide_one_softens_shadows() {
    // Single scattering in the cube under a sun from +z: a disc of 0.5° gives the delta sun's
    // image within noise; the estimate stays unbiased for any disc because all the sun's
    // irradiance arrives over its cone.
    let v = cube(1.0, 1.0);
    let cells = CellBounds::new(&v);
    let kd = KdTree::build(&cells, KdParams::default());
    let image = |radius: f64| {
        let sun = integrator::light::Sun::new(DVec3::new(0.0, 0.0, 1.0), 5800.0, 2.0)
            .expect("sun")
            .with_angular_radius(radius);
        let scene = Scene {
            sun: Some(sun),
            ..scene(&v, &kd, grey(1.5, 0.5, 0.0), along_x(), 0.0)
        };
        let settings = settings(4, 4, 4096, 21, 1);
        let (film, _) = render::<_, 4>(&scene, &settings, &|| {}).expect("render");
        let (m, sd) = luminance(&film);
        (m, sd)
    };
    // Analytic single scattering with the delta sun from +z: the shadow ray spends 0.5 in the
    // cube, so L = ∫₀¹ e^{−μt} albedo μ /4π · E · e^{−μ/2} dt.
    let mu = 1.5f64;
    let truth = (1.0 - (-mu).exp()) / mu * 0.5 * mu / (4.0 * std::f64::consts::PI)
        * 2.0
        * (-mu / 2.0).exp();
    let (m0, s0) = image(0.0);
    let (m1, s1) = image(0.5f64.to_radians());
    assert!(
        (m0 - truth).abs() < 4.0 * s0 / 4.0 + 2e-3 * truth,
        "delta sun {m0} vs {truth}"
    );
    assert!(
        (m1 - truth).abs() < 4.0 * s1 / 4.0 + 3e-3 * truth,
        "0.5° sun {m1} vs {truth}"
    );
    // A 60° disc: most of its directions cross more of the cube than the vertical one, so the
    // image comes out dimmer (about 3.5%). Its truth by midpoint quadrature over the
    // camera ray's collision point and the cone's directions (uniform in cos θ and φ).
    let cos_max = 60f64.to_radians().cos();
    let exit = |p: f64, d: f64| {
        if d > 0.0 {
            (1.0 - p) / d
        } else if d < 0.0 {
            -p / d
        } else {
            f64::INFINITY
        }
    };
    let (nx, nc, nphi) = (64, 64, 128);
    let mut wide = 0.0;
    for i in 0..nx {
        let x = (i as f64 + 0.5) / nx as f64;
        for j in 0..nc {
            let c = 1.0 - (j as f64 + 0.5) / nc as f64 * (1.0 - cos_max);
            let sn = (1.0 - c * c).sqrt();
            for k in 0..nphi {
                let phi = std::f64::consts::TAU * (k as f64 + 0.5) / nphi as f64;
                let len = exit(x, sn * phi.cos())
                    .min(exit(0.5, sn * phi.sin()))
                    .min(exit(0.5, c));
                wide += (-mu * x).exp() * (-mu * len).exp();
            }
        }
    }
    let wide = wide / (nx * nc * nphi) as f64 * 0.5 * mu / (4.0 * std::f64::consts::PI) * 2.0;
    let (m2, s2) = image(60f64.to_radians());
    assert!(
        (m2 - wide).abs() < 4.0 * s2 / 4.0 + 3e-3 * wide && wide < 0.97 * truth,
        "60° sun {m2} vs {wide} (delta sun {truth})"
    );
}

#[test]
fn every_emission_estimator_agrees_in_a_scattering_emissive_cube() {
    // Flame 0.5 and heat 2 in a unit cube of density 1, albedo 0.8, σ_t 2, g 0.3, no other
    // light: emission lights the medium that scatters it. The other five estimators, and
    // collision gathering and FNEE with forced first scattering, against the collision
    // estimator, pixel by pixel (collision + FNEE's balance heuristic over directions
    // included: a wrong weight biases the scattered glow).
    use integrator::render::EmissionEstimator as E;
    let v = Volume::new(
        vec![
            filled(ChannelKind::Density, 1.0),
            filled(ChannelKind::Flame, 0.5),
        ],
        Lookup::Trilinear,
        VoxelCenter::Cell,
    )
    .expect("volume");
    let (kd, grid) = walks(&v);
    let medium = Medium {
        emission: Some(integrator::render::Emission::new(2.0, 1500.0, 3000.0, 5.0)),
        ..grey(2.0, 0.8, 0.3)
    };
    let emitter = integrator::emitters::EmissionSampler::build(&v, &medium).expect("emitter");
    let camera = camera([0.5, -1.2, 0.5], [0.5, 0.5, 0.5], 50.0, 8, 8);
    let image = |est: E, forced: bool, absorption: Absorption| {
        let mut s = scene(&v, &kd, medium.clone(), camera, 0.0);
        s.emission = est;
        s.forced_first = forced;
        s.instances[0].emitter = Some(&emitter);
        if matches!(est, E::Line | E::LineNee | E::LineFnee) {
            s = with_voxels(s, &grid);
            s.tracking = integrator::render::Tracking::Regular;
        }
        let settings = Settings {
            absorption,
            ..settings(8, 8, 1024, 5, 0)
        };
        let (film, _) = render::<_, 4>(&s, &settings, &|| {}).expect("render");
        common::pixel_luminance(&film)
    };
    let reference = image(E::Collision, false, Absorption::Weight);
    let m0 = reference.iter().sum::<f64>() / 64.0;
    assert!(m0 > 0.01, "the cube should glow: {m0}");
    // Every other estimator (the reference is the first), and FNEE with forced camera rays.
    let others = common::EVERY_EMISSION_ESTIMATOR.into_iter().skip(1);
    for (est, forced) in others.chain([(E::Fnee, true)]) {
        let what = format!("{est:?}, forced {forced}, vs collision");
        common::assert_pixels_agree(&image(est, forced, Absorption::Weight), &reference, &what);
    }
    // Absorption as an event at the collisions (the medium's albedo 0.8 played as Russian
    // roulette before each vertex's light sampling): the same glow.
    for (est, forced) in [(E::Collision, false), (E::Fnee, true), (E::LineNee, false)] {
        let what = format!("{est:?}, forced {forced}, absorption events, vs collision");
        common::assert_pixels_agree(&image(est, forced, Absorption::Event), &reference, &what);
    }
}

#[test]
fn sphere_transmittance_matches_its_chords_for_every_estimator() {
    // A sphere of radius 0.4 and density 1 voxelised on 64³ voxels of 1/64 (nearest
    // lookups), σ 3, with one hot voxel outside it so the global majorant is 2σ. Along rays at
    // several offsets from the centre: every estimator against the voxel walk's exact
    // transmittance within 4σ̂; that against exp(−σ · chord) within the staircase's error.
    let mut b = volume_core::ChannelBuilder::new(
        ChannelKind::Density,
        volume_core::IndexTransform::uniform(1.0 / 64.0),
        volume_core::NonFinitePolicy::Reject,
    );
    for lx in 0..8 {
        for ly in 0..8 {
            for lz in 0..8 {
                let mut values = [0.0f32; 512];
                let mut mask = [0u64; 8];
                for n in 0..512 {
                    let (x, y, z) = (lx * 8 + n / 64, ly * 8 + (n / 8) % 8, lz * 8 + n % 8);
                    let c = DVec3::new(x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5) / 64.0;
                    let v = if (x, y, z) == (0, 0, 0) {
                        2.0
                    } else if (c - DVec3::splat(0.5)).length() < 0.4 {
                        1.0
                    } else {
                        continue;
                    };
                    values[n as usize] = v;
                    mask[(n / 64) as usize] |= 1 << (n % 64);
                }
                if mask != [0; 8] {
                    b.add_leaf(&volume_core::LeafInput {
                        origin: [lx * 8, ly * 8, lz * 8],
                        values: &values,
                        mask: &mask,
                    })
                    .expect("leaf");
                }
            }
        }
    }
    let v = Volume::new(
        vec![b.finish().expect("build").0],
        Lookup::Nearest,
        VoxelCenter::Cell,
    )
    .expect("volume");
    let cells = CellBounds::new(&v);
    let grid = VoxelGrid::build(&cells);
    let structures = [
        Structure::Global(GlobalBound::build(&cells)),
        Structure::KdTree(KdTree::build(&cells, KdParams::default())),
    ];
    let sigma = 3.0f32;
    let ext = Extinction::new(&v, Mix::DENSITY, sigma);
    for offset in [0.0f64, 0.2, 0.35] {
        let ray = WorldRay {
            origin: DVec3::new(-1.0, 0.5 + offset, 0.5 + 0.013),
            dir: DVec3::X,
        };
        let wr = v.walk_ray(&ray).expect("ray");
        let exact = f64::from(exact_transmittance(&grid, &ext, &wr, 0.0, f32::INFINITY));
        let r2: f64 = offset * offset + 0.013 * 0.013;
        let chord = 2.0 * (0.16 - r2).sqrt();
        let analytic = (-f64::from(sigma) * chord).exp();
        assert!(
            (exact - analytic).abs() < 0.1 * analytic + 0.01,
            "offset {offset}: voxel walk {exact} vs exp(−σ·chord) {analytic}"
        );
        for s in &structures {
            let mut rng = Pcg32::new(4, 7);
            for est in [
                Transmittance::ResidualRatio(Control::Zero),
                Transmittance::ResidualRatio(Control::Minorant),
                Transmittance::ResidualRatio(Control::Mean),
                Transmittance::TrackLength,
            ] {
                let m = integrator::track::SingleRay::new(s, &ext, &wr);
                let (mean, se) = mean_and_error(20_000, || {
                    f64::from(est.estimate(&m, 0.0, f32::INFINITY, &mut rng).value)
                });
                assert!(
                    (mean - exact).abs() < 4.0 * se + 2e-4,
                    "offset {offset}, {}, {est:?}: {mean} vs exact {exact} (σ̂ {se})",
                    s.kind()
                );
            }
        }
    }
}
