//! The command's options as users give them: flags and `--set` overrides, `auto` settings,
//! frame ranges, quick looks, adaptive sampling and interrupts.

use super::{exr_channels, plume, quick_look_at, shot, shot_attribute, smoke_shot, tmp};
use plume_tests::data;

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
        "--resolution-scale",
        "0.25",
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

#[test]
fn resolution_scale_renders_the_same_view_at_another_size() {
    let dir = tmp("resolution-scale");
    let s = smoke_shot(&dir, "");
    let s = s.to_str().expect("utf-8");
    // The 48 × 48 smoke at half size, with the same samples in all (64 spp against 16): the
    // same view, so the same share of the film covered and the same mean colour, within
    // the noise (block means of the full film against the half one's pixels, 4 × 4 of them).
    let render = |scale: &str, spp: &str, name: &str| {
        let out = dir.join(name);
        let o = out.to_str().expect("utf-8");
        let r = plume(&[
            "render",
            s,
            "-o",
            o,
            "--spp",
            spp,
            "--resolution-scale",
            scale,
        ]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        super::read_exr(&out)
    };
    let (full, half) = (
        render("1", "16", "full.exr"),
        render("0.5", "64", "half.exr"),
    );
    assert_eq!((half.width, half.height), (24, 24));
    let (_, table) = shot_attribute(&dir.join("half.exr"));
    assert_eq!(table["camera"]["width"].as_integer(), Some(24));
    for c in ["A", "R", "G", "B"] {
        let mean = |img: &super::super::Exr| {
            img.channels[c].iter().map(|&v| f64::from(v)).sum::<f64>()
                / img.channels[c].len() as f64
        };
        let (m_full, m_half) = (mean(&full), mean(&half));
        assert!(
            (m_full - m_half).abs() < 0.03 * m_full.max(0.01),
            "{c}: mean {m_full} at 48 × 48, {m_half} at half size"
        );
    }
    // Pixel by pixel the half film is the full one's 2 × 2 boxes: the framing did not move
    // (the coverage's centroid within a tenth of a pixel of the half film).
    let centroid = |img: &super::super::Exr| {
        let a = &img.channels["A"];
        let (mut sx, mut sy, mut sw) = (0.0f64, 0.0f64, 0.0f64);
        for y in 0..img.height {
            for x in 0..img.width {
                let w = f64::from(a[y * img.width + x]);
                sx += w * (x as f64 + 0.5) / img.width as f64;
                sy += w * (y as f64 + 0.5) / img.height as f64;
                sw += w;
            }
        }
        (sx / sw, sy / sw)
    };
    let ((fx, fy), (hx, hy)) = (centroid(&full), centroid(&half));
    assert!(
        (fx - hx).abs() < 0.1 / 24.0 && (fy - hy).abs() < 0.1 / 24.0,
        "coverage centroid ({fx}, {fy}) at full size, ({hx}, {hy}) at half"
    );
    // A crop scales with the film: its edges rounded alike, so tiles still tile.
    let out = dir.join("crop.exr");
    let r = plume(&[
        "render",
        s,
        "-o",
        out.to_str().expect("utf-8"),
        "--spp",
        "1",
        "--crop",
        "10,0,30,47",
        "--resolution-scale",
        "0.5",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let (data, display) = super::exr_windows(&out);
    assert_eq!(
        (data.as_str(), display.as_str()),
        ("(5 0) - (14 23)", "(0 0) - (23 23)")
    );
    // Too small a film, or a crop that vanishes, is an error naming the flag; nothing is
    // written.
    for (args, says) in [
        (
            &["--resolution-scale", "0.001"][..],
            "the 48x48 film would be 0x0 pixels",
        ),
        (
            &["--resolution-scale", "400"][..],
            "would be 19200x19200 pixels",
        ),
        (
            &["--resolution-scale", "0.05", "--crop", "0,0,5,5"][..],
            "vanishes at 2x2",
        ),
    ] {
        let out = dir.join("bad.exr");
        let r = plume(&[&["render", s, "-o", out.to_str().expect("utf-8")][..], args].concat());
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains("--resolution-scale") && err.contains(says),
            "{args:?}: {err}"
        );
        assert!(!out.exists(), "{args:?}");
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
    // a second after the load began (the small frame loads in milliseconds): the pass in
    // hand and then the EXR, PNG and figures, exit status 128 + SIGINT.
    let r = super::interrupted_after(
        &[
            "render",
            s,
            "--time-limit",
            "60",
            "--stats-json",
            json.to_str().expect("utf-8"),
        ],
        libc::SIGINT,
        std::time::Duration::from_secs(1),
    );
    let (out, err) = crate::streams(&r);
    assert_eq!(r.status.code(), Some(130), "{out}{err}");
    if out.contains("before the first pixel") {
        // A machine so loaded that the load took the second: nothing was rendered.
        assert!(
            err.contains("interrupted before any work began") && !dir.join("out.exr").exists(),
            "{out}{err}"
        );
    } else {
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
    }
    // A sequence ended by a farm (SIGTERM) during its first frame: that frame is written,
    // the next is not started.
    let seq = smoke_sequence(&dir, |t| t);
    let r = super::interrupted_after(
        &["render", &seq, "--frames", "20-21", "--time-limit", "60"],
        libc::SIGTERM,
        std::time::Duration::from_secs(1),
    );
    let (out, err) = crate::streams(&r);
    assert_eq!(r.status.code(), Some(143), "{out}{err}");
    // On a loaded machine the signal can land before the first frame's load ends: then no
    // frame is rendered (and until 2026-12-20 the summary line panicked on it). Either way
    // the summary says what was done and nothing more is.
    if out.contains("rendered 0 of 2 frames") {
        assert!(
            out.contains("(stopped by SIGTERM before frame 20)")
                && err.contains("interrupted before any work began")
                && !err.contains("finishing"),
            "{out}{err}"
        );
        assert!(!dir.join("seq_0020.exr").exists() && !dir.join("seq_0021.exr").exists());
    } else {
        assert!(
            out.contains("rendered 1 of 2 frames")
                && out.contains("(stopped by SIGTERM after frame 20)")
                && err.contains("finishing the pass in hand"),
            "{out}{err}"
        );
        assert!(dir.join("seq_0020.exr").exists() && !dir.join("seq_0021.exr").exists());
    }
}

/// The test smoke shot as a sequence of frames 20 and 21 (`fluid_data_####.vdb`, written
/// to `seq_####.exr` and `.png`), its text then changed by `edit`; its path.
fn smoke_sequence(dir: &std::path::Path, edit: impl Fn(String) -> String) -> String {
    let seq = smoke_shot(dir, "").to_str().expect("utf-8").to_string();
    let text = std::fs::read_to_string(&seq)
        .expect("shot")
        .replace("fluid_data_0020.vdb", "fluid_data_####.vdb")
        .replace("out.exr", "seq_####.exr")
        .replace("out.png", "seq_####.png");
    std::fs::write(&seq, edit(text)).expect("shot");
    seq
}

/// `plume render SHOT -o OUT` of a `size` × `size` frame at 64 spp, and `extra`: the
/// renders the tests below cut short and finish.
fn cut_render(shot: &str, out: &str, size: u32, extra: &[&str]) -> Vec<String> {
    let size = (
        format!("camera.width={size}"),
        format!("camera.height={size}"),
    );
    let head = [
        "render", shot, "-o", out, "--spp", "64", "--set", &size.0, "--set", &size.1,
    ];
    head.iter().chain(extra).map(|a| a.to_string()).collect()
}

/// `plume ARGS` started, sent `signal` as soon as the checkpoint `out` it writes exists
/// (the render is under way), and waited for.
pub(super) fn signal_after_first_checkpoint(
    args: &[String],
    out: &std::path::Path,
    signal: i32,
) -> std::process::Output {
    let child = std::process::Command::new(crate::PLUME)
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start plume");
    let started = std::time::Instant::now();
    while !out.exists() && started.elapsed() < std::time::Duration::from_secs(60) {
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    // SAFETY: kill(2) on the child's pid, which it keeps until waited for below.
    let sent = unsafe { libc::kill(child.id() as libc::pid_t, signal) };
    assert_eq!(sent, 0, "kill");
    child.wait_with_output().expect("wait for plume")
}

/// `args` as `&str`s, for [`plume`].
fn refs(args: &[String]) -> Vec<&str> {
    args.iter().map(String::as_str).collect()
}

#[test]
fn an_interrupt_ends_a_fixed_sample_render_after_its_rows_and_skip_rendered_finishes_it() {
    let dir = tmp("interrupt-rows");
    let s = smoke_shot(&dir, "");
    let s = s.to_str().expect("utf-8");
    let whole = dir.join("whole.exr");
    let r = plume(&refs(&cut_render(
        s,
        whole.to_str().expect("utf-8"),
        64,
        &[],
    )));
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    // Interrupted once the first checkpoint shows it under way: the pixels in hand are
    // finished, the rest left out, and the EXR, PNG and figures written; exit status 128
    // + SIGINT.
    let cut = dir.join("cut.exr");
    let json = dir.join("cut.json");
    let (cut_s, json_s) = (cut.to_str().expect("utf-8"), json.to_str().expect("utf-8"));
    let extra = ["--stats-json", json_s, "--checkpoint", "0.05"];
    let r = signal_after_first_checkpoint(&cut_render(s, cut_s, 64, &extra), &cut, libc::SIGINT);
    let (out, err) = crate::streams(&r);
    assert_eq!(r.status.code(), Some(130), "{out}{err}");
    assert!(
        out.contains("stopped early by SIGINT: ")
            && out.contains(" of 4096 pixels not rendered")
            && err.contains("plume: interrupted: finishing the pixels in hand"),
        "{out}{err}"
    );
    let img = super::read_exr(&cut);
    let samples = &img.channels["samples"];
    assert!(
        samples.iter().all(|&n| n == 0.0 || n == 64.0),
        "every pixel rendered whole, or not at all"
    );
    let kept = samples.iter().filter(|&&n| n == 64.0).count();
    assert!((1..4096).contains(&kept), "{kept} pixels rendered");
    // A pixel left out is a hole: no colour, alpha 0.
    let hole = samples
        .iter()
        .position(|&n| n == 0.0)
        .expect("a pixel left out");
    assert_eq!(img.rgba(hole % 64, hole / 64), [0.0; 4]);
    let missing = 4096 - kept;
    let r = plume(&["info", cut_s]);
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(
        out.contains(&format!(
            "{missing} of 4096 pixels have no samples: it was cut short"
        )),
        "{out}"
    );
    // Merged, the holes stay holes, and the merge says so and names the cut input.
    let merged = dir.join("merged.exr");
    let r = plume(&["merge", cut_s, "-o", merged.to_str().expect("utf-8")]);
    let (said, err) = crate::streams(&r);
    assert!(
        r.status.success()
            && err.contains(&format!(
                "plume: warning: {missing} of 4096 merged pixels have no samples"
            ))
            && err.contains(cut_s),
        "{said}{err}"
    );
    let holes = super::read_exr(&merged).channels["samples"]
        .iter()
        .filter(|&&n| n == 0.0)
        .count();
    assert_eq!(holes, missing);
    // The cut EXR alone is enough: rendered from, it is finished in place, unless the
    // render asked for is another (a new seed), which is refused with the file untouched.
    let alone = dir.join("alone.exr");
    std::fs::copy(&cut, &alone).expect("copy");
    let alone_s = alone.to_str().expect("utf-8");
    let r = plume(&["render", alone_s, "--skip-rendered", "--seed", "9"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("is the file rendered from, and not this render"),
        "{err}"
    );
    let bytes = |p: &std::path::Path| std::fs::read(p).expect("read");
    assert!(bytes(&alone) == bytes(&cut));
    let r = plume(&["render", alone_s, "--skip-rendered"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(
        bytes(&alone) == bytes(&whole),
        "finished in place, as rendered whole"
    );
    let figures = || -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(&json).expect("stats")).expect("json")
    };
    let resume = || {
        let extra = ["--stats-json", json_s, "--skip-rendered"];
        plume(&refs(&cut_render(s, cut_s, 64, &extra)))
    };
    assert_eq!(figures()["interrupted"], "SIGINT");
    assert_eq!(figures()["missing_pixels"], missing as u64);
    // --skip-rendered renders only the rows left out, and the outputs are the whole
    // render's, byte for byte.
    let r = resume();
    let (out, err) = crate::streams(&r);
    assert!(r.status.success(), "{out}{err}");
    assert!(
        out.contains(&format!("kept {kept} of 4096 pixels")),
        "{out}"
    );
    let figures = figures();
    assert_eq!(figures["paths"], 64 * missing as u64);
    assert_eq!(figures["interrupted"], serde_json::Value::Null);
    assert_eq!(figures["missing_pixels"], 0);
    assert!(
        bytes(&cut) == bytes(&whole),
        "the finished EXR is the whole render's"
    );
    // Its PNG too: the kept pixels' colour is the EXR's full floats in linear sRGB.
    assert!(
        bytes(&cut.with_extension("png")) == bytes(&whole.with_extension("png")),
        "the finished PNG is the whole render's"
    );
    let r = resume();
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success() && out.contains("already rendered"),
        "{out}"
    );
    // Another seed's render at that path is not this one's: it is rendered again whole.
    let extra = ["--skip-rendered", "--seed", "9"];
    let r = plume(&refs(&cut_render(s, cut_s, 64, &extra)));
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success() && !out.contains("kept"), "{out}");
    assert!(bytes(&cut) != bytes(&whole));
}

#[test]
fn a_sequence_cut_in_a_frames_rows_is_finished_by_skip_rendered() {
    let dir = tmp("interrupt-seq-rows");
    let seq = smoke_sequence(&dir, |t| {
        t.replace("width = 48", "width = 64")
            .replace("height = 48", "height = 64")
            .replace("spp = 8", "spp = 64")
            .replace("[output]", "[output]\nhalf = true")
    });
    // A farm's SIGTERM in the first frame, once its first checkpoint shows it under way:
    // its pixels in hand are written, the next frame is not started.
    let first = dir.join("seq_0020.exr");
    let args = ["render", &seq, "--frames", "20-21", "--checkpoint", "0.05"].map(String::from);
    let r = signal_after_first_checkpoint(&args, &first, libc::SIGTERM);
    let (out, err) = crate::streams(&r);
    assert_eq!(r.status.code(), Some(143), "{out}{err}");
    assert!(
        out.contains("stopped early by SIGTERM")
            && out.contains("(stopped by SIGTERM after frame 20)"),
        "{out}{err}"
    );
    let samples = &super::read_exr(&first).channels["samples"];
    assert!(samples.contains(&0.0) && samples.contains(&64.0));
    assert!(!dir.join("seq_0021.exr").exists());
    // Resumed: frame 20 keeps what it has, frame 21 renders whole; every pixel ends with
    // its 64 samples, and frame 20 is its uninterrupted render, byte for byte, though its
    // colour is in half floats (a half read to f32 and written back is the same half).
    let r = plume(&["render", &seq, "--frames", "20-21", "--skip-rendered"]);
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(out.contains("rendered 2 of 2 frames"), "{out}");
    for n in [20, 21] {
        let img = super::read_exr(&dir.join(format!("seq_00{n}.exr")));
        assert!(
            img.channels["samples"].iter().all(|&s| s == 64.0),
            "frame {n}"
        );
    }
    let whole = dir.join("whole_0020.exr");
    let r = plume(&[
        "render",
        &seq,
        "--frames",
        "20",
        "--set",
        &format!(
            "output.exr=\"{}\"",
            whole.display().to_string().replace("0020", "####")
        ),
        "--set",
        "output.png=\"whole_####.png\"",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let bytes = |p: &std::path::Path| std::fs::read(p).expect("read");
    assert!(
        bytes(&whole) == bytes(&first),
        "frame 20 finished is frame 20 whole"
    );
}

#[test]
fn a_render_killed_outright_leaves_its_last_checkpoint_which_skip_rendered_finishes() {
    let dir = tmp("checkpoint");
    let s = smoke_shot(&dir, "");
    let s = s.to_str().expect("utf-8");
    let run = |out: &str, extra: &[&str]| cut_render(s, out, 96, extra);
    let whole = dir.join("whole.exr");
    let r = plume(&refs(&run(whole.to_str().expect("utf-8"), &[])));
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    // A checkpoint every 50 ms; SIGKILL, which nothing catches, as soon as the first is
    // on disk.
    let cut = dir.join("cut.exr");
    let args = run(cut.to_str().expect("utf-8"), &["--checkpoint", "0.05"]);
    let r = signal_after_first_checkpoint(&args, &cut, libc::SIGKILL);
    assert!(
        !r.status.success(),
        "killed before it finished: {:?}",
        r.status
    );
    let samples = &super::read_exr(&cut).channels["samples"];
    let kept = samples.iter().filter(|&&n| n == 64.0).count();
    assert!(
        kept > 0 && samples.iter().all(|&n| n == 0.0 || n == 64.0) && kept < samples.len(),
        "the checkpoint holds some rows whole and the rest at 0 samples: {kept} kept"
    );
    let r = plume(&refs(&run(
        cut.to_str().expect("utf-8"),
        &["--skip-rendered"],
    )));
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(
        out.contains(&format!("kept {kept} of 9216 pixels")),
        "{out}"
    );
    let bytes = |p: &std::path::Path| std::fs::read(p).expect("read");
    assert!(
        bytes(&cut) == bytes(&whole),
        "finished, it is the whole render"
    );
    // A progressive render's checkpoint holds its passes so far, whole: every pixel the
    // same samples. It says it is a checkpoint, and --skip-rendered would render it again.
    let p = dir.join("p.exr");
    let p_s = p.to_str().expect("utf-8");
    let budget = ["render", s, "-o", p_s, "--time-limit", "60"].map(String::from);
    let args = [&budget[..], &["--checkpoint".into(), "0.05".into()]].concat();
    let r = signal_after_first_checkpoint(&args, &p, libc::SIGKILL);
    assert!(
        !r.status.success(),
        "killed before its minute: {:?}",
        r.status
    );
    let samples = &super::read_exr(&p).channels["samples"];
    assert!(
        samples[0] >= 1.0 && samples.iter().all(|&n| n == samples[0]),
        "whole passes: {} to {} samples",
        samples.iter().copied().fold(f32::INFINITY, f32::min),
        samples.iter().copied().fold(0.0, f32::max)
    );
    let r = plume(&["info", p_s]);
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(
        out.contains("a checkpoint of a progressive render: it holds the passes rendered by then"),
        "{out}"
    );
    let r = plume(&refs(
        &[&budget[..], &["--skip-rendered".into(), "--check".into()]].concat(),
    ));
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success() && out.contains("p.exr: ready: "),
        "{out}"
    );
}

#[test]
fn check_reads_every_frame_as_a_render_would_and_writes_nothing() {
    let dir = tmp("check");
    let seq = smoke_sequence(&dir, |t| t);
    // Frames 19-22 of a cache that holds 20 and 21: two ready, two named as missing, and
    // nothing written.
    let r = plume(&["render", &seq, "--frames", "19-22", "--check"]);
    let (out, err) = crate::streams(&r);
    assert!(!r.status.success(), "{out}{err}");
    assert!(
        out.contains("seq_0020.exr: ready: 1 volume read and built")
            && out.contains("seq_0021.exr: ready: ")
            && out.contains("48x48 at 8 spp")
            && out.contains("ready to render: 2 of 4 frames"),
        "{out}"
    );
    for n in [19, 22] {
        assert!(
            err.contains(&format!("plume: error: frame {n}: "))
                && err.contains(&format!("fluid_data_00{n}.vdb")),
            "{err}"
        );
    }
    let written: Vec<_> = std::fs::read_dir(&dir)
        .expect("dir")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("seq_"))
        .collect();
    assert!(written.is_empty(), "{written:?}");
    // --json: the same as one document, the film's bytes those plume info names.
    let r = plume(&["render", &seq, "--frames", "19-22", "--check", "--json"]);
    let (out, err) = crate::streams(&r);
    assert_eq!(r.status.code(), Some(1), "{out}{err}");
    let doc: serde_json::Value = serde_json::from_str(&out).expect("one JSON document");
    let info = plume(&["info", &seq, "--json"]);
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).expect("info json");
    let film_bytes = &info["shots"][0]["film_bytes"];
    assert!(film_bytes.as_u64().is_some_and(|b| b > 0), "{info}");
    assert_eq!(doc["ready"], false);
    let frames = doc["frames"].as_array().expect("frames");
    // Keys in the order written, the verdict and each frame's name and status first (they
    // came out alphabetically until 2026-12-21).
    let keys = |v: &serde_json::Value| -> Vec<String> {
        v.as_object()
            .expect("object")
            .keys()
            .take(3)
            .cloned()
            .collect()
    };
    assert_eq!(keys(&doc), ["ready", "frames"]);
    assert_eq!(keys(&frames[1]), ["frame", "exr", "status"]);
    let status: Vec<_> = frames.iter().map(|f| (&f["frame"], &f["status"])).collect();
    assert_eq!(
        format!("{status:?}"),
        r#"[(Number(19), String("error")), (Number(20), String("ready")), (Number(21), String("ready")), (Number(22), String("error"))]"#
    );
    assert!(frames[0]["error"]
        .as_str()
        .is_some_and(|e| e.contains("fluid_data_0019.vdb")));
    for f in &frames[1..3] {
        assert!(
            f["volumes"] == 1
                && f["structure"] == "kdtree"
                && f["spp"] == 8
                && f["pixels"] == 48 * 48
                && f["pixels_left"] == 48 * 48
                && &f["film_bytes"] == film_bytes
                && f["exr"]
                    .as_str()
                    .is_some_and(|e| e.ends_with("seq_0020.exr") || e.ends_with("seq_0021.exr")),
            "{f}"
        );
    }
    // A shot that does not read is the document's one entry, without a frame.
    let r = plume(&["render", &seq, "--check", "--json", "--set", "render.spp=0"]);
    let doc: serde_json::Value = serde_json::from_slice(&r.stdout).expect("json");
    assert!(
        !r.status.success()
            && doc["ready"] == false
            && doc["frames"][0]["frame"].is_null()
            && doc["frames"][0]["error"]
                .as_str()
                .is_some_and(|e| e.contains("render.spp must be at least 1")),
        "{doc}"
    );
    // An output that cannot be written (a file where its folder would be) is found
    // without rendering.
    let r = plume(&[
        "render",
        &seq,
        "--frames",
        "20",
        "--check",
        "--set",
        "output.exr=\"shot.toml/seq_####.exr\"",
    ]);
    let (out, err) = crate::streams(&r);
    assert!(
        !r.status.success() && err.contains("cannot be written"),
        "{out}{err}"
    );
    let r = plume(&["render", &seq, "--frames", "20-21", "--check"]);
    let (out, err) = crate::streams(&r);
    assert!(
        r.status.success() && out.contains("ready to render: 2 of 2 frames"),
        "{out}{err}"
    );
    // With --skip-rendered it says what is left: a frame rendered is skipped.
    let r = plume(&["render", &seq, "--frames", "20"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let left = [
        "render",
        &seq,
        "--frames",
        "20-21",
        "--check",
        "--skip-rendered",
    ];
    let r = plume(&left);
    let (out, err) = crate::streams(&r);
    assert!(
        r.status.success()
            && out.contains("frame 20: ")
            && out.contains("already rendered")
            && out.contains("ready to render: 1 of 2 frames (1 already rendered)"),
        "{out}{err}"
    );
    let r = plume(&[&left[..], &["--json"]].concat());
    let doc: serde_json::Value = serde_json::from_slice(&r.stdout).expect("json");
    assert!(
        r.status.success()
            && doc["ready"] == true
            && doc["frames"][0]["status"] == "already rendered"
            && doc["frames"][1]["status"] == "ready",
        "{doc}"
    );
    assert!(!dir.join("seq_0021.exr").exists());
}

#[test]
fn skip_rendered_renders_a_progressive_render_an_interrupt_cut_short_again() {
    let dir = tmp("interrupt-progressive-again");
    let s = smoke_shot(&dir, "");
    let s = s.to_str().expect("utf-8");
    let budget = ["render", s, "--time-limit", "1.5"];
    // Cut short half a second in (the frame loads in hundredths of one): its settings are
    // the render's, but it says it was cut.
    let r = super::interrupted_after(&budget, libc::SIGINT, std::time::Duration::from_millis(500));
    assert_eq!(r.status.code(), Some(130));
    let out = dir.join("out.exr");
    let shot = plume_cli::rendered::shot_text(&out).expect("shot");
    assert!(
        shot.ends_with("# cut short by SIGINT: the passes before it only\n"),
        "{shot}"
    );
    let r = plume(&["info", out.to_str().expect("utf-8")]);
    let info = String::from_utf8_lossy(&r.stdout);
    assert!(
        info.contains("cut short by SIGINT: a progressive render"),
        "{info}"
    );
    // --skip-rendered renders it again, for its whole budget; that render, not cut, is
    // then left alone.
    let again = [&budget[..], &["--skip-rendered"]].concat();
    let r = plume(&again);
    let (said, err) = crate::streams(&r);
    assert!(
        r.status.success() && said.contains("rendered 48x48") && !said.contains("already"),
        "{said}{err}"
    );
    let shot = plume_cli::rendered::shot_text(&out).expect("shot");
    assert!(!shot.contains("# cut short by"), "{shot}");
    let r = plume(&again);
    let said = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success() && said.contains("already rendered"),
        "{said}"
    );
}

#[test]
fn an_interrupt_while_the_volumes_load_writes_nothing() {
    let dir = tmp("interrupt-load");
    // The explosion under time-resolved motion blur: advecting its voxels at load takes
    // seconds, so a signal sent as soon as plume catches it lands before the first pixel.
    let blur = std::fs::read_to_string(data().join("shots/explosion_blur.toml")).expect("shot");
    // The shot beside the test's outputs, for frame 7 or a #### sequence.
    let shot = |name: &str, frame: &str| {
        let file = data().join(format!("explosion/fluid_data_{frame}.vdb"));
        let text = blur.replace(
            "\"../explosion/fluid_data_0007.vdb\"",
            &format!("{:?}", file.to_str().expect("utf-8")),
        );
        let path = dir.join(name);
        std::fs::write(&path, text).expect("shot");
        path.to_str().expect("utf-8").to_string()
    };
    let (one_shot, seq_shot) = (shot("blur.toml", "0007"), shot("seq.toml", "####"));
    let small = [
        "--set",
        "camera.width=40",
        "--set",
        "camera.height=32",
        "--spp",
        "1",
    ];
    // An earlier render stays as it was, and no preview or figures appear beside it.
    let out = dir.join("out.exr");
    std::fs::write(&out, b"an earlier render").expect("write");
    let json = dir.join("out.json");
    let (out_s, json_s) = (out.to_str().expect("utf-8"), json.to_str().expect("utf-8"));
    let one = [
        &["render", &one_shot, "-o", out_s][..],
        &small,
        &["--stats-json", json_s],
    ];
    let r = super::interrupted(&one.concat(), libc::SIGINT);
    let (said, err) = crate::streams(&r);
    assert_eq!(r.status.code(), Some(130), "{said}{err}");
    assert!(
        said.contains("stopped by SIGINT before the first pixel: nothing rendered, and ")
            && said.contains("out.exr left as it was")
            && err.contains("interrupted before any work began")
            && !err.contains("finishing"),
        "{said}{err}"
    );
    assert_eq!(std::fs::read(&out).expect("read"), b"an earlier render");
    assert!(!dir.join("out.png").exists() && !json.exists());
    // A sequence stopped so in its first frame rendered no frame, and wrote none: a
    // progressive render too, which until 2026-12-21 rendered its first pass after the
    // load (the note meanwhile said that no work had begun).
    let seq = dir.join("seq_####.exr");
    let seq = [
        &[
            "render",
            &seq_shot,
            "--frames",
            "7-8",
            "-o",
            seq.to_str().expect("utf-8"),
        ][..],
        &small[..4],
        &["--time-limit", "60"],
    ];
    let r = super::interrupted(&seq.concat(), libc::SIGTERM);
    let (said, err) = crate::streams(&r);
    assert_eq!(r.status.code(), Some(143), "{said}{err}");
    assert!(
        said.contains("seq_0007.exr not written")
            && said.contains("rendered 0 of 2 frames in ")
            && said.contains("(stopped by SIGTERM before frame 7)")
            && err.contains("interrupted before any work began")
            && !err.contains("finishing"),
        "{said}{err}"
    );
    assert!(!dir.join("seq_0007.exr").exists() && !dir.join("seq_0008.exr").exists());
}
