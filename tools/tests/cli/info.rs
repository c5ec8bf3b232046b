//! `plume info` as users run it, checked against OpenVDB's own `vdb_print -l`
//! (Debian's libopenvdb-tools), an independent reader of the same files.

use std::path::Path;
use std::process::Command;

use super::{plume, tmp};
use plume_tests::{data, shipped_vdb_files};
use serde_json::Value;

/// One grid as `vdb_print -l` describes it.
#[derive(Debug, Default)]
struct OracleGrid {
    name: String,
    value_type: String,
    class: String,
    active_voxels: u64,
    bbox: Option<([i64; 3], [i64; 3])>,
    voxel_size: f64,
    min: Option<f64>,
    max: Option<f64>,
    /// Index-to-world rows as printed (3 significant digits).
    matrix: Vec<[f64; 4]>,
}

fn parse_triple(s: &str) -> [i64; 3] {
    let v: Vec<i64> = s
        .trim()
        .trim_matches(['[', ']'])
        .split(',')
        .map(|x| x.trim().parse().expect("integer in bbox"))
        .collect();
    [v[0], v[1], v[2]]
}

fn vdb_print(path: &Path) -> Vec<OracleGrid> {
    let out = Command::new("vdb_print")
        .arg("-l")
        .arg(path)
        .output()
        .expect("vdb_print runs (Debian's libopenvdb-tools; scripts/setup.sh installs it)");
    assert!(
        out.status.success(),
        "vdb_print failed on {}",
        path.display()
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let mut grids: Vec<OracleGrid> = Vec::new();
    let mut in_matrix = false;
    for line in text.lines() {
        let t = line.trim();
        if let Some(name) = line.strip_prefix("Name: ") {
            grids.push(OracleGrid {
                name: name.trim().to_string(),
                ..Default::default()
            });
            in_matrix = false;
            continue;
        }
        let Some(g) = grids.last_mut() else { continue };
        if in_matrix && t.starts_with('[') {
            let row: Vec<f64> = t
                .trim_matches(['[', ']', ' '])
                .split(',')
                .map(|x| x.trim().parse().expect("matrix entry"))
                .collect();
            g.matrix.push([row[0], row[1], row[2], row[3]]);
            continue;
        }
        in_matrix = false;
        if let Some(ty) = t.strip_prefix("Type: Tree_") {
            // Tree_float_5_4_3 → float, Tree_vec3s_5_4_3 → vec3s
            g.value_type = ty.split('_').next().expect("type").to_string();
        } else if let Some(n) = t.strip_prefix("Number of active voxels:") {
            g.active_voxels = n.trim().replace(',', "").parse().expect("voxel count");
        } else if let Some(b) = t.strip_prefix("Bounding box of active voxels:") {
            let (lo, hi) = b.split_once("->").expect("bbox arrow");
            g.bbox = Some((parse_triple(lo), parse_triple(hi)));
        } else if let Some(c) = t.strip_prefix("class: ") {
            g.class = c.to_string();
        } else if let Some(v) = t.strip_prefix("voxel size: ") {
            g.voxel_size = v.trim().parse().expect("voxel size");
        } else if let Some(v) = t.strip_prefix("Min value: ") {
            g.min = v.trim().parse().ok();
        } else if let Some(v) = t.strip_prefix("Max value: ") {
            g.max = v.trim().parse().ok();
        } else if t == "index to world:" {
            in_matrix = true;
        }
    }
    grids
}

fn info_json(args: &[&str]) -> Value {
    let out = plume(&[&["info", "--json"], args].concat());
    assert!(
        out.status.success(),
        "plume info failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("plume info --json prints one JSON document")
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-30)
}

#[test]
fn info_json_agrees_with_vdb_print_on_every_shipped_file() {
    let files = shipped_vdb_files();
    assert!(files.len() >= 6, "data/ holds {} frames", files.len());
    for path in files {
        let oracle = vdb_print(&path);
        let doc = info_json(&[path.to_str().expect("utf-8 path")]);
        let grids = doc["files"][0]["grids"].as_array().expect("grids array");
        assert_eq!(grids.len(), oracle.len(), "{}: grid count", path.display());
        for o in &oracle {
            let g = grids
                .iter()
                .find(|g| g["name"] == o.name.as_str())
                .unwrap_or_else(|| {
                    panic!(
                        "{}: grid {} missing from plume info",
                        path.display(),
                        o.name
                    )
                });
            let ctx = format!("{} grid {}", path.display(), o.name);
            assert_eq!(
                o.matrix.len(),
                4,
                "{ctx}: vdb_print's matrix was not parsed"
            );
            assert_eq!(g["type"], o.value_type.as_str(), "{ctx}: type");
            assert_eq!(g["class"], o.class.as_str(), "{ctx}: class");
            assert_eq!(
                g["active_voxels"].as_u64(),
                Some(o.active_voxels),
                "{ctx}: active voxels"
            );
            if let Some((lo, hi)) = o.bbox {
                let jl: Vec<i64> = g["bbox_min"]
                    .as_array()
                    .expect("bbox")
                    .iter()
                    .map(|v| v.as_i64().expect("int"))
                    .collect();
                let jh: Vec<i64> = g["bbox_max"]
                    .as_array()
                    .expect("bbox")
                    .iter()
                    .map(|v| v.as_i64().expect("int"))
                    .collect();
                assert_eq!(jl, lo, "{ctx}: bbox min");
                assert_eq!(jh, hi, "{ctx}: bbox max");
            }
            for axis in 0..3 {
                let vs = g["voxel_size"][axis].as_f64().expect("voxel size");
                // vdb_print prints three significant digits.
                assert!(
                    close(vs, o.voxel_size, 2e-3),
                    "{ctx}: voxel size {vs} vs {}",
                    o.voxel_size
                );
            }
            // Row-major, translation in the last row, as vdb_print shows it.
            let t: Vec<f64> = g["transform"]
                .as_array()
                .expect("transform")
                .iter()
                .map(|v| v.as_f64().expect("num"))
                .collect();
            assert_eq!(t.len(), 16);
            for (r, row) in o.matrix.iter().enumerate() {
                for c in 0..4 {
                    assert!(
                        (t[4 * r + c] - row[c]).abs() <= 2e-3 * row[c].abs().max(1e-3),
                        "{ctx}: transform[{r}][{c}]"
                    );
                }
            }
            if o.value_type == "float" && o.active_voxels > 0 {
                let (omin, omax) = (o.min.expect("min"), o.max.expect("max"));
                assert!(
                    close(g["min"].as_f64().expect("min"), omin, 1e-5),
                    "{ctx}: min {} vs {omin}",
                    g["min"]
                );
                assert!(
                    close(g["max"].as_f64().expect("max"), omax, 1e-5),
                    "{ctx}: max {} vs {omax}",
                    g["max"]
                );
            }
        }
    }
}

/// The first line `plume info FILE` prints: the file, its grids and bytes, and its origin.
fn info_header(path: &Path) -> String {
    let out = plume(&["info", path.to_str().expect("utf-8")]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines().next().unwrap_or("").to_string()
}

#[test]
fn skewed_transform_reads_as_vdb_print_shows_it() {
    use vdb_sys::{GridSpec, LeafBlock, Writer};
    let dir = tmp("info-skewed");
    let path = dir.join("skewed.vdb");
    let mut spec = GridSpec::fog("density", 1.0);
    // Non-uniform scale, a shear and a translation in the last row.
    spec.index_to_world = [
        0.5, 0.0, 0.0, 0.0, 0.25, 2.0, 0.0, 0.0, 0.0, 0.0, 0.75, 0.0, 10.0, -20.0, 30.0, 1.0,
    ];
    let mut block = LeafBlock::<f32>::empty([8, 16, -8]);
    block.values[5] = 1.5;
    block.set_active(5, true);
    let mut w = Writer::new(&path).expect("writer");
    w.add_grid(&spec, 0.0, &[block], &[]).expect("grid");
    w.write().expect("write");
    let oracle = vdb_print(&path);
    let doc = info_json(&[path.to_str().expect("utf-8")]);
    let t: Vec<f64> = doc["files"][0]["grids"][0]["transform"]
        .as_array()
        .expect("t")
        .iter()
        .map(|v| v.as_f64().expect("n"))
        .collect();
    assert_eq!(
        t,
        spec.index_to_world.to_vec(),
        "plume must print the exact matrix"
    );
    for (r, row) in oracle[0].matrix.iter().enumerate() {
        for c in 0..4 {
            assert!(
                (t[4 * r + c] - row[c]).abs() < 1e-2,
                "row {r} col {c}: {} vs vdb_print {}",
                t[4 * r + c],
                row[c]
            );
        }
    }
    assert_eq!(doc["files"][0]["grids"][0]["active_voxels"], 1);
    assert_eq!(doc["files"][0]["grids"][0]["min"], 1.5);
    // Not a Mantaflow cache, which the table's header would say; the same frame renamed
    // from a shipped one is, by its grids' metadata.
    assert_eq!(doc["files"][0]["mantaflow"], false);
    let header = info_header(&path);
    assert!(
        header.contains("(1 grid, ") && header.ends_with(" bytes)"),
        "{header}"
    );
    assert!(!header.contains("Mantaflow"), "{header}");
    let renamed = dir.join("smoke.0020.vdb");
    std::fs::copy(data().join("smoke/fluid_data_0020.vdb"), &renamed).expect("copy");
    let doc = info_json(&[renamed.to_str().expect("utf-8")]);
    assert_eq!(doc["files"][0]["mantaflow"], true);
    let header = info_header(&renamed);
    assert!(
        header.ends_with("; a Mantaflow cache: values at cell centres, z up)"),
        "{header}"
    );
}

#[test]
fn a_directory_is_summarised_one_line_per_frame() {
    let out = plume(&["info", data().join("explosion").to_str().expect("utf-8")]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert!(
        lines[0].contains("fluid_data_####.vdb") && lines[0].contains("frames 7–8"),
        "{text}"
    );
    assert!(
        lines[1].split_whitespace().eq([
            "frame",
            "bytes",
            "velocity",
            "density",
            "shadow",
            "temperature",
            "flame"
        ]),
        "{text}"
    );
    assert_eq!(
        lines.len(),
        4,
        "header, column names and one line per frame: {text}"
    );
    // PROVENANCE.md: frame 8 has 18,988 active density voxels, max 0.4287.
    assert!(
        lines[3].starts_with("  8 ") && lines[3].contains("18,988 / 0.4287"),
        "{text}"
    );
}

#[test]
fn a_hash_pattern_selects_frames() {
    let pattern = data().join("smoke/fluid_data_002#.vdb");
    let doc = info_json(&[pattern.to_str().expect("utf-8")]);
    let files = doc["files"].as_array().expect("files");
    assert_eq!(files.len(), 2);
    assert!(files[0]["path"]
        .as_str()
        .expect("path")
        .ends_with("fluid_data_0020.vdb"));
    assert_eq!(files[1]["grids"][1]["name"], "density");
}

#[test]
fn every_bad_file_gets_one_error_line_and_a_failing_exit() {
    let dir = tmp("info-bad");
    let empty = dir.join("empty.vdb");
    std::fs::write(&empty, b"").expect("write");
    let foreign = dir.join("notes.vdb");
    std::fs::write(&foreign, b"this is not a VDB file at all").expect("write");
    let good = data().join("fire/fluid_data_0024.vdb");
    let missing = dir.join("missing.vdb");
    let args = [&good, &empty, &foreign, &missing].map(|p| p.to_str().expect("utf-8").to_string());
    let out = plume(&["info", &args[0], &args[1], &args[2], &args[3]]);
    assert!(
        !out.status.success(),
        "exit status must fail when a file could not be read"
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 3, "one line per bad file: {stderr}");
    assert!(
        lines
            .iter()
            .any(|l| l.contains("empty.vdb") && l.contains("empty")),
        "{stderr}"
    );
    assert!(
        lines
            .iter()
            .any(|l| l.contains("notes.vdb") && l.contains("not an OpenVDB file")),
        "{stderr}"
    );
    assert!(
        lines
            .iter()
            .any(|l| l.contains("missing.vdb") && l.contains("no such file")),
        "{stderr}"
    );
    // The good file is still listed.
    assert!(String::from_utf8_lossy(&out.stdout).contains("temperature"));
    // An asset given to info, and a VDB to stats, are named with the command that reads them.
    let asset = dir.join("a.plume");
    std::fs::write(&asset, b"PLUMEVOL and the rest").expect("write");
    let out = plume(&["info", asset.to_str().expect("utf-8")]);
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success()
            && e.contains("a.plume: not an OpenVDB file: no VDB magic number at the start (21 bytes); it is a .plume asset, which `plume stats` reads"),
        "{e}"
    );
    let out = plume(&["stats", &args[0]]);
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success()
            && e.contains("fluid_data_0024.vdb: an OpenVDB file, not a plume asset: `plume info` lists its grids"),
        "{e}"
    );
    // A frame of a directory that is a broken link is named, not left out of the sequence.
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).expect("dir");
    std::fs::copy(&good, frames.join("fluid_data_0024.vdb")).expect("copy");
    std::os::unix::fs::symlink(dir.join("gone.vdb"), frames.join("fluid_data_0025.vdb"))
        .expect("symlink");
    let out = plume(&["info", frames.to_str().expect("utf-8")]);
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && e.contains("fluid_data_0025.vdb: cannot read: no such file"),
        "{e}"
    );
}

