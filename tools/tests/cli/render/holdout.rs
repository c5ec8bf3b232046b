//! `[holdout]`: a CG plate's depth pass ends the camera rays. Where the pass holds nothing
//! the render is the render without it, bit for bit; where its depth is 0 nothing is seen;
//! between, the volume behind the depth is cut away. Bad depth passes get clear errors.

use super::{exr_channels, plume, shot, smoke_shot, tmp};
use plume_tests::write_exr_channels;
use std::path::Path;

/// The smoke test shot over a transparent background with `extra` appended.
fn transparent_smoke(dir: &Path, extra: &str) -> std::path::PathBuf {
    let s = smoke_shot(dir, "");
    let body = std::fs::read_to_string(&s).expect("read").replace(
        "intensity = 0.25\n",
        "intensity = 0.25\nvisible_to_camera = false\n",
    );
    shot(dir, &format!("{body}\n{extra}"))
}

/// Renders shot `s` to `dir/out.exr`: its channels, or the error.
fn render(dir: &Path, s: &Path) -> Result<std::collections::HashMap<String, Vec<f32>>, String> {
    let _ = std::fs::remove_file(dir.join("out.exr"));
    let r = plume(&["render", s.to_str().expect("utf-8")]);
    if r.status.success() {
        Ok(exr_channels(&dir.join("out.exr")))
    } else {
        Err(String::from_utf8_lossy(&r.stderr).into_owned())
    }
}

/// Which of three bands column `x` lies in: 0–19 (the smoke's left part), 20–27 (its
/// middle) and 28–47 (its right part).
fn band(x: usize) -> usize {
    match x {
        0..20 => 0,
        20..28 => 1,
        _ => 2,
    }
}

/// Band 2's planar depth: through the smoke's front (its dense smoke is nearly opaque by
/// 4.7, its middle; it starts at about 4.1).
const DEPTH: f32 = 4.3;

/// Blender's depth pass of a plate: `ViewLayer.Depth.Z` (beside its colour): +∞ (nothing)
/// in band 0, 0 (a wall at the lens) in band 1, [`DEPTH`] in band 2.
fn three_bands(x: usize, _y: usize) -> f32 {
    [f32::INFINITY, 0.0, DEPTH][band(x)]
}

#[test]
fn a_depth_pass_cuts_the_volume_behind_it_and_leaves_the_rest_as_it_was() {
    let dir = tmp("holdout");
    let depth = dir.join("plate.exr");
    write_exr_channels(
        &depth,
        48,
        48,
        &[
            ("ViewLayer.Combined.R", &|_, _| 0.5),
            ("ViewLayer.Depth.Z", &three_bands),
        ],
    );
    let plain = render(&dir, &transparent_smoke(&dir, "")).expect("render");
    let held = render(
        &dir,
        &transparent_smoke(&dir, "[holdout]\ndepth = \"plate.exr\"\n"),
    )
    .expect("render");
    for i in 0..48 * 48 {
        match band(i % 48) {
            0 => {
                for c in ["R", "G", "B", "A", "samples"] {
                    assert_eq!(plain[c][i], held[c][i], "{c} at pixel {i}");
                }
            }
            1 => {
                for c in ["R", "G", "B", "A"] {
                    assert_eq!(
                        held[c][i], 0.0,
                        "{c} at pixel {i}, behind a wall at the lens"
                    );
                }
            }
            _ => {}
        }
    }
    // Where the smoke covers band 2 (alpha 0.3 or more without a holdout), cut near its
    // front, much less of it is left, but some.
    let covered: Vec<usize> = (0..48 * 48)
        .filter(|i| band(i % 48) == 2 && plain["A"][*i] > 0.3)
        .collect();
    let alpha = |c: &std::collections::HashMap<String, Vec<f32>>| {
        covered.iter().map(|&i| f64::from(c["A"][i])).sum::<f64>() / covered.len() as f64
    };
    let (full, cut) = (alpha(&plain), alpha(&held));
    assert!(
        covered.len() > 100 && cut > 0.1 && cut < 0.8 * full,
        "{} pixels: alpha {full} → {cut}",
        covered.len()
    );
    // A crop reads the pass at its pixels' places in the frame: it renders the frame's
    // pixels.
    let crop = transparent_smoke(&dir, "[holdout]\ndepth = \"plate.exr\"\n");
    let r = plume(&[
        "render",
        crop.to_str().expect("utf-8"),
        "--crop",
        "12,6,40,30",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let cropped = exr_channels(&dir.join("out.exr"));
    for (k, a) in cropped["A"].iter().enumerate() {
        let (x, y) = (12 + k % 28, 6 + k / 28);
        assert_eq!(*a, held["A"][y * 48 + x], "alpha at ({x}, {y}) of the crop");
    }
    // The render's shot names the depth pass, so it renders again from its EXR.
    let (text, _) = super::shot_attribute(&dir.join("out.exr"));
    assert!(
        text.contains("[holdout]") && text.contains("plate.exr"),
        "{text}"
    );
}

#[test]
fn bad_depth_passes_get_clear_errors_and_render_nothing() {
    let dir = tmp("holdout-errors");
    let z = |name: &'static str, w: usize, value: f32| {
        let p = dir.join(format!("{name}-{w}.exr"));
        write_exr_channels(&p, w, w, &[(name, &move |_, _| value)]);
        p
    };
    let with = |depth: &Path, extra: &str| {
        format!(
            "[holdout]\ndepth = \"{}\"\n{extra}",
            depth.file_name().and_then(|n| n.to_str()).expect("name")
        )
    };
    std::fs::write(dir.join("text.exr"), b"not an image").expect("write");
    let two = dir.join("two.exr");
    write_exr_channels(
        &two,
        48,
        48,
        &[("Z", &|_, _| 1.0), ("depth.Z", &|_, _| 1.0)],
    );
    let nan = dir.join("nan.exr");
    write_exr_channels(
        &nan,
        48,
        48,
        &[("Z", &|x, y| if (x, y) == (7, 3) { f32::NAN } else { 2.0 })],
    );
    let cases = [
        (
            with(&dir.join("missing.exr"), ""),
            "missing.exr (holdout.depth): cannot read",
        ),
        (
            with(&dir.join("text.exr"), ""),
            "text.exr (holdout.depth): not an OpenEXR file",
        ),
        (
            with(&z("Z", 24, 1.0), ""),
            "a 24×24 depth pass for a 48×48 frame",
        ),
        (
            with(&z("R", 48, 1.0), ""),
            "no depth channel (Z or *.Z) among R",
        ),
        (with(&two, ""), "several depth channels (Z, depth.Z)"),
        (
            with(&z("Z", 48, 1.0), "channel = \"depth\"\n"),
            "no channel \"depth\" (it has Z)",
        ),
        (with(&nan, ""), "the depth at pixel (7, 3) is NaN"),
        (
            with(&z("Z", 48, 1.0), "measure = \"radial\"\n"),
            "holdout.measure must be planar or distance",
        ),
    ];
    for (extra, want) in cases {
        let err = render(&dir, &transparent_smoke(&dir, &extra)).expect_err(want);
        assert!(
            err.contains(want) && !err.contains("panicked"),
            "{want}: {err}"
        );
        assert!(!dir.join("out.exr").exists(), "{want}: an EXR was written");
    }
    // A camera that sees the sky would add it where the plate is the background.
    let s = smoke_shot(&dir, &with(&z("Z", 48, 1.0), ""));
    let err = render(&dir, &s).expect_err("sees the sky");
    assert!(
        err.contains("shot.toml") && err.contains("environment.visible_to_camera = false"),
        "{err}"
    );
}
