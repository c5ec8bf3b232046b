//! A render carries its shot: `plume render OUT.exr -o AGAIN.exr` renders it again bit for
//! bit, under another seed it adds samples that `plume merge` pools, `plume info` says what
//! the render is and `plume info --shot` gives the shot as a file that renders it again.
//! What is not a plume render is refused by name, and a render never writes over itself.
//! `--skip-rendered` leaves the frames whose outputs already hold this render.

use super::smoke_shot;
use crate::{plume, tmp};
use std::path::Path;

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8")
}

fn ok(r: &std::process::Output) -> String {
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    String::from_utf8_lossy(&r.stdout).into_owned()
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn a_render_renders_again_from_its_exr_and_its_shot_bit_for_bit() {
    let dir = tmp("from-render");
    let shot = smoke_shot(&dir, "");
    let a = dir.join("a.exr");
    ok(&plume(&["render", s(&shot), "--spp", "4", "-o", s(&a)]));
    let original = bytes(&a);

    // Its EXR as the shot: the same bytes (its plume/shot attribute included).
    let b = dir.join("b.exr");
    let said = ok(&plume(&["render", s(&a), "-o", s(&b)]));
    assert!(said.contains("48x48 at 4 spp"), "{said}");
    assert_eq!(
        bytes(&b),
        original,
        "the render's own shot renders it again"
    );

    // Without -o the shot's EXR is the render itself: refused, the render untouched.
    let r = plume(&["render", s(&a)]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("is the file rendered from") && err.contains("-o"),
        "{err}"
    );
    assert_eq!(bytes(&a), original);

    // `plume info --shot` saves the shot as a file, which renders the same bytes again.
    let text = ok(&plume(&["info", "--shot", s(&a)]));
    assert!(
        text.contains("[render]") && text.contains("spp = 4"),
        "{text}"
    );
    let look = dir.join("look.toml");
    std::fs::write(&look, &text).expect("write look.toml");
    let c = dir.join("c.exr");
    ok(&plume(&["render", s(&look), "-o", s(&c)]));
    assert_eq!(bytes(&c), original, "the saved shot renders it again");

    // Under another seed it adds samples: merged, 8 spp a pixel under 2 seeds.
    let d = dir.join("d.exr");
    ok(&plume(&["render", s(&a), "--seed", "2", "-o", s(&d)]));
    assert_ne!(bytes(&d), original);
    let m = dir.join("m.exr");
    let said = ok(&plume(&["merge", s(&a), s(&d), "-o", s(&m)]));
    assert!(
        said.contains("merged 2 renders under 2 seeds into 48x48 at 8 spp"),
        "{said}"
    );

    // `plume info` describes renders and caches side by side; --json lists the renders.
    let vdb = plume_tests::data().join("smoke/fluid_data_0020.vdb");
    let said = ok(&plume(&["info", s(&a), s(&m), s(&vdb)]));
    assert!(
        said.contains("a.exr  (a plume render, ")
            && said.contains("48x48 at 4 spp, seed 1, delta tracking")
            && said.contains("channels R G B A emission.R emission.G emission.B samples")
            && said.contains("m.exr  (a plume render, a merge of 2 renders, ")
            && said.contains("48x48 at 8 spp, seed 1")
            && said.contains("density"),
        "{said}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&ok(&plume(&["info", "--json", s(&d), s(&vdb)]))).expect("json");
    let render = &json["renders"][0];
    assert_eq!(render["window"], serde_json::json!([0, 0, 48, 48]));
    assert_eq!(
        (render["spp_min"].as_u64(), render["seed"].as_u64()),
        (Some(4), Some(2))
    );
    assert!(render["shot"]
        .as_str()
        .is_some_and(|t| t.contains("seed = 2")));
    assert_eq!(json["files"].as_array().map(Vec::len), Some(1));
    // No `renders` key where there are none: the caches' document is as it was.
    let caches: serde_json::Value =
        serde_json::from_str(&ok(&plume(&["info", "--json", s(&vdb)]))).expect("json");
    assert!(caches.get("renders").is_none(), "{caches}");
}

#[test]
fn what_is_not_a_plume_render_is_refused_by_name() {
    let dir = tmp("from-render-refused");
    let shot = smoke_shot(&dir, "");
    let a = dir.join("a.exr");
    ok(&plume(&["render", s(&shot), "--spp", "1", "-o", s(&a)]));
    // Another program's EXR: no plume/shot.
    let foreign = dir.join("foreign.exr");
    exr::prelude::write_rgb_file(&foreign, 8, 4, |_, _| (0.5f32, 0.5f32, 0.5f32))
        .expect("write foreign");
    // A render cut inside its header.
    let cut = dir.join("cut.exr");
    std::fs::write(&cut, &bytes(&a)[..200]).expect("write cut");
    let out = dir.join("out.exr");
    for (file, says) in [
        (&foreign, "not a plume render (no plume/shot attribute)"),
        (&cut, "not a readable OpenEXR file"),
    ] {
        for args in [
            vec!["render", s(file), "-o", s(&out)],
            vec!["info", "--shot", s(file)],
            vec!["info", s(file)],
        ] {
            let r = plume(&args);
            let err = String::from_utf8_lossy(&r.stderr);
            assert!(
                !r.status.success() && err.contains(s(file)) && err.contains(says),
                "{args:?}: {err}"
            );
        }
    }
    assert!(!out.exists(), "nothing was rendered");
    // A render's shot is checked as a file's is: an edit out of range names the render.
    let r = plume(&["render", s(&a), "--set", "medium.g=2", "-o", s(&out)]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success()
            && err.contains("a.exr (the shot it carries) (with --set medium.g)")
            && err.contains("medium.g"),
        "{err}"
    );
    // --shot describes one render, and says so.
    let r = plume(&["info", "--shot", s(&a), s(&a)]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && err.contains("one render"), "{err}");
}

#[test]
fn skip_rendered_skips_only_the_frames_whose_outputs_hold_this_render() {
    let dir = tmp("skip-rendered");
    let smoke = plume_tests::data().join("smoke/fluid_data_0020.vdb");
    let frames = plume_tests::data().join("fire/fluid_data_####.vdb");
    let body = std::fs::read_to_string(smoke_shot(&dir, ""))
        .expect("read")
        .replace(s(&smoke), s(&frames))
        .replace("out.exr", "out_####.exr")
        .replace("out.png", "out_####.png");
    let shot = super::shot(&dir, &body);
    let run = |extra: &[&str]| {
        let mut args = vec!["render", s(&shot), "--frames", "24-25", "--spp", "2"];
        args.extend_from_slice(extra);
        ok(&plume(&args))
    };
    let exr = |n: u32| dir.join(format!("out_{n:04}.exr"));
    let said = run(&[]);
    assert!(said.contains("rendered 2 of 2 frames in"), "{said}");
    let first = [bytes(&exr(24)), bytes(&exr(25))];
    let modified = |n: u32| {
        std::fs::metadata(exr(n))
            .and_then(|m| m.modified())
            .expect("mtime")
    };
    let stamps = [modified(24), modified(25)];

    // Both hold this render: nothing renders, nothing is written.
    let said = run(&["--skip-rendered"]);
    assert!(
        said.contains("frame 24: ")
            && said.contains("already rendered")
            && said.contains("rendered 0 of 2 frames (2 already rendered)"),
        "{said}"
    );
    assert_eq!([modified(24), modified(25)], stamps);

    // A cut EXR, or a missing preview, is not a render: that frame alone renders again, to
    // the same bytes.
    std::fs::write(exr(25), &first[1][..first[1].len() / 2]).expect("cut");
    let said = run(&["--skip-rendered"]);
    assert!(
        said.contains("rendered 1 of 2 frames (1 already rendered)"),
        "{said}"
    );
    assert_eq!(bytes(&exr(25)), first[1]);
    assert_eq!(modified(24), stamps[0]);
    std::fs::remove_file(dir.join("out_0024.png")).expect("remove png");
    let said = run(&["--skip-rendered"]);
    assert!(
        said.contains("rendered 1 of 2 frames (1 already rendered)"),
        "{said}"
    );
    assert_eq!(bytes(&exr(24)), first[0]);

    // A render made before a key existed (its shot without `light_group`, whose defaults
    // it had) is this render too.
    let text = super::shot_attribute(&exr(24)).0;
    assert!(text.contains("light_group = "), "{text}");
    let older: String = text
        .lines()
        .filter(|l| !l.starts_with("light_group = "))
        .map(|l| format!("{l}\n"))
        .collect();
    set_shot_attribute(&exr(24), &older);
    let stamp = modified(24);
    let said = run(&["--skip-rendered"]);
    assert!(
        said.contains("rendered 0 of 2 frames (2 already rendered)"),
        "{said}"
    );
    assert_eq!(modified(24), stamp);

    // Other settings are another render: every frame renders again.
    let said = run(&["--skip-rendered", "--seed", "5"]);
    assert!(said.contains("rendered 2 of 2 frames in"), "{said}");
    assert_ne!(bytes(&exr(24)), first[0]);

    // One frame alone, the same way.
    let single = super::shot(
        &dir,
        &body
            .replace(s(&frames), s(&smoke))
            .replace("out_####", "one"),
    );
    let once = |extra: &[&str]| {
        let mut args = vec!["render", s(&single), "--spp", "2"];
        args.extend_from_slice(extra);
        ok(&plume(&args))
    };
    once(&[]);
    let said = once(&["--skip-rendered"]);
    assert!(said.contains("one.exr: already rendered"), "{said}");
    let said = once(&["--skip-rendered", "--seed", "3"]);
    assert!(said.contains("rendered 48x48 at 2 spp"), "{said}");
}

/// Rewrites the `plume/shot` attribute of the EXR at `path` to `text`, keeping its pixels.
fn set_shot_attribute(path: &Path, text: &str) {
    use exr::prelude::*;
    let mut image = plume_cli::rendered::read_flat(path).expect("read");
    for layer in &mut image.layer_data {
        layer.attributes.other.insert(
            Text::from("plume/shot"),
            exr::meta::attribute::AttributeValue::Text(Text::from(text)),
        );
    }
    image.write().to_file(path).expect("write");
}
