//! What a render writes: a sensible EXR and PNG, environment maps, AOVs, half floats, the
//! settings attribute, crops' data windows.

use super::{exr_channels, exr_windows, plume, render_body, shot, shot_attribute, smoke_shot, tmp};
use plume_tests::data;
use std::path::PathBuf;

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

/// The smoke shot in `dir` lit by a uniform lat-long map of `rgb` alone (the constant sky
/// off), written with the exr crate: the map's path, the shot's and the shot's text.
fn map_shot(dir: &std::path::Path, rgb: [f32; 3]) -> (PathBuf, PathBuf, String) {
    let map = dir.join("sky.exr");
    exr::prelude::write_rgb_file(&map, 32, 16, |_x, _y| (rgb[0], rgb[1], rgb[2]))
        .expect("write map");
    let s = smoke_shot(dir, "");
    let body = std::fs::read_to_string(&s).expect("read").replace(
        "[environment]\nintensity = 0.25",
        &format!(
            "[environment]\nintensity = 0.0\nmap = \"{}\"",
            map.display()
        ),
    );
    std::fs::write(&s, &body).expect("write");
    (map, s, body)
}

/// The mean RGB of the smoke shot's top four rows, which see only the sky.
fn sky_mean(px: &[[f64; 3]]) -> [f64; 3] {
    let sky = &px[..48 * 4];
    let n = sky.len() as f64;
    [0, 1, 2].map(|c| sky.iter().map(|p| p[c]).sum::<f64>() / n)
}

#[test]
fn an_environment_map_lights_the_shot_and_shows_behind_it() {
    // A uniform blue-ish map: the sky behind the plume must come out in the map's colour
    // (RGB → spectrum → RGB round trip through rendering).
    let dir = tmp("envmap");
    let (_, s, body) = map_shot(&dir, [0.2, 0.3, 0.6]);
    let mean = sky_mean(&render_body(&dir, &body));
    for (c, want) in mean.iter().zip([0.2, 0.3, 0.6]) {
        assert!((c - want).abs() < 0.03, "sky {mean:?}, map (0.2, 0.3, 0.6)");
    }
    let bad = body.replace("sky.exr", "nowhere.exr");
    std::fs::write(&s, bad).expect("write");
    let r = plume(&["render", s.to_str().expect("utf-8")]);
    assert!(!r.status.success() && String::from_utf8_lossy(&r.stderr).contains("nowhere.exr"));
}

