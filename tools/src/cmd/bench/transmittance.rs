//! `plume bench transmittance`: transmittance estimators through every structure.

use std::process::ExitCode;
use std::time::Instant;

use super::super::CmdError;

pub(super) fn transmittance(
    path: &std::path::Path,
    n_lines: usize,
    samples: usize,
    depth: f64,
) -> Result<ExitCode, CmdError> {
    use integrator::rng::Pcg32;
    use integrator::track::{
        exact_transmittance, optical_depth, ratio_tracking, residual_ratio_tracking, Control,
        Extinction,
    };
    use volume_core::bounds::CellBounds;
    use volume_core::metrics::random_lines;
    use volume_core::walk::{GlobalBound, KdParams, KdTree, Structure, SuperVoxelGrid, VoxelGrid};
    use volume_core::Mix;

    let (volume, _) =
        plume_cli::frame::load_frame(path, &plume_cli::frame::FrameSettings::default())?;
    let mix = Mix::SUM;
    let cells = CellBounds::new(&volume);
    let grid = VoxelGrid::build(&cells);
    let lines = random_lines(cells.tight_box(mix), n_lines, 0x5eed);
    let tau = lines
        .iter()
        .map(|(r, a, b)| optical_depth(&grid, &volume, r, *a, *b, mix, None))
        .sum::<f64>()
        / lines.len() as f64;
    let ext = Extinction::new(&volume, mix, (depth / tau) as f32);
    let exact: Vec<f64> = lines
        .iter()
        .map(|(r, a, b)| f64::from(exact_transmittance(&grid, &ext, r, *a, *b)))
        .collect();
    let structures = [
        ("global", Structure::Global(GlobalBound::build(&cells))),
        (
            "super voxels 8^3",
            Structure::SuperVoxel(SuperVoxelGrid::build(&cells, 8)),
        ),
        (
            "super voxels 16^3",
            Structure::SuperVoxel(SuperVoxelGrid::build(&cells, 16)),
        ),
        (
            "kd-tree",
            Structure::KdTree(KdTree::build(&cells, KdParams::default())),
        ),
    ];
    println!(
        "{}: {} lines, {samples} estimates each, mean optical depth {depth}, trilinear; 1 thread",
        path.display(),
        lines.len()
    );
    println!(
        "  {:<18} {:<26} {:>9} {:>11} {:>9} {:>11} {:>10}",
        "structure", "estimator", "lookups", "variance", "ns", "rmse", "efficiency"
    );
    // Warm caches and clocks before the baseline is timed.
    let mut warm = Pcg32::new(1, 1);
    for (r, a, b) in &lines {
        for _ in 0..samples.min(32) {
            std::hint::black_box(ratio_tracking(&structures[0].1, &ext, r, *a, *b, &mut warm));
        }
    }
    let mut baseline = None;
    for (name, s) in &structures {
        for (est, control) in [
            ("ratio", None),
            ("residual ratio, minorant", Some(Control::Minorant)),
            ("residual ratio, mean", Some(Control::Mean)),
        ] {
            let mut rng = Pcg32::new(11, 5);
            let (mut var, mut lookups, mut err2) = (0.0f64, 0u64, 0.0f64);
            let t = Instant::now();
            for ((r, a, b), ex) in lines.iter().zip(&exact) {
                let (mut s1, mut s2) = (0.0f64, 0.0f64);
                for _ in 0..samples {
                    let e = match control {
                        Some(c) => residual_ratio_tracking(s, &ext, c, r, *a, *b, &mut rng),
                        None => ratio_tracking(s, &ext, r, *a, *b, &mut rng),
                    };
                    lookups += u64::from(e.lookups);
                    s1 += f64::from(e.value);
                    s2 += f64::from(e.value).powi(2);
                }
                let m = s1 / samples as f64;
                var += (s2 / samples as f64 - m * m).max(0.0);
                err2 += (m - ex).powi(2);
            }
            let secs = t.elapsed().as_secs_f64();
            let n = (lines.len() * samples) as f64;
            let var = var / lines.len() as f64;
            let ns = secs / n * 1e9;
            let eff = 1.0 / (var.max(1e-30) * ns);
            let base = *baseline.get_or_insert(eff);
            println!(
                "  {:<18} {:<26} {:>9.2} {:>11.3e} {:>9.1} {:>11.2e} {:>9.2}x",
                name,
                est,
                lookups as f64 / n,
                var,
                ns,
                (err2 / lines.len() as f64).sqrt(),
                eff / base
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
