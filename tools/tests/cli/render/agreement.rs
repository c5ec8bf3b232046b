//! Independent estimators agree on shipped frames: wavelength counts, trackers and
//! transmittance estimators, instances, emission estimators, chromatic modes, voxel centres.

use super::{
    assert_blocks_agree, block_stats, block_stats_from, fire_body, plume, render_body,
    seed_renders, shot, smoke_body, smoke_shot, tmp,
};
use plume_tests::data;

#[test]
fn one_four_and_eight_wavelengths_agree_on_a_shipped_frame() {
    // Mean luminance-weighted RGB of the whole image for N = 1, 4, 8, two seeds each; the
    // seed-to-seed spread gives the tolerance (plus 1% for its own uncertainty).
    let dir = tmp("hero");
    let mut means = Vec::new();
    for n in [1, 4, 8] {
        let mut m = Vec::new();
        for seed in [1, 2] {
            let s = smoke_shot(&dir, "");
            let body = std::fs::read_to_string(&s).expect("read").replace(
                "[render]\nspp = 8",
                &format!("[render]\nspp = 16\nseed = {seed}\nwavelengths = {n}"),
            );
            std::fs::write(&s, body).expect("write");
            let r = plume(&["render", s.to_str().expect("utf-8")]);
            assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
            let img = super::read_exr(&dir.join("out.exr"));
            let mean: [f64; 3] = ["R", "G", "B"].map(|c| {
                img.channels[c].iter().map(|&v| f64::from(v)).sum::<f64>() / (48.0 * 48.0)
            });
            m.push(mean);
        }
        means.push((n, m));
    }
    for c in 0..3 {
        let avg: Vec<f64> = means
            .iter()
            .map(|(_, m)| 0.5 * (m[0][c] + m[1][c]))
            .collect();
        let var: Vec<f64> = means
            .iter()
            .map(|(_, m)| (m[0][c] - m[1][c]).powi(2) / 4.0)
            .collect();
        for k in 1..3 {
            let tol = 4.0 * (var[0] + var[k]).sqrt() + 0.01 * avg[0];
            assert!(
                (avg[k] - avg[0]).abs() < tol,
                "channel {c}: N={} mean {} vs N=1 {} (tol {tol})",
                means[k].0,
                avg[k],
                avg[0]
            );
        }
    }
}

#[test]
fn every_tracker_and_transmittance_estimator_agree_on_a_shipped_frame() {
    // Against delta + ratio tracking, six seeds each.
    let dir = tmp("trackers");
    let d = block_stats(&dir, |seed| smoke_body(&dir, &format!("seed = {seed}")));
    for other in [
        "tracking = \"regular\"",
        "transmittance = \"residual_minorant\"",
        "transmittance = \"residual_mean\"",
        "transmittance = \"track_length\"",
        "free_flight = \"decomposition\"",
    ] {
        let r = block_stats(&dir, |seed| {
            smoke_body(&dir, &format!("seed = {seed}\n{other}"))
        });
        assert_blocks_agree(&d, &r, other);
    }
}

#[test]
fn two_coincident_instances_at_half_density_render_like_one() {
    // The same frame twice at density_scale 0.5 (walks merged, majorants summed, collisions
    // shared between them) against the frame once.
    let dir = tmp("instances");
    let one = block_stats(&dir, |seed| smoke_body(&dir, &format!("seed = {seed}")));
    let vdb = data().join("smoke/fluid_data_0020.vdb");
    let two = block_stats(&dir, |seed| {
        smoke_body(&dir, &format!("seed = {seed}")).replace(
            "[medium]",
            &format!(
                "density_scale = 0.5\n[[instance]]\nfile = \"{}\"\ndensity_scale = 0.5\nscale = 1.0\n[medium]",
                vdb.display()
            ),
        )
    });
    assert_blocks_agree(&one, &two, "two half-density instances");
    // Moved out of the camera's view, the second instance leaves a dimmer, different image.
    let moved = block_stats(&dir, |seed| {
        smoke_body(&dir, &format!("seed = {seed}")).replace(
            "[medium]",
            &format!(
                "density_scale = 0.5\n[[instance]]\nfile = \"{}\"\ndensity_scale = 0.5\ntranslate = [0.0, 0.0, 30.0]\n[medium]",
                vdb.display()
            ),
        )
    });
    // Half the density (the plume is optically thick, so it changes less than one might
    // think): somewhere by far more than the noise.
    let z = one
        .iter()
        .zip(&moved)
        .map(|((m1, v1), (m2, v2))| (m1 - m2).abs() / (v1 + v2).sqrt().max(1e-12))
        .fold(0.0f64, f64::max);
    assert!(
        z > 6.0,
        "moving one half away should change the image: largest |z| {z}"
    );
}

