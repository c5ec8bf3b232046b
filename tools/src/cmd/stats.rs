//! `plume stats`: what an asset holds and what its structures cost (DESIGN.md metrics).

use std::path::PathBuf;
use std::process::ExitCode;

use serde::Serialize;
use volume_core::bounds::CellBounds;
use volume_core::metrics::{optical_depths, random_lines, voxel_limit, walk_stats};
use volume_core::walk::{Structure, VoxelGrid};
use volume_core::{Asset, Mix};

use super::CmdError;

#[derive(clap::Args)]
pub struct Args {
    /// A `.plume` asset.
    pub asset: PathBuf,
    /// Print one JSON document.
    #[arg(long)]
    pub json: bool,
    /// Random lines the metrics are measured on.
    #[arg(long, default_value_t = 2000, value_parser = crate::cmd::args::count::<usize>)]
    pub lines: usize,
}

#[derive(Serialize)]
struct StructureJson {
    kind: &'static str,
    block: Option<i32>,
    leaves: usize,
    majorant_overhead: f64,
    intervals_per_ray: f64,
    minorant_share: f64,
    build_seconds: Option<f64>,
    /// What a kd-tree's topology was built for (`plume convert`'s kd options or
    /// `--kd-shot`).
    #[serde(skip_serializing_if = "Option::is_none")]
    kd: Option<KdJson>,
}

#[derive(Serialize)]
struct KdJson {
    min_leaf: i32,
    cost_traverse: f32,
    cost_collision: f32,
    /// The collision rate per cell per unit of the mix the tree was built with.
    sigma: f32,
    /// The weights of density and flame in that mix.
    mix: [f32; 2],
}

#[derive(Serialize)]
struct ChannelJson {
    name: &'static str,
    precision: &'static str,
    active_voxels: u64,
    bricks: usize,
    bytes: usize,
}

/// A time-resolved channel of an asset converted with `--shutter`.
#[derive(Serialize)]
struct TemporalJson {
    channel: &'static str,
    shutter: [f32; 2],
    voxels: u64,
    samples: usize,
    bytes: usize,
    max_error: f32,
    mean_error: f64,
}

#[derive(Serialize)]
struct StatsJson {
    path: String,
    active_voxels: u64,
    bytes: u64,
    bytes_per_active_voxel: f64,
    lookup: &'static str,
    /// Where the voxel values sit: `cell` (i + ½) or `index`.
    voxel_center: &'static str,
    voxel_limit_overhead: f64,
    channels: Vec<ChannelJson>,
    structures: Vec<StructureJson>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    temporal: Vec<TemporalJson>,
}