/// An environment map in a format plume does not write, read through OpenImageIO, lights
/// the shot as the same pixels in an EXR do: a Radiance `.hdr` (from an independent writer)
/// renders the same image, bit for bit, as the EXR of the values it stores; an 8-bit sRGB
/// PNG, decoded to linear and scaled by `map_intensity`, renders as its linear EXR twin and
/// is warned about; a truncated `.hdr` is refused by name and writes nothing, and so is
/// any `.hdr` where OpenImageIO's shim cannot be loaded, while EXR maps render. And
/// `environment.map_rotation` turns the map about the up axis.
#[test]
fn a_map_in_another_format_lights_the_shot_as_its_pixels_in_an_exr_do() {
    let dir = tmp("envmap_formats");
    let (map, s, body) = map_shot(&dir, [0.0; 3]);
    let (w, h) = (32, 16);
    // Rows unlike columns and values above 1, so that a flip or a clamp shows.
    let sky = |x: usize, y: usize| {
        [
            0.2 + 0.02 * x as f32,
            1.6 - 0.08 * y as f32,
            0.3 + 0.01 * (x + y) as f32,
        ]
    };
    let write_exr = |path: &std::path::Path, px: &[[f32; 3]]| {
        exr::prelude::write_rgb_file(path, w, h, |x, y| {
            let p = px[y * w + x];
            (p[0], p[1], p[2])
        })
        .expect("write map");
    };
    // The shot lit by the map `file` instead.
    let with_map = |file: &std::path::Path| {
        body.replace(&map.display().to_string(), &file.display().to_string())
    };
    let render_with = |file: &std::path::Path, intensity: f32| {
        let b = with_map(file).replace(
            "intensity = 0.0\nmap",
            &format!("intensity = 0.0\nmap_intensity = {intensity}\nmap"),
        );
        std::fs::write(&s, &b).expect("write");
        let r = plume(&["render", s.to_str().expect("utf-8")]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let rgb = exr_channels(&dir.join("out.exr"));
        (
            ["R", "G", "B"].map(|c| rgb[c].clone()),
            String::from_utf8_lossy(&r.stderr).into_owned(),
        )
    };

    let hdr = dir.join("sky.hdr");
    let stored = plume_tests::write_radiance_hdr(&hdr, w, h, sky);
    let twin = dir.join("hdr_twin.exr");
    write_exr(&twin, &stored);
    let (from_hdr, said) = render_with(&hdr, 1.0);
    assert!(said.is_empty(), "a float map warned: {said}");
    assert_eq!(
        from_hdr,
        render_with(&twin, 1.0).0,
        ".hdr and EXR renders differ"
    );
    // The sky seen behind the plume is the map a little above the horizon (θ ≈ 78°, row
    // 6.9 of 16, looking along +y: column 8): G ≈ 1.05 and R ≈ 0.36; flipped, G would be
    // 0.87.
    let top = sky_mean(
        &(0..48 * 48)
            .map(|i| [0, 1, 2].map(|c| f64::from(from_hdr[c][i])))
            .collect::<Vec<_>>(),
    );
    assert!(
        (top[1] - 1.05).abs() < 0.08 && (top[0] - 0.36).abs() < 0.05,
        "sky {top:?}"
    );
    // Seen from inside as photographed (Blender's lat-long): the camera's right is +x,
    // clockwise from +y seen from above, where the map's columns, and R with them, grow.
    // Mirrored, as plume's maps were until 2026-12-21, R would fall to the right. (Column
    // 8 is seen along ±y either way.)
    let side = |cols: std::ops::Range<usize>| {
        let n = (4 * cols.len()) as f64;
        (0..4)
            .flat_map(|y| cols.clone().map(move |x| y * 48 + x))
            .map(|i| f64::from(from_hdr[0][i]))
            .sum::<f64>()
            / n
    };
    let (left, right) = (side(0..12), side(36..48));
    assert!(
        right - left > 0.02,
        "sky R {left} on the left, {right} on the right"
    );
    // Turned by 180° about z, the camera (looking along +y, azimuth 90°) sees the map's
    // azimuth 270°, column 24: R ≈ 0.69. A non-finite turn is refused by its key.
    let turned = with_map(&hdr).replace(
        "intensity = 0.0\nmap",
        "intensity = 0.0\nmap_rotation = 180.0\nmap",
    );
    let top = sky_mean(&render_body(&dir, &turned));
    assert!(
        (top[0] - 0.69).abs() < 0.05 && (top[1] - 1.05).abs() < 0.08,
        "turned sky {top:?}"
    );
    let r = plume(&[
        "render",
        s.to_str().expect("utf-8"),
        "--set",
        "environment.map_rotation=nan",
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("environment.map_rotation"),
        "{err}"
    );

    // The PNG holds the sky at half brightness in sRGB codes; map_intensity 2 restores it.
    let code =
        |v: f32| (integrator::film::srgb_transfer(v / 2.0).clamp(0.0, 1.0) * 255.0).round() as u8;
    let png_path = dir.join("sky.png");
    plume_tests::write_png_rgb8(&png_path, w, h, |x, y| sky(x, y).map(code));
    let linear: Vec<[f32; 3]> = (0..w * h)
        .map(|i| {
            sky(i % w, i / w).map(|v| integrator::film::srgb_to_linear(f32::from(code(v)) / 255.0))
        })
        .collect();
    let png_twin = dir.join("png_twin.exr");
    write_exr(&png_twin, &linear);
    let (from_png, said) = render_with(&png_path, 2.0);
    assert!(
        said.contains("sky.png") && said.contains("8 bits a channel"),
        "{said}"
    );
    let (from_twin, _) = render_with(&png_twin, 2.0);
    for c in 0..3 {
        let (a, b) = (&from_png[c], &from_twin[c]);
        let mean = |v: &[f32]| v.iter().map(|x| f64::from(*x)).sum::<f64>() / v.len() as f64;
        assert!(
            (mean(a) - mean(b)).abs() <= 1e-3 * mean(b),
            "channel {c}: PNG {} against its EXR twin {}",
            mean(a),
            mean(b)
        );
    }

    // Where the shim cannot be loaded (PLUME_OIIO_SHIM names a file that is not there),
    // a .hdr map is refused naming the file it looked for; an EXR map renders as before.
    let nowhere = dir.join("no_shim.so");
    let without_shim = |file: &std::path::Path| {
        std::fs::write(&s, with_map(file)).expect("write");
        std::process::Command::new(super::super::PLUME)
            .args(["render", s.to_str().expect("utf-8")])
            .env("PLUME_OIIO_SHIM", &nowhere)
            .output()
            .expect("run plume")
    };
    let r = without_shim(&hdr);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success()
            && err.contains("sky.hdr")
            && err.contains("OpenImageIO is not available")
            && err.contains(&nowhere.display().to_string()),
        "{err}"
    );
    let r = without_shim(&twin);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));

    let cut = dir.join("cut.hdr");
    let bytes = std::fs::read(&hdr).expect("read");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).expect("write");
    std::fs::remove_file(dir.join("out.exr")).expect("remove");
    std::fs::write(&s, with_map(&cut)).expect("write");
    let r = plume(&["render", s.to_str().expect("utf-8")]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("cut.hdr") && err.contains("truncated"),
        "{err}"
    );
    assert!(
        !dir.join("out.exr").exists(),
        "a refused map wrote an image"
    );
}

