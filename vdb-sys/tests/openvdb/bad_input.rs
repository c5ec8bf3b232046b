//! Each bad input gets its own error, naming the file (and grid), and the process survives.

use crate::common;

use std::path::PathBuf;

use vdb_sys::{ErrorKind, VdbError, VdbFile};

/// A scratch folder for one test (removed when it passes) and the file `name` in it.
fn tmp(name: &str) -> (plume_tests::Scratch, std::path::PathBuf) {
    let dir = plume_tests::Scratch::new(&format!("vdb-bad-{name}"));
    let path = dir.join(name);
    (dir, path)
}

fn fire24() -> PathBuf {
    common::data_dir().join("fire/fluid_data_0024.vdb")
}

/// Opens and reads every grid of `path`; the first error.
fn read_all(path: &std::path::Path) -> Result<(), VdbError> {
    let f = VdbFile::open(path)?;
    for name in f.grid_names() {
        f.read_any(name)?;
    }
    Ok(())
}

fn assert_names(err: &VdbError, path: &std::path::Path, grid: Option<&str>) {
    let text = err.to_string();
    assert!(
        text.contains(&path.display().to_string()),
        "error does not name the file: {text}"
    );
    if let Some(g) = grid {
        assert!(text.contains(g), "error does not name grid {g}: {text}");
    }
}

#[test]
fn missing_file() {
    let (_path_dir, path) = tmp("does-not-exist.vdb");
    let err = VdbFile::open(&path).expect_err("opened a missing file");
    assert_eq!(err.kind, ErrorKind::NotFound);
    assert_names(&err, &path, None);
    assert!(
        err.to_string().ends_with(": cannot read: no such file"),
        "{err}"
    );
}

#[test]
fn a_directory_is_named_as_one() {
    // (An ifstream opens a directory and reads no bytes from it.)
    let (dir, _) = tmp("unused.vdb");
    let err = VdbFile::open(&*dir).expect_err("opened a directory");
    assert_eq!(err.kind, ErrorKind::NotFound);
    assert!(
        err.to_string()
            .ends_with(": cannot read: it is a directory"),
        "{err}"
    );
}

#[test]
fn empty_file() {
    let (_path_dir, path) = tmp("empty.vdb");
    std::fs::write(&path, b"").expect("write");
    let err = VdbFile::open(&path).expect_err("opened an empty file");
    assert_eq!(err.kind, ErrorKind::Empty);
    assert_names(&err, &path, None);
}

#[test]
fn foreign_file() {
    let (_path_dir, path) = tmp("foreign.vdb");
    // An EXR's magic number and some bytes: not a VDB file.
    std::fs::write(&path, [0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0, b'c', b'h']).expect("write");
    let err = VdbFile::open(&path).expect_err("opened a foreign file");
    assert_eq!(err.kind, ErrorKind::NotVdb);
    assert_names(&err, &path, None);
    let (_short_dir, short) = tmp("short.vdb");
    std::fs::write(&short, b"VDB").expect("write");
    assert_eq!(
        VdbFile::open(&short).expect_err("3-byte file").kind,
        ErrorKind::NotVdb
    );
}

#[test]
fn truncated_file_at_many_lengths() {
    // blosc + half (fire), raw 32-bit (smoke), blosc + half with larger grids (explosion).
    for frame in [
        "fire/fluid_data_0024.vdb",
        "smoke/fluid_data_0020.vdb",
        "explosion/fluid_data_0008.vdb",
    ] {
        truncations_of(&common::data_dir().join(frame));
    }
}

fn truncations_of(src: &std::path::Path) {
    let bytes = std::fs::read(src).expect("read shipped frame");
    let (_path_dir, path) = tmp("truncated.vdb");
    // From inside the header to one byte short of the end.
    let mut cuts: Vec<usize> = vec![8, 16, 64, 200, 1000, bytes.len() - 1];
    cuts.extend((1..100).map(|i| bytes.len() * i / 100));
    for cut in cuts {
        std::fs::write(&path, &bytes[..cut]).expect("write");
        let err = read_all(&path).expect_err(&format!(
            "a file cut at {cut} of {} bytes read fine",
            bytes.len()
        ));
        assert_eq!(err.kind, ErrorKind::Corrupt, "cut at {cut}: {err}");
        assert_names(&err, &path, None);
    }
}

#[test]
fn absent_grid_name() {
    let f = VdbFile::open(fire24()).expect("open");
    let err = f.read::<f32>("densityy").expect_err("read an absent grid");
    assert_eq!(err.kind, ErrorKind::NoSuchGrid);
    assert_names(&err, &fire24(), Some("densityy"));
    for g in ["density", "flame", "temperature", "velocity"] {
        assert!(err.to_string().contains(g), "should list the grids: {err}");
    }
}

#[test]
fn grid_of_another_type() {
    let f = VdbFile::open(fire24()).expect("open");
    let err = f.read::<f32>("velocity").expect_err("read vec3s as float");
    assert_eq!(err.kind, ErrorKind::WrongType);
    assert_names(&err, &fire24(), Some("velocity"));
    assert!(err.to_string().contains("vec3s"), "{err}");
    let err = f
        .read::<[f32; 3]>("density")
        .expect_err("read float as vec3s");
    assert_eq!(err.kind, ErrorKind::WrongType);
}

#[test]
fn frustum_transform() {
    let (_path_dir, path) = tmp("frustum.vdb");
    vdb_sys::write_frustum_fixture(&path).expect("write fixture");
    let f = VdbFile::open(&path).expect("a frustum file opens; its grids are refused");
    let err = f.read_any("density").expect_err("read a frustum grid");
    assert_eq!(err.kind, ErrorKind::NonAffine);
    assert_names(&err, &path, Some("density"));
    assert!(err.to_string().to_lowercase().contains("frustum"), "{err}");
}

#[test]
fn directory_instead_of_file() {
    let dir = common::data_dir();
    let err = VdbFile::open(&dir).expect_err("opened a directory");
    assert!(
        matches!(
            err.kind,
            ErrorKind::NotFound | ErrorKind::NotVdb | ErrorKind::Empty
        ),
        "{err}"
    );
    assert_names(&err, &dir, None);
}
