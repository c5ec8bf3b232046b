//! Write → read round trips through OpenVDB are exact: voxels, tiles, transforms, metadata.

use crate::common;

use vdb_sys::{GridSpec, LeafBlock, MetaValue, Tile, VdbFile, Writer};

/// A scratch folder for one test (removed when it passes) and the file `name` in it.
fn tmp(name: &str) -> (plume_tests::Scratch, std::path::PathBuf) {
    let dir = plume_tests::Scratch::new(&format!("vdb-sys-{name}"));
    let path = dir.join(name);
    (dir, path)
}

/// Rotation about z by 30°, non-uniform scale (0.5, 2, 0.25) and a translation, as a
/// row-vector Mat4d.
fn skewed_transform() -> [f64; 16] {
    let (s, c) = 30f64.to_radians().sin_cos();
    let scale = [0.5, 2.0, 0.25];
    let rot = [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]];
    let mut m = [0.0; 16];
    for r in 0..3 {
        for col in 0..3 {
            m[4 * r + col] = scale[r] * rot[r][col];
        }
    }
    m[12] = 1.25;
    m[13] = -3.5;
    m[14] = 7.0;
    m[15] = 1.0;
    m
}

/// Deterministic pseudo-random float in [0, 1) (a 64-bit LCG; no rand crate needed).
fn lcg(state: &mut u64) -> f32 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*state >> 40) as f32 / (1u64 << 24) as f32
}

fn blocks<T: vdb_sys::LeafValue>(make: impl Fn(&mut u64) -> T) -> Vec<LeafBlock<T>> {
    let mut rng = 7u64;
    let origins = [[0, 0, 0], [8, 0, -16], [-64, 24, 40], [800, -8, 8]];
    origins
        .iter()
        .map(|&o| {
            let mut b = LeafBlock::<T>::empty(o);
            for n in 0..vdb_sys::LEAF_VOXELS {
                if lcg(&mut rng) < 0.6 {
                    b.values[n] = make(&mut rng);
                    b.set_active(n, true);
                }
            }
            b
        })
        .collect()
}

fn metadata() -> Vec<(String, MetaValue)> {
    vec![
        (
            "blender/fluid_domain".into(),
            MetaValue::String("Smoke Domain".into()),
        ),
        ("frame".into(), MetaValue::Int32(24)),
        ("frame_long".into(), MetaValue::Int64(1 << 40)),
        ("fps".into(), MetaValue::Float(24.0)),
        ("time".into(), MetaValue::Double(0.1041666666)),
        ("noise".into(), MetaValue::Bool(true)),
        (
            "file_base_resolution".into(),
            MetaValue::Vec3i([38, 38, 64]),
        ),
        ("min_corner".into(), MetaValue::Vec3s([-1.5, -1.5, -0.5])),
        ("domain".into(), MetaValue::Vec3d([2.96875, 2.96875, 5.0])),
    ]
}

fn read_back_leaves<T: vdb_sys::LeafValue>(g: &vdb_sys::TypedGrid<T>) -> Vec<LeafBlock<T>> {
    let mut leaves: Vec<_> = g.leaves().map(|l| l.expect("leaf")).collect();
    leaves.sort_by_key(|l| l.origin);
    leaves
}

fn assert_same_active<T: vdb_sys::LeafValue>(written: &[LeafBlock<T>], read: &[LeafBlock<T>]) {
    let mut written = written.to_vec();
    written.sort_by_key(|l| l.origin);
    assert_eq!(written.len(), read.len());
    for (w, r) in written.iter().zip(read) {
        assert_eq!(w.origin, r.origin);
        assert_eq!(w.mask, r.mask, "active mask of block {:?}", w.origin);
        for n in 0..vdb_sys::LEAF_VOXELS {
            if w.is_active(n) {
                assert_eq!(w.values[n], r.values[n], "block {:?} voxel {n}", w.origin);
            }
        }
    }
}

