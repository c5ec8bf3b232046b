//! `plume render` as users run it: a shipped frame renders to a readable EXR whose values
//! make sense, and bad shot files get clear errors.

use super::{plume, tmp};
use plume_tests::data;

fn shot(dir: &std::path::Path, body: &str) -> std::path::PathBuf {
    let p = dir.join("shot.toml");
    std::fs::write(&p, body).expect("write shot");
    p
}

fn smoke_shot(dir: &std::path::Path, extra: &str) -> std::path::PathBuf {
    let vdb = data().join("smoke/fluid_data_0020.vdb");
    shot(
        dir,
        &format!(
            r#"
[volume]
file = "{}"
[medium]
sigma_t = 60.0
albedo = 0.95
g = 0.4
[camera]
eye = [1.48, -3.2, 1.6]
look_at = [1.48, 1.48, 1.35]
fov = 32.0
width = 48
height = 48
[render]
spp = 8
[environment]
intensity = 0.25
[sun]
direction = [-0.6, -0.5, 0.8]
intensity = 2.5
[output]
exr = "out.exr"
png = "out.png"
{extra}
"#,
            vdb.display()
        ),
    )
}

#[test]
fn a_shipped_frame_renders_to_a_sensible_exr_and_png() {
    let dir = tmp("ok");
    let s = smoke_shot(&dir, "");
    let r = plume(&["render", s.to_str().expect("utf-8")]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(
        out.contains("rendered 48x48 at 8 spp") && out.contains("paths/s"),
        "{out}"
    );
    assert!(dir.join("out.png").is_file());
    let img = super::read_exr(&dir.join("out.exr"));
    assert_eq!((img.width, img.height), (48, 48));
    let px: Vec<Vec<[f32; 4]>> = (0..48)
        .map(|y| (0..48).map(|x| img.rgba(x, y)).collect())
        .collect();
    for row in &px {
        for &[r, g, b, a] in row {
            // Spectral noise may put a few colours a hair outside the sRGB gamut; nothing
            // may be NaN, infinite or far negative.
            assert!(
                [r, g, b, a].iter().all(|v| v.is_finite() && *v > -0.05),
                "bad pixel {r} {g} {b} {a}"
            );
        }
    }
    // The top rows see only the sky: alpha 0, and on average the sky's grey (D65 at
    // Y = 0.25 is sRGB 0.25). Single pixels carry spectral noise (σ ≈ 0.06 in R at 8 spp).
    let sky: Vec<[f32; 4]> = px[..4].iter().flatten().copied().collect();
    assert!(sky.iter().all(|p| p[3] == 0.0), "sky alpha");
    let n = sky.len() as f32;
    let mean = [
        sky.iter().map(|p| p[0]).sum::<f32>() / n,
        sky.iter().map(|p| p[1]).sum::<f32>() / n,
        sky.iter().map(|p| p[2]).sum::<f32>() / n,
    ];
    for c in mean {
        assert!((c - 0.25).abs() < 0.03, "sky mean {mean:?}");
    }
    // The plume's middle (a little below the centre of the frame) is opaque.
    let mid = px[28][24];
    assert!(mid[3] > 0.9, "plume pixel {mid:?}");
}

#[test]
fn an_output_that_cannot_be_written_gets_a_clear_error_and_loses_nothing() {
    let dir = tmp("unwritable");
    let s = smoke_shot(&dir, "");
    let s = s.to_str().expect("utf-8");
    // The EXR's path is a directory: the error names it and says so before the render, the
    // directory and what is in it stay, and no temporary file is left beside it.
    std::fs::create_dir_all(dir.join("out.exr").join("keep")).expect("dir");
    let r = plume(&["render", s, "--spp", "1"]);
    assert_eq!(r.status.code(), Some(1));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("output.exr ")
            && err.contains("out.exr: cannot be written (is a directory), so nothing was rendered")
            && !err.contains("panicked"),
        "{err}"
    );
    assert!(dir.join("out.exr").join("keep").is_dir());
    // So is a --stats-json that names a directory; the EXR and PNG are not written either.
    std::fs::remove_dir_all(dir.join("out.exr")).expect("rm");
    let r = plume(&[
        "render",
        s,
        "--spp",
        "1",
        "--stats-json",
        dir.to_str().expect("utf-8"),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        r.status.code() == Some(1)
            && err.contains("--stats-json ")
            && err.contains("(is a directory), so nothing was rendered"),
        "{err}"
    );
    assert!(!dir.join("out.exr").exists() && !dir.join("out.png").exists());
    // The PNG's folder is a file: the error names the folder, and the EXR that would have
    // been written before the PNG failed is not.
    std::fs::write(dir.join("blocker"), b"a file").expect("file");
    let png = dir.join("blocker").join("out.png");
    let r = plume(&[
        "render",
        s,
        "--spp",
        "1",
        "--png",
        png.to_str().expect("utf-8"),
    ]);
    assert_eq!(r.status.code(), Some(1));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("--png ")
            && err.contains("cannot create its folder")
            && err.contains("blocker")
            && !err.contains("panicked"),
        "{err}"
    );
    assert!(!dir.join("out.exr").exists());
    assert_eq!(std::fs::read(dir.join("blocker")).expect("file"), b"a file");
    let names: Vec<String> = std::fs::read_dir(&dir)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(names.is_empty(), "temporaries left: {names:?}");
}

