//! Deep output (`output.deep`): a deep OpenEXR beside the flat one, each pixel's light and
//! opacity by slab of camera depth. OpenImageIO's own flattening of it (an implementation
//! of OpenEXR's deep compositing independent of plume's) gives the flat render back, the
//! flat EXR keeps its every bit, and the deep file follows the outputs' rules.

use super::light_groups::render;
use super::{fire_body, plume, tmp};

/// The fire lit by its flames and the sky, the sky not seen (a transparent render: its
/// colour is the volume's alone, as the deep image's), with collision gathering of
/// emission along forced camera rays, at `spp`.
fn transparent_fire(dir: &std::path::Path) -> String {
    fire_body(dir, 1, "delta", "collision")
        .replace(
            "[render]\nspp = 16",
            "[render]\nspp = 4\ncamera_rays = \"forced\"",
        )
        .replace(
            "[environment]\nintensity = 0.25",
            "[environment]\nintensity = 0.25\nvisible_to_camera = false",
        )
}

#[test]
fn a_deep_render_flattens_to_the_flat_one_and_leaves_its_bits() {
    let dir = tmp("deep-flatten");
    let body = transparent_fire(&dir);
    let flat = render(&dir, &body, &[]);
    let with_deep = render(
        &dir,
        &body,
        &[
            "--set",
            "output.deep=deep.exr",
            "--set",
            "output.deep_slabs=24",
        ],
    );
    for (name, values) in &flat {
        assert_eq!(with_deep.get(name), Some(values), "{name} changed");
    }
    let (image, flattened) =
        oiio_sys::read_deep_flattened(&dir.join("deep.exr")).expect("read the deep EXR");
    assert_eq!((image.width, image.height), (48, 48));
    let ch = image.channels.len();
    let [r, g, b, a, z, zb] = ["R", "G", "B", "A", "Z", "ZBack"]
        .map(|c| image.channel(c).unwrap_or_else(|| panic!("no channel {c}")));
    // Samples front to back without overlap, each at most one slab deep, 24 slabs at most.
    let mut k = 0;
    let mut slab_depth = None;
    for &n in &image.counts {
        assert!(n <= 24, "{n} samples in a pixel");
        let mut back = f32::NEG_INFINITY;
        for s in &image.values[k * ch..(k + n as usize) * ch]
            .chunks_exact(ch)
            .collect::<Vec<_>>()
        {
            assert!(s[z] >= back && s[zb] > s[z], "samples overlap: {s:?}");
            let d = s[zb] - s[z];
            let d0 = *slab_depth.get_or_insert(d);
            assert!((d - d0).abs() < 1e-4 * d0, "slabs of {d} and {d0}");
            assert!((0.0..=1.0).contains(&s[a]), "alpha {}", s[a]);
            back = s[zb];
        }
        k += n as usize;
    }
    let filled = image.counts.iter().filter(|&&n| n > 1).count();
    assert!(filled > 200, "only {filled} pixels with several samples");
    // OpenImageIO's flattening is the flat render, colour and alpha.
    let mut worst = 0.0f32;
    for i in 0..48 * 48 {
        for (c, name) in [(r, "R"), (g, "G"), (b, "B"), (a, "A")] {
            let want = flat[name][i];
            let got = flattened[i * ch + c];
            let err = (got - want).abs() / want.abs().max(0.05);
            worst = worst.max(err);
            assert!(
                err < 1e-4,
                "pixel {i} {name}: flattened {got} vs flat {want}"
            );
        }
    }
    eprintln!("worst relative difference {worst:e}");
    // plume info describes it; plume merge refuses it by name.
    let deep = dir.join("deep.exr");
    let deep = deep.to_str().expect("utf-8");
    let info = plume(&["info", deep]);
    let text = String::from_utf8_lossy(&info.stdout);
    let samples: u32 = image.counts.iter().sum();
    assert!(
        info.status.success() && text.contains("a plume deep image"),
        "{text}"
    );
    // (Thousands apart, as plume info writes counts: here between a thousand and a million.)
    assert!((1000..1_000_000).contains(&samples), "{samples} samples");
    let shown = format!("48x48: {},{:03} samples", samples / 1000, samples % 1000);
    assert!(text.contains(&shown), "{text}");
    let json = plume(&["info", "--json", deep]);
    let doc: serde_json::Value = serde_json::from_slice(&json.stdout).expect("json");
    assert_eq!(doc["deep_images"][0]["samples"], u64::from(samples));
    // plume merge takes a deep image with deep images only.
    let merged = dir.join("merged.exr");
    let flat_exr = dir.join("out.exr");
    let merge = plume(&[
        "merge",
        deep,
        flat_exr.to_str().expect("utf-8"),
        "-o",
        merged.to_str().expect("utf-8"),
    ]);
    let said = String::from_utf8_lossy(&merge.stderr);
    assert!(
        !merge.status.success()
            && said.contains("deep.exr is a deep image and")
            && said.contains("out.exr is not: merge the deep images apart"),
        "{said}"
    );
    // With output.half, colour and alpha are halves as in the flat EXR, the depths floats:
    // a smaller file that flattens to the half render within half's rounding.
    let halves = render(
        &dir,
        &body,
        &[
            "--set",
            "output.deep=deep_half.exr",
            "--set",
            "output.deep_slabs=24",
            "--set",
            "output.half=true",
        ],
    );
    let half_path = dir.join("deep_half.exr");
    let (image, flattened) =
        oiio_sys::read_deep_flattened(&half_path).expect("read the half deep EXR");
    for (name, &half) in image.channels.iter().zip(&image.half) {
        assert_eq!(half, !name.starts_with('Z'), "{name}");
    }
    let size = |p: &std::path::Path| std::fs::metadata(p).expect("size").len();
    let (full, half) = (size(&dir.join("deep.exr")), size(&half_path));
    assert!(
        half * 10 < full * 8,
        "{half} bytes in half, {full} in float"
    );
    let mut worst = 0.0f32;
    for i in 0..48 * 48 {
        for (c, name) in [(r, "R"), (g, "G"), (b, "B"), (a, "A")] {
            let (want, got) = (halves[name][i], flattened[i * ch + c]);
            worst = worst.max((got - want).abs() / want.abs().max(0.05));
        }
    }
    eprintln!("half: worst relative difference {worst:e}, {half} bytes against {full}");
    assert!(
        worst < 4e-3,
        "flattened halves {worst:e} from the flat render"
    );
    let text = plume(&["info", half_path.to_str().expect("utf-8")]);
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(text.contains(" (half floats: "), "{text}");
    // OpenEXR's own tool reads a deep scanline file that says what made it.
    let header = std::process::Command::new("exrheader")
        .arg(dir.join("deep.exr"))
        .output()
        .expect("run exrheader");
    let text = String::from_utf8_lossy(&header.stdout);
    for key in [
        "deepscanline",
        "plume/shot",
        "worldToCamera",
        "worldToNDC",
        "plume ",
    ] {
        assert!(text.contains(key), "no {key} in {text}");
    }
}

