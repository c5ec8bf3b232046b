//! `plume merge`: crops that tile a frame assemble into its full render bit for bit; renders
//! under other seeds merge into one whose mean is their sample-weighted mean and whose
//! variance AOV is the merged mean's real variance; and what would make a wrong image is
//! refused by name, with nothing written.

use super::render::smoke_shot;
use super::{plume, read_exr, tmp};
use std::path::{Path, PathBuf};

/// `plume render SHOT -o DIR/NAME extra…`, which must succeed: the EXR's path.
fn render(shot: &Path, dir: &Path, name: &str, extra: &[&str]) -> PathBuf {
    let out = dir.join(name);
    let mut args = vec![
        "render",
        shot.to_str().expect("utf-8"),
        "-o",
        out.to_str().expect("utf-8"),
    ];
    args.extend_from_slice(extra);
    let r = plume(&args);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    out
}

/// `plume merge INPUTS… -o OUT extra…`.
fn merge(inputs: &[&Path], out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["merge"];
    args.extend(inputs.iter().map(|p| p.to_str().expect("utf-8")));
    args.extend_from_slice(&["-o", out.to_str().expect("utf-8")]);
    args.extend_from_slice(extra);
    plume(&args)
}

/// An 8-bit PNG's size and bytes.
fn read_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .expect("png header");
    let mut buf = vec![0; reader.output_buffer_size().expect("png size")];
    let info = reader.next_frame(&mut buf).expect("png data");
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

