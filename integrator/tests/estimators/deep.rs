//! Deep output against the analytic truth of an emitting, absorbing cube: the slabs'
//! opacity composites to the camera ray's `1 − T(d)` at every slab's back, their light to
//! the emission in front of that depth, and the whole to the flat film, for every emission
//! estimator's camera ray (analog and forced, delta and regular tracking).

use crate::common;

use common::{camera, cube, grey, settings, walks, with_voxels};
use glam::DVec3;
use integrator::render::{render, Medium, Scene, Tracking};
use volume_core::bounds::CellBounds;
use volume_core::walk::{KdParams, KdTree, VoxelGrid};
use volume_core::Lookup;

/// The flat colour (Y) and alpha that pixel `i`'s deep samples composite to, front to
/// back, and the running pair after each slab (by slab index; a slab without a sample
/// keeps the pair before it).
fn composite(film: &integrator::film::Film, i: usize) -> ([f64; 2], Vec<[f64; 2]>) {
    let deep = film.deep.as_ref().expect("a deep film");
    let mut out = Vec::new();
    deep.samples(i, film.samples[i], |x| x, &mut out);
    let mut running = vec![[f64::NAN; 2]; deep.slabs.count as usize];
    let (mut y, mut a) = (0.0f64, 0.0f64);
    let mut slab = 0;
    for s in out.chunks_exact(6) {
        let here = deep.slabs.slab(0.5 * (s[4] + s[5]));
        while slab < here {
            running[slab] = [y, a];
            slab += 1;
        }
        let t = 1.0 - a;
        y += t * f64::from(s[1]);
        a += t * f64::from(s[3]);
    }
    for r in &mut running[slab..] {
        *r = [y, a];
    }
    ([y, a], running)
}

/// The pixels' mean of pixel profiles `p` at `slab`, component `c`, and its standard error.
fn mean_at(profiles: &[Vec<[f64; 2]>], slab: usize, c: usize) -> (f64, f64) {
    let x: Vec<f64> = profiles.iter().map(|p| p[slab][c]).collect();
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    (mean, sd / n.sqrt())
}

/// Each pixel's deep profile, after checking that it composites to the flat film.
fn profiles(film: &integrator::film::Film, what: &str) -> Vec<Vec<[f64; 2]>> {
    (0..film.xyz.len())
        .map(|i| {
            let ([y, a], running) = composite(film, i);
            // The whole: the flat film's colour and alpha (a transparent render's colour
            // is all the volume's).
            let flat_y = film.xyz[i][1] / f64::from(film.samples[i]);
            let flat_a = f64::from(film.alpha(i));
            assert!(
                (y - flat_y).abs() < 1e-5 * flat_y.max(1.0),
                "{what}, pixel {i}: deep Y {y} vs flat {flat_y}"
            );
            assert!(
                (a - flat_a).abs() < 1e-4,
                "{what}, pixel {i}: deep alpha {a} vs flat {flat_a}"
            );
            running
        })
        .collect()
}

