//! `plume info`: what a VDB cache holds, as `vdb_print -l` tells it, a frame sequence one
//! line per frame, what a render plume wrote holds (`render`), what a shot will render
//! (`shot`), or one JSON document for pipelines (`--json`).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

use rayon::prelude::*;
use serde::Serialize;
use vdb_sys::{GridInfo, MetaValue, VdbError, VdbFile};

use super::CmdError;
use plume_cli::inputs::{self, Sequence};
use plume_cli::rendered::{is_openexr_file, sample_counts, Render};

mod deep;
mod render;
mod shot;

#[derive(clap::Args)]
pub struct Args {
    /// VDB files, directories of frames, or patterns (`#` = one digit, `*`, `?`); renders
    /// (EXRs plume wrote); shots (`.toml`).
    #[arg(required = true, value_name = "FILE|DIR|PATTERN")]
    pub inputs: Vec<String>,
    /// Print one JSON document: {"files":[{"path","grids":[...]}]}.
    #[arg(long)]
    pub json: bool,
    /// Also list file and grid metadata, and a render's whole shot (tables only; JSON
    /// always has them).
    #[arg(short, long)]
    pub metadata: bool,
    /// Print the shot a render (an EXR plume wrote) was rendered with, alone: a shot file
    /// to save and edit (`plume info --shot out/fire.exr > look.toml`); or a shot file's
    /// every setting, defaults included. One input.
    #[arg(long, conflicts_with_all = ["json", "metadata"])]
    pub shot: bool,
}

/// One grid as `--json` prints it.
#[derive(Serialize)]
struct GridJson {
    name: String,
    #[serde(rename = "type")]
    value_type: String,
    class: String,
    half: bool,
    active_voxels: u64,
    leaf_count: u64,
    active_tiles: u64,
    bbox_min: [i32; 3],
    bbox_max: [i32; 3],
    voxel_size: [f64; 3],
    /// OpenVDB's index-to-world Mat4d, row-major, translation in the last row.
    transform: [f64; 16],
    /// Minimum over active values (vec3 grids: of the length); null when empty.
    min: Option<f64>,
    max: Option<f64>,
    metadata: BTreeMap<String, serde_json::Value>,
}

#[derive(Serialize)]
struct FileJson {
    path: String,
    bytes: u64,
    /// A Mantaflow cache (by its name or its grids' metadata): what `auto` reads at cell
    /// centres, z up.
    mantaflow: bool,
    metadata: BTreeMap<String, serde_json::Value>,
    grids: Vec<GridJson>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_print_to_four_significant_digits() {
        assert_eq!(fmt_num(0.119263), "0.1193");
        assert_eq!(fmt_num(23.94024), "23.94");
        assert_eq!(fmt_num(1.01328e-6), "1.013e-6");
        assert_eq!(fmt_num(-1.0), "-1");
        assert_eq!(fmt_num(0.0), "0");
        assert_eq!(fmt_sig(0.078125, 7), "0.078125");
        assert_eq!(thousands(2095747), "2,095,747");
        assert_eq!(thousands(12), "12");
    }
}

#[derive(Serialize)]
struct Document {
    openvdb: String,
    files: Vec<FileJson>,
    /// The renders (EXRs plume wrote) among the inputs; absent when there are none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    renders: Vec<render::RenderJson>,
    /// The deep images plume wrote (`output.deep`) among the inputs; absent when there
    /// are none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    deep_images: Vec<deep::DeepJson>,
    /// The shots (`.toml`) among the inputs; absent when there are none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    shots: Vec<shot::ShotJson>,
}

/// A file read whole: its grids' info and metadata.
struct FileReport {
    path: PathBuf,
    bytes: u64,
    metadata: Vec<(String, MetaValue)>,
    grids: Vec<(GridInfo, Vec<(String, MetaValue)>)>,
}

impl FileReport {
    /// Whether it is a Mantaflow cache ([`plume_cli::frame::is_mantaflow`]), which
    /// `voxel_center = "auto"` and the quick look read at cell centres, z up.
    fn mantaflow(&self) -> bool {
        let first = self.grids.first().map(|(_, m)| m.as_slice());
        plume_cli::frame::is_mantaflow_read(&self.path, first)
    }
}

