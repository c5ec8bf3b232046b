//! Adaptive sampling: samples go where the variance is, every pixel that stopped early met
//! the threshold, the first pass is a uniform render, and the image agrees with the
//! analytic transmittance of an absorbing cube.

use crate::common;

use common::{camera, cube, grey, scene, settings, walks};
use integrator::adaptive::{neighbourhood_error, render_adaptive, Adaptive};
use integrator::render::render;

/// 24 × 24 pixels, looking along x from far away: the unit cube fills the middle 12 × 12
/// pixels (image half-width 1 unit at the cube), sky all round.
fn view() -> integrator::camera::Camera {
    let fov = 2.0 * (1.0f64 / 1000.5).atan().to_degrees();
    camera([-1000.0, 0.5, 0.5], [0.5, 0.5, 0.5], fov, 24, 24)
}

#[test]
fn adaptive_sampling_spends_its_samples_on_the_noisy_pixels_and_agrees_with_the_truth() {
    // An absorbing cube (albedo 0) of optical depth 1 under a sky of luminance 1: a camera
    // sample through the cube sees the sky with probability T = e⁻¹, else 0.
    let v = cube(1.0, 1.0);
    let (kd, _) = walks(&v);
    let s = scene(&v, &kd, grey(1.0, 0.0, 0.0), view(), 1.0);
    let max_spp = 2048;
    let base = settings(24, 24, max_spp, 7, 0);
    let adaptive = Adaptive {
        threshold: 0.01,
        min_spp: 16,
    };
    let (film, stats, report) =
        render_adaptive::<_, 4>(&s, &base, &adaptive, None, &|_| true, None).expect("render");
    assert_eq!(
        stats.paths,
        film.samples.iter().map(|&n| u64::from(n)).sum::<u64>()
    );
    // Every pixel either met the threshold (its neighbourhood's error) or ran out of room.
    let error = neighbourhood_error(&film);
    let step = adaptive.step();
    for (i, (&e, &n)) in error.iter().zip(&film.samples).enumerate() {
        assert!(n >= 16 && n <= max_spp, "pixel {i}: {n} samples");
        assert!(
            e <= 0.01 || n + step > max_spp,
            "pixel {i}: error {e} with {n} samples"
        );
    }
    let above = error.iter().filter(|&&e| e > 0.01).count();
    assert_eq!(report.unconverged, above, "{report:?}");
    // The cube's pixels (Bernoulli outcomes) take far more samples than the sky's (only
    // the hero wavelengths' colour noise).
    let inside = |x: usize, y: usize| (7..17).contains(&x) && (7..17).contains(&y);
    let outside = |x: usize, y: usize| !(5..19).contains(&x) || !(5..19).contains(&y);
    let mean_of = |keep: &dyn Fn(usize, usize) -> bool, f: &dyn Fn(usize) -> f64| {
        let v: Vec<f64> = (0..24 * 24)
            .filter(|&i| keep(i % 24, i / 24))
            .map(f)
            .collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
        (m, (var / v.len() as f64).sqrt())
    };
    let spp = |i: usize| f64::from(film.samples[i]);
    let (spp_in, _) = mean_of(&inside, &spp);
    let (spp_out, _) = mean_of(&outside, &spp);
    assert!(spp_in > 8.0 * spp_out, "cube {spp_in} spp, sky {spp_out}");
    // The cube's pixels see the sky's luminance times T = e⁻¹. The pixels' spread gives
    // the standard error of their mean; stopping on a pixel's own estimate may bias it,
    // and the test allows none beyond 4 se.
    let y = |i: usize| film.xyz[i][1] / f64::from(film.samples[i]);
    let (sky, sky_se) = mean_of(&outside, &y);
    let (through, se) = mean_of(&inside, &y);
    let want = sky * (-1.0f64).exp();
    let tol = 4.0 * (se * se + (sky_se * (-1.0f64).exp()).powi(2)).sqrt();
    assert!(
        (through - want).abs() < tol,
        "through the cube {through} ± {se}, want {want} (sky {sky} ± {sky_se})"
    );
}

#[test]
fn a_threshold_no_pixel_exceeds_renders_the_uniform_first_pass_bit_for_bit() {
    let v = cube(1.0, 1.0);
    let (kd, _) = walks(&v);
    let s = scene(&v, &kd, grey(1.0, 0.5, 0.3), view(), 1.0);
    let adaptive = Adaptive {
        threshold: 1e9,
        min_spp: 8,
    };
    let (film, _, report) = render_adaptive::<_, 4>(
        &s,
        &settings(24, 24, 64, 3, 0),
        &adaptive,
        None,
        &|_| true,
        None,
    )
    .expect("adaptive");
    let (uniform, _) = render::<_, 4>(&s, &settings(24, 24, 8, 3, 0), &|| {}).expect("uniform");
    assert_eq!(report.passes, 1);
    assert!(film.samples.iter().all(|&n| n == 8));
    assert_eq!(film.xyz, uniform.xyz);
    assert_eq!(film.y_squared, uniform.y_squared);
}