/// A map with colours outside Rec.709's gamut (negative components, as an ACEScg plate
/// converted to Rec.709 has) is refused, naming the map and the key that clamps it; with
/// `environment.map_clamp_negative` it lights the shot as the clamped map would. A NaN is
/// refused either way.
#[test]
fn a_map_with_negative_values_is_refused_or_clamped_when_asked() {
    let dir = tmp("envmap_negative");
    // A negative red everywhere: clamped, the map is (0, 0.3, 0.6).
    let (map, s, body) = map_shot(&dir, [-0.1, 0.3, 0.6]);
    let r = plume(&["render", s.to_str().expect("utf-8")]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success(), "a negative map rendered");
    for want in [
        "sky.exr",
        "512 negative values",
        "-0.1",
        "environment.map_clamp_negative",
    ] {
        assert!(err.contains(want), "{want} missing: {err}");
    }
    assert!(!dir.join("out.exr").exists(), "an output was written");
    let clamped = body.replace(
        "intensity = 0.0\nmap",
        "intensity = 0.0\nmap_clamp_negative = true\nmap",
    );
    let mean = sky_mean(&render_body(&dir, &clamped));
    for (c, want) in mean.iter().zip([0.0, 0.3, 0.6]) {
        assert!(
            (c - want).abs() < 0.03,
            "sky {mean:?}, clamped map (0, 0.3, 0.6)"
        );
    }
    exr::prelude::write_rgb_file(&map, 32, 16, |x, y| {
        let red = if (x, y) == (3, 4) { f32::NAN } else { 0.2 };
        (red, 0.3f32, 0.6f32)
    })
    .expect("write map");
    std::fs::write(&s, &clamped).expect("write");
    let r = plume(&["render", s.to_str().expect("utf-8")]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("sky.exr") && err.contains("1 NaN or infinite"),
        "{err}"
    );
}

