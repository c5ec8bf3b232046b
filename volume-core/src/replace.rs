//! Writing an output file whole or not at all, and knowing before long work that it can be
//! written: the one way plume's assets, EXRs and previews reach the disk.
//!
//! A pipeline reads outputs while they are written (a compositor watching a frame folder)
//! and reruns failed jobs: so a file is filled under a temporary name beside it and renamed
//! over the final name, and a failed write leaves the file that was there before and no
//! temporary. [`check_writable`] runs the same steps on an empty temporary before a render
//! or a conversion starts, so that a bad output path is reported in a second rather than
//! after an hour of work that then has nowhere to go.

use std::ffi::OsString;
use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The temporary beside `path` that [`write_replacing`] fills: hidden, and named for the
/// process so that two jobs writing the same output do not share one.
fn temporary(path: &Path) -> Result<PathBuf, String> {
    let name = path
        .file_name()
        .ok_or_else(|| "not a file name".to_string())?;
    let mut tmp = OsString::from(".");
    tmp.push(name);
    tmp.push(format!(".{}.tmp", std::process::id()));
    Ok(path.with_file_name(tmp))
}

/// Writes `path` whole or not at all: `write` fills a temporary file beside it, which is
/// synced and then replaces `path` in one rename. On failure the file that was there
/// before is untouched and the temporary is removed. The error is the reason alone; the
/// caller names the file.
pub fn write_replacing(
    path: &Path,
    write: impl FnOnce(&mut File) -> Result<(), String>,
) -> Result<(), String> {
    write_replacing_at(path, |tmp| {
        let mut file = File::create(tmp).map_err(|e| e.to_string())?;
        write(&mut file)?;
        file.sync_all().map_err(|e| e.to_string())
    })
}

/// [`write_replacing`] for a writer that takes a path (a library that opens the file
/// itself): `write` creates the temporary at the path it is given, which is then synced
/// and renamed over `path`.
pub fn write_replacing_at(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), String>,
) -> Result<(), String> {
    if path.is_dir() {
        return Err("is a directory".into());
    }
    let tmp = temporary(path)?;
    let result = (|| {
        write(&tmp)?;
        File::open(&tmp)
            .and_then(|f| f.sync_all())
            .map_err(|e| e.to_string())?;
        std::fs::rename(&tmp, path).map_err(|e| e.to_string())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// [`write_replacing`] with bytes in memory.
pub fn write_bytes_replacing(path: &Path, bytes: &[u8]) -> Result<(), String> {
    write_replacing(path, |f| f.write_all(bytes).map_err(|e| e.to_string()))
}

/// Whether `path` can be written by [`write_replacing`], found by doing it with nothing:
/// its folder is created (as the write would), a temporary is created there and removed.
/// `path` itself is not touched, so an earlier output survives a render that then fails.
/// The error says why, as "cannot create its folder …", "is a directory" or the system's
/// reason.
pub fn check_writable(path: &Path) -> Result<(), String> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        // The system's reason for a file where a folder belongs is "File exists".
        if let Some(file) = dir.ancestors().find(|a| a.exists() && !a.is_dir()) {
            return Err(format!(
                "cannot create its folder: {} is a file",
                file.display()
            ));
        }
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create its folder {}: {e}", dir.display()))?;
    }
    if path.is_dir() {
        return Err("is a directory".into());
    }
    let tmp = temporary(path)?;
    File::create(&tmp).map_err(|e| e.to_string())?;
    std::fs::remove_file(&tmp).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> plume_tests::Scratch {
        plume_tests::Scratch::new(&format!("replace-{name}"))
    }

    fn entries(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_failed_write_keeps_the_old_file_and_leaves_no_temporary() {
        let d = scratch("fail");
        let p = d.join("beauty.exr");
        write_bytes_replacing(&p, b"old").unwrap();
        let e = write_replacing(&p, |f| {
            f.write_all(b"half").unwrap();
            Err("disk full".into())
        });
        assert_eq!(e, Err("disk full".into()));
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(entries(&d), ["beauty.exr"]);
        write_bytes_replacing(&p, b"new").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
    }

    #[test]
    fn writability_is_checked_without_touching_the_output() {
        let d = scratch("check");
        let p = d.join("shots/a/beauty.exr");
        check_writable(&p).unwrap();
        // The folder is made, and nothing is left in it.
        assert!(entries(&d.join("shots/a")).is_empty());
        write_bytes_replacing(&p, b"old").unwrap();
        check_writable(&p).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        // A folder in the file's place, and a file in a folder's place: refused, by reason.
        assert_eq!(
            check_writable(&d.join("shots")),
            Err("is a directory".into())
        );
        let e = check_writable(&p.join("x/y.exr")).unwrap_err();
        assert_eq!(
            e,
            format!("cannot create its folder: {} is a file", p.display())
        );
        assert_eq!(
            write_bytes_replacing(&d.join("shots"), b""),
            Err("is a directory".into())
        );
    }
}