#[test]
fn float_and_vec3_grids_round_trip_exactly() {
    let (_path_dir, path) = tmp("roundtrip.vdb");
    let floats = blocks(|r| lcg(r) * 3.0 - 1.0);
    let vecs = blocks(|r| [lcg(r) * 100.0 - 50.0, lcg(r), -lcg(r)]);
    let float_tiles = vec![
        Tile {
            origin: [128, 128, 0],
            dim: 8,
            value: 0.75f32,
        },
        Tile {
            origin: [-256, 0, 0],
            dim: 128,
            value: 2.5,
        },
    ];
    let vec_tiles = vec![Tile {
        origin: [16, 16, 16],
        dim: 8,
        value: [1.0f32, -2.0, 3.5],
    }];

    let mut dens = GridSpec::fog("density", 1.0);
    dens.index_to_world = skewed_transform();
    dens.metadata = metadata();
    let mut vel = GridSpec::fog("velocity", 0.078125);
    vel.grid_class = "staggered".into();

    let mut w = Writer::new(&path).expect("writer");
    w.add_grid(&dens, 0.0f32, &floats, &float_tiles)
        .expect("add density");
    w.add_grid(&vel, [0.0f32; 3], &vecs, &vec_tiles)
        .expect("add velocity");
    w.set_file_metadata("creator", &MetaValue::String("plume tests".into()))
        .expect("file meta");
    w.set_file_metadata("version", &MetaValue::Int32(3))
        .expect("file meta");
    w.write().expect("write");

    let f = VdbFile::open(&path).expect("open written file");
    assert_eq!(f.grid_names(), ["density", "velocity"]);
    assert!(f
        .metadata()
        .contains(&("creator".into(), MetaValue::String("plume tests".into()))));
    assert!(f
        .metadata()
        .contains(&("version".into(), MetaValue::Int32(3))));

    let d = f.read::<f32>("density").expect("density");
    assert_eq!(
        d.info().index_to_world,
        skewed_transform(),
        "transform must be bit-exact"
    );
    assert_eq!(d.info().grid_class, "fog volume");
    assert!(!d.info().saved_as_half);
    for m in metadata() {
        assert!(
            d.grid().metadata().contains(&m),
            "metadata {m:?} lost: {:?}",
            d.grid().metadata()
        );
    }
    assert_same_active(&floats, &read_back_leaves(&d));
    let mut tiles = d.tiles().expect("tiles");
    tiles.sort_by_key(|t| t.origin);
    let mut want = float_tiles.clone();
    want.sort_by_key(|t| t.origin);
    assert_eq!(tiles, want);
    let voxels: u64 = floats.iter().map(|b| b.active_count()).sum::<u64>() + 512 + 128 * 128 * 128;
    assert_eq!(d.info().active_voxels, voxels);

    let v = f.read::<[f32; 3]>("velocity").expect("velocity");
    assert_eq!(v.info().grid_class, "staggered");
    assert_eq!(v.info().voxel_size, [0.078125; 3]);
    assert_same_active(&vecs, &read_back_leaves(&v));
    assert_eq!(v.tiles().expect("tiles"), vec_tiles);
    std::fs::remove_file(&path).ok();
}

#[test]
fn half_saved_grid_round_trips_values_representable_in_half() {
    let (_path_dir, path) = tmp("half.vdb");
    // Multiples of 1/1024 in [0, 2): exact in IEEE half.
    let floats = blocks(|r| (lcg(r) * 2048.0).floor() / 1024.0);
    let mut spec = GridSpec::fog("density", 0.5);
    spec.save_as_half = true;
    let mut w = Writer::new(&path).expect("writer");
    w.add_grid(&spec, 0.0f32, &floats, &[]).expect("add");
    w.write().expect("write");
    let f = VdbFile::open(&path).expect("open");
    let d = f.read::<f32>("density").expect("density");
    assert!(d.info().saved_as_half);
    assert_same_active(&floats, &read_back_leaves(&d));
    std::fs::remove_file(&path).ok();
}

#[test]
fn writing_a_non_affine_matrix_is_refused() {
    let (_path_dir, path) = tmp("bad-matrix.vdb");
    let mut spec = GridSpec::fog("density", 1.0);
    spec.index_to_world[3] = 0.5; // a projective column
    let mut w = Writer::new(&path).expect("writer");
    let err = w
        .add_grid(&spec, 0.0f32, &[], &[])
        .expect_err("projective matrix accepted");
    assert_eq!(err.kind, vdb_sys::ErrorKind::NonAffine);
    assert!(err.to_string().contains("density"), "{err}");
}

#[test]
fn shipped_frame_rewritten_reads_back_identical() {
    let src = common::data_dir().join("smoke/fluid_data_0020.vdb");
    let f = VdbFile::open(&src).expect("open");
    let d = f.read::<f32>("density").expect("density");
    let leaves: Vec<_> = d.leaves().map(|l| l.expect("leaf")).collect();
    let mut spec = GridSpec::fog("density", d.info().voxel_size[0]);
    spec.index_to_world = d.info().index_to_world;
    let (_path_dir, path) = tmp("rewritten.vdb");
    let mut w = Writer::new(&path).expect("writer");
    w.add_grid(&spec, 0.0f32, &leaves, &d.tiles().expect("tiles"))
        .expect("add");
    w.write().expect("write");
    let back = VdbFile::open(&path)
        .expect("open")
        .read::<f32>("density")
        .expect("density");
    assert_eq!(back.info().active_voxels, d.info().active_voxels);
    assert_eq!(back.info().bbox_min, d.info().bbox_min);
    assert_eq!(back.info().bbox_max, d.info().bbox_max);
    assert_eq!(back.info().range, d.info().range);
    assert_same_active(&leaves, &read_back_leaves(&back));
    std::fs::remove_file(&path).ok();
}