#[test]
fn crops_that_tile_a_frame_merge_into_its_full_render_bit_for_bit() {
    let dir = tmp("merge-crops");
    let s = smoke_shot(&dir, "");
    // Full and half floats: a pixel one crop alone covers keeps its bits either way.
    for half in ["false", "true"] {
        let set = format!("output.half={half}");
        let full = render(&s, &dir, "full.exr", &["--set", &set]);
        // Three crops of unequal shapes that tile the frame (and meet inside the plume).
        let crops = ["0,0,48,17", "0,17,29,48", "29,17,48,48"];
        let parts: Vec<PathBuf> = crops
            .iter()
            .enumerate()
            .map(|(k, c)| {
                render(
                    &s,
                    &dir,
                    &format!("crop{k}.exr"),
                    &["--crop", c, "--set", &set],
                )
            })
            .collect();
        let out = dir.join("merged.exr");
        let png = dir.join("merged.png");
        let inputs: Vec<&Path> = parts.iter().map(PathBuf::as_path).collect();
        let r = merge(&inputs, &out, &["--png", png.to_str().expect("utf-8")]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let said = String::from_utf8_lossy(&r.stdout);
        assert!(
            said.contains("merged 3 renders under 1 seed into 48x48 at 8 spp"),
            "{said}"
        );
        // OpenEXR's own reader sees the whole frame as the data window.
        assert_eq!(
            super::render::exr_windows(&out),
            ("(0 0) - (47 47)".into(), "(0 0) - (47 47)".into())
        );
        let (a, b) = (read_exr(&full), read_exr(&out));
        assert_eq!((b.width, b.height), (48, 48));
        let mut names: Vec<&String> = a.channels.keys().collect();
        names.sort();
        let mut merged_names: Vec<&String> = b.channels.keys().collect();
        merged_names.sort();
        assert_eq!(names, merged_names);
        for name in names {
            for (i, (x, y)) in a.channels[name].iter().zip(&b.channels[name]).enumerate() {
                assert!(
                    x.to_bits() == y.to_bits(),
                    "half {half}: {name} at pixel {i}: {x} vs {y}"
                );
            }
        }
        // The preview is the full render's (its colour goes back through XYZ in floats, so
        // a code on a rounding edge may move by one).
        let (fw, fh, f) = read_png(&full.with_extension("png"));
        let (mw, mh, m) = read_png(&png);
        assert_eq!((fw, fh, f.len()), (mw, mh, m.len()));
        let moved = f.iter().zip(&m).filter(|(p, q)| p != q).count();
        assert!(
            f.iter().zip(&m).all(|(p, q)| p.abs_diff(*q) <= 1) && moved * 100 < f.len(),
            "half {half}: {moved} of {} PNG codes differ",
            f.len()
        );
        // The merged shot says the whole frame (no crop) and lists what was merged.
        let (text, table) = super::render::shot_attribute(&out);
        assert!(table["camera"].get("crop").is_none(), "{text}");
        assert!(
            text.starts_with("# plume merge of 3 renders:") && text.contains("crop2.exr: seed 1"),
            "{text}"
        );
        // Under one seed the merge's shot is the whole render, which renders it again
        // (bit for bit), as plume info says, without a warning.
        let info = plume(&["info", out.to_str().expect("utf-8")]);
        assert!(String::from_utf8_lossy(&info.stdout).contains("-o OUT.exr renders it again)"));
        let again = dir.join("again.exr");
        let r = plume(&[
            "render",
            out.to_str().expect("utf-8"),
            "-o",
            again.to_str().expect("utf-8"),
        ]);
        assert!(
            r.status.success() && r.stderr.is_empty(),
            "{}",
            String::from_utf8_lossy(&r.stderr)
        );
        assert!(std::fs::read(&again).expect("again") == std::fs::read(&full).expect("full"));
    }
}

/// The Y of linear Rec.709 RGB (the shot's EXR colour space), as plume's film holds it.
fn luminance(r: f32, g: f32, b: f32) -> f64 {
    0.212_672_9 * f64::from(r) + 0.715_152_2 * f64::from(g) + 0.072_175 * f64::from(b)
}

/// Ten renders under ten seeds, eight of 1 sample a pixel and two of 4 (16 in all), merge
/// into one that holds 16 samples, whose colour is their sample-weighted mean, and whose
/// variance AOV is the variance of its luminance: against an independent 256-sample render,
/// the squared error of each pixel's Y less both AOVs' variances averages 0 within 4
/// standard errors. 60% of that variance is the spread of the inputs' means (a film reports
/// 0 for one sample), and the test resolves a third of it.
#[test]
fn renders_under_other_seeds_merge_into_their_samples_with_their_variance() {
    let dir = tmp("merge-seeds");
    let s = smoke_shot(&dir, "");
    let runs = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10].map(|seed| (seed, if seed > 8 { 4 } else { 1 }));
    let size = ["--set", "camera.width=64", "--set", "camera.height=64"];
    let parts: Vec<PathBuf> = runs
        .iter()
        .map(|(seed, spp)| {
            let (seed, spp) = (seed.to_string(), spp.to_string());
            render(
                &s,
                &dir,
                &format!("seed{seed}.exr"),
                &[&["--seed", &seed, "--spp", &spp][..], &size].concat(),
            )
        })
        .collect();
    let reference = render(
        &s,
        &dir,
        "reference.exr",
        &[&["--seed", "99", "--spp", "256"][..], &size].concat(),
    );
    let out = dir.join("merged.exr");
    let inputs: Vec<&Path> = parts.iter().map(PathBuf::as_path).collect();
    let r = merge(&inputs, &out, &[]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let said = String::from_utf8_lossy(&r.stdout);
    assert!(
        said.contains("merged 10 renders under 10 seeds into 64x64 at 16 spp"),
        "{said}"
    );
    // Its shot is the first input's: rendering it renders seed 1's sample, which plume
    // info and the render say, unless the render asks for samples of its own.
    let out_s = out.to_str().expect("utf-8");
    let info = plume(&["info", out_s]);
    let info = String::from_utf8_lossy(&info.stdout);
    assert!(
        info.contains(
            "renders the first seed's part again, seed 1 at 1 spp, not the merge of 10 seeds"
        ),
        "{info}"
    );
    let again = dir.join("again.exr");
    let again = ["render", out_s, "-o", again.to_str().expect("utf-8")];
    let r = plume(&again);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        r.status.success()
            && err.contains("merges renders under 10 seeds (1, 2, 3, 4, 5, 6, 7, 8, 9, 10)")
            && err.contains("this renders seed 1 at 1 spp alone, not the merge"),
        "{err}"
    );
    let r = plume(&[&again[..], &["--spp", "16"]].concat());
    assert!(r.status.success() && r.stderr.is_empty());
    let m = read_exr(&out);
    let parts: Vec<_> = parts.iter().map(|p| read_exr(p)).collect();
    let n = 64 * 64;
    for i in 0..n {
        assert_eq!(m.channels["samples"][i], 16.0, "pixel {i}");
        for c in ["R", "G", "B", "A", "emission.R", "lookups"] {
            let want = runs
                .iter()
                .zip(&parts)
                .map(|(&(_, spp), p)| f64::from(spp) * f64::from(p.channels[c][i]))
                .sum::<f64>()
                / 16.0;
            let got = f64::from(m.channels[c][i]);
            assert!(
                (got - want).abs() <= 1e-6 * want.abs().max(1.0),
                "{c} at pixel {i}: {got} vs the weighted mean {want}"
            );
        }
    }
    let reference = read_exr(&reference);
    let y = |e: &super::Exr, i: usize| {
        luminance(e.channels["R"][i], e.channels["G"][i], e.channels["B"][i])
    };
    // Pixels whose luminance varies (the plume; the sky is exact, of variance 0).
    let d: Vec<f64> = (0..n)
        .filter(|&i| m.channels["variance"][i] > 0.0)
        .map(|i| {
            let e = y(&m, i) - y(&reference, i);
            e * e
                - f64::from(m.channels["variance"][i])
                - f64::from(reference.channels["variance"][i])
        })
        .collect();
    assert!(d.len() > n / 4, "{} pixels vary", d.len());
    let k = d.len() as f64;
    let mean = d.iter().sum::<f64>() / k;
    let se = (d.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (k - 1.0) / k).sqrt();
    let variance: f64 = (0..n)
        .map(|i| f64::from(m.channels["variance"][i]))
        .sum::<f64>()
        / k;
    assert!(
        mean.abs() < 4.0 * se,
        "squared error less variances: {mean:.3e} ± {se:.3e} (merged variance {variance:.3e} a pixel)"
    );
    // The test can tell: a third of the variance missing would be over 4 standard errors.
    assert!(variance / 3.0 > 4.0 * se, "{variance:.3e} vs {se:.3e}");
}

