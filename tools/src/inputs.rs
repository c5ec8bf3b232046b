//! What the user names on the command line, as files and frame sequences.
//!
//! An argument is a file, a directory (its `.vdb` files), or a pattern: `#` stands for one
//! digit (`fluid_data_####.vdb`), and `*`, `?` and `[...]` are shell-style wildcards.
//! Files whose names differ only in their last run of digits form a frame sequence.

use std::path::{Path, PathBuf};

/// A problem with an argument, naming it.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    #[error("{0}: no such file or directory")]
    Missing(String),
    #[error("{0}: no files match this pattern")]
    NoMatch(String),
    #[error("{0}: bad pattern: {1}")]
    BadPattern(String, String),
    #[error("{0}: directory holds no .vdb files")]
    EmptyDir(String),
    #[error("{0}: cannot list directory: {1}")]
    Unreadable(String, std::io::Error),
}

/// One file of a sequence, with its frame number when its name has one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frame {
    pub path: PathBuf,
    pub number: Option<u64>,
}

/// The files an argument named, in frame order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Sequence {
    /// The files' common name with the frame digits as `#`s, e.g. `data/fire/fluid_data_####.vdb`.
    pub label: String,
    pub frames: Vec<Frame>,
    /// Named as a directory or pattern (a sequence), not as a single file.
    pub from_pattern: bool,
}

/// `path` made absolute through its folder, which must exist; the file itself need not (an
/// output not written yet, a frame pattern). Unchanged when the folder cannot be resolved.
pub fn absolute(path: &Path) -> PathBuf {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
    match (
        std::fs::canonicalize(dir.unwrap_or(Path::new("."))),
        path.file_name(),
    ) {
        (Ok(d), Some(n)) => d.join(n),
        _ => path.to_path_buf(),
    }
}

/// `path` with `.` dropped and each `name/..` folded, as text (a shot's relative inputs
/// read `data/fire/f.vdb` rather than `data/shots/../fire/f.vdb`), for showing: the
/// file system is not asked, so a symbolic link's `..` folds as a folder's would.
pub fn tidy(path: &Path) -> PathBuf {
    use std::path::Component;
    let mut out: Vec<Component> = Vec::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if matches!(out.last(), Some(Component::Normal(_))) => {
                out.pop();
            }
            // The root's parent is the root.
            Component::ParentDir if matches!(out.last(), Some(Component::RootDir)) => {}
            c => out.push(c),
        }
    }
    if out.is_empty() {
        return PathBuf::from(".");
    }
    out.iter().collect()
}

/// Splits a file name around its last run of ASCII digits: (prefix, digits, suffix).
pub fn split_frame_number(name: &str) -> Option<(&str, &str, &str)> {
    let bytes = name.as_bytes();
    let end = bytes.iter().rposition(|b| b.is_ascii_digit())? + 1;
    let start = bytes[..end]
        .iter()
        .rposition(|b| !b.is_ascii_digit())
        .map_or(0, |p| p + 1);
    Some((&name[..start], &name[start..end], &name[end..]))
}

/// The file of the frame `delta` frames from `path`'s (its last run of digits moved by
/// `delta`, padded to the same width): `fluid_data_0007.vdb` → `fluid_data_0006.vdb` for −1.
/// `None` without digits or before frame 0.
pub fn neighbour_frame(path: &Path, delta: i64) -> Option<std::path::PathBuf> {
    let name = path.file_name()?.to_str()?;
    let (pre, digits, post) = split_frame_number(name)?;
    let n = digits.parse::<i64>().ok()?.checked_add(delta)?;
    if n < 0 {
        return None;
    }
    Some(path.with_file_name(format!("{pre}{n:0w$}{post}", w = digits.len())))
}

fn frame_of(path: &Path) -> Frame {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let number = split_frame_number(&name).and_then(|(_, d, _)| d.parse().ok());
    Frame {
        path: path.to_path_buf(),
        number,
    }
}

/// Groups files into sequences of names equal but for their frame digits.
fn group(files: Vec<PathBuf>, from_pattern: bool) -> Vec<Sequence> {
    let mut seqs: Vec<(String, Sequence)> = Vec::new();
    for path in files {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let stem = match split_frame_number(&name) {
            Some((pre, digits, post)) => format!("{pre}{}{post}", "#".repeat(digits.len())),
            None => name.clone(),
        };
        let label = dir.join(&stem).display().to_string();
        match seqs.iter_mut().find(|(l, _)| *l == label) {
            Some((_, s)) => s.frames.push(frame_of(&path)),
            None => seqs.push((
                label.clone(),
                Sequence {
                    label,
                    frames: vec![frame_of(&path)],
                    from_pattern,
                },
            )),
        }
    }
    let mut out: Vec<Sequence> = seqs.into_iter().map(|(_, s)| s).collect();
    for s in &mut out {
        s.frames
            .sort_by(|a, b| (a.number, &a.path).cmp(&(b.number, &b.path)));
    }
    out
}

fn is_pattern(arg: &str) -> bool {
    arg.contains(['#', '*', '?', '['])
}

