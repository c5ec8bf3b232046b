//! `plume render FRAME.vdb` or `ASSET.plume`: a volume alone becomes a quick-look shot.

use std::path::PathBuf;

use volume_core::Asset;

use super::CmdError;
use plume_cli::frame::{load_frame, FrameSettings};
use plume_cli::quick_look::Up;
use plume_cli::shot::Shot;

/// The quick look's shot when `path` is a volume (a `.vdb` frame or a `.plume` asset, by
/// its first bytes) rather than a shot file ([`plume_cli::quick_look`]). Under `--frames`
/// a `####` pattern is looked at in its first frame, and the shot keeps the pattern.
pub(super) fn quick_look(
    path: &std::path::Path,
    frames: Option<&str>,
    sets: &[plume_cli::overrides::Override],
) -> Result<Option<Shot>, CmdError> {
    let pattern = path.display().to_string();
    let first = match frames {
        Some(range) if pattern.contains('#') => plume_cli::inputs::parse_frames(range)?
            .first()
            .and_then(|&n| plume_cli::inputs::fill_frame(&pattern, n))
            .map(PathBuf::from),
        _ => None,
    };
    let probe = first.as_deref().unwrap_or(path);
    // By its first bytes; a file named `.vdb` or `.plume` without them is still read as
    // one, so that its reader says what is wrong with it (truncated, foreign) rather than
    // the shot parser saying it is not TOML.
    let by_name = match probe.extension().and_then(|e| e.to_str()) {
        Some("vdb") => Some(plume_cli::shot::VDB_KIND),
        Some("plume") => Some(plume_cli::shot::ASSET_KIND),
        _ => None,
    };
    let Some(kind) = plume_cli::shot::volume_file_kind_of(probe).or(by_name) else {
        return Ok(None);
    };
    // Absolute, so that the shot in the EXR renders from anywhere (the pattern's folder
    // exists; a pattern itself names no file).
    let file = plume_cli::inputs::absolute(probe);
    let (volume, up) = if kind == plume_cli::shot::ASSET_KIND {
        let asset = Asset::read(&file)?;
        // An asset is up as the frame it was converted from: by the origin convert wrote,
        // or (converted before that) by its source file.
        let value = |key: &dyn Fn(&str) -> bool| {
            let mut m = asset.metadata.iter();
            m.find(|(k, _)| key(k)).map(|(_, v)| v.as_str())
        };
        let up = match value(&|k| k == plume_cli::quick_look::ORIGIN_KEY) {
            Some(origin) => Up::of_origin(origin == plume_cli::quick_look::ORIGIN_MANTAFLOW),
            None => value(&|k| k.starts_with("source."))
                .map(|v| PathBuf::from(v.rsplit_once(':').map_or(v, |(p, _)| p)))
                .map_or(Up::Z, |s| Up::of_vdb(&s)),
        };
        (asset.volume, up)
    } else {
        // The reader decides the voxel centre by the frame's origin (Mantaflow's cell
        // centres, OpenVDB's index points); the up axis follows the same origin.
        let settings = FrameSettings {
            center: None,
            ..FrameSettings::default()
        };
        let (volume, sources) = load_frame(&file, &settings)?;
        (volume, Up::of_origin(sources.iter().any(|s| s.mantaflow)))
    };
    let look = plume_cli::quick_look::look(&volume)
        .map_err(|e| format!("{}: no quick look: {e}", path.display()))?;
    let text =
        plume_cli::quick_look::shot_text(&plume_cli::inputs::absolute(path), &volume, &look, up);
    let name = format!("{} (quick look)", path.display());
    let shot = Shot::from_text(&name, text, std::path::Path::new(""), sets)?;
    let collisions = plume_cli::quick_look::peak_collisions(&look);
    println!(
        "quick look at {} ({}, {}): σ_t {:.4} per density unit, {collisions} collision{} a \
         voxel at the peak density {:.4} (plume info --shot on the EXR prints the shot)",
        path.display(),
        if look.fire { "fire" } else { "smoke" },
        up.label(),
        plume_cli::quick_look::sigma_t(&look),
        if collisions == 1.0 { "" } else { "s" },
        look.peak
    );
    Ok(Some(shot))
}