/// A shot without `[output]` writes its own name beside it, `.exr` and `.png`; an
/// `[output]` without `exr` writes the EXR so named and no preview; a sequence gets
/// `STEM_####`. The EXR's own settings, which name no output, then render again as they
/// are, to the same bytes.
#[test]
fn unnamed_outputs_take_the_shots_name_beside_it() {
    let dir = tmp("default_outputs");
    let s = smoke_shot(&dir, "");
    let body = std::fs::read_to_string(&s)
        .expect("read")
        .replace("[output]\nexr = \"out.exr\"\npng = \"out.png\"\n", "");
    assert!(!body.contains("[output]"), "{body}");
    let render = |name: &str, text: &str, extra: &[&str]| {
        let p = dir.join(name);
        std::fs::write(&p, text).expect("write");
        let mut args = vec!["render", p.to_str().expect("utf-8"), "--spp", "2"];
        args.extend_from_slice(extra);
        let r = plume(&args);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    };
    render("look.toml", &body, &[]);
    assert!(dir.join("look.exr").is_file() && dir.join("look.png").is_file());
    assert!(!dir.join("out.exr").exists());
    render(
        "exr_only.toml",
        &format!("{body}[output]\nexposure = 0.5\n"),
        &[],
    );
    assert!(dir.join("exr_only.exr").is_file() && !dir.join("exr_only.png").exists());
    let pattern = data().join("smoke/fluid_data_####.vdb");
    let sequence = body.replace(
        &data()
            .join("smoke/fluid_data_0020.vdb")
            .display()
            .to_string(),
        &pattern.display().to_string(),
    );
    render("seq.toml", &sequence, &["--frames", "20-21"]);
    for f in [
        "seq_0020.exr",
        "seq_0020.png",
        "seq_0021.exr",
        "seq_0021.png",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let (settings, _) = super::shot_attribute(&dir.join("look.exr"));
    render("again.toml", &settings, &[]);
    let bytes = |f: &str| std::fs::read(dir.join(f)).expect("read");
    assert!(
        bytes("again.exr") == bytes("look.exr"),
        "the settings rendered another EXR"
    );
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
    // OpenImageIO, on the OpenEXR library, reads every channel of both files as the exr
    // crate does, value for value: names, row order and half floats alike.
    for (name, ours) in [("half.exr", &half), ("full.exr", &full)] {
        let theirs = oiio_sys::read(&dir.join(name)).expect("OpenImageIO reads plume's EXR");
        assert_eq!((theirs.width, theirs.height), (48, 48), "{name}");
        let mut names = theirs.channels.clone();
        names.sort();
        let mut want: Vec<&String> = ours.keys().collect();
        want.sort();
        assert_eq!(names.iter().collect::<Vec<_>>(), want, "{name}: channels");
        let n = theirs.channels.len();
        for (k, c) in theirs.channels.iter().enumerate() {
            let read: Vec<f32> = theirs.pixels.iter().skip(k).step_by(n).copied().collect();
            assert!(read == ours[c], "{name}: channel {c} differs");
        }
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

/// `environment.visible_to_camera = false` renders the volume alone over a transparent
/// background: with the same seed the paths are the same, only the camera rays' escapes see
/// nothing, so the alpha is the visible render's, a pixel every camera ray crossed unscattered
/// is 0, and the volume composited over the sky, `rgb + (1 − alpha) · sky`, is the visible
/// render (within 4 standard errors over the pixels, and the f32 film's rounding). The PNG
/// preview carries the alpha.
#[test]
fn a_transparent_background_composites_back_into_the_visible_render() {
    let dir = tmp("transparent");
    let s = smoke_shot(&dir, "");
    let render = |name: &str, extra: &[&str]| {
        let exr = dir.join(format!("{name}.exr"));
        let mut args = vec!["render", s.to_str().expect("utf-8"), "-o"];
        args.push(exr.to_str().expect("utf-8"));
        args.extend_from_slice(&["--spp", "16", "--seed", "5"]);
        args.extend_from_slice(extra);
        let r = plume(&args);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        (
            exr_channels(&exr),
            std::fs::read(exr.with_extension("png")).expect("png"),
        )
    };
    // Analog camera rays (the shot's, as it does not emit) and forced ones, whose
    // ratio-tracked background share is what the camera then does not see.
    for rays in ["analog", "forced"] {
        let mode = format!("render.camera_rays={rays}");
        let (seen, seen_png) = render("seen", &["--set", &mode]);
        let hidden = [
            "--set",
            &mode,
            "--set",
            "environment.visible_to_camera=false",
        ];
        let (alone, alone_png) = render("alone", &hidden);
        assert_eq!(
            seen["A"], alone["A"],
            "{rays}: the same paths, so the same alpha"
        );
        // PNG's IHDR colour type: 2 RGB, 6 RGBA.
        assert_eq!((seen_png[25], alone_png[25]), (2, 6));
        let n = alone["A"].len();
        let clear = (0..n).filter(|&i| alone["A"][i] == 0.0).collect::<Vec<_>>();
        assert!(
            clear.len() > n / 10,
            "{rays}: {} of {n} pixels see only sky",
            clear.len()
        );
        for c in ["R", "G", "B"] {
            // (A forced camera ray through a wisp keeps a vertex of weight below f32's
            // resolution of 1 − w: its light is ~1e-9 where the alpha rounds to 0.)
            let most = clear
                .iter()
                .map(|&i| alone[c][i].abs())
                .fold(0.0f32, f32::max);
            assert!(
                most < 1e-6,
                "{rays} {c}: {most} where nothing is in front of the sky"
            );
            // The sky behind: the test shot's D65 sky of luminance 0.25, linear Rec.709 (0.25,
            // 0.25, 0.25) up to the tables' white point, the same in every clear pixel as exact
            // colour integrates its spectrum.
            let behind: Vec<f64> = clear.iter().map(|&i| f64::from(seen[c][i])).collect();
            let sky = behind.iter().sum::<f64>() / behind.len() as f64;
            let spread = behind.iter().map(|v| (v - sky).abs()).fold(0.0, f64::max);
            assert!((sky - 0.25).abs() < 1e-3, "{rays} {c}: the sky is {sky}");
            assert!(spread < 1e-6, "{rays} {c}: the sky varies by {spread}");
            let d: Vec<f64> = (0..n)
                .map(|i| {
                    let over = f64::from(alone[c][i]) + (1.0 - f64::from(alone["A"][i])) * sky;
                    f64::from(seen[c][i]) - over
                })
                .collect();
            let mean = d.iter().sum::<f64>() / n as f64;
            let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            let se = (var / n as f64).sqrt();
            assert!(se < 0.01, "{rays} {c}: standard error {se}");
            assert!(
                mean.abs() < 4.0 * se + 1e-5 * sky,
                "{rays} {c}: composite off by {mean} (se {se})"
            );
        }
    }
}
