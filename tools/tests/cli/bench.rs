//! `plume bench` as users run it: the figures of `structures` (not its timings) obey the
//! orderings the structures guarantee, and `--peak-collisions` builds and prices for the
//! thickness asked for; `chromatic` renders every configuration of an emissive shot, grey
//! or chromatic.

use super::{plume, tmp};
use plume_tests::data;

/// One structure's row: name, leaves, overhead, intervals per line.
struct Row {
    name: String,
    leaves: u64,
    overhead: f64,
}

/// The per-voxel limit, the cost model's σ and the rows of one frame's report.
fn bench(extra: &[&str]) -> (f64, f64, Vec<Row>) {
    let frame = data().join("smoke/fluid_data_0020.vdb");
    let mut args = vec![
        "bench",
        "structures",
        frame.to_str().expect("utf-8"),
        "--lines",
        "300",
        "--kd-min-leaf",
        "1,2",
    ];
    args.extend_from_slice(extra);
    let out = stdout_of(&args);
    let after = |key: &str| -> f64 {
        let rest = &out[out.find(key).unwrap_or_else(|| panic!("{key} in {out}")) + key.len()..];
        rest.split_whitespace()
            .next()
            .and_then(|v| v.trim_end_matches(';').parse().ok())
            .unwrap_or_else(|| panic!("a number after {key} in {out}"))
    };
    let limit = after("per-voxel limit ");
    let sigma = after("cost model: σ ");
    let rows = out
        .lines()
        .filter(|l| l.starts_with("  global") || l.starts_with("  super") || l.starts_with("  kd"))
        .map(|l| {
            // The name is everything before the leaves column: split from the right.
            let cols: Vec<&str> = l.split_whitespace().collect();
            let n = cols.len();
            assert!(n >= 10, "row {l}");
            Row {
                name: cols[..n - 8].join(" "),
                leaves: cols[n - 8].parse().expect("leaves"),
                overhead: cols[n - 7].parse().expect("overhead"),
            }
        })
        .collect();
    (limit, sigma, rows)
}

/// Runs `plume` with `args`, asserts it succeeded, and returns its standard output.
fn stdout_of(args: &[&str]) -> String {
    let r = plume(args);
    let out = String::from_utf8_lossy(&r.stdout).to_string();
    assert!(
        r.status.success(),
        "{args:?}: {out}{}",
        String::from_utf8_lossy(&r.stderr)
    );
    out
}

/// `plume bench KIND data/shots/SHOT.toml ARGS…`'s standard output (asserting success).
fn bench_shot(kind: &str, shot: &str, args: &[&str]) -> String {
    let path = data().join(format!("shots/{shot}.toml"));
    let mut all = vec!["bench", kind, path.to_str().expect("utf-8")];
    all.extend_from_slice(args);
    stdout_of(&all)
}

/// The number printed after `its own RMSE ` in a render bench's header: the reference's own
/// noise, estimated from its two halves.
fn reference_noise(out: &str) -> f64 {
    out.split("its own RMSE ")
        .nth(1)
        .and_then(|r| r.split([')', ';']).next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no reference noise in {out}"))
}

fn row<'a>(rows: &'a [Row], name: &str) -> &'a Row {
    rows.iter()
        .find(|r| r.name.starts_with(name))
        .unwrap_or_else(|| panic!("row {name}"))
}

#[test]
fn every_structure_lies_between_the_per_voxel_limit_and_the_global_bound() {
    let (limit, _, rows) = bench(&[]);
    assert!((1.0..3.0).contains(&limit), "trilinear limit {limit}");
    let global = row(&rows, "global").overhead;
    assert!(global > 5.0, "global bound overhead {global}");
    for r in &rows {
        // The same lines for every row: no voxel-aligned bound is below each cell's own.
        assert!(
            r.overhead >= limit * (1.0 - 1e-4) && r.overhead <= global * (1.0 + 1e-4),
            "{}: {} outside [{limit}, {global}]",
            r.name,
            r.overhead
        );
    }
    // Finer grids bound tighter.
    let sv: Vec<f64> = ["super voxels 4^3", "super voxels 8^3", "super voxels 16^3"]
        .iter()
        .map(|n| row(&rows, n).overhead)
        .collect();
    assert!(sv[0] < sv[1] && sv[1] < sv[2], "grids {sv:?}");
    // The tree at its default is tighter than the 8³ grid (the target).
    assert!(row(&rows, "kd min 2").overhead < sv[1]);
}

