//! `plume convert` and `plume stats` as users run them.

use super::{convert_file, plume, tmp};
use plume_tests::data;
use serde_json::Value;

/// `plume convert DATA/input -o out extra...`.
fn convert(input: &str, out: &std::path::Path, extra: &[&str]) -> std::process::Output {
    convert_file(&data().join(input), out, extra)
}

#[test]
fn a_sequence_converts_to_one_asset_per_frame_and_stats_reads_them() {
    let dir = tmp("convert-seq");
    let out = dir.join("fire_####.plume");
    let r = plume(&[
        "convert",
        data().join("fire").to_str().expect("utf-8"),
        "-o",
        out.to_str().expect("utf-8"),
        "--precision",
        "f16",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let summary = String::from_utf8_lossy(&r.stdout);
    assert!(
        summary.contains("converted 2 frames (0 failed)"),
        "{summary}"
    );
    // Piped, so no progress bar on stderr.
    assert!(
        r.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    for frame in ["0024", "0025"] {
        let doc = stats_json(&dir.join(format!("fire_{frame}.plume")));
        let kinds: Vec<&str> = doc["structures"]
            .as_array()
            .expect("structures")
            .iter()
            .map(|s| s["kind"].as_str().expect("kind"))
            .collect();
        assert_eq!(kinds, ["global", "supervoxel", "kdtree"]);
        assert_eq!(doc["lookup"], "trilinear");
        let limit = doc["voxel_limit_overhead"].as_f64().expect("limit");
        let global = doc["structures"][0]["majorant_overhead"]
            .as_f64()
            .expect("overhead");
        let kd = doc["structures"][2]["majorant_overhead"]
            .as_f64()
            .expect("overhead");
        assert!(
            limit >= 1.0 && limit < kd && kd < global,
            "limit {limit}, kd {kd}, global {global}"
        );
        assert_eq!(doc["structures"][1]["block"], 8);
        // PROVENANCE.md: frame 24 has 7,156 density voxels.
        if frame == "0024" {
            let ch = doc["channels"].as_array().expect("channels");
            assert_eq!(ch[0]["name"], "density");
            assert_eq!(ch[0]["active_voxels"], 7156);
            assert_eq!(ch[0]["precision"], "f16");
        }
    }
}

/// `plume stats --json` of `asset`.
fn stats_json(asset: &std::path::Path) -> Value {
    let s = plume(&[
        "stats",
        "--json",
        "--lines",
        "500",
        asset.to_str().expect("utf-8"),
    ]);
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    serde_json::from_slice(&s.stdout).expect("JSON")
}

#[test]
fn a_kd_tree_converted_for_a_shot_is_fitted_to_its_look() {
    // `--kd-shot data/shots/fire.toml`: the tree is built for the shot's collision rate per
    // voxel, as `plume render` builds it from a .vdb: smoke σ_t 150 m⁻¹ × density 1 × the
    // 0.078125 m voxel = 11.72 per density unit, flame 0 × 150 + the emission's sampling
    // rate 10 → 0.78 per flame unit, σ 1 (stats reports it). Without it, the defaults:
    // mix 1, 1 and σ = 3 / peak. The fitted tree is another tree, refined further (the
    // shot's smoke is thicker than three collisions per voxel at the peak, so collisions
    // cost more against steps). Its overhead is not compared: stats measures it on the sum
    // of the channels, which the shot weighs 11.7 to 0.78.
    let dir = tmp("convert-kdshot");
    let (plain, fitted) = (dir.join("plain.plume"), dir.join("fitted.plume"));
    let shot = data().join("shots/fire.toml");
    let shot = shot.to_str().expect("utf-8");
    for (out, extra) in [(&plain, vec![]), (&fitted, vec!["--kd-shot", shot])] {
        let r = convert("fire/fluid_data_0024.vdb", out, &extra);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    }
    let kd = |doc: &Value| doc["structures"][2].clone();
    let (p, f) = (kd(&stats_json(&plain)), kd(&stats_json(&fitted)));
    let num = |v: &Value| v.as_f64().expect("number");
    assert_eq!(num(&p["kd"]["mix"][0]), 1.0);
    assert_eq!(num(&p["kd"]["mix"][1]), 1.0);
    assert!(
        (num(&f["kd"]["mix"][0]) - 150.0 * 0.078125).abs() < 1e-3,
        "{f}"
    );
    assert!(
        (num(&f["kd"]["mix"][1]) - 10.0 * 0.078125).abs() < 1e-3,
        "{f}"
    );
    assert_eq!(num(&f["kd"]["sigma"]), 1.0);
    assert_eq!(num(&f["kd"]["min_leaf"]), num(&p["kd"]["min_leaf"]));
    assert!(
        num(&f["leaves"]) > num(&p["leaves"]),
        "fitted {f}, plain {p}"
    );
    // A chromatic shot: spectral tracking's flights run at the strongest wavelength's σ_t
    // (140 m⁻¹), hero-wavelength MIS's at the hero's, on average the mean over 360–830 nm
    // of the table (constant beyond its ends): the tree is fitted to that rate.
    let table = [
        (400.0, 140.0),
        (450.0, 110.0),
        (500.0, 80.0),
        (550.0, 50.0),
        (600.0, 28.0),
        (650.0, 18.0),
        (700.0, 12.0),
    ];
    let inner: f64 = table
        .windows(2)
        .map(|w| (w[1].0 - w[0].0) * (w[0].1 + w[1].1) / 2.0)
        .sum();
    let mean = (40.0 * 140.0 + inner + 130.0 * 12.0) / 470.0;
    let chromatic = std::fs::read_to_string(data().join("shots/chromatic.toml"))
        .expect("chromatic shot")
        .replace("../smoke/", &format!("{}/", data().join("smoke").display()));
    assert!(chromatic.contains("spectral = \"hero\""), "{chromatic}");
    for (spectral, sigma) in [("hero", mean), ("history", 140.0)] {
        let shot = dir.join(format!("chromatic_{spectral}.toml"));
        std::fs::write(
            &shot,
            chromatic.replace("spectral = \"hero\"", &format!("spectral = \"{spectral}\"")),
        )
        .expect("shot");
        let out = dir.join(format!("chromatic_{spectral}.plume"));
        let r = convert(
            "smoke/fluid_data_0020.vdb",
            &out,
            &["--kd-shot", shot.to_str().expect("utf-8")],
        );
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let got = num(&kd(&stats_json(&out))["kd"]["mix"][0]);
        let want = sigma * 0.078125;
        assert!(
            (got - want).abs() < 2e-3 * want,
            "{spectral}: density weight {got}, want {want}"
        );
    }
    // Bad uses name the option.
    let r = convert(
        "fire/fluid_data_0024.vdb",
        &dir.join("x.plume"),
        &["--kd-shot", "missing.toml"],
    );
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && e.contains("--kd-shot") && e.contains("missing.toml"),
        "{e}"
    );
    let r = convert(
        "fire/fluid_data_0024.vdb",
        &dir.join("x.plume"),
        &["--kd-shot", shot, "--kd-sigma", "1"],
    );
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && e.contains("--kd-sigma"), "{e}");
}

#[test]
fn several_frames_need_a_hash_pattern_and_bad_assets_are_named() {
    let dir = tmp("convert-bad");
    let r = plume(&[
        "convert",
        data().join("smoke").to_str().expect("utf-8"),
        "-o",
        dir.join("x.plume").to_str().expect("utf-8"),
    ]);
    assert!(!r.status.success());
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("#### pattern"),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let bad = dir.join("bad.plume");
    std::fs::write(&bad, b"PLUMEVOL but nothing else").expect("write");
    let s = plume(&["stats", bad.to_str().expect("utf-8")]);
    assert!(!s.status.success());
    let e = String::from_utf8_lossy(&s.stderr);
    assert!(e.contains("bad.plume") && e.contains("truncated"), "{e}");
    let r = convert(
        "smoke/fluid_data_0020.vdb",
        &dir.join("y.plume"),
        &["--channels", "densty"],
    );
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("unknown channel 'densty'"));
    // A grid named by --grid must be there (Mantaflow's default names may be missing), and
    // nothing is written without it.
    let r = convert(
        "smoke/fluid_data_0020.vdb",
        &dir.join("z.plume"),
        &["--grid", "density=smoke"],
    );
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success()
            && e.contains(
                "no grid 'smoke' for the density channel (the frame has velocity, density"
            )
            && !dir.join("z.plume").exists(),
        "{e}"
    );
    // An output that cannot be written is refused before the conversion, by its reason, and
    // what stands in its place is left as it was.
    std::fs::write(dir.join("blocker"), b"a file").expect("file");
    for (out, why) in [
        (
            dir.join("blocker").join("w.plume"),
            "cannot create its folder",
        ),
        (dir.to_path_buf(), "is a directory"),
    ] {
        let r = convert("smoke/fluid_data_0020.vdb", &out, &[]);
        let e = String::from_utf8_lossy(&r.stderr);
        assert!(
            !r.status.success()
                && e.contains(&format!("{}: cannot be written ({why}", out.display()))
                && e.contains("fluid_data_0020.vdb was not converted"),
            "{e}"
        );
    }
    assert_eq!(std::fs::read(dir.join("blocker")).expect("file"), b"a file");
    // Bad options are refused by their flag before any frame is read, once for a sequence
    // rather than once a frame (exit status `code`); the motion options need the shutter
    // they shape.
    let check = |args: &[&str], says: &str, code: i32| {
        let r = convert("smoke", &dir.join("opts_####.plume"), args);
        let e = String::from_utf8_lossy(&r.stderr);
        assert!(
            r.status.code() == Some(code) && e.contains(says) && e.matches("error:").count() == 1,
            "{args:?}: {e}"
        );
        assert!(!dir.join("opts_0020.plume").exists(), "{args:?}");
    };
    for (args, says) in [
        (
            vec!["--shutter", "0.5,-0.5"],
            "invalid value '0.5,-0.5' for '--shutter <OPEN,CLOSE>': must be finite with open ≤ close",
        ),
        (vec!["--shutter", "nan,1"], "for '--shutter <OPEN,CLOSE>'"),
        (vec!["--structures", "global,kd"], "invalid value 'kd' for '--structures"),
        (
            vec!["--shutter=-0.25,0.25", "--resolve", "densty"],
            "invalid value 'densty' for '--resolve",
        ),
        (
            vec!["--shutter=-0.25,0.25", "--sub-frames", "1"],
            "invalid value '1' for '--sub-frames",
        ),
        (vec!["--resolve", "density"], "--shutter <OPEN,CLOSE>"),
        (vec!["--motion", "interpolated"], "--shutter <OPEN,CLOSE>"),
        (vec!["--kd-camera-outside", "0.2"], "--kd-camera <EYE,AT,FOV>"),
    ] {
        check(&args, says, 2);
    }
    // A structure's options without the structure would change nothing: refused by name.
    for (args, says) in [
        (
            vec!["--structures", "global", "--kd-min-leaf", "4"],
            "--kd-min-leaf shapes the kdtree structure, which --structures global does not build",
        ),
        (
            vec!["--structures", "global,kdtree", "--block", "16"],
            "--block shapes the supervoxel structure",
        ),
    ] {
        check(&args, says, 1);
    }
}