/// A render's progress that says to stop at its `n`th call (`calls` counts them, from 0).
fn stop_after_calls(calls: &std::sync::atomic::AtomicU32, n: u32) -> impl Fn(f64) -> bool + '_ {
    calls.store(0, std::sync::atomic::Ordering::SeqCst);
    move |_: f64| calls.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1 < n
}

#[test]
fn progressive_renders_stop_after_the_pass_whose_progress_says_so() {
    // (An interrupt.) A time budget of 20 s, far beyond three passes of this image (a broken
    // stop then fails in 20 s, not an hour), and progress that asks to stop after its third
    // call: three passes of `spp` samples a pixel, or under adaptive sampling the first
    // pass and the one after progress's second call.
    let v = cube(1.0, 1.0);
    let (kd, _) = walks(&v);
    let s = scene(&v, &kd, grey(1.0, 0.0, 0.0), view(), 1.0);
    let calls = std::sync::atomic::AtomicU32::new(0);
    let stop_at = |n: u32| stop_after_calls(&calls, n);
    let budget = std::time::Duration::from_secs(20);
    let (film, _, passes) = integrator::render::render_for::<_, 4>(
        &s,
        &settings(24, 24, 2, 1, 0),
        budget,
        &stop_at(3),
        None,
    )
    .expect("render");
    assert_eq!(passes, 3);
    assert!(
        film.samples.iter().all(|&n| n == 6),
        "{:?}",
        &film.samples[..4]
    );
    let adaptive = Adaptive {
        threshold: 1e-6,
        min_spp: 16,
    };
    for limit in [Some(budget), None] {
        let (film, _, report) = render_adaptive::<_, 4>(
            &s,
            &settings(24, 24, 4096, 1, 0),
            &adaptive,
            limit,
            &stop_at(2),
            None,
        )
        .expect("render");
        assert_eq!(report.passes, 2, "limit {limit:?}");
        let most = film.samples.iter().max().copied().unwrap_or(0);
        assert_eq!(most, 16 + adaptive.step(), "limit {limit:?}");
    }
}

#[test]
fn progressive_checkpoints_get_the_passes_so_far_between_two_passes() {
    // Checkpoints due at once: each pass but the last is offered, whole, with the samples
    // of the passes before it; the last goes to the caller, not to a checkpoint. Progress
    // stops the render after its fourth call (four passes).
    let v = cube(1.0, 1.0);
    let (kd, _) = walks(&v);
    let s = scene(&v, &kd, grey(1.0, 0.0, 0.0), view(), 1.0);
    let snapshots = std::sync::Mutex::new(Vec::<integrator::film::Film>::new());
    let write = |f: integrator::film::Film| snapshots.lock().expect("lock").push(f);
    let every = integrator::render::Checkpoints {
        every: std::time::Duration::ZERO,
        write: &write,
    };
    let calls = std::sync::atomic::AtomicU32::new(0);
    let stop_after = |n: u32| stop_after_calls(&calls, n);
    let budget = std::time::Duration::from_secs(20);
    let (film, _, passes) = integrator::render::render_for::<_, 4>(
        &s,
        &settings(16, 16, 2, 1, 0),
        budget,
        &stop_after(4),
        Some(&every),
    )
    .expect("render");
    assert_eq!(passes, 4);
    let taken = std::mem::take(&mut *snapshots.lock().expect("lock"));
    let counts: Vec<Vec<u32>> = taken.iter().map(|f| f.samples.clone()).collect();
    assert_eq!(counts.len(), 3, "a snapshot before each later pass");
    for (k, c) in counts.iter().enumerate() {
        assert!(
            c.iter().all(|&n| n == 2 * (k as u32 + 1)),
            "snapshot {k}: {:?}",
            &c[..4]
        );
    }
    // A snapshot is the render so far, bit for bit: the third is a render of three passes.
    let (three, _, _) = integrator::render::render_for::<_, 4>(
        &s,
        &settings(16, 16, 2, 1, 0),
        budget,
        &stop_after(3),
        None,
    )
    .expect("render");
    assert!(taken[2].xyz == three.xyz && taken[2].samples == three.samples);
    assert!(film.xyz != three.xyz, "the fourth pass adds to it");
    // A time budget that is never due writes nothing; adaptive sampling offers its first
    // pass, uniform at min_spp, before its second.
    let never = integrator::render::Checkpoints {
        every: std::time::Duration::from_secs(3600),
        write: &write,
    };
    integrator::render::render_for::<_, 4>(
        &s,
        &settings(16, 16, 2, 1, 0),
        budget,
        &stop_after(3),
        Some(&never),
    )
    .expect("render");
    assert!(snapshots.lock().expect("lock").is_empty());
    let adaptive = Adaptive {
        threshold: 1e-6,
        min_spp: 16,
    };
    render_adaptive::<_, 4>(
        &s,
        &settings(16, 16, 4096, 1, 0),
        &adaptive,
        None,
        &stop_after(3),
        Some(&every),
    )
    .expect("render");
    let taken = snapshots.lock().expect("lock");
    assert_eq!(taken.len(), 2, "before the second and third passes");
    assert!(taken[0].samples.iter().all(|&n| n == 16));
    let most = taken[1].samples.iter().max().copied().unwrap_or(0);
    assert_eq!(most, 16 + adaptive.step());
}