#[test]
fn the_deep_output_follows_the_outputs_rules() {
    let dir = tmp("deep-rules");
    let body = transparent_fire(&dir).replace("width = 48\nheight = 48", "width = 16\nheight = 16");
    let s = super::shot(&dir, &body);
    let shot = s.to_str().expect("utf-8");
    let run = |extra: &[&str]| {
        let mut args = vec!["render", shot];
        args.extend_from_slice(extra);
        let r = plume(&args);
        let said = format!(
            "{}{}",
            String::from_utf8_lossy(&r.stdout),
            String::from_utf8_lossy(&r.stderr)
        );
        (r.status.success(), said)
    };
    // plume info names it, and its memory.
    let deep_shot = super::shot(
        &dir,
        &body.replace(
            "[output]\n",
            "[output]\ndeep = \"d.exr\"\ndeep_slabs = 20\n",
        ),
    );
    let info = plume(&["info", deep_shot.to_str().expect("utf-8"), "--json"]);
    let doc: serde_json::Value = serde_json::from_slice(&info.stdout).expect("json");
    let entry = &doc["shots"][0];
    assert!(
        entry["deep"].as_str().is_some_and(|d| d.ends_with("d.exr")),
        "{entry}"
    );
    assert_eq!(entry["deep_slabs"], 20);
    let text = plume(&["info", deep_shot.to_str().expect("utf-8")]);
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(text.contains("d.exr (deep, 20 slabs)"), "{text}");
    super::shot(&dir, &body);
    // Bad slabs and a name of another format are refused before rendering.
    for (set, says) in [
        ("output.deep_slabs=0", "output.deep_slabs must be 1 to 64"),
        ("output.deep_slabs=65", "output.deep_slabs must be 1 to 64"),
    ] {
        let (ok, said) = run(&["--set", "output.deep=d.exr", "--set", set]);
        assert!(!ok && said.contains(says), "{set}: {said}");
    }
    let (ok, said) = run(&["--set", "output.deep=d.png"]);
    assert!(
        !ok && said.contains("output.deep") && said.contains("d.png"),
        "{said}"
    );
    assert!(!dir.join("out.exr").exists(), "rendered after a refusal");
    // A deep path that cannot be written is refused in the first second.
    std::fs::create_dir_all(dir.join("taken.exr")).expect("mkdir");
    let (ok, said) = run(&["--set", "output.deep=taken.exr"]);
    assert!(
        !ok && said.contains("output.deep") && said.contains("nothing was rendered"),
        "{said}"
    );
    // -o moves it beside the EXR it goes with.
    let (ok, said) = run(&[
        "--set",
        "output.deep=d.exr",
        "-o",
        dir.join("moved.exr").to_str().unwrap(),
    ]);
    assert!(ok, "{said}");
    assert!(
        dir.join("moved_deep.exr").exists() && !dir.join("d.exr").exists(),
        "{said}"
    );
    // A sequence names its frames in it.
    let seq = body
        .replace("fluid_data_0024.vdb", "fluid_data_####.vdb")
        .replace("out.exr", "out_####.exr")
        .replace("out.png", "out_####.png");
    let seq_shot = super::shot(&dir, &seq);
    let frames = |deep: &str| {
        let r = plume(&[
            "render",
            seq_shot.to_str().expect("utf-8"),
            "--frames",
            "24",
            "--set",
            deep,
        ]);
        (
            r.status.success(),
            String::from_utf8_lossy(&r.stderr).into_owned(),
        )
    };
    let (ok, said) = frames("output.deep=d.exr");
    assert!(
        !ok && said.contains("#### frame pattern in output.deep"),
        "{said}"
    );
    let (ok, said) = frames("output.deep=d_####.exr");
    assert!(ok && dir.join("d_0024.exr").exists(), "{said}");
    super::shot(&dir, &body);
    // --skip-rendered takes a render as done only with its deep image there, and the deep
    // image's bytes are the same again.
    let (ok, said) = run(&["--set", "output.deep=d.exr"]);
    assert!(ok, "{said}");
    let bytes = std::fs::read(dir.join("d.exr")).expect("the deep EXR");
    let (ok, said) = run(&["--set", "output.deep=d.exr", "--skip-rendered"]);
    assert!(ok && said.contains("already rendered"), "{said}");
    std::fs::remove_file(dir.join("d.exr")).expect("rm");
    let (ok, said) = run(&["--set", "output.deep=d.exr", "--skip-rendered"]);
    assert!(
        ok && said.contains("rendered 16x16") && said.contains("d.exr, "),
        "{said}"
    );
    assert_eq!(std::fs::read(dir.join("d.exr")).expect("again"), bytes);
}

