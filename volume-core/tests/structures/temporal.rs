//! Time-resolved channels: a single time sample is the static channel; temporal majorants
//! bound the field at every time of the shutter (property test); advection by a constant
//! velocity moves the field rigidly, and by a rotation turns it.

use glam::{DVec3, IVec3, Vec3};
use proptest::prelude::*;
use volume_core::bounds::CellBounds;
use volume_core::temporal::{
    advect_channel, interpolate_channel, AdvectSettings, TemporalChannel, Tolerance, VoxelCurve,
};
use volume_core::walk::{GlobalBound, KdParams, KdTree, MajorantWalk, Structure, SuperVoxelGrid};
use volume_core::{
    Channel, ChannelBuilder, ChannelKind, IndexTransform, LeafInput, Lookup, Mix, NonFinitePolicy,
    TileInput, Volume, VoxelCenter, WalkRay,
};

fn lcg(s: &mut u64) -> f32 {
    *s = s
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*s >> 40) as f32 / (1u64 << 24) as f32
}

/// A sparse density channel: two bricks with random masks and values.
fn sparse(seed: u64) -> Channel {
    let mut s = seed;
    let mut b = ChannelBuilder::new(
        ChannelKind::Density,
        IndexTransform::uniform(0.1),
        NonFinitePolicy::Reject,
    );
    for origin in [[0, 0, 0], [8, 0, 8]] {
        let mut values = [0.0f32; 512];
        let mut mask = [0u64; 8];
        for n in 0..512 {
            if lcg(&mut s) < 0.6 {
                mask[n / 64] |= 1 << (n % 64);
                values[n] = 2.0 * lcg(&mut s);
            }
        }
        b.add_leaf(&LeafInput {
            origin,
            values: &values,
            mask: &mask,
        })
        .expect("leaf");
    }
    b.finish().expect("channel").0
}

#[test]
fn a_single_time_sample_is_the_static_channel() {
    let c = sparse(5);
    let t = TemporalChannel::constant(&c, [-0.25, 0.25]).expect("temporal");
    assert_eq!(t.active_voxels(), c.active_voxels());
    assert_eq!(t.sample_count() as u64, c.active_voxels());
    let mut s = 9u64;
    for lookup in [Lookup::Nearest, Lookup::Trilinear] {
        for _ in 0..20_000 {
            let h = Vec3::new(
                -2.0 + 20.0 * lcg(&mut s),
                -2.0 + 12.0 * lcg(&mut s),
                -2.0 + 20.0 * lcg(&mut s),
            );
            let time = -0.25 + 0.5 * lcg(&mut s);
            let a = c.sample_walk(h, lookup, 0);
            let b = t.sample_walk(h, lookup, time);
            assert_eq!(
                a.to_bits(),
                b.to_bits(),
                "{lookup:?} at {h} t {time}: {a} vs {b}"
            );
        }
    }
}

