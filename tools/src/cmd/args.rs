//! Value parsers for the subcommands' numeric flags, so that clap refuses an out-of-range
//! number by its flag (`invalid value '0' for '--spp <SPP>': must be at least 1`) before
//! any work starts, instead of a bench or render running with it.

use std::fmt::Display;
use std::str::FromStr;

/// A whole number of at least 1 (samples, threads, widths, repetitions, lines).
pub fn count<T>(s: &str) -> Result<T, String>
where
    T: FromStr + PartialOrd + From<u8>,
    T::Err: Display,
{
    let v: T = s.trim().parse().map_err(|e: T::Err| e.to_string())?;
    if v < T::from(1) {
        return Err("must be at least 1".into());
    }
    Ok(v)
}

/// A finite number above 0 (seconds, optical depths, time units).
pub fn positive<T>(s: &str) -> Result<T, String>
where
    T: FromStr + Into<f64> + Copy,
    T::Err: Display,
{
    finite(s, |v| v > 0.0, "must be above 0")
}

/// A finite number of at least 0 (tolerances, costs, σ where 0 means auto).
pub fn non_negative<T>(s: &str) -> Result<T, String>
where
    T: FromStr + Into<f64> + Copy,
    T::Err: Display,
{
    finite(s, |v| v >= 0.0, "must be at least 0")
}

/// A number in [0, 1] (weights).
pub fn fraction(s: &str) -> Result<f32, String> {
    finite(s, |v| (0.0..=1.0).contains(&v), "must lie in [0, 1]")
}

/// A finite number for which `ok` holds, or `why` it is refused.
fn finite<T>(s: &str, ok: impl Fn(f64) -> bool, why: &str) -> Result<T, String>
where
    T: FromStr + Into<f64> + Copy,
    T::Err: Display,
{
    let v: T = s.trim().parse().map_err(|e: T::Err| e.to_string())?;
    let x: f64 = v.into();
    if !x.is_finite() {
        return Err("must be a finite number".into());
    }
    if !ok(x) {
        return Err(why.into());
    }
    Ok(v)
}

/// A shutter `OPEN,CLOSE` in frames from the cached frame: finite, open ≤ close, each within
/// one frame (the time-resolved channels' and the frame interpolation's range).
pub fn shutter(s: &str) -> Result<[f32; 2], String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|x| x.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| "expected OPEN,CLOSE in frames, e.g. -0.25,0.25".to_string())?;
    let [open, close] = v[..] else {
        return Err("expected two numbers, OPEN,CLOSE".into());
    };
    if !volume_core::temporal::valid_shutter([open, close]) {
        return Err("must be finite with open ≤ close, within one frame (−1 to 1)".into());
    }
    Ok([open, close])
}

/// The image format an output's name says when it is another than the one `plume` writes
/// there (`want`, `exr` or `png`): `-o beauty.png` for an EXR. Such an output is refused
/// before any work, so that a file never holds what its name does not say.
pub fn other_image_format(path: &std::path::Path, want: &str) -> Option<String> {
    const IMAGES: [&str; 8] = ["exr", "png", "jpg", "jpeg", "tif", "tiff", "hdr", "dpx"];
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    (IMAGES.contains(&ext.as_str()) && ext != want).then_some(ext)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_out_of_range_are_refused_with_the_reason() {
        assert_eq!(count::<u32>("16"), Ok(16));
        assert_eq!(count::<usize>("0"), Err("must be at least 1".into()));
        assert!(count::<u32>("-1").is_err() && count::<u32>("x").is_err());
        assert_eq!(positive::<f64>("0.5"), Ok(0.5));
        assert_eq!(positive::<f64>("0"), Err("must be above 0".into()));
        assert_eq!(
            positive::<f32>("inf"),
            Err("must be a finite number".into())
        );
        assert_eq!(
            non_negative::<f32>("nan"),
            Err("must be a finite number".into())
        );
        assert_eq!(non_negative::<f32>("0"), Ok(0.0));
        assert_eq!(
            non_negative::<f32>("-0.1"),
            Err("must be at least 0".into())
        );
        assert_eq!(fraction("1"), Ok(1.0));
        assert_eq!(fraction("1.5"), Err("must lie in [0, 1]".into()));
    }

    #[test]
    fn shutters_lie_within_a_frame_open_first() {
        assert_eq!(shutter("-0.25, 0.25"), Ok([-0.25, 0.25]));
        assert_eq!(shutter("0,0"), Ok([0.0, 0.0]));
        for bad in ["0.5,-0.5", "-1.5,0", "0,nan", "0,inf"] {
            assert!(
                shutter(bad).unwrap_err().starts_with("must be finite"),
                "{bad}"
            );
        }
        assert!(shutter("0")
            .unwrap_err()
            .starts_with("expected two numbers"));
        assert!(shutter("a,b")
            .unwrap_err()
            .starts_with("expected OPEN,CLOSE"));
    }
}