#[test]
fn deep_slabs_of_an_emitting_cube_composite_to_its_analytic_depth_profile() {
    // The 16³-voxel unit cube of density 1 (σ_t 2, albedo 0), physical emission of
    // intensity 3: along the camera ray, the emission in front of depth d into the cube is
    // 3 (1 − e^{−2d}) and the opacity 1 − e^{−2d}. The slabs span the cube's bricks a voxel
    // wider on each side, 18 slabs of one voxel (1/16): slab i's back is at d = i/16.
    let v = common::burning_cube(Lookup::Nearest);
    let cells = CellBounds::new(&v);
    let kd = KdTree::build(&cells, KdParams::default());
    let grid = VoxelGrid::build(&cells);
    let (mu, intensity) = (2.0f64, 3.0f32);
    for (est, forced) in common::EVERY_EMISSION_ESTIMATOR {
        let medium = Medium {
            emission: Some(common::physical_emission(intensity)),
            ..grey(mu as f32, 0.0, 0.0)
        };
        let emitter = integrator::emitters::EmissionSampler::build(&v, &medium);
        let scene = Scene {
            camera_sees_environment: false,
            ..common::burning_scene(&v, &kd, &grid, medium, emitter.as_ref(), est, forced, 0.0)
        };
        let settings = integrator::render::Settings {
            deep: 18,
            ..settings(4, 4, 4096, 8, 0)
        };
        let (film, _) = render::<_, 4>(&scene, &settings, &|| {}).expect("render");
        let deep = film.deep.as_ref().expect("a deep film");
        assert_eq!(deep.slabs.count, 18);
        assert!(
            (f64::from(deep.slabs.far - deep.slabs.near) - 18.0 / 16.0).abs() < 1e-3,
            "{est:?}: slabs {:?}",
            deep.slabs
        );
        let profiles = profiles(&film, &format!("{est:?}, forced {forced}"));
        // The profile at every slab's back inside the cube, pixel means against the truth
        // within 4 standard errors (the pixels' spread over √pixels) and 0.2%.
        for slab in 1..=16 {
            let d = slab as f64 / 16.0;
            let opacity = 1.0 - (-mu * d).exp();
            for (c, truth, what) in [
                (0, f64::from(intensity) * opacity, "Y"),
                (1, opacity, "alpha"),
            ] {
                let (mean, se) = mean_at(&profiles, slab, c);
                assert!(
                    (mean - truth).abs() < 4.0 * se + 2e-3 * truth,
                    "{est:?}, forced {forced}: {what} in front of d = {d}: {mean} vs {truth} \
                     (σ̂ {se})"
                );
            }
        }
    }
}

#[test]
fn scattered_light_lies_at_the_first_vertex_in_analytic_single_scattering() {
    // The 64³-voxel unit cube of density 1, σ_t 2, albedo 0.8, isotropic, lit by a sun
    // behind the camera (its light runs along the camera rays), single scattering only: the
    // light scattered in front of depth d is a μ E/(4π) ∫₀^d e^{−2μs} ds, its path in and
    // out the same. Analog and forced delta tracking and regular tracking put it at their
    // first vertex; 33 slabs of two voxels, the cube's front at camera depth 1000.
    let v = cube(1.0, 1.0);
    let (kd, voxels) = walks(&v);
    let (mu, albedo, sun) = (2.0f64, 0.8f64, 2.0f32);
    let light = |d: f64| {
        albedo * mu * f64::from(sun) / (4.0 * std::f64::consts::PI) * (1.0 - (-2.0 * mu * d).exp())
            / (2.0 * mu)
    };
    for (what, tracking, forced) in [
        ("analog delta", Tracking::DeltaRatio, false),
        ("forced delta", Tracking::DeltaRatio, true),
        ("regular", Tracking::Regular, false),
    ] {
        let scene = with_voxels(
            Scene {
                sun: integrator::light::Sun::new(DVec3::new(-1.0, 0.0, 0.0), 5800.0, sun),
                tracking,
                forced_first: forced,
                camera_sees_environment: false,
                ..common::scene(
                    &v,
                    &kd,
                    grey(mu as f32, albedo as f32, 0.0),
                    common::along_x(),
                    0.0,
                )
            },
            &voxels,
        );
        let settings = integrator::render::Settings {
            deep: 33,
            ..settings(4, 4, 4096, 21, 1)
        };
        let (film, _) = render::<_, 4>(&scene, &settings, &|| {}).expect("render");
        let profiles = profiles(&film, what);
        let slabs = film.deep.as_ref().expect("deep").slabs;
        for slab in [1, 4, 16, 24, 31] {
            let d = f64::from(slabs.span(slab).1) - 1000.0;
            let (mean, se) = mean_at(&profiles, slab, 0);
            let truth = light(d);
            assert!(
                (mean - truth).abs() < 4.0 * se + 2e-3 * truth,
                "{what}: Y in front of d = {d}: {mean} vs {truth} (σ̂ {se})"
            );
            let (opacity, se) = mean_at(&profiles, slab, 1);
            let truth = 1.0 - (-mu * d).exp();
            assert!(
                (opacity - truth).abs() < 4.0 * se + 2e-3 * truth,
                "{what}: alpha in front of d = {d}: {opacity} vs {truth} (σ̂ {se})"
            );
        }
    }
}

