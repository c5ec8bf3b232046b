//! `plume render` as users run it: shipped frames render to readable EXRs whose values make
//! sense, estimators agree, options do what they say, and bad input gets clear errors. The
//! helpers here write shots and read EXRs for the tests beside them.

mod agreement;
mod blender_camera;
mod deep;
mod errors;
mod from_render;
mod holdout;
mod lens;
mod light_groups;
mod motion;
mod options;
mod outputs;
mod scattering;

use super::{convert_file, interrupted, interrupted_after, plume, read_exr, tmp};
use plume_tests::data;

pub(super) fn shot(dir: &std::path::Path, body: &str) -> std::path::PathBuf {
    let p = dir.join("shot.toml");
    std::fs::write(&p, body).expect("write shot");
    p
}

pub(super) fn smoke_shot(dir: &std::path::Path, extra: &str) -> std::path::PathBuf {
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

/// Renders the test smoke shot with `render` lines replaced, returning RGB per pixel.
pub(super) fn render_body(dir: &std::path::Path, body: &str) -> Vec<[f64; 3]> {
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
pub(super) fn block_stats(dir: &std::path::Path, body: impl Fn(u64) -> String) -> Vec<(f64, f64)> {
    block_stats_from(&seed_renders(dir, body), [1.0 / 3.0; 3])
}

/// The shot `body(seed)` rendered at seeds 1 to 6: each run's pixels, for
/// [`block_stats_from`] to weigh as often as a test needs without rendering again.
pub(super) fn seed_renders(
    dir: &std::path::Path,
    body: impl Fn(u64) -> String,
) -> Vec<Vec<[f64; 3]>> {
    (1..=6).map(|seed| render_body(dir, &body(seed))).collect()
}

/// [`block_stats`] of runs already rendered ([`seed_renders`]), of their RGB weighted by
/// `rgb`. A block's variance is pooled over its 144 pixels: each pixel's variance across the
/// runs (5 degrees of freedom with six seeds) summed, as pixels draw from independent
/// streams (`integrator::rng`), which gives the block's about 700. A variance from the six
/// block means alone has 5, and at 4 of its σ̂ the 112 comparisons of the emission test
/// would fail about one time in two.
pub(super) fn block_stats_from(runs: &[Vec<[f64; 3]>], rgb: [f64; 3]) -> Vec<(f64, f64)> {
    let n = runs.len() as f64;
    let value = |p: &[f64; 3]| rgb[0] * p[0] + rgb[1] * p[1] + rgb[2] * p[2];
    let (mut mean, mut var) = (vec![0.0; 16], vec![0.0; 16]);
    for i in 0..48 * 48 {
        let k = (i / 48 / 12) * 4 + (i % 48) / 12;
        let xs: Vec<f64> = runs.iter().map(|px| value(&px[i])).collect();
        let m = xs.iter().sum::<f64>() / n;
        let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
        mean[k] += m / 144.0;
        var[k] += v / (144.0 * 144.0) / n;
    }
    mean.into_iter().zip(var).collect()
}

/// Each block of `a` and `b` within 4 σ̂ plus 0.5%.
pub(super) fn assert_blocks_agree(a: &[(f64, f64)], b: &[(f64, f64)], what: &str) {
    for (k, ((ma, va), (mb, vb))) in a.iter().zip(b).enumerate() {
        assert!(
            (ma - mb).abs() <= 4.0 * (va + vb).sqrt() + 0.005 * ma.max(*mb),
            "block {k}: {ma} vs {what}: {mb}"
        );
    }
}

/// The smoke shot at 16 spp with `render` lines in its `[render]` table.
pub(super) fn smoke_body(dir: &std::path::Path, render: &str) -> String {
    std::fs::read_to_string(smoke_shot(dir, ""))
        .expect("read")
        .replace(
            "[render]\nspp = 8",
            &format!("[render]\nspp = 16\n{render}"),
        )
}

/// Every channel of an EXR by name.
pub(super) fn exr_channels(path: &std::path::Path) -> std::collections::HashMap<String, Vec<f32>> {
    super::read_exr(path).channels
}

/// The test shot on the fire frame lit by its own flames (and a dim sky), at `seed`, with
/// `tracking` and the emission `estimator`.
pub(super) fn fire_body(
    dir: &std::path::Path,
    seed: u64,
    tracking: &str,
    estimator: &str,
) -> String {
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

/// The `plume/shot` attribute of an EXR, as text and as a table.
pub(super) fn shot_attribute(exr: &std::path::Path) -> (String, toml::Table) {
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

/// `plume render VOLUME -o OUT --spp 2 --resolution-scale 0.25`, which must succeed: its
/// stdout and stderr. (A quarter of the quick look's 400 rows: its framing is the same.)
pub(super) fn quick_look_at(volume: &std::path::Path, out: &std::path::Path) -> String {
    let r = plume(&[
        "render",
        volume.to_str().expect("utf-8"),
        "-o",
        out.to_str().expect("utf-8"),
        "--spp",
        "2",
        "--resolution-scale",
        "0.25",
    ]);
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&r.stdout),
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(r.status.success(), "{said}");
    said
}

/// The data and display windows of an EXR as OpenEXR's own `exrheader` prints them.
pub(super) fn exr_windows(path: &std::path::Path) -> (String, String) {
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