#[test]
fn all_good_files_exit_zero() {
    let out = plume(&[
        "info",
        data().join("fire").to_str().expect("utf-8"),
        data().join("smoke").to_str().expect("utf-8"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.stderr.is_empty());
}

#[test]
fn a_closed_pipe_ends_plume_quietly() {
    // `plume info … | head -1`: the reader goes away; plume must stop without a panic.
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};
    let file = data().join("fire/fluid_data_0024.vdb");
    let args: Vec<String> = std::iter::once("info".to_string())
        .chain(std::iter::once("-m".to_string()))
        .chain((0..300).map(|_| file.display().to_string()))
        .collect();
    let mut child = Command::new(super::PLUME)
        .args(&args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn plume");
    let stdout = child.stdout.take().expect("stdout");
    let mut first = String::new();
    BufReader::new(stdout)
        .read_line(&mut first)
        .expect("read a line");
    // The reader is dropped here, closing the pipe.
    let out = child.wait_with_output().expect("wait");
    assert!(first.contains("fluid_data_0024.vdb"), "{first}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !err.contains("panicked"),
        "plume panicked on a closed pipe: {err}"
    );
}

#[test]
fn a_shot_says_what_it_will_render_without_rendering_it() {
    let shot = "data/shots/two_fires.toml";
    let out = plume(&["info", shot]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for want in [
        "data/shots/two_fires.toml  (a shot: 2 volumes)",
        "volume data/fire/fluid_data_0024.vdb (kdtree, its emission in light group front)",
        "volume data/fire/fluid_data_0025.vdb (kdtree, its emission in light group back)",
        "480x320 at 32 spp, 4 wavelengths, delta tracking, fnee emission",
        "lights: sky 0.03, sun 0.6 (6500 K); light groups sky sun lights front back",
        // 153,600 pixels at 3 x (76 + 5 x 24) + 4 x (10 + 5 x 3) bytes, and for the deep
        // image at most 4 + 32 x (3 x 20 + 24).
        "writes out/two_fires.exr, out/two_fires_deep.exr (deep, 32 slabs) and \
         out/two_fires.png; the film needs about 106 MB, and its deep slabs at most 413 MB \
         (plume render --check counts those its volumes can fill)",
    ] {
        assert!(text.contains(want), "no {want:?} in\n{text}");
    }
    let doc = info_json(&[shot]);
    let s = &doc["shots"][0];
    assert_eq!(s["volumes"][1]["light_group"], "back");
    assert_eq!(s["film_bytes"], 153_600 * (688 + 4 + 32 * 84));
    assert_eq!(s["deep_slabs"], 32);
    assert_eq!(s["holdout"], Value::Null);
    let held = info_json(&["data/shots/explosion_holdout.toml"]);
    assert_eq!(held["shots"][0]["holdout"], "data/holdout/wall_depth.exr");
    // --shot prints every setting, which saved is the same shot again.
    let out = plume(&["info", "--shot", shot]);
    let settings = String::from_utf8_lossy(&out.stdout).to_string();
    assert_eq!(settings, s["settings"].as_str().expect("settings"));
    assert!(
        settings.contains("wavelength_roulette = true"),
        "{settings}"
    );
    let dir = tmp("info-shot");
    let again = dir.join("again.toml");
    std::fs::write(&again, &settings).expect("write");
    let a = info_json(&[again.to_str().expect("utf-8")]);
    for key in ["light_groups", "settings"] {
        assert_eq!(a["shots"][0][key], s[key], "{key}");
    }
    // Output paths are not settings: saved, the shot writes no deep image (its slabs stay).
    assert_eq!(a["shots"][0]["film_bytes"], 153_600 * 688);
    assert_eq!(a["shots"][0]["deep"], Value::Null);
    // Its inputs by absolute path, the same files.
    let file = a["shots"][0]["volumes"][1]["file"].as_str().expect("file");
    assert!(file.starts_with('/') && file.ends_with("data/fire/fluid_data_0025.vdb"));
    // A bad shot is named, and the good ones are still described.
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[volume]\n").expect("write");
    let out = plume(&["info", bad.to_str().expect("utf-8"), shot]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("bad.toml") && err.contains("missing field `file`"),
        "{err}"
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("(a shot: 2 volumes)"));
    let out = plume(&["info", "--shot", shot, "data/shots/fire.toml"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("2 shots"), "{err}");
}