#[test]
fn a_time_resolved_asset_renders_within_its_shutter_and_refuses_a_wider_one() {
    let dir = tmp("convert-shutter");
    let asset = dir.join("explosion_0007.plume");
    let frame = "explosion/fluid_data_0007.vdb";
    let r = convert(frame, &asset, &["--shutter", "-0.25,0.25"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let s = plume(&["stats", asset.to_str().expect("utf-8"), "--json"]);
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    let doc: Value = serde_json::from_slice(&s.stdout).expect("json");
    // Density, flame and temperature each vary over the shutter.
    let channels: Vec<&str> = doc["temporal"]
        .as_array()
        .map(|a| a.iter().filter_map(|t| t["channel"].as_str()).collect())
        .unwrap_or_default();
    assert_eq!(channels, ["density", "flame", "temperature"], "{doc}");
    let t = &doc["temporal"][0];
    assert_eq!(t["shutter"][0].as_f64(), Some(-0.25), "{doc}");
    let (voxels, samples) = (
        t["voxels"].as_u64().unwrap_or(0),
        t["samples"].as_u64().unwrap_or(0),
    );
    assert!(
        voxels > 15_000 && samples > voxels && samples < 17 * voxels,
        "{t}"
    );
    assert!(t["max_error"].as_f64().is_some_and(|e| e < 0.01), "{t}");
    // Bad shutters are named.
    let bad = convert(frame, &dir.join("bad.plume"), &["--shutter", "0.5,-0.5"]);
    assert!(!bad.status.success());
    assert!(
        String::from_utf8_lossy(&bad.stderr)
            .contains("invalid value '0.5,-0.5' for '--shutter <OPEN,CLOSE>'"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
    // Frame interpolation (the labelled baseline) from frame 7 towards frame 8: curves of
    // at most three samples, recorded as such; a shutter reaching frame 6 names that file.
    let interp = dir.join("explosion_0007_interp.plume");
    let r = convert(
        frame,
        &interp,
        &["--shutter", "0,0.5", "--motion", "interpolated"],
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let s = plume(&["stats", interp.to_str().expect("utf-8"), "--json"]);
    let doc: Value = serde_json::from_slice(&s.stdout).expect("json");
    let t = &doc["temporal"][0];
    let (voxels, samples) = (
        t["voxels"].as_u64().unwrap_or(0),
        t["samples"].as_u64().unwrap_or(0),
    );
    assert!(
        voxels > 15_000 && samples > voxels && samples <= 2 * voxels,
        "{t}"
    );
    let r = convert(
        frame,
        &dir.join("bad_interp.plume"),
        &["--shutter", "-0.25,0.25", "--motion", "interpolated"],
    );
    assert!(!r.status.success());
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(e.contains("fluid_data_0006.vdb"), "{e}");
    let shot = |shutter: &str| {
        let path = dir.join("shot.toml");
        std::fs::write(
            &path,
            format!(
                r#"
[volume]
file = "{}"
[medium]
sigma_t = 25.0
albedo = 0.85
[camera]
eye = [2.47, -3.6, 1.7]
look_at = [2.47, 2.5, 1.5]
fov = 38.0
width = 32
height = 24
shutter = {shutter}
[render]
spp = 4
[output]
exr = "out.exr"
"#,
                asset.display()
            ),
        )
        .expect("shot");
        plume(&["render", path.to_str().expect("utf-8")])
    };
    let ok = shot("[-0.25, 0.25]");
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let wide = shot("[-0.5, 0.25]");
    assert!(!wide.status.success());
    let err = String::from_utf8_lossy(&wide.stderr);
    assert!(
        err.contains("falls outside the shutter [-0.25, 0.25]"),
        "{err}"
    );
}

/// An interrupt during a sequence's conversion stops starting frames: the frames in hand are
/// written whole, the summary says how many were not started and by which signal, and the
/// exit status is 128 + the signal.
#[test]
fn an_interrupt_stops_a_sequence_conversion_between_frames() {
    let dir = tmp("convert-interrupt");
    // 300 frames (links to one shipped frame), about two seconds of work on two cores;
    // the signal comes within 10 ms of plume catching it.
    let frames = dir.join("frames");
    std::fs::create_dir(&frames).expect("mkdir");
    let frame = data().join("fire/fluid_data_0024.vdb");
    for n in 1..=300 {
        std::os::unix::fs::symlink(&frame, frames.join(format!("fluid_data_{n:04}.vdb")))
            .expect("symlink");
    }
    let out = dir.join("out");
    let pattern = out.join("fire_####.plume");
    let r = super::interrupted(
        &[
            "convert",
            frames.to_str().expect("utf-8"),
            "-o",
            pattern.to_str().expect("utf-8"),
        ],
        libc::SIGINT,
    );
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&r.stdout),
        String::from_utf8_lossy(&r.stderr)
    );
    assert_eq!(r.status.code(), Some(130), "{said}");
    let line = said
        .lines()
        .find(|l| l.starts_with("converted "))
        .unwrap_or_else(|| panic!("no summary: {said}"));
    let count = |after: &str| -> usize {
        line.split(after)
            .next()
            .and_then(|s| s.split_whitespace().last())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("{after}: {line}"))
    };
    let (converted, skipped) = (count(" frame"), count(" not started"));
    assert!(
        line.contains("(0 failed, ") && line.contains("not started: stopped by SIGINT"),
        "{line}"
    );
    assert!(skipped > 0 && converted + skipped == 300, "{line}");
    // What it wrote is whole: one asset per converted frame, no partial files beside them,
    // and each reads back.
    let written: Vec<_> = std::fs::read_dir(&out)
        .map(|d| d.map(|e| e.expect("entry").path()).collect())
        .unwrap_or_default();
    assert_eq!(written.len(), converted, "{written:?}");
    for asset in &written {
        assert!(
            asset.extension().is_some_and(|e| e == "plume"),
            "{}",
            asset.display()
        );
        let r = plume(&["stats", asset.to_str().expect("utf-8")]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    }
}

/// `--center auto`, the default, puts a Mantaflow cache's values at cell centres, by its
/// name or (renamed) by the metadata Mantaflow writes on its grids, and any other OpenVDB
/// file's at index points; `--center` overrides it, and `plume stats` reports it.
#[test]
fn the_voxel_centre_follows_where_a_cache_came_from() {
    let dir = tmp("convert-center");
    let renamed = dir.join("smoke.0020.vdb");
    std::fs::copy(data().join("smoke/fluid_data_0020.vdb"), &renamed).expect("copy");
    let other = dir.join("cube.vdb");
    plume_tests::write_foreign_vdb(&other);
    for (input, extra, want) in [
        (data().join("smoke/fluid_data_0020.vdb"), None, "cell"),
        (renamed.clone(), None, "cell"),
        (other.clone(), None, "index"),
        (other.clone(), Some("cell"), "cell"),
        (renamed.clone(), Some("index"), "index"),
    ] {
        let out = dir.join("a.plume");
        let mut args = vec!["--structures", "global"];
        if let Some(c) = extra {
            args.extend(["--center", c]);
        }
        let r = convert_file(&input, &out, &args);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let doc = stats_json(&out);
        assert_eq!(doc["voxel_center"], want, "{} {extra:?}", input.display());
        let text = plume(&["stats", "--lines", "100", out.to_str().expect("utf-8")]);
        let line = String::from_utf8_lossy(&text.stdout)
            .lines()
            .next()
            .unwrap_or("")
            .to_string();
        let said = if want == "cell" {
            "voxels at cell centres"
        } else {
            "voxels at index points"
        };
        assert!(line.contains(said), "{line}");
    }
}