#[test]
fn every_emission_estimator_agrees_on_a_shipped_fire_frame() {
    // The fire frame lit by its own flames (and a dim sky): collision, nee, fnee, line,
    // line_nee and line_fnee, and collision and fnee (the shipped fire's) with forced
    // first scattering on the camera rays, six seeds each, per 12 × 12 block. nee and
    // line_nee render four times the samples: their block means are right-skewed by
    // fireflies from vertices near the flame (block 6 over 24 seeds at 16 spp: 0.105–0.164,
    // collision's 0.114–0.128), so that six seeds at 16 spp often miss the tail, and with it
    // their own variance (seeds 1–6 read 9% low at 4.5 σ̂; all 24 agree).
    let dir = tmp("emission");
    // `forced` in the tracking column: delta tracking with forced camera rays.
    let body = |seed: u64, tracking: &str, estimator: &str| {
        let b = match tracking {
            "forced" => fire_body(&dir, seed, "delta", estimator).replace(
                "tracking = \"delta\"",
                "tracking = \"delta\"\ncamera_rays = \"forced\"",
            ),
            _ => fire_body(&dir, seed, tracking, estimator),
        };
        if estimator.ends_with("nee") && !estimator.ends_with("fnee") {
            b.replace("spp = 16", "spp = 64")
        } else {
            b
        }
    };
    let reference = block_stats(&dir, |seed| body(seed, "delta", "collision"));
    assert!(
        reference[5].0 > 0.02,
        "the fire should glow: {:?}",
        reference[5]
    );
    for (tracking, estimator) in [
        ("delta", "nee"),
        ("delta", "fnee"),
        ("regular", "line"),
        ("regular", "line_nee"),
        ("regular", "line_fnee"),
        ("forced", "collision"),
        ("forced", "fnee"),
    ] {
        let r = block_stats(&dir, |seed| body(seed, tracking, estimator));
        assert_blocks_agree(&reference, &r, &format!("{estimator} ({tracking})"));
    }
}

#[test]
fn spectral_tracking_hero_mis_and_single_wavelengths_agree_on_a_chromatic_frame() {
    // The smoke frame with an extinction that rises from red to blue: spectral tracking
    // (history-aware probabilities) and hero-wavelength MIS over null-scattering PDFs under
    // delta tracking, each also with forced camera rays, hero-wavelength MIS under regular
    // tracking, and single-wavelength paths, six seeds each, per 12 × 12 block. (The max
    // probabilities are unbiased too but converge far too slowly in this dense smoke: a
    // wavelength the strongest absorber would kill survives only on rare, heavy paths;
    // integrator/tests/chromatic.rs checks them on a moderate medium.)
    let dir = tmp("chromatic");
    let body = |seed: u64, render: &str| {
        smoke_body(&dir, &format!("seed = {seed}\n{render}"))
            .replace("sigma_t = 60.0", "sigma_t = [20.0, 50.0, 110.0]")
            .replace("albedo = 0.95", "albedo = [0.95, 0.85, 0.7]")
    };
    let reference = block_stats(&dir, |seed| body(seed, "tracking = \"regular\""));
    for other in [
        "spectral = \"history\"",
        "spectral = \"hero\"",
        "tracking = \"regular\"\nwavelengths = 1",
        "spectral = \"history\"\ncamera_rays = \"forced\"",
        "spectral = \"hero\"\ncamera_rays = \"forced\"",
    ] {
        let r = block_stats(&dir, |seed| body(seed, other));
        assert_blocks_agree(&reference, &r, other);
    }
}