#[test]
fn bad_shot_files_get_clear_errors() {
    let dir = tmp("bad");
    // The good smoke shot with one edit.
    let good = std::fs::read_to_string(smoke_shot(&dir, "")).expect("read");
    let edit = |from: &str, to: &str| good.replace(from, to);
    let cases: Vec<(String, &str)> = vec![
        ("[volume]\nfile = \"x.vdb\"\n[medium\n".into(), "shot.toml"),
        (
            edit("albedo = 0.95", "albedo = 1.5"),
            // A bad value names its line (the shot's 6th) and key.
            "line 6, column 1: medium.albedo",
        ),
        (edit("g = 0.4", "g = 0.4\ncolour = 3"), "colour"),
        (
            edit("albedo = 0.95", "albedo = [0.9, 0.8]"),
            "line 6, column 10: expected a number, an RGB triple [r, g, b] or a table",
        ),
        (
            edit(
                "[medium]",
                "[[instance]]\nfile = \"a.vdb\"\nscale = \"big\"\n[medium]",
            ),
            "expected a number or one per axis [x, y, z]",
        ),
        (
            // Hero MIS under delta tracking needs every wavelength's extinction > 0.
            edit(
                "sigma_t = 60.0",
                "sigma_t = { nm = [400, 700], value = [0, 2] }",
            )
            .replace("[render]\n", "[render]\nspectral = \"hero\"\n"),
            "sigma_t must be > 0 at every wavelength",
        ),
        (
            edit(
                "sigma_t = 60.0",
                "sigma_t = { nm = [700, 400], value = [1, 2] }",
            ),
            "increasing wavelengths",
        ),
        (
            edit(
                "[sun]",
                "[emission]\nintensity = 1.0\nestimator = \"line_fnee\"\n[sun]",
            ),
            "set render.tracking = \"regular\"",
        ),
        (
            edit(
                "[sun]",
                "[emission]\nintensity = 1.0\nestimator = \"nee\"\nnear_field = -1.0\n[sun]",
            ),
            "emission.near_field = -1: expected a finite distance ≥ 0 in voxel edges",
        ),
        (
            edit(
                "[sun]",
                "[emission]\nintensity = 1.0\ntemperature_min = 2000.0\ntemperature_max = 1000.0\n[sun]",
            ),
            "emission.temperature_max must be finite and ≥ emission.temperature_min",
        ),
        (
            // Line 13 of the shot: height, not width.
            edit("height = 48", "height = 0"),
            "line 13, column 1: camera.height must be 1 … 16384 pixels",
        ),
        (
            // Each key of a light is named, at its line.
            edit(
                "[sun]",
                "[[light]]\nposition = [0.0, 0.0, 0.0]\nintensity = 1.0\nradius = -1.0\n[sun]",
            ),
            "light 1: radius must be finite and ≥ 0",
        ),
        (
            edit("[medium]", "voxel_center = \"middle\"\n[medium]"),
            "volume.voxel_center must be auto, cell or index",
        ),
        (
            edit(
                "[medium]",
                "[[instance]]\nfile = \"a.vdb\"\ng = 2.0\n[medium]",
            ),
            "line 6, column 1: instance 1: g must lie in",
        ),
        (
            edit("[medium]", "grids = { smoke = \"density\" }\n[medium]"),
            "unknown channel 'smoke'",
        ),
        (
            edit("[medium]", "grids = { density = \"smoke\" }\n[medium]"),
            "no grid 'smoke' for the density channel",
        ),
        (
            format!("{good}\n[motion_blur]\nmode = \"advected\"\nsub_frames = 1\n"),
            "motion_blur.sub_frames must be 2 to 1024",
        ),
        (
            format!("{good}\n[motion_blur]\nmode = \"lagrangian\"\n"),
            "motion_blur.mode must be eulerian, advected or interpolated",
        ),
        (
            edit("fluid_data_0020.vdb", "fluid_data_9999.vdb"),
            "fluid_data_9999.vdb",
        ),
        (
            edit(
                "look_at = [1.48, 1.48, 1.35]",
                "look_at = [1.48, -3.2, 1.6]",
            ),
            "camera",
        ),
    ];
    for (body, needle) in cases {
        let s = shot(&dir, &body);
        let r = plume(&["render", s.to_str().expect("utf-8")]);
        assert!(!r.status.success(), "accepted a bad shot ({needle})");
        let e = String::from_utf8_lossy(&r.stderr);
        assert!(
            e.contains(needle),
            "error for {needle} does not say so: {e}"
        );
        assert_eq!(e.lines().count(), 1, "one error line: {e}");
    }
    let r = plume(&["render", dir.join("missing.toml").to_str().expect("utf-8")]);
    assert!(!r.status.success() && String::from_utf8_lossy(&r.stderr).contains("missing.toml"));
    // A volume where the shot belongs is named for what it is; other binary files are not TOML.
    let asset = dir.join("a.plume");
    let vdb = data().join("smoke/fluid_data_0020.vdb");
    let r = super::convert_file(&vdb, &asset, &["--channels", "density"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    // Fire from a volume without flames is refused, not rendered dark.
    let fire = good
        .replace(&vdb.display().to_string(), "a.plume")
        .replace("[sun]", "[emission]\nintensity = 8.0\n[sun]");
    assert!(fire.contains("\"a.plume\""), "{fire}");
    let r = plume(&["render", shot(&dir, &fire).to_str().expect("utf-8")]);
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success()
            && e.contains("[emission] (model mantaflow) emits from the flame channel, and no volume has one (")
            && e.contains("a.plume has density)"),
        "{e}"
    );
    let binary = dir.join("binary.toml");
    std::fs::write(&binary, [0xff_u8, 0xfe, 0, 1, 2]).expect("write");
    for (file, needle) in [
        (
            vdb.clone(),
            "fluid_data_0020.vdb: an OpenVDB file, not a shot",
        ),
        (asset, "a.plume: a .plume asset, not a shot"),
        (binary, "binary.toml: not a shot file: a shot is TOML text"),
    ] {
        // `plume render` looks at a volume alone (the quick look); a bench needs a shot.
        let f = file.to_str().expect("utf-8");
        let r = plume(&["bench", "render", f, "--spp", "1", "--reference-spp", "1"]);
        let e = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success() && e.contains(needle), "{needle}: {e}");
    }
    // A file named as a volume that is not one (cut short, or another format) is read as
    // that volume, so that its reader says what is wrong, not the shot parser.
    let bytes = std::fs::read(&vdb).expect("read");
    let cut = dir.join("cut.vdb");
    std::fs::write(&cut, &bytes[..3000]).expect("write");
    let foreign = dir.join("foreign.vdb");
    std::fs::write(&foreign, [0xff_u8; 64]).expect("write");
    let not_asset = dir.join("foreign.plume");
    std::fs::write(&not_asset, [0xff_u8; 64]).expect("write");
    for (file, needle) in [
        (cut, "cut.vdb: corrupt or truncated"),
        (
            foreign,
            "foreign.vdb: not an OpenVDB file: no VDB magic number",
        ),
        (not_asset, "foreign.plume: not a plume asset"),
    ] {
        let r = plume(&["render", file.to_str().expect("utf-8"), "--spp", "1"]);
        let e = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success() && e.contains(needle), "{needle}: {e}");
        assert!(!e.contains("shot"), "{needle}: {e}");
    }
}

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

