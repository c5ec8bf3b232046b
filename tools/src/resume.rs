//! Finishing a render an interrupt cut short. A render of a fixed sample count that gets
//! SIGINT or SIGTERM (or a checkpoint of one, `--checkpoint`) holds the pixels it finished,
//! the others at 0 samples; rendering the same shot again with `--skip-rendered` keeps the
//! pixels that file holds and renders only the rest. Every pixel draws from its own
//! streams, so the pixels rendered then are the ones the whole render would have made, and
//! the kept ones are copied bit for bit: the finished EXR is the one an uninterrupted
//! render writes.

use integrator::film::{ColorSpace, ExrChannel, ExrLayer, Preview};

use crate::rendered::channel;

/// The pixels of an earlier render of the same shot that are done (all the samples the
/// shot asks for), with that render's channels to copy them from.
#[derive(Debug)]
pub struct Kept {
    /// Per pixel of the window (rows from the top): whether it is done.
    pub done: Vec<bool>,
    /// How many are.
    pub count: usize,
    channels: Vec<ExrChannel>,
    /// The earlier render's deep image (`output.deep`), whose done pixels' samples are kept
    /// too ([`Kept::with_deep`]).
    deep: Option<oiio_sys::DeepImage>,
}

impl Kept {
    /// The done pixels of `channels`, an earlier render's of a `pixels`-pixel window at
    /// `spp` samples a pixel: those whose `samples` are `spp`. `None` when the channels
    /// are not of such a window (no samples channel, or one of another size).
    pub fn new(channels: Vec<ExrChannel>, pixels: usize, spp: u32) -> Option<Kept> {
        let samples = channel(&channels, "samples")?;
        if samples.len() != pixels || channels.iter().any(|c| c.values.len() != pixels) {
            return None;
        }
        let done: Vec<bool> = samples.iter().map(|&n| n == spp as f32).collect();
        let count = done.iter().filter(|&&d| d).count();
        Some(Kept {
            done,
            count,
            channels,
            deep: None,
        })
    }

    /// The kept pixels with the earlier render's deep image too, whose done pixels' samples
    /// are kept ([`Kept::fill_deep`]). `None` when it is not of the same window. A render
    /// writes its deep image before its EXR, so an EXR's done pixels are done in the deep
    /// image beside it, whichever write a kill came between.
    pub fn with_deep(self, deep: oiio_sys::DeepImage) -> Option<Kept> {
        (deep.counts.len() == self.done.len()).then_some(Kept {
            deep: Some(deep),
            ..self
        })
    }

    /// The bytes it holds: the earlier render's channels (4 a value), its deep image's
    /// counts and values (4 each), and a flag a pixel.
    pub fn bytes(&self) -> u64 {
        let values: usize = self.channels.iter().map(|c| c.values.len()).sum();
        let deep = self
            .deep
            .as_ref()
            .map_or(0, |d| d.counts.len() + d.values.len());
        (4 * (values + deep) + self.done.len()) as u64
    }

    /// Puts the done pixels' deep samples into `image`, the deep image of a render of the
    /// others (the same window): each done pixel's samples as the earlier deep image holds
    /// them, channel by channel by name. Nothing without an earlier deep image. The error
    /// names the first channel the earlier one lacks.
    pub fn fill_deep(&self, image: &mut oiio_sys::DeepImage) -> Result<(), String> {
        let Some(old) = &self.deep else {
            return Ok(());
        };
        if old.counts.len() != image.counts.len() {
            return Err("the earlier deep image is of another window".into());
        }
        let order = old
            .channels_as(&image.channels)
            .map_err(|c| format!("the earlier deep image has no {c} channel"))?;
        let (ch, old_ch) = (image.channels.len(), old.channels.len());
        let (mut counts, mut values) = (Vec::with_capacity(image.counts.len()), Vec::new());
        let (mut at, mut old_at) = (0usize, 0usize);
        for (i, &done) in self.done.iter().enumerate() {
            let (n, old_n) = (image.counts[i] as usize, old.counts[i] as usize);
            if done {
                for s in old.values[old_at..old_at + old_n * old_ch].chunks_exact(old_ch) {
                    values.extend(order.iter().map(|&c| s[c]));
                }
                counts.push(old_n as u32);
            } else {
                values.extend_from_slice(&image.values[at..at + n * ch]);
                counts.push(n as u32);
            }
            at += n * ch;
            old_at += old_n * old_ch;
        }
        image.counts = counts;
        image.values = values;
        Ok(())
    }

    /// Whether every pixel is done.
    pub fn all(&self) -> bool {
        self.count == self.done.len()
    }

    /// Copies the done pixels into `layer`, the EXR of a render of the others, channel by
    /// channel by name. The error names the first channel the earlier render lacks (it
    /// was not this shot's).
    pub fn fill_layer(&self, layer: &mut ExrLayer) -> Result<(), String> {
        for c in &mut layer.channels {
            let old = channel(&self.channels, &c.name)
                .ok_or_else(|| format!("the earlier render has no {} channel", c.name))?;
            self.copy(&mut c.values, old);
        }
        Ok(())
    }

    /// Puts the done pixels into `preview`, the PNG preview of a render of the others:
    /// their colour and alpha as the earlier render's R, G, B (in `colorspace`) and A give
    /// them ([`Preview::of_exr`]).
    pub fn fill_preview(&self, preview: &mut Preview, colorspace: ColorSpace) {
        let plane = |n: &str| channel(&self.channels, n);
        let (Some(r), Some(g), Some(b)) = (plane("R"), plane("G"), plane("B")) else {
            return;
        };
        let size = [preview.width, preview.height];
        let old = Preview::of_exr(size, preview.transparent, colorspace, [r, g, b], plane("A"));
        for (i, _) in self.done.iter().enumerate().filter(|(_, &d)| d) {
            preview.rgb[i] = old.rgb[i];
            preview.alpha[i] = old.alpha[i];
        }
    }

