//! The asset file: exact round trips, and a distinct error for each kind of damage.

use volume_core::bounds::CellBounds;
use volume_core::walk::{GlobalBound, KdParams, KdTree, Structure, SuperVoxelGrid};
use volume_core::{
    Asset, AssetErrorKind, ChannelBuilder, ChannelKind, IndexTransform, LeafInput, Lookup,
    NonFinitePolicy, Precision, TileInput, Volume, VoxelCenter,
};

fn lcg(s: &mut u64) -> f32 {
    *s = s
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*s >> 40) as f32 / (1u64 << 24) as f32
}

fn channel(kind: ChannelKind, seed: u64, precision: Precision) -> volume_core::Channel {
    let t = IndexTransform::from_vdb_mat4(&[
        0.5, 0.1, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.25, 0.0, 1.0, -2.0, 3.0, 1.0,
    ])
    .expect("affine");
    let mut b = ChannelBuilder::new(kind, t, NonFinitePolicy::Reject);
    let mut s = seed;
    let comps = kind.components();
    for origin in [[0, 0, 0], [8, 0, 0], [-16, 8, 24], [40, -8, 0]] {
        let mut values = vec![0.0f32; 512 * comps];
        let mut mask = [0u64; 8];
        for n in 0..512 {
            if lcg(&mut s) < 0.4 {
                mask[n >> 6] |= 1 << (n & 63);
                for c in 0..comps {
                    values[n * comps + c] = lcg(&mut s) * 2.0;
                }
            }
        }
        b.add_leaf(&LeafInput {
            origin,
            values: &values,
            mask: &mask,
        })
        .expect("leaf");
    }
    b.add_tile(&TileInput {
        origin: [64, 64, 64],
        dim: 8,
        value: [0.75, 0.5, 0.25],
    })
    .expect("tile");
    b.finish().expect("build").0.with_precision(precision)
}

fn asset() -> Asset {
    let volume = Volume::new(
        vec![
            channel(ChannelKind::Density, 1, Precision::F16),
            channel(ChannelKind::Flame, 2, Precision::F32),
            channel(ChannelKind::Velocity, 3, Precision::F16),
        ],
        Lookup::Trilinear,
        VoxelCenter::Cell,
    )
    .expect("volume");
    let cells = CellBounds::new(&volume);
    let structures = vec![
        Structure::Global(GlobalBound::build(&cells)),
        Structure::SuperVoxel(SuperVoxelGrid::build(&cells, 8)),
        Structure::KdTree(KdTree::build(
            &cells,
            KdParams {
                min_leaf: 1,
                ..KdParams::default()
            },
        )),
    ];
    // Time-resolved density and flame: pulses over the shutter on a few voxels of one brick.
    let curves = |kind: ChannelKind| {
        (0..40)
            .map(|k| volume_core::temporal::VoxelCurve {
                voxel: glam::IVec3::new(k % 8, (k / 8) % 8, 3),
                samples: (0..9)
                    .map(|j| {
                        let t = -0.25 + 0.5 * j as f32 / 8.0;
                        (t, ((k + j + kind as i32) % 5) as f32 * 0.1)
                    })
                    .collect(),
            })
            .collect()
    };
    let resolved = |kind: ChannelKind| {
        volume_core::temporal::TemporalChannel::from_curves(
            kind,
            *volume.channel(kind).expect("channel").transform(),
            curves(kind),
            volume_core::temporal::Tolerance {
                absolute: 0.01,
                relative: 0.0,
            },
            [-0.25, 0.25],
        )
        .expect("temporal")
    };
    let temporal = volume_core::temporal::TemporalSet::new(vec![
        resolved(ChannelKind::Density),
        resolved(ChannelKind::Flame),
    ])
    .expect("set");
    Asset {
        volume,
        structures,
        temporal: Some(temporal),
        metadata: vec![
            ("source".into(), "test".into()),
            ("build_seconds.kdtree".into(), "0.01".into()),
        ],
    }
}

/// (tag, offset, length) of every section, read from the table.
fn sections(bytes: &[u8]) -> Vec<(String, usize, usize)> {
    let n = u32::from_le_bytes(bytes[12..16].try_into().expect("4 bytes")) as usize;
    (0..n)
        .map(|k| {
            let e = &bytes[64 + 32 * k..64 + 32 * (k + 1)];
            let off = u64::from_le_bytes(e[8..16].try_into().expect("8 bytes")) as usize;
            let len = u64::from_le_bytes(e[16..24].try_into().expect("8 bytes")) as usize;
            (String::from_utf8_lossy(&e[0..4]).into_owned(), off, len)
        })
        .collect()
}