/// Random curves on random voxels: smooth pulses that start, peak and vanish inside the
/// shutter.
fn curves(seed: u64, n: usize) -> Vec<VoxelCurve> {
    let mut s = seed;
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    while out.len() < n {
        let v = IVec3::new(
            (lcg(&mut s) * 20.0) as i32 - 4,
            (lcg(&mut s) * 12.0) as i32 - 2,
            (lcg(&mut s) * 20.0) as i32 - 4,
        );
        if !seen.insert(v.to_array()) {
            continue;
        }
        let (c, w, a) = (lcg(&mut s), 0.05 + 0.3 * lcg(&mut s), 3.0 * lcg(&mut s));
        let samples = (0..17)
            .map(|k| {
                let t = -0.25 + 0.5 * k as f32 / 16.0;
                let x = ((t + 0.25) / 0.5 - c) / w;
                (t, (a * (1.0 - x * x)).max(0.0))
            })
            .collect();
        out.push(VoxelCurve { voxel: v, samples });
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn temporal_majorants_bound_the_field_at_every_time(
        seed in 0u64..1_000_000,
        trilinear in any::<bool>(),
        abs in 0.0f32..0.05,
    ) {
        let lookup = if trilinear { Lookup::Trilinear } else { Lookup::Nearest };
        let t = TemporalChannel::from_curves(
            ChannelKind::Density,
            IndexTransform::uniform(0.1),
            curves(seed, 300),
            Tolerance { absolute: abs, relative: 0.01 },
            [-0.25, 0.25],
        ).expect("temporal");
        let vol = |c: &Channel| Volume::new(vec![c.clone()], lookup, VoxelCenter::Cell).expect("volume");
        let (vmax, vmin) = (vol(t.max()), vol(t.min()));
        let cells = CellBounds::over_time(&vmax, &vmin);
        let structures = [
            Structure::Global(GlobalBound::build(&cells)),
            Structure::SuperVoxel(SuperVoxelGrid::build(&cells, 4)),
            Structure::KdTree(KdTree::build(&cells, KdParams { min_leaf: 1, ..KdParams::default() })),
        ];
        let mut s = seed ^ 0xABCDEF;
        for _ in 0..40 {
            let o = Vec3::new(-8.0, -4.0 + 16.0 * lcg(&mut s), -8.0 + 30.0 * lcg(&mut s));
            let to = Vec3::new(24.0, -4.0 + 16.0 * lcg(&mut s), -8.0 + 30.0 * lcg(&mut s));
            let ray = WalkRay { origin: o, dir: (to - o).normalize() };
            for st in &structures {
                for iv in st.walk(&ray, 0.0, 100.0, Mix::DENSITY) {
                    for k in 0..8 {
                        let tt = iv.t0 + (iv.t1 - iv.t0) * (k as f32 + 0.5) / 8.0;
                        let time = -0.25 + 0.5 * lcg(&mut s);
                        let v = t.sample_walk(ray.at(tt), lookup, time);
                        prop_assert!(v <= iv.majorant * (1.0 + 1e-5) + 1e-6,
                            "{} {:?}: {} above majorant {} at time {}", st.kind(), lookup, v, iv.majorant, time);
                        prop_assert!(v >= iv.minorant * (1.0 - 1e-5) - 1e-6,
                            "{} {:?}: {} below minorant {} at time {}", st.kind(), lookup, v, iv.minorant, time);
                    }
                }
            }
        }
    }
}

/// The density of `d` advected by the velocity of `vel` (trilinear, cell-centred) over a
/// half-frame shutter in nine sub-frames, steps of at most a voxel, a scale of one voxel of
/// 0.1 per velocity unit per frame, RDP within 1% and 10⁻³: the frame's density, its curves
/// and the report.
fn advect_half_frame(
    d: ChannelBuilder,
    vel: ChannelBuilder,
) -> (
    Channel,
    TemporalChannel,
    volume_core::temporal::AdvectReport,
) {
    let density = d.finish().expect("density").0;
    let volume = Volume::new(
        vec![density.clone(), vel.finish().expect("velocity").0],
        Lookup::Trilinear,
        VoxelCenter::Cell,
    )
    .expect("volume");
    let settings = AdvectSettings {
        shutter: [-0.25, 0.25],
        sub_frames: 9,
        max_step_voxels: 1.0,
        scale: 0.1,
        tolerance: Tolerance {
            absolute: 1e-3,
            relative: 0.01,
        },
    };
    let (t, report) = advect_channel(&volume, ChannelKind::Density, &settings).expect("advect");
    (density, t, report)
}

#[test]
fn a_constant_velocity_moves_the_field_rigidly() {
    // A Gaussian blob in a box of 32³ voxels (voxel 0.1), moving at (12, 0, -6) voxels per
    // frame-time-unit with a scale of one voxel per unit per frame.
    let tr = IndexTransform::uniform(0.1);
    let mut d = ChannelBuilder::new(ChannelKind::Density, tr, NonFinitePolicy::Reject);
    for bx in 0..4 {
        for by in 0..4 {
            for bz in 0..4 {
                let mut values = [0.0f32; 512];
                for (n, v) in values.iter_mut().enumerate() {
                    let p = IVec3::new(bx * 8, by * 8, bz * 8)
                        + IVec3::new(n as i32 >> 6, (n as i32 >> 3) & 7, n as i32 & 7);
                    let r2 = (p.as_vec3() - Vec3::splat(16.0)).length_squared();
                    *v = (-r2 / (2.0 * 9.0)).exp(); // a Gaussian of σ = 3 voxels, peak 1
                }
                d.add_leaf(&LeafInput {
                    origin: [bx * 8, by * 8, bz * 8],
                    values: &values,
                    mask: &[u64::MAX; 8],
                })
                .expect("leaf");
            }
        }
    }
    let mut vel = ChannelBuilder::new(ChannelKind::Velocity, tr, NonFinitePolicy::Reject);
    for bx in -2..6 {
        for by in -2..6 {
            for bz in -2..6 {
                vel.add_tile(&TileInput {
                    origin: [bx * 8, by * 8, bz * 8],
                    dim: 8,
                    value: [12.0, 0.0, -6.0],
                })
                .expect("tile");
            }
        }
    }
    let (density, t, report) = advect_half_frame(d, vel);
    // The moving blob covers more voxels over the shutter than at the frame.
    let nonzero = density
        .active_voxels_iter()
        .filter(|(_, c)| c[0] > 0.0)
        .count() as u64;
    assert!(
        report.voxels > nonzero,
        "{report:?} vs {nonzero} at the frame"
    );
    assert!(report.kept_samples < report.raw_samples, "{report:?}");
    let mut s = 3u64;
    let mut worst = 0.0f32;
    for _ in 0..5000 {
        let p = DVec3::new(
            0.4 + 2.4 * lcg(&mut s) as f64,
            0.4 + 2.4 * lcg(&mut s) as f64,
            0.4 + 2.4 * lcg(&mut s) as f64,
        );
        let time = -0.25 + 0.5 * lcg(&mut s);
        let shift = DVec3::new(12.0, 0.0, -6.0) * 0.1 * f64::from(time);
        let want = density.sample_world(p - shift, Lookup::Trilinear, VoxelCenter::Cell, 0);
        let got = t.sample_world(p, Lookup::Trilinear, VoxelCenter::Cell, time);
        worst = worst.max((got - want).abs());
    }
    // RDP tolerance, linear interpolation between sub-frames (0.84 voxels apart) and the
    // second trilinear interpolation: a few percent of the peak.
    assert!(worst < 0.03, "largest error {worst}");
    // The field moved: at the shutter's ends it differs from the static frame.
    let p = DVec3::new(1.0, 1.6, 1.6);
    let a = t.sample_world(p, Lookup::Trilinear, VoxelCenter::Cell, 0.25);
    let b = density.sample_world(p, Lookup::Trilinear, VoxelCenter::Cell, 0);
    assert!((a - b).abs() > 0.05, "{a} vs {b}");
}

#[test]
fn a_rotating_velocity_turns_the_field_about_its_axis() {
    // A Gaussian blob (σ 2.5 voxels) 6 voxels off the z axis of a solid-body rotation at
    // 2 radians a frame, over a half-frame shutter: ±0.5 rad, an arc of 3 voxels to each
    // side. The characteristics are circles; each sub-frame's point is traced on from the
    // one before (advect.rs), so the pieces must compose to the turn.
    let tr = IndexTransform::uniform(0.1);
    let world = |v: IVec3| (v.as_dvec3() + DVec3::splat(0.5)) * 0.1;
    let (blob, axis, omega) = (DVec3::new(2.2, 1.6, 1.6), DVec3::new(1.6, 1.6, 0.0), 2.0);
    let leaf = |b: IVec3, f: &dyn Fn(DVec3) -> Vec<f32>| -> Vec<f32> {
        (0..512)
            .flat_map(|n: i32| f(world(b * 8 + IVec3::new(n >> 6, (n >> 3) & 7, n & 7))))
            .collect()
    };
    let mut d = ChannelBuilder::new(ChannelKind::Density, tr, NonFinitePolicy::Reject);
    let mut vel = ChannelBuilder::new(ChannelKind::Velocity, tr, NonFinitePolicy::Reject);
    for bx in -1..6 {
        for by in -1..6 {
            for bz in -1..6 {
                let b = IVec3::new(bx, by, bz);
                let origin = (b * 8).to_array();
                if (0..5).contains(&bx) && (0..5).contains(&by) && (0..5).contains(&bz) {
                    let values = leaf(b, &|p| {
                        vec![(-(p - blob).length_squared() / (2.0 * 0.25 * 0.25)).exp() as f32]
                    });
                    d.add_leaf(&LeafInput {
                        origin,
                        values: &values,
                        mask: &[u64::MAX; 8],
                    })
                    .expect("density leaf");
                }
                // ω ẑ × (p − axis) in world units a frame, over the scale of 0.1.
                let values = leaf(b, &|p| {
                    let r = p - axis;
                    vec![(-omega * r.y / 0.1) as f32, (omega * r.x / 0.1) as f32, 0.0]
                });
                vel.add_leaf(&LeafInput {
                    origin,
                    values: &values,
                    mask: &[u64::MAX; 8],
                })
                .expect("velocity leaf");
            }
        }
    }
    let (density, t, _) = advect_half_frame(d, vel);
    // At voxel centres and sub-frame times the curves hold the traced samples themselves
    // (to the RDP tolerance), so what is left is the tracing's error.
    let mut s = 5u64;
    let mut worst = 0.0f32;
    for _ in 0..5000 {
        let v = IVec3::new(
            13 + (12.0 * lcg(&mut s)) as i32,
            9 + (14.0 * lcg(&mut s)) as i32,
            12 + (8.0 * lcg(&mut s)) as i32,
        );
        let p = world(v);
        let time = -0.25 + 0.0625 * (9.0 * lcg(&mut s)).floor();
        // Where the point came from: turned back by ω t about the axis.
        let (sin, cos) = (-omega * f64::from(time)).sin_cos();
        let r = p - axis;
        let from = axis + DVec3::new(cos * r.x - sin * r.y, sin * r.x + cos * r.y, r.z);
        let want = density.sample_world(from, Lookup::Trilinear, VoxelCenter::Cell, 0);
        let got = t.sample_world(p, Lookup::Trilinear, VoxelCenter::Cell, time);
        worst = worst.max((got - want).abs());
    }
    // The RDP tolerance (1% and 10⁻³) and the midpoint steps' error.
    assert!(worst < 0.015, "largest error {worst}");
    // At the shutter's end the blob has turned: its centre is 3 voxels round the arc.
    let (sin, cos) = (omega * 0.25f64).sin_cos();
    let turned = axis + DVec3::new(0.6 * cos, 0.6 * sin, 1.6);
    let at = t.sample_world(turned, Lookup::Trilinear, VoxelCenter::Cell, 0.25);
    assert!(
        at > 0.9,
        "the blob's centre at the shutter's end reads {at}"
    );
}

#[test]
fn frame_interpolation_passes_through_the_frames_and_ghosts_a_moving_puff() {
    // Three random sparse frames on one grid: every voxel's curve takes the frame values at
    // the frame times and the linear blend between them (exact curves: tolerance 0).
    let frames: Vec<Volume> = [11u64, 12, 13]
        .iter()
        .map(|&s| Volume::new(vec![sparse(s)], Lookup::Nearest, VoxelCenter::Cell).expect("v"))
        .collect();
    let at: Vec<(i32, &Volume)> = vec![(-1, &frames[0]), (0, &frames[1]), (1, &frames[2])];
    let exact = Tolerance {
        absolute: 0.0,
        relative: 0.0,
    };
    let tc = interpolate_channel(&at, ChannelKind::Density, [-1.0, 1.0], exact).expect("interp");
    let ch = |k: usize| frames[k].channel(ChannelKind::Density).expect("density");
    let mut s = 3u64;
    for _ in 0..5000 {
        let v = IVec3::new(
            (lcg(&mut s) * 16.0) as i32,
            (lcg(&mut s) * 8.0) as i32,
            (lcg(&mut s) * 16.0) as i32,
        );
        for (t, want) in [
            (-1.0, ch(0).voxel(v)),
            (0.0, ch(1).voxel(v)),
            (1.0, ch(2).voxel(v)),
            (-0.25, 0.25 * ch(0).voxel(v) + 0.75 * ch(1).voxel(v)),
            (0.5, 0.5 * ch(1).voxel(v) + 0.5 * ch(2).voxel(v)),
        ] {
            let got = tc.voxel_at(v, t);
            assert!(
                (got - want).abs() <= 1e-6 * want.max(1.0),
                "{v} t {t}: {got} vs {want}"
            );
        }
    }
    // A one-voxel puff moving 4 voxels between frames 0 and +1: halfway it is half there at
    // both places and nowhere between (two ghosts, not a streak).
    let puff = |x: i32| {
        let mut b = ChannelBuilder::new(
            ChannelKind::Density,
            IndexTransform::uniform(0.1),
            NonFinitePolicy::Reject,
        );
        let mut values = [0.0f32; 512];
        let mut mask = [0u64; 8];
        let n = (x << 6) as usize;
        values[n] = 1.0;
        mask[n / 64] |= 1 << (n % 64);
        b.add_leaf(&LeafInput {
            origin: [0, 0, 0],
            values: &values,
            mask: &mask,
        })
        .expect("leaf");
        Volume::new(
            vec![b.finish().expect("c").0],
            Lookup::Nearest,
            VoxelCenter::Cell,
        )
        .expect("v")
    };
    let (a, b) = (puff(1), puff(5));
    let tc = interpolate_channel(&[(0, &a), (1, &b)], ChannelKind::Density, [0.0, 1.0], exact)
        .expect("interp");
    let row: Vec<f32> = (0..8)
        .map(|x| tc.voxel_at(IVec3::new(x, 0, 0), 0.5))
        .collect();
    assert_eq!(row, [0.0, 0.5, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0]);
    // A shutter reaching a frame that is not given is an error naming it.
    let e = interpolate_channel(
        &[(0, &a), (1, &b)],
        ChannelKind::Density,
        [-0.25, 0.25],
        exact,
    );
    assert!(
        matches!(
            e,
            Err(volume_core::temporal::InterpolateError::MissingFrame { need: -1, .. })
        ),
        "{e:?}"
    );
}