    /// `to[i] = from[i]` for every done pixel `i`.
    fn copy(&self, to: &mut [f32], from: &[f32]) {
        for ((t, &f), _) in to.iter_mut().zip(from).zip(&self.done).filter(|(_, &d)| d) {
            *t = f;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn channels(samples: &[f32], red: &[f32]) -> Vec<ExrChannel> {
        vec![
            ExrChannel::new("R", red.to_vec(), false),
            ExrChannel::new("samples", samples.to_vec(), false),
        ]
    }

    #[test]
    fn only_pixels_at_the_shots_samples_are_kept_and_copied() {
        let k =
            Kept::new(channels(&[8.0, 0.0, 8.0, 7.0], &[1.0, 2.0, 3.0, 4.0]), 4, 8).expect("kept");
        assert_eq!(k.done, [true, false, true, false]);
        assert_eq!(k.count, 2);
        assert!(!k.all());
        assert_eq!(k.bytes(), 2 * 4 * 4 + 4);
        let mut layer = ExrLayer {
            size: [2, 2],
            origin: [0, 0],
            full: [2, 2],
            channels: channels(&[0.0, 8.0, 0.0, 8.0], &[9.0, 9.0, 9.0, 9.0]),
            settings: None,
            camera: None,
            compression: Default::default(),
        };
        k.fill_layer(&mut layer).expect("fill");
        assert_eq!(layer.channels[0].values, [1.0, 9.0, 3.0, 9.0]);
        assert_eq!(layer.channels[1].values, [8.0, 8.0, 8.0, 8.0]);
        layer
            .channels
            .push(ExrChannel::new("key.R", vec![0.0; 4], false));
        let e = k.fill_layer(&mut layer).expect_err("a channel it lacks");
        assert!(e.contains("no key.R channel"), "{e}");
    }

    #[test]
    fn a_done_pixels_deep_samples_come_from_the_earlier_deep_image_by_channel_name() {
        // Two pixels, the first done: its two samples come from the earlier image, whose
        // channels OpenImageIO gave in another order; the second keeps the new render's.
        let deep = |channels: &[&str], counts: Vec<u32>, values: Vec<f32>| oiio_sys::DeepImage {
            width: 2,
            height: 1,
            origin: [0, 0],
            full: [2, 1],
            channels: channels.iter().map(|c| c.to_string()).collect(),
            half: vec![false; channels.len()],
            counts,
            values,
        };
        let k = Kept::new(channels(&[8.0, 0.0], &[1.0, 2.0]), 2, 8).expect("kept");
        let earlier = deep(
            &["A", "R", "Z"],
            vec![2, 0],
            vec![0.5, 0.1, 1.0, 0.25, 0.2, 2.0],
        );
        let k = k.with_deep(earlier).expect("same window");
        let mut image = deep(&["R", "A", "Z"], vec![0, 1], vec![0.9, 0.8, 3.0]);
        k.fill_deep(&mut image).expect("fill");
        assert_eq!(image.counts, [2, 1]);
        assert_eq!(image.values, [0.1, 0.5, 1.0, 0.2, 0.25, 2.0, 0.9, 0.8, 3.0]);
        let mut other = deep(&["R", "G", "Z"], vec![0, 0], vec![]);
        let e = k.fill_deep(&mut other).expect_err("a channel it lacks");
        assert!(e.contains("no G channel"), "{e}");
        let k = Kept::new(channels(&[8.0; 3], &[0.0; 3]), 3, 8).expect("kept");
        assert!(k.with_deep(deep(&["R"], vec![0, 0], vec![])).is_none());
    }

    #[test]
    fn channels_of_another_window_keep_nothing() {
        assert!(Kept::new(channels(&[8.0; 4], &[0.0; 4]), 6, 8).is_none());
        assert!(Kept::new(channels(&[8.0; 4], &[0.0; 3]), 4, 8).is_none());
        let no_samples = vec![ExrChannel::new("R", vec![0.0; 4], false)];
        assert!(Kept::new(no_samples, 4, 8).is_none());
        assert!(Kept::new(channels(&[8.0; 4], &[0.0; 4]), 4, 8).is_some_and(|k| k.all()));
    }

    #[test]
    fn a_kept_pixels_preview_colour_comes_back_from_the_exrs_colour_space() {
        let xyz = [0.3f32, 0.2, 0.1];
        for cs in [ColorSpace::LinearSrgb, ColorSpace::AcesCg] {
            let rgb = cs.from_xyz(xyz);
            let k = Kept::new(
                vec![
                    ExrChannel::new("R", vec![rgb[0]], false),
                    ExrChannel::new("G", vec![rgb[1]], false),
                    ExrChannel::new("B", vec![rgb[2]], false),
                    ExrChannel::new("A", vec![0.5], false),
                    ExrChannel::new("samples", vec![4.0], false),
                ],
                1,
                4,
            )
            .expect("kept");
            let mut p = Preview {
                width: 1,
                height: 1,
                transparent: true,
                rgb: vec![[0.0; 3]],
                alpha: vec![0.0],
            };
            k.fill_preview(&mut p, cs);
            let want = ColorSpace::LinearSrgb.from_xyz(xyz);
            for (got, want) in p.rgb[0].iter().zip(want) {
                assert!((got - want).abs() < 1e-6, "{cs:?}: {:?}", p.rgb[0]);
            }
            assert_eq!(p.alpha[0], 0.5);
        }
    }
}