/// Recomputes every checksum, as a careful forger would.
fn reseal(bytes: &mut [u8]) {
    let secs = sections(bytes);
    for (k, (_, off, len)) in secs.iter().enumerate() {
        let crc = crc32fast::hash(&bytes[*off..off + len]);
        bytes[64 + 32 * k + 24..64 + 32 * k + 28].copy_from_slice(&crc.to_le_bytes());
    }
    let table = crc32fast::hash(&bytes[64..64 + 32 * secs.len()]);
    bytes[32..36].copy_from_slice(&table.to_le_bytes());
    let header = crc32fast::hash(&bytes[0..36]);
    bytes[36..40].copy_from_slice(&header.to_le_bytes());
}

#[test]
fn round_trip_is_exact() {
    let a = asset();
    let bytes = a.to_bytes();
    let b = Asset::from_bytes(&bytes).expect("decode");
    assert_eq!(a, b);
    assert_eq!(b.meta("source"), Some("test"));
    for (tag, off, _) in sections(&bytes) {
        assert_eq!(off % 64, 0, "section {tag} not 64-byte aligned");
    }
    let dir = plume_tests::Scratch::new("asset");
    let path = dir.join("a.plume");
    a.write(&path).expect("write");
    assert_eq!(Asset::read(&path).expect("read"), a);
}

#[test]
fn truncation_at_any_length_is_an_error() {
    let bytes = asset().to_bytes();
    let mut cuts: Vec<usize> = (0..80).collect();
    cuts.extend((1..200).map(|k| bytes.len() * k / 200));
    cuts.push(bytes.len() - 1);
    for cut in cuts {
        let e = Asset::from_bytes(&bytes[..cut]).expect_err(&format!("cut at {cut} decoded"));
        assert!(
            matches!(
                e,
                AssetErrorKind::Truncated { .. } | AssetErrorKind::BadMagic
            ),
            "cut at {cut}: {e}"
        );
    }
}

#[test]
fn a_flipped_bit_in_any_section_fails_its_checksum() {
    let bytes = asset().to_bytes();
    let secs = sections(&bytes);
    assert_eq!(
        secs.len(),
        1 + 3 + 2 + 3,
        "META, three channels, the time-resolved density and flame, three structures"
    );
    for (tag, off, len) in &secs {
        for pos in [*off, off + len / 2, off + len - 1] {
            let mut b = bytes.clone();
            b[pos] ^= 0x10;
            match Asset::from_bytes(&b) {
                Err(AssetErrorKind::Checksum { tag: t, .. }) => assert_eq!(&t, tag),
                other => panic!("flip in {tag} at {pos}: {other:?}"),
            }
        }
    }
    let mut b = bytes.clone();
    b[70] ^= 1; // inside the section table
    assert_eq!(Asset::from_bytes(&b), Err(AssetErrorKind::TableChecksum));
    let mut b = bytes.clone();
    b[14] ^= 1; // the section count, in the header
    assert_eq!(Asset::from_bytes(&b), Err(AssetErrorKind::HeaderChecksum));
}

#[test]
fn another_version_or_magic_is_refused() {
    let mut b = asset().to_bytes();
    b[8..12].copy_from_slice(&4u32.to_le_bytes());
    assert_eq!(
        Asset::from_bytes(&b),
        Err(AssetErrorKind::Version { found: 4 })
    );
    // A version-2 asset (one time-resolved density section) still reads.
    let full = asset();
    let density = full
        .temporal
        .as_ref()
        .and_then(|t| t.get(ChannelKind::Density))
        .expect("density")
        .clone();
    let v2 = Asset {
        temporal: Some(density.into()),
        ..full
    };
    let mut b = v2.to_bytes();
    b[8..12].copy_from_slice(&2u32.to_le_bytes());
    reseal(&mut b);
    assert_eq!(Asset::from_bytes(&b).as_ref(), Ok(&v2));
    // A version-1 asset (no time-resolved section) still reads.
    let v1 = Asset {
        temporal: None,
        ..asset()
    };
    let mut b = v1.to_bytes();
    b[8..12].copy_from_slice(&1u32.to_le_bytes());
    reseal(&mut b);
    assert_eq!(Asset::from_bytes(&b).as_ref(), Ok(&v1));
    let mut b = asset().to_bytes();
    b[0] = b'X';
    assert_eq!(Asset::from_bytes(&b), Err(AssetErrorKind::BadMagic));
    assert_eq!(
        Asset::from_bytes(b"not an asset at all, just text"),
        Err(AssetErrorKind::BadMagic)
    );
}