#[test]
fn equiangular_points_send_their_light_from_where_they_lie() {
    // A point light 0.1 above the camera rays in the unit cube (density 1, σ_t 1.5, albedo
    // 0.5, isotropic), single scattering, regular tracking with equi-angular sampling
    // MIS-combined: the light scattered in front of depth d is the quadrature of
    // e^{−μt} a μ (1/4π) I/r² e^{−μ·inside} over t < d. Equi-angular points lie anywhere on
    // the camera ray, before any vertex: their light goes to their own slab.
    let v = cube(1.0, 1.0);
    let (kd, voxels) = walks(&v);
    let (mu, albedo, intensity, z) = (1.5f64, 0.5f64, 2.0f32, 0.6f64);
    let truth = |d: f64| {
        common::point_light_single_scattering(mu, albedo, f64::from(intensity), z, d, 100_000)
    };
    let camera = camera([-1000.0, 0.5, 0.5], [0.5, 0.5, 0.5], 1e-6, 4, 4);
    let scene = with_voxels(
        Scene {
            lights: vec![integrator::light::PointLight::new(
                DVec3::new(0.5, 0.5, z),
                0.0,
                3000.0,
                intensity,
            )],
            light_groups: integrator::light_groups::LightGroups::by_kind(1),
            tracking: Tracking::Regular,
            equiangular: true,
            camera_sees_environment: false,
            ..common::scene(&v, &kd, grey(mu as f32, albedo as f32, 0.0), camera, 0.0)
        },
        &voxels,
    );
    let settings = integrator::render::Settings {
        deep: 33,
        ..settings(4, 4, 4096, 12, 1)
    };
    let (film, _) = render::<_, 4>(&scene, &settings, &|| {}).expect("render");
    let profiles = profiles(&film, "equi-angular");
    let slabs = film.deep.as_ref().expect("deep").slabs;
    for slab in [8, 14, 16, 18, 24, 31] {
        let d = f64::from(slabs.span(slab).1) - 1000.0;
        let (mean, se) = mean_at(&profiles, slab, 0);
        let truth = truth(d);
        assert!(
            (mean - truth).abs() < 4.0 * se + 3e-3 * truth,
            "Y in front of d = {d}: {mean} vs {truth} (σ̂ {se})"
        );
    }
}