#[test]
fn peak_collisions_builds_and_prices_for_a_thicker_medium() {
    let (_, sigma1, rows1) = bench(&["--peak-collisions", "1"]);
    let (_, sigma4, rows4) = bench(&["--peak-collisions", "4"]);
    assert!(
        (sigma4 / sigma1 - 4.0).abs() < 0.02,
        "priced at σ {sigma1} and {sigma4}"
    );
    // Collisions dearer, so the tree refines: more leaves, lower overhead.
    let (a, b) = (row(&rows1, "kd min 1"), row(&rows4, "kd min 1"));
    assert!(
        b.leaves > a.leaves && b.overhead < a.overhead,
        "K 1: {} leaves, {}; K 4: {} leaves, {}",
        a.leaves,
        a.overhead,
        b.leaves,
        b.overhead
    );
    // The grids do not depend on σ.
    assert_eq!(
        row(&rows1, "super voxels 4^3").overhead,
        row(&rows4, "super voxels 4^3").overhead
    );
}

/// Numbers out of range are refused by their flag before any work, for every command.
#[test]
fn bad_numbers_are_refused_by_their_flag() {
    let frame = data().join("smoke/fluid_data_0020.vdb");
    let dir = tmp("bad-numbers");
    let out = dir.join("x.plume");
    // FRAME and OUT stand for the paths (which may hold spaces).
    for (line, why) in [
        (
            "bench structures FRAME --peak-collisions=0",
            "must be above 0",
        ),
        (
            "bench structures FRAME --peak-collisions=-1",
            "must be above 0",
        ),
        (
            "bench structures FRAME --peak-collisions=nan",
            "must be a finite number",
        ),
        (
            "bench structures FRAME --kd-min-leaf=2,0",
            "must be at least 1",
        ),
        (
            "bench chromatic data/shots/smoke.toml --seconds=0",
            "must be above 0",
        ),
        (
            "bench emission data/shots/smoke.toml --width=0",
            "must be at least 1",
        ),
        ("stats FRAME --lines=0", "must be at least 1"),
        (
            "convert FRAME -o OUT --rdp-tolerance=nan",
            "must be a finite number",
        ),
        (
            "convert FRAME -o OUT --kd-camera-outside=2",
            "must lie in [0, 1]",
        ),
        ("convert FRAME -o OUT --time-per-frame=0", "must be above 0"),
    ] {
        let args: Vec<&str> = line
            .split(' ')
            .map(|w| match w {
                "FRAME" => frame.to_str().expect("utf-8"),
                "OUT" => out.to_str().expect("utf-8"),
                w => w,
            })
            .collect();
        let r = plume(&args);
        assert!(!r.status.success(), "{line}: accepted");
        let err = String::from_utf8_lossy(&r.stderr);
        let flag = line.rsplit(' ').next().and_then(|f| f.split('=').next());
        assert!(
            err.contains(flag.expect("a flag")) && err.contains(why),
            "{line}: {err}"
        );
    }
    assert!(!out.exists(), "a refused convert wrote its output");
}

#[test]
fn bench_chromatic_renders_every_configuration_of_an_emissive_shot_against_the_hero_baseline() {
    // The fire shot's delta-tracking emission estimator does not apply under regular
    // tracking: the bench must switch those rows (and its reference) to a line estimator
    // instead of failing, and measure every row against the first, hero MIS (on the fire in
    // chromatic soot too: hero MIS under delta tracking gathers its emission). The last two
    // rows are hero MIS and spectral tracking with forced camera rays; one is hero MIS with
    // absorption events.
    for name in ["fire", "fire_soot"] {
        let out = bench_shot(
            "chromatic",
            name,
            &["--seconds", "0.4", "--reference-spp", "16", "--width", "24"],
        );
        check_equal_time(name, &out, 12, &["hero", "MIS,", "delta"]);
        for row in [
            "  hero MIS, forced camera ",
            "  spectral, forced camera ",
            "  hero MIS, absorption events ",
        ] {
            assert!(out.contains(row), "{name}: {row}: {out}");
        }
    }
}

