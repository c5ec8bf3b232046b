//! `plume bench lookups`: nearest and trilinear lookups per second.

use std::process::ExitCode;
use std::time::Instant;

use super::super::CmdError;

pub(super) fn lookups(path: &std::path::Path, count: usize) -> Result<ExitCode, CmdError> {
    use volume_core::bounds::CellBounds;
    use volume_core::metrics::SplitMix64;
    use volume_core::{ChannelKind, Lookup, Precision};
    println!(
        "{}: {count} lookups of density at random points of the occupied box, 1 thread",
        path.display()
    );
    for precision in [Precision::F32, Precision::F16] {
        for lookup in [Lookup::Nearest, Lookup::Trilinear] {
            let settings = plume_cli::frame::FrameSettings {
                lookup,
                precision,
                ..Default::default()
            };
            let (volume, _) = plume_cli::frame::load_frame(path, &settings)?;
            let b = CellBounds::new(&volume).tight_box(volume_core::Mix::SUM);
            let c = volume
                .channel(ChannelKind::Density)
                .ok_or("the frame has no density")?;
            let mut rng = SplitMix64(3);
            let d = b.dims().as_vec3();
            let pts: Vec<glam::Vec3> = (0..count.min(1 << 20))
                .map(|_| {
                    b.min.as_vec3()
                        + d * glam::Vec3::new(
                            rng.next_f64() as f32,
                            rng.next_f64() as f32,
                            rng.next_f64() as f32,
                        )
                })
                .collect();
            let t = Instant::now();
            let mut sum = 0.0f32;
            for k in 0..count {
                sum += c.sample_walk(pts[k % pts.len()], lookup, 0);
            }
            let secs = t.elapsed().as_secs_f64();
            std::hint::black_box(sum);
            println!(
                "  {precision:?} {lookup:?}: {:.1} M lookups/s ({:.1} ns each)",
                count as f64 / secs / 1e6,
                secs / count as f64 * 1e9
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