#[test]
fn a_fire_in_chromatic_soot_renders_like_single_wavelength_paths() {
    // The fire frame with data/shots/fire_soot.toml's extinction (falling as 1/λ): line_nee
    // and line_fnee with hero-wavelength MIS under regular tracking, and collision gathering
    // with spectral tracking and with hero-wavelength MIS under delta tracking (and FNEE
    // with forced camera rays under both, and hero MIS with absorption events), against line
    // emission with one wavelength a path, whose weights span no wavelengths, six seeds each
    // per block.
    let dir = tmp("soot");
    let soot = std::fs::read_to_string(data().join("shots/fire_soot.toml")).expect("soot shot");
    let sigma = soot
        .lines()
        .find(|l| l.starts_with("sigma_t = {"))
        .expect("the shot's tabulated sigma_t");
    // `forced` in the tracking column: delta tracking with forced camera rays.
    // `hero+event` in the spectral column: hero MIS with absorption events.
    let body = |seed: u64, tracking: &str, estimator: &str, wavelengths: u32, spectral: &str| {
        let (tracking, camera) = match tracking {
            "forced" => ("delta", "forced"),
            t => (t, "analog"),
        };
        let (spectral, absorption) = match spectral {
            "hero+event" => ("hero", "event"),
            s => (s, "weight"),
        };
        fire_body(&dir, seed, tracking, estimator)
            .replace("sigma_t = 150.0", sigma)
            .replace(
                &format!("tracking = \"{tracking}\""),
                &format!(
                    "tracking = \"{tracking}\"\nwavelengths = {wavelengths}\nspectral = \"{spectral}\"\ncamera_rays = \"{camera}\"\nabsorption = \"{absorption}\""
                ),
            )
    };
    // The red and the blue apart: the luminance alone hides a wavelength mix-up, whose
    // errors of opposite sign at the two ends of the spectrum nearly cancel in it. Each
    // configuration renders its six seeds once, weighed for both channels.
    let channels = [("R", [1.0, 0.0, 0.0]), ("B", [0.0, 0.0, 1.0])];
    let one = seed_renders(&dir, |seed| body(seed, "regular", "line", 1, "hero"));
    let one = channels.map(|(_, rgb)| block_stats_from(&one, rgb));
    assert!(one[0][5].0 > 0.01, "the fire should glow: {:?}", one[0][5]);
    for (tracking, estimator, spectral) in [
        ("regular", "line_nee", "hero"),
        ("regular", "line_fnee", "hero"),
        ("delta", "collision", "history"),
        ("delta", "collision", "hero"),
        ("forced", "fnee", "history"),
        ("forced", "fnee", "hero"),
        ("forced", "fnee", "hero+event"),
    ] {
        let runs = seed_renders(&dir, |seed| body(seed, tracking, estimator, 4, spectral));
        for ((channel, rgb), one) in channels.iter().zip(&one) {
            let r = block_stats_from(&runs, *rgb);
            assert_blocks_agree(one, &r, &format!("{estimator}, {spectral}, {channel}"));
        }
    }
    // The summary line names how the wavelengths share the flights.
    let r = plume(&[
        "render",
        shot(&dir, &body(1, "delta", "collision", 4, "history"))
            .to_str()
            .expect("utf-8"),
    ]);
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(
        out.contains(
            "delta tracking with spectral tracking (history probabilities, wavelength roulette)"
        ),
        "{out}"
    );
    let hero = body(1, "delta", "collision", 4, "hero+event");
    let r = plume(&["render", shot(&dir, &hero).to_str().expect("utf-8")]);
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(
        out.contains(
            "delta tracking with hero-wavelength MIS, absorption events, collision emission"
        ),
        "{out}{}",
        String::from_utf8_lossy(&r.stderr)
    );
    // A misspelt absorption is named with its choices.
    let bad = hero.replace("absorption = \"event\"", "absorption = \"events\"");
    let r = plume(&["render", shot(&dir, &bad).to_str().expect("utf-8")]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("render.absorption must be weight or event"),
        "{err}"
    );
}

