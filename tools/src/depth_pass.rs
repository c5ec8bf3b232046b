//! A CG plate's depth pass, read with the `exr` crate: one channel of an OpenEXR file over
//! its whole frame, for `[holdout]`.

use std::path::Path;

/// One channel of depths, `width × height`, rows from the top.
#[derive(Debug, Clone)]
pub struct DepthPass {
    pub width: u32,
    pub height: u32,
    /// The channel read.
    pub channel: String,
    pub depth: Vec<f32>,
}

/// Whether `name` is a depth channel `auto` takes: `Z`, or one ending in `.Z`.
fn is_depth_name(name: &str) -> bool {
    name == "Z" || name.ends_with(".Z")
}

/// Reads channel `channel` (`auto`: the one channel [`is_depth_name`] takes) of the OpenEXR
/// file at `path`, whose data window must be its whole display window. The error is the
/// cause alone (the caller names the file).
pub fn read_depth(path: &Path, channel: &str) -> Result<DepthPass, String> {
    use exr::prelude::*;
    if let Err(e) = std::fs::File::open(path) {
        return Err(format!("cannot read: {e}"));
    }
    if !crate::rendered::is_openexr_file(path) {
        return Err("not an OpenEXR file (a depth pass is read from OpenEXR)".into());
    }
    let image = crate::rendered::read_flat(path)
        .map_err(|e| format!("not a readable OpenEXR file: {e}"))?;
    let names = || {
        image
            .layer_data
            .iter()
            .flat_map(|l| l.channel_data.list.iter().map(|c| c.name.to_string()))
            .collect::<Vec<_>>()
    };
    let wanted = |name: &str| {
        if channel == "auto" {
            is_depth_name(name)
        } else {
            name == channel
        }
    };
    let found: Vec<_> = image
        .layer_data
        .iter()
        .flat_map(|l| l.channel_data.list.iter().map(move |c| (l, c)))
        .filter(|(_, c)| wanted(&c.name.to_string()))
        .collect();
    let (layer, c) = match found.as_slice() {
        [one] => *one,
        [] if channel == "auto" => {
            return Err(format!(
                "no depth channel (Z or *.Z) among {}: name one with holdout.channel",
                names().join(", ")
            ))
        }
        [] => {
            return Err(format!(
                "no channel {channel:?} (it has {})",
                names().join(", ")
            ))
        }
        many => {
            let which: Vec<_> = many.iter().map(|(_, c)| c.name.to_string()).collect();
            return Err(format!(
                "several depth channels ({}): name one with holdout.channel",
                which.join(", ")
            ));
        }
    };
    let display = image.attributes.display_window;
    let position = layer.attributes.layer_position;
    if position != display.position || layer.size != display.size {
        return Err(format!(
            "its data window ({}×{} at ({}, {})) is not its whole frame ({}×{} at ({}, {})): \
             a depth pass covers the whole frame",
            layer.size.0,
            layer.size.1,
            position.0,
            position.1,
            display.size.0,
            display.size.1,
            display.position.0,
            display.position.1
        ));
    }
    let depth = match &c.sample_data {
        FlatSamples::F16(v) => v.iter().map(|h| h.to_f32()).collect(),
        FlatSamples::F32(v) => v.clone(),
        FlatSamples::U32(_) => {
            return Err(format!("its channel {} holds integers, not depths", c.name))
        }
    };
    let size = |v: usize| u32::try_from(v).map_err(|_| "a frame too large".to_string());
    Ok(DepthPass {
        width: size(layer.size.0)?,
        height: size(layer.size.1)?,
        channel: c.name.to_string(),
        depth,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_takes_z_and_dotted_z_only() {
        for (name, taken) in [
            ("Z", true),
            ("ViewLayer.Depth.Z", true),
            ("depth.Z", true),
            ("z", false),
            ("Zback", false),
            ("R", false),
        ] {
            assert_eq!(is_depth_name(name), taken, "{name}");
        }
    }
}