#[test]
fn bench_emission_renders_every_estimator_of_the_fire_against_collision_gathering() {
    // Collision gathering with analog camera rays first, then with forced first scattering,
    // collision + FNEE (analog, then forced: the shipped fire's, then forced with absorption
    // events), point + NEE and its near
    // field (delta tracking), and the three line estimators (regular tracking).
    let out = bench_shot(
        "emission",
        "fire",
        &["--seconds", "0.4", "--reference-spp", "16", "--width", "24"],
    );
    check_equal_time("fire", &out, 10, &["collision"]);
    assert!(out.contains("  collision + FNEE "), "{out}");
    assert!(out.contains("  FNEE, forced, absorption events "), "{out}");
    assert!(out.contains("  collision + FNEE, forced "), "{out}");
    assert!(out.contains("  collision, forced camera "), "{out}");
}

#[test]
fn bench_adaptive_renders_uniform_and_adaptive_sampling_at_equal_time() {
    // Uniform sampling first, then four adaptive rows; adaptive rows take more samples in
    // some pixels than in others, so their mean spp differs from the uniform row's.
    let out = bench_shot(
        "adaptive",
        "smoke",
        &["--seconds", "0.8", "--reference-spp", "16", "--width", "24"],
    );
    check_equal_time("smoke", &out, 5, &["uniform"]);
    for row in ["  adaptive, min 16 spp ", "  adaptive, min 16, from 0.005 "] {
        assert!(out.contains(row), "{row}: {out}");
    }
}

/// An equal-time bench's table: `rows_expected` rows, the first starting with `first`,
/// every figure finite, the baseline's gains 1 with standard error 0, and the reference's
/// own noise named in the header.
fn check_equal_time(name: &str, out: &str, rows_expected: usize, first: &[&str]) {
    let rows: Vec<Vec<&str>> = out
        .lines()
        .filter(|l| l.ends_with(|c: char| c.is_ascii_digit()) && l.contains('x'))
        .map(|l| l.split_whitespace().collect())
        .collect();
    assert_eq!(rows.len(), rows_expected, "{name}: {out}");
    assert!(rows[0].starts_with(first), "{name}: {out}");
    // The baseline's gains over itself (MSE, relMSE and sRGB MSE) are 1 in every round:
    // their standard errors are 0. Columns from the end: lookups per path, max/mean,
    // p99.9/mean, then each gain and its se (sRGB, relMSE, MSE), RMSE, spp, seconds.
    let n0 = rows[0].len();
    for k in [9, 7, 5] {
        assert_eq!(rows[0][n0 - k], "1.00x", "{name}: {out}");
        assert_eq!(rows[0][n0 - k + 1], "0.00", "{name}: {out}");
    }
    for row in &rows {
        let n = row.len();
        let rmse: f64 = row[n - 10].parse().expect("RMSE");
        let spp: f64 = row[n - 11].parse().expect("spp");
        assert!(
            rmse > 0.0 && rmse.is_finite() && spp >= 1.0,
            "{name}: {out}"
        );
        for k in [9, 7, 5] {
            let gain: f64 = row[n - k].trim_end_matches('x').parse().expect("gain");
            let se: f64 = row[n - k + 1].parse().expect("standard error");
            // Any gain may print 0.00x at these tiny sizes: the MSE where the reference's
            // own noise swamps a row's, any of them where one firefly does (point + NEE on
            // the fire, 24 × 30 at 39 spp: an RMSE of 0.74 against 0.037, max/mean 141,
            // sRGB gain 0.00x, in a run on a loaded machine).
            assert!(gain >= 0.0 && gain.is_finite(), "{name}: {out}");
            assert!(se >= 0.0 && se.is_finite(), "{name}: {out}");
        }
        let lookups: f64 = row[n - 1].parse().expect("lookups per path");
        assert!(lookups > 1.0 && lookups.is_finite(), "{name}: {out}");
    }
    let own = reference_noise(out);
    assert!(own > 0.0 && own.is_finite(), "{name}: {out}");
}

