//! Bad input and outputs that cannot be written get clear errors and lose nothing; every
//! shipped shot loads.

use super::{plume, shot, smoke_shot, tmp};
use plume_tests::data;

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
fn a_film_too_large_for_the_memory_left_is_refused_before_the_render() {
    // The largest frame a shot allows, with light groups: about 140 GB.
    let need = 16384u64 * 16384 * (3 * 148 + 4 * 19);
    let meminfo = std::fs::read_to_string("/proc/meminfo").expect("Linux's /proc/meminfo");
    let available: u64 = meminfo
        .lines()
        .find_map(|l| l.strip_prefix("MemAvailable:"))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .expect("MemAvailable");
    assert!(
        available * 1024 < need,
        "this machine has {available} kB free: the test needs a film larger than that"
    );
    let dir = tmp("too-large");
    let s = smoke_shot(&dir, "");
    let largest = |extra: &[&str]| {
        let mut args = vec![
            "render",
            s.to_str().expect("utf-8"),
            "--set",
            "camera.width=16384",
            "--set",
            "camera.height=16384",
        ];
        args.extend_from_slice(extra);
        plume(&args)
    };
    let r = largest(&["--set", "output.light_groups=true"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success()
            && err.contains("the 16384x16384 film needs about 139.6 GB")
            && err.contains("MemAvailable")
            && err.contains("plume merge"),
        "{err}"
    );
    assert!(!dir.join("out.exr").exists());
    // A crop of it holds only its own pixels, and renders.
    let r = largest(&["--crop", "8000,8000,8016,8016", "--spp", "1"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
}

/// An extinction or emission sampling rate so high that delta tracking's collisions a voxel
/// run into the millions would make a render that never ends (a fuzz of every shot key
/// found `medium.sigma_t = 4294967296` still running after 20 minutes on a 16 × 20 image):
/// it is refused once the volumes are read, with the figure and the keys, and nothing is
/// written. The values far over the limit go through `--check`, which loads the scene as a
/// render does and so fails at once, not never, if the check goes; a render is refused
/// just over the limit (2.33·10⁵ a voxel), which without the check would finish in seconds
/// and fail here. The shipped fire's own extinction, a thousand times over, still renders.
#[test]
fn an_extinction_that_would_never_finish_rendering_is_refused_by_its_figure() {
    let dir = tmp("collisions");
    let fire = data().join("shots/fire.toml");
    let fire = fire.to_str().expect("utf-8");
    let out = dir.join("out.exr");
    let out = out.to_str().expect("utf-8");
    let small = [
        "--spp",
        "1",
        "-o",
        out,
        "--set",
        "camera.width=16",
        "--set",
        "camera.height=20",
    ];
    let refused = |extra: &[&str], set: &str, says: &str| {
        let r = plume(&[&["render", fire, "--set", set][..], extra, &small].concat());
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(
            r.status.code() == Some(1) && err.contains(says) && err.contains("fluid_data_0024.vdb"),
            "{set}: {err}"
        );
        assert!(!std::path::Path::new(out).exists(), "{set}");
    };
    for (set, says) in [
        (
            "medium.sigma_t=4294967296",
            "4.002e7 collisions a voxel at its peak",
        ),
        ("medium.sigma_t=1e30", "collisions a voxel at its peak"),
        (
            "volume.density_scale=1e9",
            "lower medium.sigma_t, volume.density_scale",
        ),
        (
            "emission.sampling_rate=1e30",
            "tentative collisions (emission.sampling_rate by the flame)",
        ),
    ] {
        refused(&["--check"], set, says);
    }
    refused(
        &[],
        "medium.sigma_t=2.5e7",
        "2.329e5 collisions a voxel at its peak",
    );
    // 1.4 collisions a voxel at the peak by default: 1400 renders (in well under a second
    // at this size).
    let r = plume(
        &[
            &["render", fire, "--set", "medium.sigma_t=150000"][..],
            &small,
        ]
        .concat(),
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
}