/// Renders the test smoke shot with `render` lines replaced, returning RGB per pixel.
fn render_body(dir: &std::path::Path, body: &str) -> Vec<[f64; 3]> {
    let s = shot(dir, body);
    let r = plume(&["render", s.to_str().expect("utf-8")]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let img = super::read_exr(&dir.join("out.exr"));
    (0..48 * 48)
        .map(|i| ["R", "G", "B"].map(|c| f64::from(img.channels[c][i])))
        .collect()
}

/// Means over 4 × 4 blocks of 12 × 12 pixels of the 48 × 48 smoke shot, over six seeds:
/// each block's mean and the variance of that mean. `body(seed)` is the shot file.
fn block_stats(dir: &std::path::Path, body: impl Fn(u64) -> String) -> Vec<(f64, f64)> {
    block_stats_of(dir, [1.0 / 3.0; 3], body)
}

/// [`block_stats`] of the pixels' RGB weighted by `rgb` (the mean by default).
fn block_stats_of(
    dir: &std::path::Path,
    rgb: [f64; 3],
    body: impl Fn(u64) -> String,
) -> Vec<(f64, f64)> {
    let block_means = |px: &[[f64; 3]]| -> Vec<f64> {
        let mut out = vec![0.0; 16];
        for (i, p) in px.iter().enumerate() {
            let (x, y) = (i % 48, i / 48);
            out[(y / 12) * 4 + x / 12] += (rgb[0] * p[0] + rgb[1] * p[1] + rgb[2] * p[2]) / 144.0;
        }
        out
    };
    let runs: Vec<Vec<f64>> = (1..=6)
        .map(|seed| block_means(&render_body(dir, &body(seed))))
        .collect();
    (0..16)
        .map(|k| {
            let xs: Vec<f64> = runs.iter().map(|r| r[k]).collect();
            let m = xs.iter().sum::<f64>() / 6.0;
            let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / 5.0 / 6.0;
            (m, v)
        })
        .collect()
}

/// Each block of `a` and `b` within 4 σ̂ plus 0.5%.
fn assert_blocks_agree(a: &[(f64, f64)], b: &[(f64, f64)], what: &str) {
    for (k, ((ma, va), (mb, vb))) in a.iter().zip(b).enumerate() {
        assert!(
            (ma - mb).abs() < 4.0 * (va + vb).sqrt() + 0.005 * ma.max(*mb),
            "block {k}: {ma} vs {what}: {mb}"
        );
    }
}

/// The smoke shot at 16 spp with `render` lines in its `[render]` table.
fn smoke_body(dir: &std::path::Path, render: &str) -> String {
    std::fs::read_to_string(smoke_shot(dir, ""))
        .expect("read")
        .replace(
            "[render]\nspp = 8",
            &format!("[render]\nspp = 16\n{render}"),
        )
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
fn a_frame_range_renders_one_image_per_frame_and_names_a_missing_frame() {
    let dir = tmp("frames");
    let pattern = data().join("smoke/fluid_data_00##.vdb");
    let body = std::fs::read_to_string(smoke_shot(&dir, ""))
        .expect("read")
        .replace("fluid_data_0020.vdb", "fluid_data_00##.vdb")
        .replace("exr = \"out.exr\"", "exr = \"seq_####.exr\"")
        .replace("png = \"out.png\"", "png = \"seq_####.png\"")
        .replace("spp = 8", "spp = 1");
    assert!(body.contains(&pattern.display().to_string()));
    let s = shot(&dir, &body);
    let r = plume(&["render", s.to_str().expect("utf-8"), "--frames", "20-22"]);
    assert!(
        !r.status.success(),
        "frame 22 is not shipped: the run must fail"
    );
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(out.contains("rendered 2 of 3 frames"), "{out}");
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("frame 22") && err.contains("fluid_data_0022.vdb"),
        "{err}"
    );
    for n in ["0020", "0021"] {
        assert!(
            dir.join(format!("seq_{n}.exr")).is_file()
                && dir.join(format!("seq_{n}.png")).is_file(),
            "frame {n} missing"
        );
    }
    let plain = smoke_shot(&dir, "");
    let r = plume(&[
        "render",
        plain.to_str().expect("utf-8"),
        "--frames",
        "20-21",
    ]);
    assert!(
        !r.status.success() && String::from_utf8_lossy(&r.stderr).contains("#### frame pattern")
    );
}

#[test]
fn an_environment_map_lights_the_shot_and_shows_behind_it() {
    // A uniform blue-ish lat-long map written with the exr crate: the sky behind the plume
    // must come out in the map's colour (RGB → spectrum → RGB round trip through rendering).
    let dir = tmp("envmap");
    let map = dir.join("sky.exr");
    exr::prelude::write_rgb_file(&map, 32, 16, |_x, _y| (0.2f32, 0.3f32, 0.6f32))
        .expect("write map");
    let s = smoke_shot(&dir, "");
    let body = std::fs::read_to_string(&s).expect("read").replace(
        "[environment]\nintensity = 0.25",
        &format!(
            "[environment]\nintensity = 0.0\nmap = \"{}\"",
            map.display()
        ),
    );
    let px = render_body(&dir, &body);
    let sky: Vec<[f64; 3]> = px[..48 * 4].to_vec();
    let n = sky.len() as f64;
    let mean = [0, 1, 2].map(|c| sky.iter().map(|p| p[c]).sum::<f64>() / n);
    for (c, want) in mean.iter().zip([0.2, 0.3, 0.6]) {
        assert!((c - want).abs() < 0.03, "sky {mean:?}, map (0.2, 0.3, 0.6)");
    }
    let bad = body.replace("sky.exr", "nowhere.exr");
    std::fs::write(&s, bad).expect("write");
    let r = plume(&["render", s.to_str().expect("utf-8")]);
    assert!(!r.status.success() && String::from_utf8_lossy(&r.stderr).contains("nowhere.exr"));
}

/// Every channel of an EXR by name.
fn exr_channels(path: &std::path::Path) -> std::collections::HashMap<String, Vec<f32>> {
    super::read_exr(path).channels
}

#[test]
fn the_exr_carries_emission_and_sample_count_aovs() {
    let dir = tmp("aov");
    // With emission and no other light, the emission AOV is the whole image.
    let s = smoke_shot(&dir, "");
    let body = std::fs::read_to_string(&s)
        .expect("read")
        .replace(
            "[environment]\nintensity = 0.25",
            "[environment]\nintensity = 0.0",
        )
        .replace(
            "[sun]\ndirection = [-0.6, -0.5, 0.8]\nintensity = 2.5",
            "[emission]\nintensity = 5.0",
        )
        .replace(
            &data()
                .join("smoke/fluid_data_0020.vdb")
                .display()
                .to_string(),
            &data()
                .join("fire/fluid_data_0024.vdb")
                .display()
                .to_string(),
        );
    let s = shot(&dir, &body);
    let r = plume(&["render", s.to_str().expect("utf-8")]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let ch = exr_channels(&dir.join("out.exr"));
    for name in [
        "R",
        "G",
        "B",
        "A",
        "emission.R",
        "emission.G",
        "emission.B",
        "samples",
    ] {
        assert!(
            ch.contains_key(name),
            "channel {name} missing: {:?}",
            ch.keys().collect::<Vec<_>>()
        );
    }
    assert!(ch["samples"].iter().all(|&v| v == 8.0), "samples AOV");
    for c in ["R", "G", "B"] {
        let (total, emitted) = (&ch[c], &ch[&format!("emission.{c}")]);
        let sum: f32 = emitted.iter().sum();
        assert!(sum > 0.0, "no emission in {c}");
        for (t, e) in total.iter().zip(emitted) {
            assert!(
                (t - e).abs() <= 1e-5 * t.abs().max(1.0),
                "{c}: total {t} vs emitted {e} with no other light"
            );
        }
    }
}

#[test]
fn render_options_override_the_shot_and_report_figures() {
    let dir = tmp("options");
    let s = smoke_shot(&dir, "");
    let s = s.to_str().expect("utf-8");
    let exr = |name: &str| dir.join(name).display().to_string();
    // -o, --png, --seed, --threads and --stats-json.
    let mut images = Vec::new();
    for threads in ["1", "2"] {
        let (o, json) = (
            exr(&format!("t{threads}.exr")),
            exr(&format!("t{threads}.json")),
        );
        let r = plume(&[
            "render",
            s,
            "-o",
            &o,
            "--png",
            &exr("p.png"),
            "--seed",
            "7",
            "--threads",
            threads,
            "--stats-json",
            &json,
        ]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let plural = if threads == "1" { "" } else { "s" };
        let out = String::from_utf8_lossy(&r.stdout);
        assert!(
            out.contains(&format!("({threads} thread{plural}; ")),
            "{out}"
        );
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).expect("stats json"))
                .expect("valid json");
        assert_eq!(j["paths"], 48 * 48 * 8, "{j}");
        for key in [
            "seconds",
            "paths_per_second",
            "density_lookups_per_path",
            "null_collisions_per_path",
        ] {
            assert!(j[key].as_f64().is_some_and(|v| v > 0.0), "{key}: {j}");
        }
        images.push(exr_channels(std::path::Path::new(&o))["R"].clone());
    }
    assert!(dir.join("p.png").exists() && !dir.join("out.exr").exists());
    assert_eq!(images[0], images[1], "1 and 2 threads differ");
    // Byte for byte: the EXR's blocks are written in increasing line order.
    let bytes = |n: &str| std::fs::read(dir.join(n)).expect("exr");
    assert!(
        bytes("t1.exr") == bytes("t2.exr"),
        "1 and 2 threads wrote other bytes"
    );
    // Another seed gives another image.
    let r = plume(&["render", s, "-o", &exr("s8.exr"), "--seed", "8"]);
    assert!(r.status.success());
    assert_ne!(exr_channels(&dir.join("s8.exr"))["R"], images[0]);
    // -o alone moves the preview beside the EXR; the shot's own PNG is not written.
    assert!(dir.join("s8.png").exists() && !dir.join("out.png").exists());
    assert!(String::from_utf8_lossy(&r.stdout).contains("s8.exr, "));
    // A time budget renders passes until it is spent and writes what it has.
    let r = plume(&["render", s, "-o", &exr("tl.exr"), "--time-limit", "1.0"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let samples = &exr_channels(&dir.join("tl.exr"))["samples"];
    assert!(
        samples[0] >= 2.0 && samples.iter().all(|&v| v == samples[0]),
        "{}",
        samples[0]
    );
    for bad in [
        vec!["--time-limit", "0"],
        vec!["--threads", "0"],
        vec!["--spp", "0"],
        vec!["--time-limit", "1", "--spp", "2"],
        // An output named for another format than the one written there.
        vec!["-o", "beauty.png"],
        vec!["--png", "preview.exr"],
    ] {
        let mut args = vec!["render", s];
        args.extend(bad.iter().copied());
        let r = plume(&args);
        assert!(!r.status.success(), "accepted {bad:?}");
        assert!(
            String::from_utf8_lossy(&r.stderr).contains(bad[0]),
            "{bad:?}"
        );
    }
}

/// The test shot on the fire frame lit by its own flames (and a dim sky), at `seed`, with
/// `tracking` and the emission `estimator`.
fn fire_body(dir: &std::path::Path, seed: u64, tracking: &str, estimator: &str) -> String {
    let fire = data().join("fire/fluid_data_0024.vdb");
    let smoke = data().join("smoke/fluid_data_0020.vdb");
    smoke_body(dir, &format!("seed = {seed}\ntracking = \"{tracking}\""))
        .replace(&smoke.display().to_string(), &fire.display().to_string())
        .replace("sigma_t = 60.0", "sigma_t = 150.0")
        .replace("albedo = 0.95", "albedo = 0.5")
        .replace(
            "look_at = [1.48, 1.48, 1.35]",
            "look_at = [1.48, 1.48, 1.7]",
        )
        .replace(
            "[sun]\ndirection = [-0.6, -0.5, 0.8]\nintensity = 2.5",
            &format!("[emission]\nintensity = 8.0\nestimator = \"{estimator}\""),
        )
}

#[test]
fn a_burning_frame_blurred_over_a_shutter_agrees_between_emission_estimators() {
    // The fire frame over a half-frame shutter, flame and temperature moving with the smoke:
    // collision gathering and NEE (whose emitter must cover where the flame goes) agree per
    // block, six seeds each, for time-resolved voxels and for Eulerian blur.
    // (integrator/tests/motion.rs checks fast motion analytically. Over long shutters NEE's
    // emitter, built from each voxel's maximum over the shutter, matches the emission at any
    // one time poorly and its fireflies outgrow six seeds: over a two-frame shutter it
    // agrees only when measured over 20 seeds.)
    let dir = tmp("fire_blur");
    let blurred = |seed: u64, estimator: &str, mode: &str| {
        format!(
            "{}\n[motion_blur]\nmode = \"{mode}\"\nsub_frames = 9\n",
            fire_body(&dir, seed, "delta", estimator)
                .replace("height = 48", "height = 48\nshutter = [-0.25, 0.25]")
        )
    };
    for mode in ["advected", "eulerian"] {
        let collision = block_stats(&dir, |seed| blurred(seed, "collision", mode));
        let nee = block_stats(&dir, |seed| blurred(seed, "nee", mode));
        assert_blocks_agree(&collision, &nee, &format!("{mode}, nee"));
    }
}

#[test]
fn every_emission_estimator_agrees_on_a_shipped_fire_frame() {
    // The fire frame lit by its own flames (and a dim sky): collision, nee, fnee, line,
    // line_nee and line_fnee, and collision and fnee (the shipped fire's) with forced
    // first scattering on the camera rays, six seeds each, per 12 × 12 block.
    let dir = tmp("emission");
    // `forced` in the tracking column: delta tracking with forced camera rays.
    let body = |seed: u64, tracking: &str, estimator: &str| match tracking {
        "forced" => fire_body(&dir, seed, "delta", estimator).replace(
            "tracking = \"delta\"",
            "tracking = \"delta\"\ncamera_rays = \"forced\"",
        ),
        _ => fire_body(&dir, seed, tracking, estimator),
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
fn time_resolved_blur_renders_the_static_frame_when_closed_and_suits_every_tracker() {
    // `advected` motion blur with the shutter closed at the cached frame: every voxel's
    // curve is its own value, the kd-tree is rebuilt from the curves' bounds, and the image
    // must match the static render (block means, six seeds each).
    let dir = tmp("advected");
    let still = block_stats(&dir, |seed| smoke_body(&dir, &format!("seed = {seed}")));
    let resolved = block_stats(&dir, |seed| {
        format!(
            "{}\n[motion_blur]\nmode = \"advected\"\nsub_frames = 3\n",
            smoke_body(&dir, &format!("seed = {seed}"))
        )
    });
    assert_blocks_agree(&still, &resolved, "advected, shutter closed");
    // Over a half-frame shutter, regular tracking on the curves at each path's time (its
    // voxel walk covering the shutter) agrees with delta tracking.
    let blurred = |seed: u64, tracking: &str| {
        format!(
            "{}\n[motion_blur]\nmode = \"advected\"\nsub_frames = 5\n",
            smoke_body(&dir, &format!("seed = {seed}\ntracking = \"{tracking}\""))
                .replace("height = 48", "height = 48\nshutter = [-0.25, 0.25]")
        )
    };
    let delta = block_stats(&dir, |seed| blurred(seed, "delta"));
    let regular = block_stats(&dir, |seed| blurred(seed, "regular"));
    assert_blocks_agree(&delta, &regular, "advected, regular tracking");
}

#[test]
fn frame_interpolation_at_the_next_frames_time_renders_the_next_frame() {
    // `interpolated` motion blur of smoke frame 20 with the shutter closed at +1 frame: every
    // voxel's curve ends at its value in frame 21, so the image must match the static render
    // of frame 21 (block means, six seeds each) though the kd-tree is built from the curves.
    let dir = tmp("interpolated");
    let next = block_stats(&dir, |seed| {
        smoke_body(&dir, &format!("seed = {seed}")).replace("0020.vdb", "0021.vdb")
    });
    let interpolated = block_stats(&dir, |seed| {
        format!(
            "{}\n[motion_blur]\nmode = \"interpolated\"\n",
            smoke_body(&dir, &format!("seed = {seed}"))
                .replace("height = 48", "height = 48\nshutter = [1.0, 1.0]")
        )
    });
    assert_blocks_agree(&next, &interpolated, "interpolated at +1 frame");
    // A shutter reaching a frame that is not there names its file.
    let body = format!(
        "{}\n[motion_blur]\nmode = \"interpolated\"\n",
        smoke_body(&dir, "").replace("height = 48", "height = 48\nshutter = [-0.25, 0.25]")
    );
    let r = plume(&["render", shot(&dir, &body).to_str().expect("utf-8")]);
    assert!(!r.status.success());
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(
        e.contains("fluid_data_0019.vdb: cannot read: no such file"),
        "{e}"
    );
}

#[test]
fn the_shipped_explosion_moves_over_a_half_frame_shutter() {
    // Frame 7's density advected over a 180° shutter (the explosion_blur shot's settings):
    // the smoke reaches voxels it does not fill at the frame, and the curves vary in time.
    use volume_core::temporal::{advect_channel, AdvectSettings, Tolerance};
    let (v, _) = plume_cli::frame::load_frame(
        &data().join("explosion/fluid_data_0007.vdb"),
        &plume_cli::frame::FrameSettings::default(),
    )
    .expect("frame 7");
    let density = v
        .channel(volume_core::ChannelKind::Density)
        .expect("density");
    let at_frame = density
        .active_voxels_iter()
        .filter(|(_, c)| c[0] > 0.0)
        .count() as u64;
    let size = v
        .channel(volume_core::ChannelKind::Velocity)
        .expect("velocity")
        .transform()
        .voxel_size()
        .x;
    let settings = AdvectSettings {
        shutter: [-0.25, 0.25],
        sub_frames: 17,
        max_step_voxels: 1.0,
        scale: (size * 0.1 * 25.0 / 24.0) as f32,
        tolerance: Tolerance {
            absolute: 1e-4,
            relative: 0.01,
        },
    };
    let (tc, report) =
        advect_channel(&v, volume_core::ChannelKind::Density, &settings).expect("advect");
    assert!(
        report.voxels > at_frame * 11 / 10,
        "{report:?}: {at_frame} voxels at the frame"
    );
    assert!(report.max_displacement_voxels > 4.0, "{report:?}");
    // Curves that change: more than one kept sample on most voxels, fewer than all.
    assert!(report.kept_samples > 3 * report.voxels, "{report:?}");
    assert!(report.kept_samples < report.raw_samples, "{report:?}");
    // At the frame's time the curves give back the frame.
    let mut worst = 0.0f32;
    for (vx, c) in density.active_voxels_iter() {
        worst = worst.max((tc.voxel_at(vx, 0.0) - c[0]).abs());
    }
    assert!(
        worst < 0.01,
        "curves at time 0 differ from the frame by {worst}"
    );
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
    // errors of opposite sign at the two ends of the spectrum nearly cancel in it.
    for (channel, rgb) in [("R", [1.0, 0.0, 0.0]), ("B", [0.0, 0.0, 1.0])] {
        let one = block_stats_of(&dir, rgb, |seed| body(seed, "regular", "line", 1, "hero"));
        assert!(one[5].0 > 0.01, "the fire should glow: {:?}", one[5]);
        for (tracking, estimator, spectral) in [
            ("regular", "line_nee", "hero"),
            ("regular", "line_fnee", "hero"),
            ("delta", "collision", "history"),
            ("delta", "collision", "hero"),
            ("forced", "fnee", "history"),
            ("forced", "fnee", "hero"),
            ("forced", "fnee", "hero+event"),
        ] {
            let r = block_stats_of(&dir, rgb, |seed| {
                body(seed, tracking, estimator, 4, spectral)
            });
            assert_blocks_agree(&one, &r, &format!("{estimator}, {spectral}, {channel}"));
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

#[test]
fn every_shipped_shot_file_loads() {
    // The shots in data/shots and data/shots/bench parse and pass the shot checks (the
    // volume files they name are read only when rendered: the bench shots' may be on
    // ../shared).
    let mut n = 0;
    for dir in [data().join("shots"), data().join("shots/bench")] {
        for entry in std::fs::read_dir(&dir).expect("shots folder").flatten() {
            let p = entry.path();
            if p.extension().is_some_and(|e| e == "toml") {
                if let Err(e) = plume_cli::shot::Shot::load(&p) {
                    panic!("{}: {e}", p.display());
                }
                n += 1;
            }
        }
    }
    assert!(n >= 12, "{n} shots");
}

#[test]
fn settings_are_overridden_from_the_command_line_and_the_shot_file_is_left_as_it_was() {
    // `--set` on the smoke shot with a point light: the image's size and sample count, the
    // medium's albedo and the first [[light]]'s intensity change the render as they would
    // in the file, and the file on disk is not touched.
    let dir = tmp("set");
    let light = "[[light]]\nposition = [1.48, -1.0, 1.35]\nintensity = 0.0\n";
    let s = smoke_shot(&dir, light);
    let before = std::fs::read_to_string(&s).expect("read");
    let path = s.to_str().expect("utf-8");
    let mean = |args: &[&str]| {
        let mut all = vec!["render", path, "--set", "render.spp=4"];
        all.extend_from_slice(args);
        let r = plume(&all);
        assert!(
            r.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        let img = super::read_exr(&dir.join("out.exr"));
        let n = img.width * img.height;
        let sum: f64 = (0..n)
            .map(|i| f64::from(img.rgba(i % img.width, i / img.width)[1]))
            .sum();
        (
            img.width,
            img.height,
            sum / n as f64,
            String::from_utf8_lossy(&r.stdout).to_string(),
        )
    };
    let (w, h, base, out) = mean(&["--set", "camera.width=40", "--set", "camera.height=24"]);
    assert_eq!((w, h), (40, 24));
    assert!(out.contains("rendered 40x24 at 4 spp"), "{out}");
    let (_, _, dark, _) = mean(&[
        "--set",
        "camera.width=40",
        "--set",
        "camera.height=24",
        "--set",
        "medium.albedo=0.05",
    ]);
    let (_, _, lit, _) = mean(&[
        "--set",
        "camera.width=40",
        "--set",
        "camera.height=24",
        "--set",
        "light.0.intensity=40.0",
    ]);
    assert!(dark < 0.9 * base, "albedo 0.05: {dark} against {base}");
    assert!(lit > 1.1 * base, "a lit point light: {lit} against {base}");
    assert_eq!(std::fs::read_to_string(&s).expect("read"), before);
    // Bad overrides name the argument and the problem.
    for (args, says) in [
        (
            ["--set", "render.spp"],
            "--set render.spp: expected KEY=VALUE",
        ),
        (
            ["--set", "medium.g=2"],
            "(with --set medium.g): line 7, column 1: medium.g must lie in (−1, 1)",
        ),
        (["--set", "render.sp=2"], "unknown field `sp`"),
        // NaN is valid TOML; no vector or exposure may hold one.
        (
            ["--set", "camera.eye=[nan, 0, 1]"],
            "camera.eye must be three finite numbers",
        ),
        (
            ["--set", "sun.direction=[0, inf, 1]"],
            "sun.direction must be three finite numbers",
        ),
        // No camera frame, or no sun: refused with the line, before the volume loads.
        (
            ["--set", "sun.direction=[0, 0, 0]"],
            "(with --set sun.direction): line 19, column 1: sun.direction must not be zero",
        ),
        (
            ["--set", "camera.eye=[1.48, 1.48, 1.35]"],
            "camera.look_at equals camera.eye",
        ),
        (
            ["--set", "camera.up=[0, 0, 0]"],
            "camera.up is zero or along the view",
        ),
        (
            ["--set", "output.exposure=nan"],
            "output.exposure must be a finite number of stops",
        ),
        (
            ["--set", "output.compression=dwaa"],
            "output.compression must be zip, piz, rle or none",
        ),
        (
            ["--set", "light.3.intensity=1"],
            "--set light.3.intensity: light has 1 entries, no entry 3",
        ),
    ] {
        let r = plume(&["render", path, args[0], args[1]]);
        assert!(!r.status.success(), "{args:?}");
        let e = String::from_utf8_lossy(&r.stderr);
        assert!(e.contains(says), "{args:?}: {e}");
    }
}

#[test]
fn auto_settings_pick_fnee_and_forced_camera_rays_for_a_shot_that_emits() {
    // `emission.estimator` and `render.camera_rays` default to `auto`: fnee and forced
    // camera rays under delta tracking when the shot emits, line_fnee and analog under
    // regular tracking, analog without emission; a value the shot gives is kept. The auto
    // render is the explicit one's, pixel for pixel.
    use plume_cli::shot::Shot;
    let dir = tmp("auto");
    let plain = std::fs::read_to_string(smoke_shot(&dir, "")).expect("read");
    let emits = plain.replace(
        "[sun]\ndirection = [-0.6, -0.5, 0.8]\nintensity = 2.5",
        "[emission]\nintensity = 5.0",
    );
    let load = |name: &str, body: &str| {
        let p = dir.join(name);
        std::fs::write(&p, body).expect("write shot");
        let s = Shot::load(&p).unwrap_or_else(|e| panic!("{name}: {e}"));
        let estimator = s.emission.as_ref().map(|e| e.estimator.clone());
        (estimator, s.render.camera_rays)
    };
    let some = |e: &str| Some(e.to_string());
    let regular = emits.replace("[render]\n", "[render]\ntracking = \"regular\"\n");
    let given = emits
        .replace("[emission]\n", "[emission]\nestimator = \"collision\"\n")
        .replace("[render]\n", "[render]\ncamera_rays = \"analog\"\n");
    for (name, body, want) in [
        ("plain.toml", &plain, (None, "analog")),
        ("emits.toml", &emits, (some("fnee"), "forced")),
        ("regular.toml", &regular, (some("line_fnee"), "analog")),
        ("given.toml", &given, (some("collision"), "analog")),
    ] {
        assert_eq!(load(name, body), (want.0, want.1.to_string()), "{name}");
    }
    let explicit = emits
        .replace("[emission]\n", "[emission]\nestimator = \"fnee\"\n")
        .replace("[render]\n", "[render]\ncamera_rays = \"forced\"\n")
        .replace("out.png", "explicit.png");
    for body in [&emits, &explicit] {
        let r = plume(&["render", shot(&dir, body).to_str().expect("utf-8")]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        // The summary says what `auto` resolved to.
        let out = String::from_utf8_lossy(&r.stdout);
        assert!(
            out.contains("delta tracking, forced camera rays, fnee emission, kdtree structure"),
            "{out}"
        );
    }
    let png = |n: &str| std::fs::read(dir.join(n)).expect("png");
    assert_eq!(png("out.png"), png("explicit.png"), "auto vs explicit");
}

/// `output.half` and `output.compression` as OpenEXR's own `exrheader` reads them: the
/// picture's channels in 16 bits, the statistics AOVs in 32, PIZ; the same render in full
/// floats matches it within a half's rounding. And the summary line names what it wrote by
/// its real path.
#[test]
fn half_float_output_is_what_openexr_reads() {
    let dir = tmp("half");
    let s = smoke_shot(&dir, "");
    let s = s.to_str().expect("utf-8");
    let out = |n: &str| dir.join(n).display().to_string();
    for (name, sets) in [
        ("half.exr", ["output.half=true", "output.compression=piz"]),
        ("full.exr", ["output.half=false", "output.compression=zip"]),
    ] {
        let r = plume(&[
            "render",
            s,
            "-o",
            &out(name),
            "--spp",
            "2",
            "--set",
            sets[0],
            "--set",
            sets[1],
        ]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    }
    // The summary names a written file by its real path: no `sub/..` left in it.
    let winding = dir.join("sub").join("..").join("wound.exr");
    let r = plume(&[
        "render",
        s,
        "-o",
        winding.to_str().expect("utf-8"),
        "--spp",
        "1",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let real = std::fs::canonicalize(dir.join("wound.exr")).expect("written");
    let said = String::from_utf8_lossy(&r.stdout);
    assert!(said.contains(&format!("→ {},", real.display())), "{said}");
    let header = std::process::Command::new("exrheader")
        .arg(dir.join("half.exr"))
        .output()
        .expect("exrheader runs (Debian's openexr; scripts/setup.sh installs it)");
    let text = String::from_utf8_lossy(&header.stdout);
    for c in ["R", "G", "B", "A", "emission.R"] {
        assert!(
            text.contains(&format!("    {c}, 16-bit floating-point")),
            "{c}: {text}"
        );
    }
    for c in ["samples", "variance", "lookups"] {
        assert!(
            text.contains(&format!("    {c}, 32-bit floating-point")),
            "{c}: {text}"
        );
    }
    assert!(
        text.contains("compression (type compression): piz"),
        "{text}"
    );
    let (half, full) = (
        exr_channels(&dir.join("half.exr")),
        exr_channels(&dir.join("full.exr")),
    );
    for c in ["R", "G", "B", "A"] {
        for (h, f) in half[c].iter().zip(&full[c]) {
            assert!(
                (h - f).abs() <= f.abs() * 4.9e-4 + 1e-7,
                "{c}: {h} against {f}"
            );
        }
    }
    assert_eq!(half["samples"], full["samples"]);
}

/// The `plume/shot` attribute of an EXR, as text and as a table.
fn shot_attribute(exr: &std::path::Path) -> (String, toml::Table) {
    let meta = exr::meta::MetaData::read_from_file(exr, false).expect("meta");
    let attr = meta.headers[0]
        .own_attributes
        .other
        .get(&exr::prelude::Text::from("plume/shot"))
        .expect("a plume/shot attribute");
    let exr::meta::attribute::AttributeValue::Text(text) = attr else {
        panic!("plume/shot is not a string: {attr:?}");
    };
    let text = String::from_utf8(text.bytes().to_vec()).expect("utf-8");
    let table: toml::Table = text.parse().unwrap_or_else(|e| panic!("{e}: {text}"));
    (text, table)
}

/// `plume render VOLUME -o OUT --spp 2`, which must succeed: its stdout and stderr.
fn quick_look_at(volume: &std::path::Path, out: &std::path::Path) -> String {
    let r = plume(&[
        "render",
        volume.to_str().expect("utf-8"),
        "-o",
        out.to_str().expect("utf-8"),
        "--spp",
        "2",
    ]);
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&r.stdout),
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(r.status.success(), "{said}");
    said
}

/// A volume file alone renders as a quick look: smoke or fire by its flame channel, an
/// extinction from its peak density, and a camera that frames what it holds.
#[test]
fn a_volume_alone_renders_as_a_quick_look() {
    let dir = tmp("quick-look");
    // Y(B(T)) up to a constant, by its own quadrature (0.5 nm steps).
    let y = |kelvin: f64| -> f64 {
        (0..=940)
            .map(|i| {
                let nm = 360.0 + 0.5 * i as f32;
                f64::from(integrator::spectrum::planck(nm, kelvin as f32))
                    * f64::from(integrator::spectrum::cmf(nm)[1])
            })
            .sum()
    };
    for (frame, name, what, sigma_t, flame_peak) in [
        // 3 collisions a voxel at the peak: 3 / (0.9695 · 0.078125) (`plume info`'s peak).
        ("smoke/fluid_data_0020.vdb", "smoke", "smoke", 39.6066, 0.0),
        // The fire's soot 1 collision a voxel: 1 / (0.1193 · 0.078125); its flame peaks at
        // 0.959, the explosion's (1 / (0.5264 · 0.069444)) at 0.6895.
        ("fire/fluid_data_0024.vdb", "fire", "fire", 107.3261, 0.959),
        (
            "explosion/fluid_data_0007.vdb",
            "explosion",
            "fire",
            27.3573,
            0.6895,
        ),
    ] {
        let out = dir.join(format!("{name}.exr"));
        let said = quick_look_at(&data().join(frame), &out);
        assert!(
            said.contains(&format!("({what}, z up): σ_t {sigma_t:.4}")),
            "{said}"
        );
        assert!(dir.join(format!("{name}.png")).exists());
        let (text, table) = shot_attribute(&out);
        let st = table["medium"]["sigma_t"].as_float().expect("sigma_t");
        assert!((st - sigma_t).abs() < 1e-3, "{text}");
        assert_eq!(table.contains_key("emission"), what == "fire", "{text}");
        if what == "fire" {
            // The hottest flame at 3000 K (Blender's mapping from 1500 K stretched), and as
            // bright as flame 1 at the defaults: intensity · peak · Y(B(3000)) / Y(B(t_max))
            // is the quick look's 8 (the mantaflow model normalises at t_max).
            let e = &table["emission"];
            let t_max = e["temperature_max"].as_float().expect("temperature_max");
            let intensity = e["intensity"].as_float().expect("intensity");
            assert!(
                (t_max - (1500.0 + 1500.0 / flame_peak)).abs() < 1.0,
                "{name}: {text}"
            );
            let peak_luminance = intensity * flame_peak * y(3000.0) / y(t_max);
            assert!(
                (peak_luminance - 8.0).abs() < 0.02,
                "{name}: the hottest flame's luminance {peak_luminance}: {text}"
            );
        }
        // Framed: the volume covers the centre, fills most of the frame, and stays off
        // its border.
        let img = super::read_exr(&out);
        let alpha = &img.channels["A"];
        let (w, h) = (img.width, img.height);
        let at = |x: usize, y: usize| alpha[y * w + x];
        assert!(
            at(w / 2, h / 2) > 0.5,
            "{what}: centre alpha {}",
            at(w / 2, h / 2)
        );
        let border = (0..w)
            .flat_map(|x| [at(x, 0), at(x, h - 1)])
            .chain((0..h).flat_map(|y| [at(0, y), at(w - 1, y)]))
            .fold(0.0f32, f32::max);
        assert!(border < 0.1, "{what}: border alpha {border}");
        let covered = (0..w).filter(|&x| (0..h).any(|y| at(x, y) > 0.1)).count();
        let rows = (0..h).filter(|&y| (0..w).any(|x| at(x, y) > 0.1)).count();
        assert!(
            covered.max(rows) > w.min(h) * 6 / 10,
            "{what}: covers {covered} columns and {rows} rows of {w}x{h}"
        );
    }
    // An OpenVDB file that is not Mantaflow's is y up (Houdini's and vdb_render's axes): a
    // column along y, 8 × 32 × 8 voxels, stands upright in a portrait frame (z up would
    // show its square end), lit by a sun from above in y.
    let column = dir.join("column.vdb");
    let mut leaves = Vec::new();
    for oy in [0, 8, 16, 24] {
        let mut block = vdb_sys::LeafBlock::<f32>::empty([0, oy, 0]);
        for n in 0..512 {
            block.values[n] = 1.0;
            block.set_active(n, true);
        }
        leaves.push(block);
    }
    let mut w = vdb_sys::Writer::new(&column).expect("writer");
    w.add_grid(&vdb_sys::GridSpec::fog("density", 0.1), 0.0, &leaves, &[])
        .expect("grid");
    w.write().expect("write");
    let out = dir.join("column.exr");
    let said = quick_look_at(&column, &out);
    assert!(said.contains("(smoke, y up)"), "{said}");
    let (text, table) = shot_attribute(&out);
    let up: Vec<f64> = table["camera"]["up"]
        .as_array()
        .expect("up")
        .iter()
        .filter_map(toml::Value::as_float)
        .collect();
    assert_eq!(up, [0.0, 1.0, 0.0], "{text}");
    let sun = table["sun"]["direction"].as_array().expect("sun");
    assert!(sun[1].as_float().expect("y") > 0.5, "{text}");
    let img = super::read_exr(&out);
    assert!(img.height >= 2 * img.width, "{}x{}", img.width, img.height);
    let alpha = &img.channels["A"];
    let rows = (0..img.height)
        .filter(|&y| (0..img.width).any(|x| alpha[y * img.width + x] > 0.1))
        .count();
    assert!(rows > img.height * 6 / 10, "the column covers {rows} rows");
    // A Mantaflow cache renamed by a pipeline is still one, by the metadata on its grids:
    // z up and framed as the original.
    let renamed = dir.join("smoke.0020.vdb");
    std::fs::copy(data().join("smoke/fluid_data_0020.vdb"), &renamed).expect("copy");
    let said = quick_look_at(&renamed, &dir.join("renamed.exr"));
    assert!(said.contains("(smoke, z up): σ_t 39.6066"), "{said}");
    let (text, table) = shot_attribute(&dir.join("renamed.exr"));
    assert_eq!(
        table["volume"]["voxel_center"].as_str(),
        Some("cell"),
        "{text}"
    );
    // Their assets keep the up axis after the frames are gone: convert records where each
    // came from.
    for (vdb, up) in [(&column, "y up"), (&renamed, "z up")] {
        let asset = vdb.with_extension("plume");
        let r = super::convert_file(vdb, &asset, &["--structures", "kdtree"]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        std::fs::remove_file(vdb).expect("remove the frame");
        let said = quick_look_at(&asset, &dir.join("asset.exr"));
        assert!(said.contains(&format!("(smoke, {up})")), "{said}");
    }
    // A sequence by its pattern: looked at in its first frame, every frame under that look.
    let pattern = data().join("fire/fluid_data_####.vdb");
    let out = dir.join("seq_####.exr");
    let r = plume(&[
        "render",
        pattern.to_str().expect("utf-8"),
        "--frames",
        "24-25",
        "-o",
        out.to_str().expect("utf-8"),
        "--spp",
        "1",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for n in ["0024", "0025"] {
        let (text, table) = shot_attribute(&dir.join(format!("seq_{n}.exr")));
        let st = table["medium"]["sigma_t"].as_float().expect("sigma_t");
        assert!((st - 107.3261).abs() < 1e-3, "{text}");
        let file = table["volume"]["file"].as_str().expect("volume.file");
        assert!(
            file.ends_with(&format!("fire/fluid_data_{n}.vdb")),
            "{text}"
        );
    }
}

/// The EXR says how it was rendered: its `plume/shot` attribute holds the settings after
/// `--set` and the flags, and given an output path it renders the same pixels again, from
/// another folder (its input files are absolute).
#[test]
fn the_exr_carries_the_settings_that_render_it_again() {
    let dir = tmp("settings");
    let s = smoke_shot(&dir, "");
    let first = dir.join("first.exr");
    let r = plume(&[
        "render",
        s.to_str().expect("utf-8"),
        "-o",
        first.to_str().expect("utf-8"),
        "--spp",
        "3",
        "--seed",
        "11",
        "--set",
        "medium.g=0.5",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let (text, mut table) = shot_attribute(&first);
    let render = table["render"].as_table().expect("[render]");
    assert_eq!(render["spp"].as_integer(), Some(3), "{text}");
    assert_eq!(render["seed"].as_integer(), Some(11), "{text}");
    assert_eq!(table["medium"]["g"].as_float(), Some(0.5), "{text}");
    assert!(!text.contains("first.exr"), "{text}");
    // Written as a shot in another folder, with an output, it renders the same image.
    let again = dir.join("elsewhere");
    std::fs::create_dir_all(&again).expect("dir");
    let output = table["output"].as_table_mut().expect("[output]");
    output.insert("exr".into(), toml::Value::String("again.exr".into()));
    std::fs::write(
        again.join("shot.toml"),
        toml::to_string(&table).expect("toml"),
    )
    .expect("write");
    let r = plume(&["render", again.join("shot.toml").to_str().expect("utf-8")]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let (a, b) = (exr_channels(&first), exr_channels(&again.join("again.exr")));
    assert!(
        a["R"] == b["R"] && a["A"] == b["A"],
        "the settings rendered another image"
    );
}

/// The data and display windows of an EXR as OpenEXR's own `exrheader` prints them.
fn exr_windows(path: &std::path::Path) -> (String, String) {
    let out = std::process::Command::new("exrheader")
        .arg(path)
        .output()
        .expect("exrheader runs (Debian's openexr; scripts/setup.sh installs it)");
    assert!(out.status.success(), "exrheader {}", path.display());
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let field = |key: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(key))
            .map(|v| v.trim().to_string())
            .unwrap_or_else(|| panic!("no {key} in {text}"))
    };
    assert!(text.contains("software (type string): \"plume "), "{text}");
    assert!(!text.contains("plinear"), "{text}");
    // ZIP unless the shot says otherwise.
    assert_eq!(
        field("compression (type compression):"),
        "zip, multi-scanline blocks"
    );
    // The camera's worldToNDC (as OpenEXR prints it: four rows in parentheses) takes the
    // shot's look_at point to the middle of the display window, whatever the crop.
    let m: Vec<f64> = text
        .split("worldToNDC (type m44f):")
        .nth(1)
        .and_then(|t| t.split(')').next())
        .unwrap_or_else(|| panic!("no worldToNDC in {text}"))
        .replace(['(', '\n'], " ")
        .split_whitespace()
        .map(|v| v.parse().expect("matrix entry"))
        .collect();
    assert_eq!(m.len(), 16, "{text}");
    let p = [1.48, 1.48, 1.35, 1.0];
    let ndc: Vec<f64> = (0..4)
        .map(|j| (0..4).map(|i| p[i] * m[i * 4 + j]).sum())
        .collect();
    let (x, y) = (ndc[0] / ndc[3], ndc[1] / ndc[3]);
    assert!(
        (x - 0.5).abs() < 1e-5 && (y - 0.5).abs() < 1e-5,
        "look_at at ({x}, {y})"
    );
    assert!(text.contains("worldToCamera (type m44f):"), "{text}");
    (
        field("dataWindow (type box2i):"),
        field("displayWindow (type box2i):"),
    )
}

#[test]
fn a_crop_renders_the_full_frames_pixels_in_its_data_window() {
    let dir = tmp("crop");
    let s = smoke_shot(&dir, "");
    let s = s.to_str().expect("utf-8");
    let path = |n: &str| dir.join(n).display().to_string();
    let r = plume(&["render", s, "-o", &path("full.exr")]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    // Two crops that tile the frame's lower part, one by the flag, one by --set.
    let crops = [
        ("a.exr", "--crop", "5,20,31,48", [5usize, 20, 31, 48]),
        (
            "b.exr",
            "--set",
            "camera.crop=[31,20,48,48]",
            [31, 20, 48, 48],
        ),
    ];
    let full = super::read_exr(&dir.join("full.exr"));
    assert_eq!(
        exr_windows(&dir.join("full.exr")),
        ("(0 0) - (47 47)".into(), "(0 0) - (47 47)".into())
    );
    for (name, flag, value, [x0, y0, x1, y1]) in crops {
        let r = plume(&["render", s, "-o", &path(name), flag, value]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let out = String::from_utf8_lossy(&r.stdout);
        let (w, h) = (x1 - x0, y1 - y0);
        assert!(
            out.contains(&format!(
                "rendered 48x48 (crop {x0},{y0}–{x1},{y1}: {w}x{h}) at 8 spp"
            )),
            "{out}"
        );
        // OpenEXR reads the crop as a data window inside the full display window.
        assert_eq!(
            exr_windows(&dir.join(name)),
            (
                format!("({x0} {y0}) - ({} {})", x1 - 1, y1 - 1),
                "(0 0) - (47 47)".into()
            )
        );
        // Every pixel of every channel is the full render's, bit for bit.
        let crop = super::read_exr(&dir.join(name));
        assert_eq!((crop.width, crop.height), (w, h));
        for (channel, values) in &full.channels {
            for y in y0..y1 {
                for x in x0..x1 {
                    let (a, b) = (
                        values[y * 48 + x],
                        crop.channels[channel][(y - y0) * w + (x - x0)],
                    );
                    assert!(
                        a.to_bits() == b.to_bits(),
                        "{channel} at ({x}, {y}): {a} vs {b}"
                    );
                }
            }
        }
    }
    // A crop outside the frame, or empty, is an error that names the key.
    // (Exit status 2: clap's for a malformed argument.)
    for (bad, status) in [("0,0,49,10", 1), ("10,10,10,20", 1), ("1,2,3", 2)] {
        let r = plume(&["render", s, "--crop", bad]);
        assert_eq!(r.status.code(), Some(status), "{bad}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(
            err.contains("crop") && !err.contains("panicked"),
            "{bad}: {err}"
        );
    }
}

#[test]
fn adaptive_sampling_stops_each_pixel_at_the_threshold_and_says_so() {
    let dir = tmp("adaptive");
    let s = smoke_shot(&dir, "");
    let s = s.to_str().expect("utf-8");
    let out_exr = dir.join("a.exr");
    let r = plume(&[
        "render",
        s,
        "-o",
        out_exr.to_str().expect("utf-8"),
        "--spp",
        "256",
        "--set",
        "render.noise_threshold=0.02",
        "--set",
        "render.min_spp=16",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(
        out.contains("rendered 48x48 at 16–256 spp (adaptive: mean "),
        "{out}"
    );
    // From the EXR alone: each pixel's error is the standard error of its sRGB-encoded
    // luminance (the `variance` AOV, carried through the transfer curve's slope at the
    // pixel's luminance), averaged over its 3 × 3 neighbourhood; a pixel that stopped
    // before its last 4-sample step fits under 256 met the threshold.
    let img = super::read_exr(&out_exr);
    let ch = |c: &str| &img.channels[c];
    let (samples, variance) = (ch("samples"), ch("variance"));
    let slope = |y: f64| {
        if y <= 0.003_130_8 {
            12.92
        } else {
            1.055 / 2.4 * y.powf(1.0 / 2.4 - 1.0)
        }
    };
    let error: Vec<f64> = (0..48 * 48)
        .map(|i| {
            let y = 0.2126 * ch("R")[i] + 0.7152 * ch("G")[i] + 0.0722 * ch("B")[i];
            f64::from(variance[i]).sqrt() * slope(f64::from(y).max(0.0))
        })
        .collect();
    let mut stopped = 0;
    for y in 0..48usize {
        for x in 0..48usize {
            let i = y * 48 + x;
            let n = samples[i];
            assert!((16.0..=256.0).contains(&n), "({x}, {y}): {n} samples");
            if n + 4.0 > 256.0 {
                continue;
            }
            stopped += 1;
            let near: Vec<f64> = (y.saturating_sub(1)..(y + 2).min(48))
                .flat_map(|yy| (x.saturating_sub(1)..(x + 2).min(48)).map(move |xx| (xx, yy)))
                .map(|(xx, yy)| error[yy * 48 + xx])
                .collect();
            let e = near.iter().sum::<f64>() / near.len() as f64;
            // f32 storage and the RGB→Y round trip: 1% slack.
            assert!(e <= 0.02 * 1.01, "({x}, {y}): error {e} with {n} samples");
        }
    }
    // The sky takes the fewest samples, the plume more.
    assert!(
        stopped > 0 && samples[0] == 16.0,
        "{stopped} stopped; corner {}",
        samples[0]
    );
    assert!(samples.iter().any(|&n| n > 64.0));
    // The lookups AOV (density lookups per sample): none where the camera sees only sky
    // (the corner), several in the plume, whose middle is a little below the frame's.
    let lookups = ch("lookups");
    assert_eq!(lookups[0], 0.0);
    assert!(lookups[28 * 48 + 24] > 2.0, "{}", lookups[28 * 48 + 24]);
    // Bad settings name their keys: a min_spp above the (command line's) spp, a negative
    // threshold, a min_spp below 2.
    let r = plume(&[
        "render",
        s,
        "--spp",
        "8",
        "--set",
        "render.noise_threshold=0.02",
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("render.min_spp (16) must be at most render.spp (8)"),
        "{err}"
    );
    let r = plume(&[
        "render",
        s,
        "--set",
        "render.noise_threshold=0.02",
        "--set",
        "render.min_spp=1",
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("render.min_spp must be at least 2"),
        "{err}"
    );
    let r = plume(&["render", s, "--set", "render.noise_threshold=-1"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("render.noise_threshold"),
        "{err}"
    );
}

#[test]
fn an_interrupt_stops_a_progressive_render_or_a_sequence_and_writes_what_it_has() {
    let dir = tmp("interrupt");
    let s = smoke_shot(&dir, "");
    let s = s.to_str().expect("utf-8");
    let json = dir.join("stats.json");
    // A budget of a minute (a render that ignored the signal fails after it), interrupted
    // at once: the first pass (at least one) and then the EXR, PNG and figures, exit status
    // 128 + SIGINT.
    let r = super::interrupted(
        &[
            "render",
            s,
            "--time-limit",
            "60",
            "--stats-json",
            json.to_str().expect("utf-8"),
        ],
        libc::SIGINT,
    );
    let (out, err) = (
        String::from_utf8_lossy(&r.stdout),
        String::from_utf8_lossy(&r.stderr),
    );
    assert_eq!(r.status.code(), Some(130), "{out}{err}");
    assert!(
        out.contains("stopped early by SIGINT")
            && err.contains("plume: interrupted: finishing the pass in hand"),
        "{out}{err}"
    );
    let img = super::read_exr(&dir.join("out.exr"));
    let samples = &img.channels["samples"];
    assert!(
        samples[0] >= 1.0 && samples.iter().all(|&n| n == samples[0]),
        "every pixel has the same passes"
    );
    assert!(dir.join("out.png").exists());
    let figures: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("stats")).expect("json");
    assert_eq!(figures["interrupted"], "SIGINT");
    // A sequence ended by a farm (SIGTERM) during its first frame: that frame is written,
    // the next is not started.
    let seq = smoke_shot(&dir, "").to_str().expect("utf-8").to_string();
    let text = std::fs::read_to_string(&seq)
        .expect("shot")
        .replace("fluid_data_0020.vdb", "fluid_data_####.vdb")
        .replace("out.exr", "seq_####.exr")
        .replace("out.png", "seq_####.png");
    std::fs::write(&seq, text).expect("shot");
    let r = super::interrupted(
        &["render", &seq, "--frames", "20-21", "--time-limit", "60"],
        libc::SIGTERM,
    );
    let out = String::from_utf8_lossy(&r.stdout);
    assert_eq!(r.status.code(), Some(143), "{out}");
    assert!(
        out.contains("rendered 1 of 2 frames")
            && out.contains("(stopped by SIGTERM after frame 20)"),
        "{out}"
    );
    assert!(dir.join("seq_0020.exr").exists() && !dir.join("seq_0021.exr").exists());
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