#[test]
fn bench_render_and_wavelengths_measure_against_a_reference_whose_noise_they_print() {
    // bench render: every tracker × structure of the grey smoke shot and forced camera rays
    // (five rows), of the emissive fire without regular tracking (four); efficiency is 1 for
    // the first row.
    // The reference has fewer samples than a real run, so its noise is a sizeable part of
    // every row's error, and the rows' RMSEs against it must exceed it.
    for (name, rows_expected) in [("smoke", 5), ("fire", 4)] {
        let out = bench_shot(
            "render",
            name,
            &["--spp", "2", "--reference-spp", "16", "--width", "24"],
        );
        let own = reference_noise(&out);
        let rows: Vec<Vec<&str>> = out
            .lines()
            .filter(|l| {
                ["  delta", "  forced", "  regular"]
                    .iter()
                    .any(|t| l.starts_with(t))
            })
            .map(|l| l.split_whitespace().collect())
            .collect();
        assert_eq!(rows.len(), rows_expected, "{name}: {out}");
        assert_eq!(rows[0][7], "1.00x", "{name}: {out}");
        for row in &rows {
            let rmse: f64 = row[5].parse().expect("RMSE");
            let efficiency: f64 = row[7].trim_end_matches('x').parse().expect("efficiency");
            // 2 spp against 16: a row's own noise is about 8 times the reference's MSE.
            assert!(rmse > own && own > 0.0, "{name}: {out}");
            assert!(efficiency > 0.0 && efficiency.is_finite(), "{name}: {out}");
        }
    }
    // bench wavelengths: N = 1, 4, 8 on the chromatic shot; 4 wavelengths carry less colour
    // noise than 1 (the point of hero wavelengths), and exact colour (grey media only)
    // changes nothing there.
    let out = bench_shot(
        "wavelengths",
        "chromatic",
        &[
            "--spp",
            "4",
            "--reference-spp",
            "16",
            "--width",
            "24",
            "--repeat",
            "1",
        ],
    );
    assert!(reference_noise(&out) > 0.0, "{out}");
    // Rows: N = 1 sampled, 4 sampled, 4 exact, 8 sampled, 8 exact (RMSE, colour RMSE).
    let rows: Vec<(f64, f64)> = out
        .lines()
        .filter_map(|l| {
            let c: Vec<&str> = l.split_whitespace().collect();
            (c.len() == 8 && ["1", "4", "8"].contains(&c[0])).then(|| {
                let num = |k: usize| c[k].parse::<f64>().expect("a number");
                (num(4), num(5))
            })
        })
        .collect();
    assert_eq!(rows.len(), 5, "{out}");
    assert!(rows[1].1 < rows[0].1, "colour RMSE N = 1, 4: {rows:?}");
    // Exact colour leaves a chromatic medium's estimate as it was: the same image.
    assert_eq!((rows[1], rows[3]), (rows[2], rows[4]), "{out}");
}

#[test]
fn bench_set_overrides_the_shot_before_the_bench_resizes_it_and_names_what_it_set() {
    // The chromatic shot is 320×320: with its height set to 96 the bench's 24-pixel-wide
    // image keeps the overridden aspect (24×7). A bad override is the shot's error, naming
    // the key set; a bench of files refuses --set.
    let shot = data().join("shots/chromatic.toml");
    let path = shot.to_str().expect("utf-8");
    let quick = ["--seconds", "0.05", "--reference-spp", "2", "--width", "24"];
    let run = |set: &str| {
        let mut args = vec!["bench", "chromatic", path];
        args.extend_from_slice(&quick);
        args.extend_from_slice(&["--set", set]);
        plume(&args)
    };
    let r = run("camera.height=96");
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(out.contains("chromatic.toml: 24x7,"), "{out}");
    let r = run("medium.albedo=2");
    assert!(!r.status.success());
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(
        e.contains("(with --set medium.albedo)") && e.contains("medium.albedo must lie in [0, 1]"),
        "{e}"
    );
    let frame = data().join("smoke/fluid_data_0020.vdb");
    let r = plume(&[
        "bench",
        "read",
        frame.to_str().expect("utf-8"),
        "--set",
        "render.spp=2",
    ]);
    assert!(!r.status.success());
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(e.contains("this bench reads files, not a shot"), "{e}");
}
