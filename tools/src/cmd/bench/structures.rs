//! `plume bench structures`: every majorant structure side by side.

use std::process::ExitCode;
use std::time::Instant;

use super::super::CmdError;

use super::StructuresArgs;

pub(super) fn structures(a: &StructuresArgs) -> Result<ExitCode, CmdError> {
    use volume_core::bounds::CellBounds;
    use volume_core::metrics::{optical_depths, random_lines, voxel_limit, walk_stats};
    use volume_core::walk::{GlobalBound, KdParams, KdTree, Structure, SuperVoxelGrid, VoxelGrid};
    use volume_core::{Lookup, Mix};

    let lookup = Lookup::from_name(&a.lookup)
        .ok_or_else(|| format!("--lookup {}: expected nearest or trilinear", a.lookup))?;
    let settings = plume_cli::frame::FrameSettings {
        lookup,
        ..Default::default()
    };
    let mix = Mix::SUM;
    for path in &a.files {
        let t = Instant::now();
        let (volume, _) = plume_cli::frame::load_frame(path, &settings)?;
        let load = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let cells = CellBounds::new(&volume);
        let cell_secs = t.elapsed().as_secs_f64();
        let grid = VoxelGrid::build(&cells);
        let lines = random_lines(cells.tight_box(mix), a.lines, 0x5eed);
        let depths = optical_depths(&volume, &grid, &lines, mix);
        let limit = voxel_limit(&volume, &cells, &grid, &lines, &depths, mix);
        let ext_voxels: u64 = volume
            .extinction_channels()
            .iter()
            .flatten()
            .map(|c| c.active_voxels())
            .sum();
        println!(
            "{}: {} extinction voxels, {:?}; load {:.3} s, cell bounds {:.3} s; {} lines; per-voxel limit {:.3}",
            path.display(),
            ext_voxels,
            lookup,
            load,
            cell_secs,
            lines.len(),
            limit
        );
        // σ of the cost model: the kd-tree's auto choice (`--peak-collisions` / peak), so
        // that every row is priced with the constants the tree was built for.
        let scale = a.peak_collisions / volume_core::walk::DEFAULT_PEAK_COLLISIONS;
        let auto = KdTree::build(
            &cells,
            KdParams {
                min_leaf: 64,
                ..KdParams::default()
            },
        )
        .sigma()
            * scale;
        let sigma = f64::from(auto);
        // Every structure first, then their walks and the collision cost timed in rounds,
        // each round running all of them, best of the rounds: a shared machine's slow
        // spells then hit every row alike instead of whichever ran during one. Each walk is
        // timed warm (its structure's working set in cache).
        let mut rows: Vec<(String, usize, Structure, f64)> = Vec::new();
        let t = Instant::now();
        let g = Structure::Global(GlobalBound::build(&cells));
        rows.push(("global (baseline)".into(), 1, g, t.elapsed().as_secs_f64()));
        for b in [4, 8, 16, 32] {
            let t = Instant::now();
            let sv = SuperVoxelGrid::build(&cells, b);
            let secs = t.elapsed().as_secs_f64();
            let n = sv
                .block_bounds()
                .iter()
                .filter(|x| x[0].max > 0.0 || x[1].max > 0.0)
                .count();
            rows.push((
                format!("super voxels {b}^3"),
                n,
                Structure::SuperVoxel(sv),
                secs,
            ));
        }
        for &cc in &a.kd_cost_collision {
            for &sigma in &a.kd_sigma {
                for &m in &a.kd_min_leaf {
                    let t = Instant::now();
                    let p = KdParams {
                        min_leaf: m,
                        sigma: Some(if sigma > 0.0 { sigma } else { auto }),
                        cost_collision: cc,
                        ..KdParams::default()
                    };
                    let kd = KdTree::build(&cells, p);
                    let secs = t.elapsed().as_secs_f64();
                    let n = kd.leaf_count();
                    rows.push((
                        format!("kd min {m} σ {:.3} cc {cc}", kd.sigma()),
                        n,
                        Structure::KdTree(kd),
                        secs,
                    ));
                }
            }
        }
        let mut walk = vec![f64::MAX; rows.len()];
        let (mut c_int, mut c_col) = (f64::MAX, f64::MAX);
        for _ in 0..ROUNDS {
            let (i, c) = cost_constants(&volume, &cells, &lines, mix);
            c_int = c_int.min(i);
            c_col = c_col.min(c);
            for (w, (_, _, s, _)) in walk.iter_mut().zip(&rows) {
                // Once to bring the structure into cache, as a render's many rays do, then
                // timed.
                walk_seconds(s, &lines, mix);
                *w = w.min(walk_seconds(s, &lines, mix));
            }
        }
        let tau_real = depths.iter().sum::<f64>() / lines.len().max(1) as f64;
        println!(
            "  cost model: σ {sigma:.3} per cell per density unit (mean real optical depth {:.2}); measured c_interval {:.1} ns, c_collision {:.1} ns (best of {ROUNDS} rounds)",
            sigma * tau_real,
            c_int * 1e9,
            c_col * 1e9
        );
        println!(
            "  {:<24} {:>7} {:>9} {:>9} {:>8} {:>9} {:>9} {:>9} {:>8}",
            "structure",
            "leaves",
            "overhead",
            "intervals",
            "control",
            "walk ns",
            "cost ns",
            "model ns",
            "build s"
        );
        for ((name, leaves, s, secs), w) in rows.iter().zip(&walk) {
            let st = walk_stats(s, &lines, &depths, mix);
            // Expected cost per ray: this structure's own measured walk (all its intervals,
            // no lookups) plus tentative collisions σ ∫ majorant at the measured cost each.
            let collisions = c_col * sigma * st.majorant_overhead * tau_real;
            let cost = w + collisions;
            // The issue's own measure: one measured price per interval (a 4³ grid step),
            // whatever structure hands it out, plus the same collisions. It is what the
            // kd-tree's builder minimises; `cost` differs from it by how much dearer each
            // structure's own steps are (the tree's grow with its size: cache misses).
            let model = c_int * st.intervals_per_ray + collisions;
            println!(
                "  {:<24} {:>7} {:>9.3} {:>9.2} {:>8.3} {:>9.1} {:>9.1} {:>9.1} {:>8.4}",
                name,
                leaves,
                st.majorant_overhead,
                st.intervals_per_ray,
                st.minorant_share,
                w * 1e9,
                cost * 1e9,
                model * 1e9,
                secs
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Timing rounds of `plume bench structures`.
const ROUNDS: usize = 5;

/// Seconds per line to walk every interval of `s` along `lines` (no lookups).
pub(super) fn walk_seconds(
    s: &volume_core::walk::Structure,
    lines: &[(volume_core::WalkRay, f32, f32)],
    mix: volume_core::Mix,
) -> f64 {
    use volume_core::walk::MajorantWalk;
    let t = Instant::now();
    let mut sink = 0.0f32;
    for (r, a, b) in lines {
        for iv in s.walk(r, *a, *b, mix) {
            sink += iv.majorant * (iv.t1 - iv.t0);
        }
    }
    std::hint::black_box(sink);
    t.elapsed().as_secs_f64() / lines.len().max(1) as f64
}

/// Seconds per interval step (walking the 4³ super-voxel grid without lookups) and per
/// tentative collision (ratio tracking against the global bound, whose cost is its
/// collisions: an exponential step, a trilinear lookup and a multiply), on this machine.
pub(super) fn cost_constants(
    volume: &volume_core::Volume,
    cells: &volume_core::bounds::CellBounds,
    lines: &[(volume_core::WalkRay, f32, f32)],
    mix: volume_core::Mix,
) -> (f64, f64) {
    use integrator::rng::Pcg32;
    use integrator::track::{ratio_tracking, Extinction};
    use volume_core::walk::{GlobalBound, MajorantWalk, SuperVoxelGrid};
    let sv = SuperVoxelGrid::build(cells, 4);
    let t = Instant::now();
    let mut n = 0usize;
    let mut sink = 0.0f32;
    for _ in 0..4 {
        for (r, a, b) in lines {
            for iv in sv.walk(r, *a, *b, mix) {
                n += 1;
                sink += iv.majorant;
            }
        }
    }
    let c_int = t.elapsed().as_secs_f64() / n.max(1) as f64;
    let g = GlobalBound::build(cells);
    let ext = Extinction::new(
        volume,
        mix,
        4.0 / g.bounds()[0].max.max(g.bounds()[1].max).max(1e-6),
    );
    let mut rng = Pcg32::new(7, 7);
    let t = Instant::now();
    let mut lookups = 0u64;
    for (r, a, b) in lines {
        let e = ratio_tracking(&g, &ext, r, *a, *b, &mut rng);
        lookups += u64::from(e.lookups);
        sink += e.value;
    }
    let c_col = t.elapsed().as_secs_f64() / lookups.max(1) as f64;
    std::hint::black_box(sink);
    (c_int, c_col)
}