#[test]
fn the_memory_check_counts_the_deep_slabs_the_volumes_can_fill() {
    // The fire at 512 x 512 with 64 slabs: every slab of every pixel would be 1.5 GB, the
    // slabs its bricks can fill (seen through each pixel, at their depths) about 1.0 GB.
    // `plume info` gives the first as a bound, `--check` the second, and under an
    // address-space limit between them (ulimit -v 1.45 GB: about 1.2 GB left) the render
    // goes ahead (until 2026-12-22 it was refused), while at 768 x 768 it is refused once
    // the volumes are read, naming the deep slabs, and writes nothing.
    let dir = tmp("deep-memory");
    let body = transparent_fire(&dir)
        .replace("width = 48\nheight = 48", "width = 512\nheight = 512")
        .replace(
            "[output]\n",
            "[output]\ndeep = \"d.exr\"\ndeep_slabs = 64\n",
        );
    let s = super::shot(&dir, &body);
    let shot = s.to_str().expect("utf-8");
    let info = plume(&["info", shot, "--json"]);
    let doc: serde_json::Value = serde_json::from_slice(&info.stdout).expect("json");
    let most = doc["shots"][0]["film_bytes"].as_u64().expect("film_bytes");
    let pixels = 512 * 512;
    let flat = most - pixels * (4 + 64 * 84);
    let check = plume(&["render", shot, "--check", "--json"]);
    let doc: serde_json::Value = serde_json::from_slice(&check.stdout).expect("json");
    let counted = doc["frames"][0]["film_bytes"].as_u64().expect("film_bytes");
    eprintln!("flat {flat}, counted {counted}, at most {most}");
    assert!(
        flat < counted && counted * 10 < most * 8,
        "flat {flat}, counted {counted}, at most {most}"
    );
    let limit = 1_450_000;
    let r = crate::plume_under_ulimit_v(limit, &["render", shot, "--spp", "1"]);
    let (out, err) = crate::streams(&r);
    assert!(r.status.success(), "{out}{err}");
    assert!(dir.join("d.exr").exists(), "{out}");
    let wider = ["--set", "camera.width=768", "--set", "camera.height=768"];
    let o = dir.join("wide.exr");
    let o = o.to_str().expect("utf-8");
    let r = crate::plume_under_ulimit_v(
        limit,
        &[&["render", shot, "--spp", "1", "-o", o][..], &wider].concat(),
    );
    let (out, err) = crate::streams(&r);
    assert_eq!(r.status.code(), Some(1), "{out}{err}");
    assert!(
        err.contains("the 768x768 film needs about")
            && err.contains("(with its deep image's 64 slabs where the volumes are)")
            && err.contains("the address-space limit (ulimit -v) leaves"),
        "{err}"
    );
    assert!(!dir.join("wide.exr").exists() && !dir.join("wide_deep.exr").exists());
}