#[test]
fn an_out_of_range_offset_is_refused_even_when_resealed() {
    let bytes = asset().to_bytes();
    let mut b = bytes.clone();
    // Point the second section past the end and reseal only the table and header.
    b[64 + 32 + 8..64 + 32 + 16].copy_from_slice(&(bytes.len() as u64 + 64).to_le_bytes());
    let table = crc32fast::hash(&b[64..64 + 32 * sections(&bytes).len()]);
    b[32..36].copy_from_slice(&table.to_le_bytes());
    let header = crc32fast::hash(&b[0..36]);
    b[36..40].copy_from_slice(&header.to_le_bytes());
    assert!(
        matches!(
            Asset::from_bytes(&b),
            Err(AssetErrorKind::OutOfRange { .. })
        ),
        "{:?}",
        Asset::from_bytes(&b)
    );
}

#[test]
fn inconsistent_contents_are_refused_even_when_resealed() {
    // Checksums catch damage; a resealed file with inconsistent fields must still be refused
    // by the section's own validation, never panic or give a volume that reads out of bounds.
    let bytes = asset().to_bytes();
    let secs = sections(&bytes);
    let first = |tag: &str| {
        secs.iter()
            .find(|s| s.0 == tag)
            .map(|s| s.1)
            .expect("section present")
    };
    let cases: Vec<(&str, usize, Vec<u8>)> = vec![
        ("CHAN", 0, 9u32.to_le_bytes().to_vec()), // unknown channel kind
        ("CHAN", 4, 7u32.to_le_bytes().to_vec()), // unknown precision
        ("CHAN", 148, 1000i32.to_le_bytes().to_vec()), // slot dims disagree with slots
        ("CHAN", 176, 0x7fff_fff0u32.to_le_bytes().to_vec()), // a slot names a brick that is not there
        ("KDTR", 114, (!3u32).to_le_bytes().to_vec()),        // a child past the last node
        ("SVOX", 12, 0i32.to_le_bytes().to_vec()),            // block size 0
        ("GLOB", 24, f32::NAN.to_le_bytes().to_vec()),        // a NaN bound
        ("TDEN", 0, f32::NAN.to_le_bytes().to_vec()),         // a NaN shutter
    ];
    for (tag, at, patch) in cases {
        let mut b = bytes.clone();
        let o = first(tag) + at;
        b[o..o + patch.len()].copy_from_slice(&patch);
        reseal(&mut b);
        match Asset::from_bytes(&b) {
            Err(AssetErrorKind::Malformed(m)) => assert!(m.contains(tag), "{tag}+{at}: {m}"),
            Err(other) => panic!("{tag}+{at}: expected Malformed, got {other}"),
            Ok(_) => panic!("{tag}+{at}: inconsistent asset accepted"),
        }
    }
}

#[test]
fn time_resolved_channels_must_share_one_shutter() {
    // Each TDEN section is valid alone; the second's close moved from 0.25 to 0.5 frames.
    let mut b = asset().to_bytes();
    let tden: Vec<usize> = sections(&b)
        .iter()
        .filter(|s| s.0 == "TDEN")
        .map(|s| s.1)
        .collect();
    assert_eq!(tden.len(), 2, "one TDEN section per time-resolved channel");
    b[tden[1] + 4..tden[1] + 8].copy_from_slice(&0.5f32.to_le_bytes());
    reseal(&mut b);
    match Asset::from_bytes(&b) {
        Err(AssetErrorKind::Malformed(m)) => assert!(m.contains("shutter"), "{m}"),
        other => panic!("mismatched shutters accepted or misreported: {other:?}"),
    }
}

#[test]
fn half_precision_curves_round_trip_exactly_in_fewer_bytes() {
    let full = asset();
    let half = Asset {
        temporal: full.temporal.as_ref().map(|t| t.to_half().expect("half")),
        ..full.clone()
    };
    let (a, b) = (full.to_bytes(), half.to_bytes());
    assert_eq!(Asset::from_bytes(&b).as_ref(), Ok(&half));
    let tden = |bytes: &[u8]| {
        sections(bytes)
            .iter()
            .find(|s| s.0 == "TDEN")
            .map(|s| s.2)
            .expect("TDEN")
    };
    assert!(tden(&b) < tden(&a) * 2 / 3, "{} vs {}", tden(&b), tden(&a));
    // Rounded values stay within half precision of the originals.
    let (tf, th) = (
        full.temporal.as_ref().expect("temporal"),
        half.temporal.as_ref().expect("temporal"),
    );
    assert_eq!(tf.channels().len(), 2);
    for (cf, ch) in tf.channels().iter().zip(th.channels()) {
        assert_eq!(cf.kind(), ch.kind());
        for ((v, c), (w, d)) in cf.curves().zip(ch.curves()) {
            assert_eq!(v, w);
            for (x, y) in c.iter().zip(d) {
                assert!((x.1 - y.1).abs() <= x.1.abs() * 2f32.powi(-11) + 1e-7);
            }
        }
    }
}