/// A shot's `voxel_center = "auto"` (the default) reads a Mantaflow frame at cell centres:
/// the same image, bit for bit, as `"cell"`, and not the image of `"index"` (half a voxel
/// off).
#[test]
fn a_shot_reads_a_mantaflow_frame_at_cell_centres_by_default() {
    let dir = tmp("auto-center");
    let good = std::fs::read_to_string(smoke_shot(&dir, "")).expect("read");
    assert!(!good.contains("voxel_center"), "{good}");
    let with = |c: &str| good.replace("[medium]", &format!("voxel_center = \"{c}\"\n[medium]"));
    let auto = render_body(&dir, &good);
    let cell = render_body(&dir, &with("cell"));
    let index = render_body(&dir, &with("index"));
    assert!(auto == cell, "auto and cell differ");
    let moved = auto
        .iter()
        .zip(&index)
        .filter(|(a, b)| (a[0] - b[0]).abs() > 1e-3)
        .count();
    assert!(moved > 100, "index moves only {moved} pixels");
    // An asset keeps the centre, lookup and grids it was converted with (cell, trilinear,
    // Mantaflow's names): a shot naming others is refused, one naming the same or nothing
    // renders.
    let asset = dir.join("smoke.plume");
    let vdb = data().join("smoke/fluid_data_0020.vdb");
    let r = super::convert_file(&vdb, &asset, &["--structures", "kdtree"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let of_asset = good.replace(&vdb.display().to_string(), "smoke.plume");
    for (keys, refused) in [
        (
            "voxel_center = \"index\"",
            Some("voxel_center = \"index\", but this asset was converted with its voxel values at cell centres (plume convert --center cell)"),
        ),
        (
            "lookup = \"nearest\"",
            Some("lookup = \"nearest\", but this asset was converted with majorants for trilinear lookups (plume convert --lookup trilinear)"),
        ),
        (
            "grids = { density = \"flame\" }",
            Some("grids names OpenVDB grids, and an asset's channels were read from its frame's grids when it was converted (plume convert --grid CHANNEL=GRID)"),
        ),
        ("voxel_center = \"cell\"\nlookup = \"trilinear\"", None),
        ("", None),
    ] {
        let body = of_asset.replace("[medium]", &format!("{keys}\n[medium]"));
        let r = plume(&["render", shot(&dir, &body).to_str().expect("utf-8")]);
        let e = String::from_utf8_lossy(&r.stderr);
        match refused {
            Some(needle) => assert!(!r.status.success() && e.contains(needle), "{keys}: {e}"),
            None => assert!(r.status.success(), "{keys}: {e}"),
        }
    }
}

/// Exact colour in grey media (`render.exact_colour`, the default) integrates each light's
/// and flame's spectrum exactly instead of estimating it from the path's wavelengths: on the
/// sun- and sky-lit smoke frame (with an RGB environment map) and on the burning fire frame
/// (collision gathering and FNEE; Blender's flame model and pbrt's physical one, which reads
/// the temperature grid), each channel's block means agree with the spectral
/// estimate's over six seeds, and the chromaticity noise between two seeds falls: to under
/// half the spectral estimate's on the smoke, under 0.85 of it in the fire.
#[test]
fn exact_colour_keeps_the_mean_and_loses_the_colour_noise() {
    let dir = tmp("exact_colour");
    let map = dir.join("sky.exr");
    exr::prelude::write_rgb_file(&map, 32, 16, |x, _y| {
        (0.1 + 0.01 * x as f32, 0.2f32, 0.3f32)
    })
    .expect("write map");
    let smoke = |seed: u64, exact: bool| {
        smoke_body(&dir, &format!("seed = {seed}\nexact_colour = {exact}")).replace(
            "[environment]\nintensity = 0.25",
            &format!(
                "[environment]\nintensity = 0.1\nmap = \"{}\"",
                map.display()
            ),
        )
    };
    let fire = |seed: u64, exact: bool, estimator: &str| {
        fire_body(&dir, seed, "delta", estimator)
            .replace("spp = 16", &format!("spp = 16\nexact_colour = {exact}"))
    };
    type Body<'a> = Box<dyn Fn(u64, bool) -> String + 'a>;
    // The largest ratio of colour noise, exact over sampled: in the fire the chromaticity
    // also varies with which flames a path reaches, which no wavelength choice removes.
    let scenes: [(&str, Body, f64); 4] = [
        ("smoke", Box::new(smoke), 0.5),
        (
            "fire, collision",
            Box::new(|s, e| fire(s, e, "collision")),
            0.85,
        ),
        ("fire, fnee", Box::new(|s, e| fire(s, e, "fnee")), 0.85),
        (
            "fire, physical",
            Box::new(|s, e| {
                fire(s, e, "fnee").replace(
                    "[emission]\n",
                    "[emission]\nmodel = \"physical\"\ntemperature_scale = 1000.0\nnormalize_at = 1500.0\n",
                )
            }),
            0.85,
        ),
    ];
    for (what, body, most) in &scenes {
        assert!(
            body(1, true).contains("exact_colour = true"),
            "{what}: the setting is in"
        );
        // Six seeds each way, rendered once: weighed for every channel, and seeds 1 and 2
        // for the colour noise.
        let exact = seed_renders(&dir, |seed| body(seed, true));
        let sampled = seed_renders(&dir, |seed| body(seed, false));
        for (c, rgb) in [
            ("R", [1.0, 0.0, 0.0]),
            ("G", [0.0, 1.0, 0.0]),
            ("B", [0.0, 0.0, 1.0]),
        ] {
            assert_blocks_agree(
                &block_stats_from(&sampled, rgb),
                &block_stats_from(&exact, rgb),
                &format!("{what}, {c}, exact colour"),
            );
        }
        // Colour noise: the mean square difference between two seeds' chroma.
        let chroma_noise = |runs: &[Vec<[f64; 3]>]| {
            let (a, b) = (&runs[0], &runs[1]);
            // Chromaticity (r, b over the sum), free of the luminance's own noise.
            let d = |p: &[f64; 3], q: &[f64; 3]| {
                let (sp, sq) = (p.iter().sum::<f64>(), q.iter().sum::<f64>());
                if sp <= 1e-3 || sq <= 1e-3 {
                    return 0.0;
                }
                (p[0] / sp - q[0] / sq).powi(2) + (p[2] / sp - q[2] / sq).powi(2)
            };
            a.iter().zip(b).map(|(p, q)| d(p, q)).sum::<f64>() / a.len() as f64
        };
        let (exact, sampled) = (chroma_noise(&exact), chroma_noise(&sampled));
        eprintln!("{what}: colour noise {exact:.3e} exact, {sampled:.3e} sampled");
        assert!(
            exact < most * sampled,
            "{what}: colour noise {exact} against {sampled}"
        );
    }
}