pub fn run(a: &Args) -> Result<ExitCode, CmdError> {
    let asset = Asset::read(&a.asset).map_err(|e| -> CmdError {
        match plume_cli::shot::volume_file_kind_of(&a.asset) {
            Some(plume_cli::shot::VDB_KIND) => format!(
                "{}: an OpenVDB file, not a plume asset: `plume info` lists its grids, \
                 `plume convert` makes an asset of it",
                a.asset.display()
            )
            .into(),
            _ => e.into(),
        }
    })?;
    let bytes = std::fs::metadata(&a.asset).map(|m| m.len()).unwrap_or(0);
    let v = &asset.volume;
    let mix = Mix::SUM;
    let cells = CellBounds::new(v);
    let grid = VoxelGrid::build(&cells);
    let lines = random_lines(cells.tight_box(mix), a.lines, 0x5eed);
    let depths = optical_depths(v, &grid, &lines, mix);
    let limit = voxel_limit(v, &cells, &grid, &lines, &depths, mix);
    let voxels = v.active_voxels();
    let doc = StatsJson {
        path: a.asset.display().to_string(),
        active_voxels: voxels,
        bytes,
        bytes_per_active_voxel: bytes as f64 / voxels.max(1) as f64,
        lookup: v.lookup().name(),
        voxel_center: v.center().name(),
        voxel_limit_overhead: limit,
        channels: v
            .channels()
            .iter()
            .map(|c| ChannelJson {
                name: c.kind().name(),
                precision: match c.precision() {
                    volume_core::Precision::F16 => "f16",
                    volume_core::Precision::F32 => "f32",
                },
                active_voxels: c.active_voxels(),
                bricks: c.brick_count(),
                bytes: c.bytes(),
            })
            .collect(),
        structures: asset
            .structures
            .iter()
            .map(|s| {
                let st = walk_stats(s, &lines, &depths, mix);
                let (block, leaves) = match s {
                    Structure::Global(_) => (None, 1),
                    Structure::SuperVoxel(g) => (
                        Some(g.block()),
                        g.block_bounds()
                            .iter()
                            .filter(|b| b[0].max > 0.0 || b[1].max > 0.0)
                            .count(),
                    ),
                    Structure::KdTree(k) => (None, k.leaf_count()),
                };
                StructureJson {
                    kind: s.kind(),
                    block,
                    leaves,
                    majorant_overhead: st.majorant_overhead,
                    intervals_per_ray: st.intervals_per_ray,
                    minorant_share: st.minorant_share,
                    build_seconds: asset
                        .meta(&format!("build_seconds.{}", s.kind()))
                        .and_then(|x| x.parse().ok()),
                    kd: match s {
                        Structure::KdTree(k) => Some(KdJson {
                            min_leaf: k.params().min_leaf,
                            cost_traverse: k.params().cost_traverse,
                            cost_collision: k.params().cost_collision,
                            sigma: k.sigma(),
                            mix: k.params().mix.weights,
                        }),
                        _ => None,
                    },
                }
            })
            .collect(),
        temporal: asset
            .temporal
            .iter()
            .flat_map(|s| s.channels())
            .map(|t| {
                let (max_error, mean_error) = t.compression_error();
                TemporalJson {
                    channel: t.kind().name(),
                    shutter: t.shutter(),
                    voxels: t.active_voxels(),
                    samples: t.sample_count(),
                    bytes: t.bytes(),
                    max_error,
                    mean_error,
                }
            })
            .collect(),
    };
    if a.json {
        println!("{}", serde_json::to_string(&doc)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "{}: {} active voxels, {} bytes ({:.2} bytes/voxel), {} lookups, voxels at {}; per-voxel limit {:.3} ({} random lines)",
        doc.path, doc.active_voxels, doc.bytes, doc.bytes_per_active_voxel, doc.lookup,
        v.center().describe(), limit, lines.len()
    );
    for c in &doc.channels {
        println!(
            "  channel {:<12} {}  {:>9} voxels  {:>6} bricks  {:>10} bytes",
            c.name, c.precision, c.active_voxels, c.bricks, c.bytes
        );
    }
    for t in &doc.temporal {
        println!(
            "  time-resolved {} over [{}, {}] frames: {} voxels, {} samples ({:.1} a voxel), {} bytes in memory, largest curve error {:.5} (mean {:.6})",
            t.channel,
            t.shutter[0],
            t.shutter[1],
            t.voxels,
            t.samples,
            t.samples as f64 / t.voxels.max(1) as f64,
            t.bytes,
            t.max_error,
            t.mean_error
        );
    }
    println!(
        "  {:<12} {:>6} {:>8} {:>10} {:>10} {:>9} {:>9}",
        "structure", "block", "leaves", "overhead", "intervals", "control", "build s"
    );
    for s in &doc.structures {
        println!(
            "  {:<12} {:>6} {:>8} {:>10.3} {:>10.2} {:>9.3} {:>9}",
            s.kind,
            s.block.map_or("-".into(), |b| b.to_string()),
            s.leaves,
            s.majorant_overhead,
            s.intervals_per_ray,
            s.minorant_share,
            s.build_seconds.map_or("-".into(), |b| format!("{b:.3}"))
        );
    }
    for k in doc.structures.iter().filter_map(|s| s.kd.as_ref()) {
        println!(
            "  kdtree built for σ {:.4} per cell of density × {:.4} + flame × {:.4}, min leaf {}, cost traverse {} collision {}",
            k.sigma, k.mix[0], k.mix[1], k.min_leaf, k.cost_traverse, k.cost_collision
        );
    }
    Ok(ExitCode::SUCCESS)
}