#[test]
fn a_pixels_deep_slabs_are_among_those_its_reach_allows() {
    // Two half-unit cubes of smoke apart (one 8³-voxel tile each), at different depths and
    // places in the frame, lit by the sky: each pixel's slabs filled lie within the slabs
    // the memory check counts for it (reach::slab_masks), through a pinhole and a Gaussian
    // filter, analog and forced camera rays, a lens out of focus, a crop; and the count is
    // well below every slab of every pixel.
    use integrator::deep::reach::{reach, slab_masks};
    let tile = |at: [i32; 3]| {
        let d = common::tiles_sized(
            volume_core::ChannelKind::Density,
            1.0 / 16.0,
            at[0]..at[0] + 1,
            at[1]..at[1] + 1,
            at[2]..at[2] + 1,
            |_| [3.0, 0.0, 0.0],
        );
        volume_core::Volume::new(vec![d], Lookup::Trilinear, volume_core::VoxelCenter::Cell)
            .expect("volume")
    };
    let (near, far) = (tile([0, 0, 0]), tile([3, 3, 1]));
    let (kn, _) = walks(&near);
    let (kf, _) = walks(&far);
    let view = camera([-1.2, -2.0, 1.4], [1.0, 1.0, 0.5], 40.0, 40, 32);
    let lens = view.with_lens(0.4, Some(1.2)).expect("lens");
    for (what, cam, forced, crop) in [
        ("pinhole", view, false, None),
        ("forced", view, true, None),
        ("lens", lens, true, None),
        ("crop", view, false, Some([6, 4, 30, 26])),
    ] {
        let mut s = common::scene(&near, &kn, grey(4.0, 0.8, 0.0), cam, 1.0);
        s.forced_first = forced;
        s.camera_sees_environment = false;
        s.instances.push(integrator::render::Instance {
            volume: &far,
            walk: &kf,
            voxels: None,
            medium: grey(4.0, 0.8, 0.0),
            emitter: None,
            motion: None,
        });
        let set = integrator::render::Settings {
            deep: 32,
            filter: integrator::render::Filter::Gaussian { sigma: 0.7 },
            crop,
            ..settings(40, 32, 16, 5, 0)
        };
        let film = render::<_, 4>(&s, &set, &|| {}).expect("render").0;
        let deep = film.deep.as_ref().expect("deep");
        let masks = slab_masks(&s, &set);
        assert_eq!(masks.len(), film.samples.len(), "{what}");
        let (mut filled, mut several) = (0u64, 0);
        for (i, &m) in masks.iter().enumerate() {
            let bins = deep.pixel(i);
            for b in bins {
                assert!(
                    m >> b.slab & 1 == 1,
                    "{what}, pixel {i}: slab {} filled, outside {m:#b}",
                    b.slab
                );
            }
            filled += bins.len() as u64;
            several += usize::from(bins.len() > 1);
        }
        let counted = reach(&s, &set);
        let every = masks.len() as u64 * 32;
        eprintln!("{what}: {filled} slabs filled, {counted} counted, {every} in all");
        assert!(
            several > 20,
            "{what}: only {several} pixels with several slabs"
        );
        // (The lens blurs each cube over a third of the frame: more of it counts.)
        let most = if cam.has_lens() {
            2 * every / 3
        } else {
            every / 3
        };
        assert!(counted < most, "{what}: {counted} of {every} counted");
    }
}

#[test]
fn a_checkpoint_holds_each_done_rows_deep_slabs_with_its_samples() {
    // Checkpoints due at every row, two threads rendering: each snapshot's pixels with
    // samples hold the finished render's slabs, and its pixels without hold none (a row
    // finished while a snapshot was being assembled was once in its flat sums but not in
    // its slabs, and a render finished from that checkpoint lost the row's deep samples).
    let v = cube(2.0, 2.0);
    let (kd, _) = walks(&v);
    let view = camera([0.5, -2.5, 0.5], [0.5, 0.5, 0.5], 30.0, 24, 48);
    let s = common::scene(&v, &kd, grey(3.0, 0.8, 0.0), view, 1.0);
    let set = integrator::render::Settings {
        deep: 16,
        ..settings(24, 48, 2, 3, 0)
    };
    let snapshots = std::sync::Mutex::new(Vec::new());
    let write = |f: integrator::film::Film| snapshots.lock().expect("lock").push(f);
    let every = integrator::render::Checkpoints {
        every: std::time::Duration::ZERO,
        write: &write,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    let (whole, _) = pool
        .install(|| {
            integrator::render::render_rows::<_, 4>(&s, &set, &|_| true, &|| true, Some(&every))
        })
        .expect("render");
    let whole_deep = whole.deep.as_ref().expect("deep");
    let taken = snapshots.into_inner().expect("lock");
    assert!(taken.len() > 10, "{} snapshots", taken.len());
    for (k, f) in taken.iter().enumerate() {
        let d = f.deep.as_ref().expect("deep");
        for (i, &n) in f.samples.iter().enumerate() {
            let want = if n > 0 { whole_deep.pixel(i) } else { &[][..] };
            assert_eq!(d.pixel(i), want, "snapshot {k}, pixel {i} ({n} samples)");
        }
    }
}