fn read_report(path: &std::path::Path) -> Result<FileReport, VdbError> {
    let file = VdbFile::open(path)?;
    let grids = file
        .grid_names()
        .iter()
        .map(|name| {
            let g = file.read_any(name)?;
            Ok((g.info().clone(), g.metadata().to_vec()))
        })
        .collect::<Result<Vec<_>, VdbError>>()?;
    let bytes = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    Ok(FileReport {
        path: path.to_path_buf(),
        bytes,
        metadata: file.metadata().to_vec(),
        grids,
    })
}

fn meta_json(meta: &[(String, MetaValue)]) -> BTreeMap<String, serde_json::Value> {
    use serde_json::json;
    meta.iter()
        .map(|(k, v)| {
            let j = match v {
                MetaValue::String(s) => json!(s),
                MetaValue::Bool(b) => json!(b),
                MetaValue::Int32(i) => json!(i),
                MetaValue::Int64(i) => json!(i),
                MetaValue::Float(f) => json!(f),
                MetaValue::Double(d) => json!(d),
                MetaValue::Vec3i(a) => json!(a),
                MetaValue::Vec3s(a) => json!(a),
                MetaValue::Vec3d(a) => json!(a),
                MetaValue::Other { text, .. } => json!(text),
            };
            (k.clone(), j)
        })
        .collect()
}

fn to_json(r: &FileReport) -> FileJson {
    FileJson {
        path: r.path.display().to_string(),
        bytes: r.bytes,
        mantaflow: r.mantaflow(),
        metadata: meta_json(&r.metadata),
        grids: r
            .grids
            .iter()
            .map(|(g, meta)| GridJson {
                name: g.name.clone(),
                value_type: g.value_type.clone(),
                class: g.grid_class.clone(),
                half: g.saved_as_half,
                active_voxels: g.active_voxels,
                leaf_count: g.leaf_count,
                active_tiles: g.active_tile_count,
                bbox_min: g.bbox_min,
                bbox_max: g.bbox_max,
                voxel_size: g.voxel_size,
                transform: g.index_to_world,
                min: g.range.map(|r| r.0),
                max: g.range.map(|r| r.1),
                metadata: meta_json(meta),
            })
            .collect(),
    }
}

/// 1234567 → "1,234,567".
fn thousands(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// `x` to `digits` significant digits, shortest form: 0.1193, 23.94, 1.013e-6.
fn fmt_sig(x: f64, digits: usize) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let e = format!("{:.*e}", digits - 1, x);
    if (1e-3..1e6).contains(&x.abs()) {
        e.parse::<f64>().map_or(e, |r| format!("{r}"))
    } else {
        e
    }
}

fn fmt_num(x: f64) -> String {
    fmt_sig(x, 4)
}

fn fmt_range(g: &GridInfo) -> String {
    match g.range {
        Some((lo, hi)) if g.value_type.starts_with("vec3") => {
            format!("|v| {} .. {}", fmt_num(lo), fmt_num(hi))
        }
        Some((lo, hi)) => format!("{} .. {}", fmt_num(lo), fmt_num(hi)),
        None => "-".into(),
    }
}

fn fmt_voxel_size(v: [f64; 3]) -> String {
    if v[0] == v[1] && v[1] == v[2] {
        fmt_sig(v[0], 7)
    } else {
        format!(
            "{} {} {}",
            fmt_sig(v[0], 7),
            fmt_sig(v[1], 7),
            fmt_sig(v[2], 7)
        )
    }
}