#[test]
fn merge_refuses_what_would_make_a_wrong_image_and_writes_nothing() {
    let dir = tmp("merge-refusals");
    let s = smoke_shot(&dir, "");
    let top = render(&s, &dir, "top.exr", &["--crop", "0,0,48,24"]);
    let bottom = render(&s, &dir, "bottom.exr", &["--crop", "0,24,48,48"]);
    let overlap = render(&s, &dir, "overlap.exr", &["--crop", "0,20,48,48"]);
    let other_seed = render(
        &s,
        &dir,
        "seed2.exr",
        &["--crop", "0,20,48,48", "--seed", "2"],
    );
    let denser = render(&s, &dir, "denser.exr", &["--set", "medium.sigma_t=80"]);
    let smaller = render(
        &s,
        &dir,
        "smaller.exr",
        &["--set", "camera.width=40", "--set", "camera.height=40"],
    );
    let foreign = dir.join("foreign.exr");
    exr::prelude::write_rgb_file(&foreign, 48, 48, |_, _| (0.5f32, 0.5, 0.5)).expect("write");
    // Cut in its pixels (its header plans a merge; reading it finds the cut), and in its
    // header.
    let truncated = dir.join("truncated.exr");
    let bottom_bytes = std::fs::read(&bottom).expect("read");
    std::fs::write(&truncated, &bottom_bytes[..bottom_bytes.len() / 2]).expect("write");
    let cut_header = dir.join("cut_header.exr");
    std::fs::write(&cut_header, &bottom_bytes[..64]).expect("write");
    let bytes = std::fs::read(&top).expect("read");
    let text = dir.join("shot.toml");
    let missing = dir.join("missing.exr");
    let gap = render(&s, &dir, "gap.exr", &["--crop", "0,30,48,48"]);
    // What each case must name in its one error line.
    let cases: Vec<(Vec<&Path>, Vec<&str>)> = vec![
        (
            vec![&top, &overlap],
            vec!["top.exr", "overlap.exr", "[0, 20, 48, 24)", "same seed (1)"],
        ),
        (
            vec![&top, &denser],
            vec!["different shots", "medium.sigma_t is 60.0 in one and 80.0"],
        ),
        (
            vec![&top, &smaller],
            vec!["top.exr is a 48x48 frame", "smaller.exr a 40x40"],
        ),
        (
            vec![&top, &foreign],
            vec!["foreign.exr", "not a plume render", "samples"],
        ),
        (
            vec![&top, &truncated],
            vec!["truncated.exr", "not a readable OpenEXR file"],
        ),
        (
            vec![&top, &cut_header],
            vec!["cut_header.exr", "not a readable OpenEXR file"],
        ),
        (
            vec![&top, &text],
            vec!["shot.toml", "not a readable OpenEXR file"],
        ),
        (vec![&top, &missing], vec!["missing.exr", "cannot read"]),
        (
            vec![&top, &gap],
            vec![
                "no input covers 288 of the 2304 pixels",
                "the first at (0, 24)",
            ],
        ),
    ];
    let out = dir.join("merged.exr");
    std::fs::write(&out, b"kept").expect("write");
    for (inputs, names) in &cases {
        let r = merge(inputs, &out, &[]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(1), "{inputs:?}: {err}");
        for name in names {
            assert!(err.contains(name), "{inputs:?}: no {name:?} in {err}");
        }
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(std::fs::read(&out).expect("read"), b"kept", "{inputs:?}");
    }
    // Merging into an input would lose it.
    let r = merge(&[&top, &bottom], &top, &[]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("is one of the inputs"), "{err}");
    assert_eq!(std::fs::read(&top).expect("read"), bytes);
    // The same overlap under another seed is more samples of those rows: 16 there, 8 above.
    let r = merge(&[&top, &bottom, &other_seed], &out, &[]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(
        String::from_utf8_lossy(&r.stdout).contains("under 2 seeds into 48x48 at 8–16 spp"),
        "{}",
        String::from_utf8_lossy(&r.stdout)
    );
    let samples = &read_exr(&out).channels["samples"];
    for (i, &n) in samples.iter().enumerate() {
        assert_eq!(n, if i / 48 < 20 { 8.0 } else { 16.0 }, "pixel {i}");
    }
    assert!(!String::from_utf8_lossy(&r.stderr).contains("warning"));
    // Crops of an adaptive render merge, with a warning that they are renders of their own.
    let adaptive = [
        "--set",
        "render.noise_threshold=0.02",
        "--set",
        "render.spp=32",
    ];
    let crop =
        |name: &str, c: &str| render(&s, &dir, name, &[&["--crop", c][..], &adaptive].concat());
    let (a, b) = (
        crop("ad_top.exr", "0,0,48,24"),
        crop("ad_bottom.exr", "0,24,48,48"),
    );
    let r = merge(&[&a, &b], &out, &[]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("warning: crops of an adaptive render"),
        "{err}"
    );
}

#[test]
fn a_merge_of_merges_knows_every_seed_it_holds() {
    let dir = tmp("merge-staged");
    let s = smoke_shot(&dir, "");
    let spp = ["--spp", "2"];
    let seeded =
        |seed: &str, name: &str| render(&s, &dir, name, &[&spp[..], &["--seed", seed]].concat());
    let (a, b, c) = (
        seeded("1", "a.exr"),
        seeded("2", "b.exr"),
        seeded("3", "c.exr"),
    );
    let ab = dir.join("ab.exr");
    let r = merge(&[&a, &b], &ab, &[]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    // b's samples are in ab already: merging them again would count them twice.
    let out = dir.join("out.exr");
    let r = merge(&[&ab, &b], &out, &[]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success()
            && err.contains("(its input ")
            && err.contains("b.exr")
            && err.contains("under the same seed (2)"),
        "{err}"
    );
    assert!(!out.exists());
    // A new seed adds to it, and the merge lists every render at the bottom.
    let r = merge(&[&ab, &c], &out, &[]);
    let said = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success() && said.contains("under 3 seeds into 48x48 at 6 spp"),
        "{said}{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let (text, _) = super::render::shot_attribute(&out);
    assert!(text.starts_with("# plume merge of 3 renders:\n"), "{text}");
    for (name, seed) in [("a.exr", 1), ("b.exr", 2), ("c.exr", 3)] {
        assert!(
            text.contains(&format!("{name}: seed {seed}, pixels [0, 0, 48, 48)")),
            "{text}"
        );
    }
}

#[test]
fn a_merge_plan_knows_from_headers_what_its_reads_hold_and_which_pixels_are_shared() {
    // A crop's channels (halves and light groups included) as its header gives them and as
    // its pixels read; and the pixels it shares with a full render under another seed,
    // which alone keep sums in the merge (Plan::bytes).
    let dir = tmp("merge-memory");
    let shot = smoke_shot(&dir, "");
    let groups = [
        "--set",
        "output.half=true",
        "--set",
        "output.light_groups=true",
    ];
    let crop = render(
        &shot,
        &dir,
        "crop.exr",
        &[&["--spp", "1", "--crop", "4,8,40,30"][..], &groups].concat(),
    );
    let full = render(
        &shot,
        &dir,
        "full.exr",
        &[&["--spp", "1", "--seed", "2"][..], &groups].concat(),
    );
    let header = plume_cli::rendered::Render::read_header(&crop).expect("header");
    let pixels = header.pixels().expect("pixels");
    assert_eq!(header.channels.len(), 19);
    assert_eq!(pixels.len(), 19);
    for (c, h) in pixels.iter().zip(&header.channels) {
        assert_eq!((&c.name, c.half), (&h.name, h.half));
        assert_eq!(c.values.len(), 36 * 22, "{}", c.name);
    }
    // Colour, alpha, emission and the three light groups are halves; the AOVs stay 32-bit.
    assert_eq!(header.channels.iter().filter(|c| c.half).count(), 16);
    let both = [
        plume_cli::rendered::Render::read_header(&full).expect("header"),
        header,
    ];
    let plan = plume_cli::merge::plan(&both).expect("plan");
    assert_eq!((plan.window(), plan.shared()), ([0, 0, 48, 48], 36 * 22));
    let alone = plume_cli::merge::plan(&both[..1]).expect("plan");
    assert_eq!(alone.shared(), 0);
    // Merging: the largest read (the full render's), the merged channels and their slots,
    // and the shared pixels' sums; writing: the merged channels, the halves the writer
    // makes, and the preview's linear and 8-bit RGBA.
    let process = plume_cli::merge::PROCESS_BYTES;
    let merged = 48 * 48 * (19 * 4 + 4);
    assert_eq!(alone.bytes(false), 48 * 48 * 19 * 4 + merged + process);
    let (reading, png) = (48 * 48 * 19 * 4, 48 * 48 * (16 + 4));
    let writing = merged + 48 * 48 * 16 * 2 + png;
    assert_eq!(alone.bytes(true), (reading + merged).max(writing) + process);
    assert_eq!(
        plan.bytes(false),
        alone.bytes(false) + 36 * 22 * (19 * 8 + 24)
    );
}

/// The EXR at `path` with its header rewritten to a display window of `full` pixels and a
/// data window `[x0, y0, x1, y1)` (its pixels stay a smaller frame's: the file is cut for
/// the windows it claims).
fn claim_windows(path: &Path, full: [i32; 2], [x0, y0, x1, y1]: [i32; 4]) {
    let mut bytes = std::fs::read(path).expect("read");
    let boxes = [
        (
            &b"displayWindow\0box2i\0"[..],
            [0, 0, full[0] - 1, full[1] - 1],
        ),
        (&b"dataWindow\0box2i\0"[..], [x0, y0, x1 - 1, y1 - 1]),
    ];
    for (name, values) in boxes {
        let at = bytes
            .windows(name.len())
            .position(|b| b == name)
            .expect("a box2i window attribute")
            + name.len()
            + 4;
        for (k, v) in values.iter().enumerate() {
            bytes[at + 4 * k..at + 4 * k + 4].copy_from_slice(&v.to_le_bytes());
        }
    }
    std::fs::write(path, bytes).expect("write");
}

/// The figure in GB of a "needs about N GB" error.
fn needs_gb(err: &str) -> f64 {
    err.split("needs about ")
        .nth(1)
        .and_then(|r| r.split(" GB").next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no \"needs about N GB\" in {err}"))
}

#[test]
fn a_merge_too_large_for_the_memory_left_is_refused_from_the_headers() {
    // Two renders under two seeds whose headers claim 60000 x 60000 pixels: the merge would
    // hold about 680 GB (their pixels are not there; the refusal comes before any is read,
    // and the plan holds nothing a pixel).
    let dir = tmp("merge-too-large");
    let s = smoke_shot(&dir, "");
    let a = render(&s, &dir, "a.exr", &["--spp", "1"]);
    let b = render(&s, &dir, "b.exr", &["--spp", "1", "--seed", "2"]);
    let full = [60000, 60000];
    for p in [&a, &b] {
        claim_windows(p, full, [0, 0, 60000, 60000]);
    }
    let header = plume_cli::rendered::Render::read_header(&a).expect("header");
    assert_eq!((header.full, header.size), ([60000; 2], [60000; 2]));
    let out = dir.join("merged.exr");
    let r = merge(&[&a, &b], &out, &[]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(err.contains("merging 2 renders needs about") && err.contains(" leaves "));
    assert!(err.contains("merge each crop's renders apart"), "{err}");
    // 10 channels: the larger read and the merged channels (40 and 44 bytes a pixel) and
    // every pixel's sums (104).
    let seeds = needs_gb(&err);
    assert!((seeds - 3.6e9 * 188.0 / 1e9).abs() < 0.5, "{err}");
    assert!(!out.exists());
    // Past 2^32 shared pixels a merge's slots would not number them: refused as such.
    for p in [&a, &b] {
        claim_windows(p, [70000, 70000], [0, 0, 70000, 70000]);
    }
    let r = merge(&[&a, &b], &out, &[]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        err.contains("4900000000 pixels of the merged window"),
        "{err}"
    );
    assert!(!out.exists());
    // Two tiles of it share no pixels and keep no sums: half a frame read and the merged
    // channels.
    let top = render(&s, &dir, "top.exr", &["--spp", "1", "--crop", "0,0,48,24"]);
    let bottom = render(
        &s,
        &dir,
        "bottom.exr",
        &["--spp", "1", "--crop", "0,24,48,48"],
    );
    claim_windows(&top, full, [0, 0, 60000, 30000]);
    claim_windows(&bottom, full, [0, 30000, 60000, 60000]);
    let r = merge(&[&top, &bottom], &out, &[]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    let tiles = needs_gb(&err);
    assert!((tiles - 3.6e9 * 64.0 / 1e9).abs() < 0.5, "{err}");
    assert!(!out.exists());
}

#[test]
fn under_an_address_space_limit_a_render_or_merge_past_it_is_refused_not_aborted() {
    // ulimit -v 1.5 GB: before the limit was read, a 4096 x 4096 render aborted on its first
    // large allocation ("memory allocation of … bytes failed"), however much memory was free.
    let dir = tmp("ulimit-v");
    let s = smoke_shot(&dir, "");
    let limit = 1_500_000;
    let out = dir.join("big.exr");
    let (shot, exr) = (s.to_str().expect("utf-8"), out.to_str().expect("utf-8"));
    let size = ["--set", "camera.width=4096", "--set", "camera.height=4096"];
    let r = super::plume_under_ulimit_v(
        limit,
        &[&["render", shot, "--spp", "1", "-o", exr][..], &size].concat(),
    );
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        err.contains("the 4096x4096 film needs about 4.5 GB")
            && err.contains("the address-space limit (ulimit -v) leaves"),
        "{err}"
    );
    assert!(!err.contains("allocation") && !out.exists(), "{err}");
    // A render that fits renders under the same limit.
    let r = super::plume_under_ulimit_v(limit, &["render", shot, "--spp", "1", "-o", exr]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    // Two seeds whose headers claim 8000 x 8000 pixels: 12 GB to merge.
    let a = render(&s, &dir, "a.exr", &["--spp", "1"]);
    let b = render(&s, &dir, "b.exr", &["--spp", "1", "--seed", "2"]);
    for p in [&a, &b] {
        claim_windows(p, [8000, 8000], [0, 0, 8000, 8000]);
    }
    let merged = dir.join("merged.exr");
    let (a, b, m) = (
        a.to_str().expect("utf-8"),
        b.to_str().expect("utf-8"),
        merged.to_str().expect("utf-8"),
    );
    let r = super::plume_under_ulimit_v(limit, &["merge", a, b, "-o", m]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        err.contains("merging 2 renders needs about 12.1 GB")
            && err.contains("the address-space limit (ulimit -v) leaves"),
        "{err}"
    );
    assert!(!merged.exists());
}