/// Expands one argument into sequences.
pub fn expand(arg: &str) -> Result<Vec<Sequence>, InputError> {
    let path = Path::new(arg);
    if path.is_dir() {
        let mut files = Vec::new();
        let entries = std::fs::read_dir(path).map_err(|e| InputError::Unreadable(arg.into(), e))?;
        for e in entries {
            let p = e.map_err(|e| InputError::Unreadable(arg.into(), e))?.path();
            // Not `is_file`: a broken link or an unreadable entry is a frame that is named
            // when it fails to open, not one left out of the sequence without a word.
            if !p.is_dir() && p.extension().is_some_and(|x| x.eq_ignore_ascii_case("vdb")) {
                files.push(p);
            }
        }
        if files.is_empty() {
            return Err(InputError::EmptyDir(arg.into()));
        }
        files.sort();
        return Ok(group(files, true));
    }
    if path.exists() || !is_pattern(arg) {
        if !path.exists() {
            return Err(InputError::Missing(arg.into()));
        }
        return Ok(group(vec![path.to_path_buf()], false));
    }
    let glob_pattern = arg.replace('#', "[0-9]");
    let paths =
        glob::glob(&glob_pattern).map_err(|e| InputError::BadPattern(arg.into(), e.to_string()))?;
    let files: Vec<PathBuf> = paths
        .filter_map(Result::ok)
        .filter(|p| !p.is_dir())
        .collect();
    if files.is_empty() {
        return Err(InputError::NoMatch(arg.into()));
    }
    Ok(group(files, true))
}

/// `pattern` with its first run of `#`s replaced by `n`, zero-padded to the run's length
/// (`fire_####.exr`, 24 → `fire_0024.exr`); `None` when it has no `#`.
pub fn fill_frame(pattern: &str, n: u64) -> Option<String> {
    let start = pattern.find('#')?;
    let len = pattern[start..].chars().take_while(|&c| c == '#').count();
    Some(format!(
        "{}{n:0len$}{}",
        &pattern[..start],
        &pattern[start + len..]
    ))
}

/// A frame range `A-B` (inclusive) or a single frame `A`.
pub fn parse_frames(s: &str) -> Result<Vec<u64>, String> {
    let bad = || format!("--frames {s}: expected A-B or A (frame numbers, A ≤ B)");
    let (a, b) = match s.split_once('-') {
        Some((a, b)) => (
            a.trim().parse::<u64>().map_err(|_| bad())?,
            b.trim().parse::<u64>().map_err(|_| bad())?,
        ),
        None => {
            let a = s.trim().parse::<u64>().map_err(|_| bad())?;
            (a, a)
        }
    };
    if a > b || b - a > 100_000 {
        return Err(bad());
    }
    Ok((a..=b).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tidy_paths_fold_dots_lexically() {
        let t = |p: &str| tidy(Path::new(p)).display().to_string();
        assert_eq!(t("data/shots/../fire/f.vdb"), "data/fire/f.vdb");
        assert_eq!(t("data/shots/../../out/a.exr"), "out/a.exr");
        assert_eq!(t("./a/./b"), "a/b");
        assert_eq!(t("../x/../y"), "../y");
        assert_eq!(t("/a/../../b"), "/b");
        assert_eq!(t("a/.."), ".");
    }

    #[test]
    fn frame_numbers_split_at_the_last_digit_run() {
        assert_eq!(
            split_frame_number("fluid_data_0024.vdb"),
            Some(("fluid_data_", "0024", ".vdb"))
        );
        assert_eq!(
            split_frame_number("v2_shot_17"),
            Some(("v2_shot_", "17", ""))
        );
        assert_eq!(split_frame_number("12"), Some(("", "12", "")));
        assert_eq!(split_frame_number("density.vdb"), None);
    }

    #[test]
    fn frame_patterns_fill_and_ranges_parse() {
        assert_eq!(
            fill_frame("out/fire_####.exr", 24).as_deref(),
            Some("out/fire_0024.exr")
        );
        assert_eq!(fill_frame("f_##_x", 7).as_deref(), Some("f_07_x"));
        assert_eq!(fill_frame("plain.exr", 3), None);
        assert_eq!(parse_frames("24-26"), Ok(vec![24, 25, 26]));
        assert_eq!(parse_frames("5"), Ok(vec![5]));
        assert!(parse_frames("9-3").is_err() && parse_frames("a-b").is_err());
    }

    #[test]
    fn files_group_into_sequences_by_name() {
        let files = ["a/f_0002.vdb", "a/f_0001.vdb", "a/g_01.vdb", "a/lone.vdb"]
            .map(PathBuf::from)
            .to_vec();
        let seqs = group(files, true);
        assert_eq!(seqs.len(), 3);
        assert_eq!(seqs[0].label, "a/f_####.vdb");
        assert_eq!(
            seqs[0].frames.iter().map(|f| f.number).collect::<Vec<_>>(),
            [Some(1), Some(2)]
        );
        assert_eq!(seqs[1].label, "a/g_##.vdb");
        assert_eq!(seqs[2].frames[0].number, None);
    }
}
