//! Per-call cost of the C ABI against the Rust API, same run, same inputs:
//! point sampling (one call per point, and one batched call) and interval iteration.
//!
//!   cargo run --release -p plume-capi --example abi_bench -- [FRAME.vdb ...]
//!
//! Each frame (default: the shipped fire frame 24) is read with its Mantaflow grids, its
//! kd-tree and 8³ super-voxel grid are built, and both sides query the same structures.
//! The ABI calls go through the exported `extern "C"` functions (not inlined across the
//! crate boundary: the same code a C host reaches through libplume.so, minus one PLT jump).
//! Times are the best of 5 repetitions.

use std::ffi::CString;
use std::hint::black_box;
use std::time::Instant;

use glam::Vec3;
use integrator::rng::Pcg32;
use volume_core::bounds::CellBounds;
use volume_core::walk::{KdParams, KdTree, MajorantWalk, Structure, SuperVoxelGrid};
use volume_core::{Asset, ChannelKind, Mix, WorldRay};

fn best<F: FnMut() -> u64>(mut f: F) -> (f64, u64) {
    let mut t_best = f64::INFINITY;
    let mut n = 0;
    for _ in 0..5 {
        let t = Instant::now();
        n = f();
        t_best = t_best.min(t.elapsed().as_secs_f64());
    }
    (t_best, n)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let frames = if args.is_empty() {
        vec![concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../data/fire/fluid_data_0024.vdb"
        )
        .to_string()]
    } else {
        args
    };
    println!("| frame | query | Rust API ns/call | C ABI ns/call | ABI / Rust |");
    println!("|---|---|---:|---:|---:|");
    for frame in frames {
        let settings = vdb_frame::FrameSettings {
            map: vdb_frame::GridMap::mantaflow().only(&[ChannelKind::Density]),
            ..Default::default()
        };
        let (volume, _) = match vdb_frame::load_frame(std::path::Path::new(&frame), &settings) {
            Ok(v) => v,
            Err(e) => {
                eprintln!("abi_bench: {e}");
                std::process::exit(1);
            }
        };
        let cells = CellBounds::new(&volume);
        let structures = vec![
            Structure::SuperVoxel(SuperVoxelGrid::build(&cells, 8)),
            Structure::KdTree(KdTree::build(&cells, KdParams::default())),
        ];
        let path = std::env::temp_dir().join(format!("abi_bench_{}.plume", std::process::id()));
        let asset = Asset {
            volume,
            structures,
            temporal: None,
            metadata: vec![],
        };
        asset.write(&path).expect("write asset");
        let name = std::path::Path::new(&frame)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let cpath = CString::new(path.display().to_string()).expect("path");
        let mut v = std::ptr::null_mut();
        let mut s = std::ptr::null_mut();
        let mut info = unsafe { std::mem::zeroed::<plume::PlumeVolumeInfo>() };
        // SAFETY: valid pointers; handles released at the end.
        unsafe {
            assert_eq!(
                plume::plume_volume_open(cpath.as_ptr(), &mut v),
                plume::PlumeStatus::Ok
            );
            assert_eq!(
                plume::plume_volume_info(v, &mut info),
                plume::PlumeStatus::Ok
            );
            assert_eq!(
                plume::plume_sampler_create(v, 0, 1, &mut s),
                plume::PlumeStatus::Ok
            );
        }
        let lo = Vec3::from_array(info.world_min);
        let hi = Vec3::from_array(info.world_max);
        let mut rng = Pcg32::new(3, 0);
        let points: Vec<Vec3> = (0..1_000_000)
            .map(|_| lo + (hi - lo) * Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()))
            .collect();
        let density = asset.volume.channel(ChannelKind::Density).expect("density");
        let (lookup, center) = (asset.volume.lookup(), asset.volume.center());

        let (t_rust, _) = best(|| {
            let mut sum = 0.0f32;
            for p in &points {
                sum += density.sample_world(p.as_dvec3(), lookup, center, 0);
            }
            black_box(sum);
            points.len() as u64
        });
        let (t_abi, _) = best(|| {
            let mut sum = 0.0f32;
            for p in &points {
                let mut x = 0.0f32;
                // SAFETY: valid handle and pointers.
                unsafe { plume::plume_sampler_sample(s, &p.to_array(), 0.0, &mut x, 1) };
                sum += x;
            }
            black_box(sum);
            points.len() as u64
        });
        let flat: Vec<f32> = points.iter().flat_map(|p| p.to_array()).collect();
        let mut out = vec![0.0f32; points.len()];
        let (t_batch, _) = best(|| {
            // SAFETY: the arrays hold the counts passed.
            unsafe {
                plume::plume_sampler_sample_n(
                    s,
                    points.len(),
                    flat.as_ptr(),
                    std::ptr::null(),
                    out.as_mut_ptr(),
                    out.len(),
                )
            };
            black_box(&out);
            points.len() as u64
        });
        let n = points.len() as f64;
        let row = |q: &str, r: f64, a: f64| {
            println!(
                "| {name} | {q} | {:.1} | {:.1} | {:.2}× |",
                r * 1e9,
                a * 1e9,
                a / r
            )
        };
        row(
            "sample (trilinear), one call per point",
            t_rust / n,
            t_abi / n,
        );
        row(
            "sample_n (1 M points in one call), per point",
            t_rust / n,
            t_batch / n,
        );

        // Rays: random lines through the box (points on two faces' sphere).
        let c = 0.5 * (lo + hi);
        let r = 0.5 * (hi - lo).length();
        let rays: Vec<(Vec3, Vec3)> = (0..100_000)
            .map(|_| {
                let dir = |rng: &mut Pcg32| {
                    let z = 2.0 * rng.next_f32() - 1.0;
                    let phi = std::f32::consts::TAU * rng.next_f32();
                    let s = (1.0 - z * z).max(0.0).sqrt();
                    Vec3::new(s * phi.cos(), s * phi.sin(), z)
                };
                let a = c + r * dir(&mut rng);
                let b = c + r * 0.5 * dir(&mut rng);
                (a, (b - a).normalize())
            })
            .collect();
        for (kind, index) in [("supervoxel 8³", 0usize), ("kd-tree", 1)] {
            let st = &asset.structures[index];
            let (t_rust, iv_rust) = best(|| {
                let mut count = 0u64;
                for (o, d) in &rays {
                    let world = WorldRay {
                        origin: o.as_dvec3(),
                        dir: d.as_dvec3(),
                    };
                    let walk = asset.volume.walk_ray(&world).expect("walk ray");
                    for iv in st.walk(&walk, 0.0, f32::INFINITY, Mix::DENSITY) {
                        count += 1;
                        black_box(iv.majorant);
                    }
                }
                count
            });
            let code = if index == 0 { 1 } else { 2 };
            let mix = plume::PlumeMix {
                density: 1.0,
                flame: 0.0,
            };
            let (t_abi, iv_abi) = best(|| {
                let mut count = 0u64;
                let mut it = plume::PlumeIntervalIterator { opaque: [0; 128] };
                for (o, d) in &rays {
                    let ray = plume::PlumeRay {
                        origin: o.to_array(),
                        dir: d.to_array(),
                        t_min: 0.0,
                        t_max: f32::INFINITY,
                        time: 0.0,
                    };
                    // SAFETY: valid handle, storage and pointers.
                    unsafe {
                        plume::plume_intervals_begin(
                            v,
                            code,
                            &mix,
                            &ray,
                            &mut it,
                            std::mem::size_of::<plume::PlumeIntervalIterator>(),
                        );
                        let mut iv = std::mem::zeroed::<plume::PlumeInterval>();
                        let mut found = 0u32;
                        loop {
                            plume::plume_intervals_next(&mut it, &mut iv, &mut found);
                            if found == 0 {
                                break;
                            }
                            count += 1;
                            black_box(iv.majorant);
                        }
                    }
                }
                count
            });
            assert_eq!(iv_rust, iv_abi, "both sides walk the same intervals");
            let per = iv_rust.max(1) as f64;
            row(
                &format!(
                    "{kind} intervals ({:.1} per ray), per interval",
                    per / rays.len() as f64
                ),
                t_rust / per,
                t_abi / per,
            );
            row(
                &format!("{kind} walk (begin + all next), per ray"),
                t_rust / rays.len() as f64,
                t_abi / rays.len() as f64,
            );
        }
        // SAFETY: handles from above.
        unsafe {
            plume::plume_sampler_release(s);
            plume::plume_volume_release(v);
        }
        let _ = std::fs::remove_file(&path);
    }
}