#[test]
fn deep_crops_merge_into_the_whole_renders_deep_image() {
    // The fire in two crops that tile its 48 x 48 frame, each with its deep image: plume
    // merge joins the deep crops into the whole render's deep image, sample for sample.
    // Crops sharing pixels (other seeds) and a preview are refused.
    let dir = tmp("deep-merge");
    let body = transparent_fire(&dir).replace("[output]\n", "[output]\ndeep = \"d.exr\"\n");
    let s = super::shot(&dir, &body);
    let shot = s.to_str().expect("utf-8");
    let out = |name: &str| dir.join(name).to_str().expect("utf-8").to_string();
    let run = |extra: &[&str]| {
        let r = plume(&[&["render", shot][..], extra].concat());
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    };
    run(&["-o", &out("whole.exr")]);
    run(&["--crop", "0,0,48,20", "-o", &out("top.exr")]);
    run(&["--crop", "0,20,48,48", "-o", &out("bottom.exr")]);
    let merged = out("merged_deep.exr");
    let r = plume(&[
        "merge",
        &out("bottom_deep.exr"),
        &out("top_deep.exr"),
        "-o",
        &merged,
    ]);
    let said = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success() && said.contains("merged 2 deep images into 48x48"),
        "{said}{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let whole = oiio_sys::read_deep(&dir.join("whole_deep.exr")).expect("whole");
    let m = oiio_sys::read_deep(std::path::Path::new(&merged)).expect("merged");
    assert_eq!((m.width, m.height, m.origin), (48, 48, [0, 0]));
    assert_eq!(m.counts, whole.counts);
    assert!(m.counts.iter().sum::<u32>() > 1000);
    assert_eq!(m.channels, whole.channels);
    assert!(
        m.values == whole.values,
        "the merged samples are the whole render's"
    );
    // It says what it merged, and is a crop of nothing.
    let (shot_text, _) = super::shot_attribute(std::path::Path::new(&merged));
    assert!(
        shot_text.starts_with("# plume merge of 2 renders:") && !shot_text.contains("crop ="),
        "{shot_text}"
    );
    // Under another seed, the top crop shares pixels with the whole: refused.
    run(&[
        "--seed",
        "9",
        "--crop",
        "0,0,48,20",
        "-o",
        &out("seeded.exr"),
    ]);
    let r = plume(&[
        "merge",
        &out("whole_deep.exr"),
        &out("seeded_deep.exr"),
        "-o",
        &out("x.exr"),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success()
            && err.contains("960 pixels are covered by two or more of the deep images"),
        "{err}"
    );
    let r = plume(&[
        "merge",
        &out("bottom_deep.exr"),
        &out("top_deep.exr"),
        "-o",
        &out("y.exr"),
        "--png",
        &out("y.png"),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("a deep merge writes no preview"),
        "{err}"
    );
    assert!(!dir.join("x.exr").exists() && !dir.join("y.exr").exists());
}

#[test]
fn a_deep_render_killed_outright_is_finished_deep_image_and_all() {
    // A deep render writes checkpoints (every 50 ms) and is killed (SIGKILL) once the first
    // is on disk: --skip-rendered keeps its done pixels, their deep samples too, and the
    // finished EXR and deep image are the uninterrupted render's, byte for byte.
    let dir = tmp("deep-resume");
    let body = transparent_fire(&dir)
        .replace("width = 48\nheight = 48", "width = 96\nheight = 96")
        .replace("spp = 4", "spp = 32")
        .replace("[output]\n", "[output]\ndeep = \"d.exr\"\n");
    let s = super::shot(&dir, &body);
    let shot = s.to_str().expect("utf-8");
    let out = |name: &str| dir.join(name).to_str().expect("utf-8").to_string();
    let r = plume(&["render", shot, "-o", &out("whole.exr")]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let args = [
        "render",
        shot,
        "-o",
        &out("cut.exr"),
        "--checkpoint",
        "0.05",
    ]
    .map(String::from);
    let r =
        super::options::signal_after_first_checkpoint(&args, &dir.join("cut.exr"), libc::SIGKILL);
    assert!(
        !r.status.success(),
        "killed before it finished: {:?}",
        r.status
    );
    let samples = &super::read_exr(&dir.join("cut.exr")).channels["samples"];
    let kept = samples.iter().filter(|&&n| n == 32.0).count();
    assert!(
        kept > 0 && kept < samples.len(),
        "{kept} of {} done",
        samples.len()
    );
    let r = plume(&["render", shot, "-o", &out("cut.exr"), "--skip-rendered"]);
    let said = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success() && said.contains(&format!("kept {kept} of 9216 pixels")),
        "{said}{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let bytes = |name: &str| std::fs::read(dir.join(name)).expect("read");
    assert!(
        bytes("cut.exr") == bytes("whole.exr"),
        "the EXR is the whole render's"
    );
    assert!(
        bytes("cut_deep.exr") == bytes("whole_deep.exr"),
        "the deep image is the whole render's"
    );
}