/// Left-aligned columns separated by two spaces.
fn print_table(rows: &[Vec<String>], indent: &str) {
    let cols = rows.iter().map(Vec::len).max().unwrap_or(0);
    let widths: Vec<usize> = (0..cols)
        .map(|c| {
            rows.iter()
                .filter_map(|r| r.get(c))
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    for r in rows {
        let mut line = String::from(indent);
        for (c, cell) in r.iter().enumerate() {
            let pad = if c + 1 == r.len() {
                0
            } else {
                widths[c] - cell.chars().count() + 2
            };
            line.push_str(cell);
            line.push_str(&" ".repeat(pad));
        }
        println!("{}", line.trim_end());
    }
}

fn print_file(r: &FileReport, metadata: bool) {
    println!(
        "{}  ({} grid{}, {} bytes{})",
        r.path.display(),
        r.grids.len(),
        if r.grids.len() == 1 { "" } else { "s" },
        thousands(r.bytes),
        if r.mantaflow() {
            "; a Mantaflow cache: values at cell centres, z up"
        } else {
            ""
        }
    );
    let mut rows = vec![[
        "name",
        "type",
        "class",
        "half",
        "active voxels",
        "tiles",
        "bbox min",
        "bbox max",
        "voxel size",
        "range",
    ]
    .map(String::from)
    .to_vec()];
    for (g, _) in &r.grids {
        rows.push(vec![
            g.name.clone(),
            g.value_type.clone(),
            g.grid_class.clone(),
            if g.saved_as_half { "yes" } else { "no" }.into(),
            thousands(g.active_voxels),
            g.active_tile_count.to_string(),
            if g.active_voxels > 0 {
                format!("{:?}", g.bbox_min)
            } else {
                "-".into()
            },
            if g.active_voxels > 0 {
                format!("{:?}", g.bbox_max)
            } else {
                "-".into()
            },
            fmt_voxel_size(g.voxel_size),
            fmt_range(g),
        ]);
    }
    print_table(&rows, "  ");
    if metadata {
        for (k, v) in &r.metadata {
            println!("  file {k} ({}): {v}", v.type_name());
        }
        for (g, meta) in &r.grids {
            for (k, v) in meta {
                println!("  {}: {k} ({}): {v}", g.name, v.type_name());
            }
        }
    }
}

/// A frame sequence, one line per frame: active voxels and maximum of each grid.
fn print_sequence(seq: &Sequence, reports: &[Option<FileReport>]) {
    let read: Vec<&FileReport> = reports.iter().flatten().collect();
    let mut names: Vec<String> = Vec::new();
    for r in &read {
        for (g, _) in &r.grids {
            if !names.contains(&g.name) {
                names.push(g.name.clone());
            }
        }
    }
    let numbers: Vec<u64> = seq.frames.iter().filter_map(|f| f.number).collect();
    let span = match (numbers.first(), numbers.last()) {
        (Some(a), Some(b)) => format!(", frames {a}–{b}"),
        _ => String::new(),
    };
    println!(
        "{}  ({} files{span}; per grid: active voxels / max)",
        seq.label,
        seq.frames.len()
    );
    let mut header = vec!["frame".to_string(), "bytes".to_string()];
    header.extend(names.iter().cloned());
    let mut rows = vec![header];
    for (frame, report) in seq.frames.iter().zip(reports) {
        let Some(r) = report else { continue };
        let mut row = vec![
            frame
                .number
                .map_or_else(|| frame.path.display().to_string(), |n| n.to_string()),
            thousands(r.bytes),
        ];
        for n in &names {
            row.push(match r.grids.iter().find(|(g, _)| &g.name == n) {
                Some((g, _)) => match g.range {
                    Some((_, hi)) => format!("{} / {}", thousands(g.active_voxels), fmt_num(hi)),
                    None => thousands(g.active_voxels),
                },
                None => "-".into(),
            });
        }
        rows.push(row);
    }
    print_table(&rows, "  ");
}

/// `--shot`: the one render's shot text alone, as the file holds it, or the one shot
/// file's every setting.
fn print_shot(
    args: &Args,
    exrs: &[PathBuf],
    shots: &[PathBuf],
    caches: &[Sequence],
    failed: bool,
) -> Result<ExitCode, CmdError> {
    if failed {
        return Ok(ExitCode::FAILURE);
    }
    let inputs = [exrs, shots].concat();
    let ([path], true) = (inputs.as_slice(), caches.is_empty()) else {
        return Err(format!(
            "--shot prints the shot of one render (an EXR plume wrote) or shot file, and {} \
             name{} {} renders, {} shots and {} other files",
            args.inputs.join(" "),
            if args.inputs.len() == 1 { "s" } else { "" },
            exrs.len(),
            shots.len(),
            caches.iter().map(|c| c.frames.len()).sum::<usize>()
        )
        .into());
    };
    let text = if shots.is_empty() {
        plume_cli::rendered::shot_text(path)?
    } else {
        shot::load(path)?.rendered_settings()
    };
    print!("{text}");
    if !text.ends_with('\n') {
        println!();
    }
    Ok(ExitCode::SUCCESS)
}

pub fn run(args: &Args) -> Result<ExitCode, CmdError> {
    let mut failed = false;
    let mut sequences = Vec::new();
    for arg in &args.inputs {
        match inputs::expand(arg) {
            Ok(s) => sequences.extend(s),
            Err(e) => {
                eprintln!("plume: error: {e}");
                failed = true;
            }
        }
    }
    // Renders (EXRs, by their first bytes) are described as renders, shots (.toml) as
    // shots, the rest as caches.
    let (mut exrs, mut shots) = (Vec::new(), Vec::new());
    for seq in &mut sequences {
        let (e, rest): (Vec<_>, Vec<_>) = std::mem::take(&mut seq.frames)
            .into_iter()
            .partition(|f| is_openexr_file(&f.path));
        let (t, vdb): (Vec<_>, Vec<_>) = rest.into_iter().partition(|f| shot::is_shot(&f.path));
        exrs.extend(e.into_iter().map(|f| f.path));
        shots.extend(t.into_iter().map(|f| f.path));
        seq.frames = vdb;
    }
    sequences.retain(|s| !s.frames.is_empty());
    if args.shot {
        return print_shot(args, &exrs, &shots, &sequences, failed);
    }
    let mut doc = Document {
        openvdb: vdb_sys::openvdb_version(),
        files: Vec::new(),
        renders: Vec::new(),
        deep_images: Vec::new(),
        shots: Vec::new(),
    };
    for p in &shots {
        match shot::load(p) {
            Ok(s) if args.json => doc.shots.push(shot::to_json(p, &s)),
            Ok(s) => shot::print(p, &s, args.metadata),
            Err(e) => {
                eprintln!("plume: error: {e}");
                failed = true;
            }
        }
    }
    let (deep_exrs, exrs): (Vec<_>, Vec<_>) =
        exrs.iter().partition(|p| plume_cli::rendered::is_deep(p));
    for d in deep_exrs
        .par_iter()
        .map(|p| deep::read(p))
        .collect::<Vec<_>>()
    {
        match d {
            Ok(d) if args.json => doc.deep_images.push(d),
            Ok(d) => deep::print(&d, args.metadata),
            Err(e) => {
                eprintln!("plume: error: {e}");
                failed = true;
            }
        }
    }
    let read = |p: &&PathBuf| Render::read(p).map(|(r, pixels)| (r, sample_counts(&pixels)));
    for r in exrs.par_iter().map(read).collect::<Vec<_>>() {
        match r {
            Ok((r, spp)) if args.json => doc.renders.push(render::to_json(&r, spp)),
            Ok((r, spp)) => render::print(&r, spp, args.metadata),
            Err(e) => {
                eprintln!("plume: error: {e}");
                failed = true;
            }
        }
    }
    for seq in &sequences {
        let reports: Vec<Option<FileReport>> = seq
            .frames
            .par_iter()
            .map(|f| read_report(&f.path))
            .collect::<Vec<_>>()
            .into_iter()
            .zip(&seq.frames)
            .map(|(r, f)| {
                r.map_err(|e| {
                    // An asset where a VDB belongs: say which command reads it.
                    let hint = match plume_cli::shot::volume_file_kind_of(&f.path) {
                        Some(plume_cli::shot::ASSET_KIND) => {
                            "; it is a .plume asset, which `plume stats` reads"
                        }
                        _ => "",
                    };
                    eprintln!("plume: error: {e}{hint}")
                })
                .ok()
            })
            .collect();
        failed |= reports.iter().any(Option::is_none);
        if args.json {
            doc.files.extend(reports.iter().flatten().map(to_json));
        } else if seq.from_pattern && seq.frames.len() > 1 {
            print_sequence(seq, &reports);
        } else {
            for r in reports.iter().flatten() {
                print_file(r, args.metadata);
            }
        }
    }
    if args.json {
        println!("{}", serde_json::to_string(&doc)?);
    }
    Ok(if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
