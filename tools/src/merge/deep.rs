//! Merging the deep images of crops that tile a frame (`plume merge A_deep.exr B_deep.exr -o
//! M_deep.exr`), as a farm splits a deep render: each merged pixel takes its samples, as
//! they are, from the one crop that covers it. Every pixel of a crop is the full render's
//! and its slabs' edges are the frame's alone, so crops that tile the frame assemble into
//! the full render's deep image, sample for sample.
//!
//! Renders of the same pixels under other seeds are refused: pooling two deep pixels needs
//! each one's sample count, which a deep image does not hold (the flat EXR does), so the
//! flat EXRs are merged and the deep images are not.

use oiio_sys::DeepImage;

use super::{merged_settings, pixels_of, Plan, Render};

/// A merged deep image, and the `plume/shot` it carries (the first input's, with the merged
/// window as its crop, after the list of what was merged).
pub struct MergedDeep {
    pub image: DeepImage,
    pub settings: String,
    pub camera: Option<([f32; 16], [f32; 16])>,
}

impl Plan<'_> {
    /// Merges deep crops, reading each one's samples with `read` (what `oiio_sys::read_deep`
    /// gives), all of them held until the merged image is laid out. Refuses inputs that
    /// share pixels (renders under other seeds, [`super`]), and an input whose samples are
    /// not what its header said (another window, other channels).
    pub fn merge_deep(
        self,
        mut read: impl FnMut(&Render) -> Result<DeepImage, String>,
    ) -> Result<MergedDeep, String> {
        let shared = self.shared();
        let Plan {
            renders,
            parts,
            window,
            ..
        } = self;
        if shared > 0 {
            return Err(format!(
                "{shared} pixels are covered by two or more of the deep images (renders under \
                 other seeds): plume merge joins deep crops that tile a frame, and pooling a \
                 deep pixel's samples needs their counts, which only the flat EXR holds \
                 (merge the flat EXRs; render the deep image under one seed)"
            ));
        }
        let [x0, y0, x1, y1] = window;
        let (w, h) = ((x1 - x0) as usize, (y1 - y0) as usize);
        // The first input's channels, in its order; the others' are put in it.
        let mut images = Vec::with_capacity(renders.len());
        for r in renders {
            let image = read(r)?;
            let name = r.path.display();
            if [image.origin, [image.width, image.height]] != [r.origin, r.size] {
                return Err(format!(
                    "{name}: its samples are of another window than its header's (rewritten \
                     since it was read?)"
                ));
            }
            images.push(image);
        }
        let first = &images[0];
        let order: Vec<Vec<usize>> = images
            .iter()
            .zip(renders)
            .map(|(im, r)| {
                im.channels_as(&first.channels).map_err(|c| {
                    format!(
                        "{}: no {c} channel, which the others have",
                        r.path.display()
                    )
                })
            })
            .collect::<Result<_, _>>()?;
        let ch = first.channels.len();
        if let Some((im, r)) = images
            .iter()
            .zip(renders)
            .find(|(im, _)| im.channels.len() != ch)
        {
            return Err(format!(
                "{}: {} channels where the others have {ch}",
                r.path.display(),
                im.channels.len()
            ));
        }
        // Each merged pixel's input and its index there (the plan found every pixel covered
        // once).
        let mut owner = vec![(0u32, 0u32); w * h];
        for (k, r) in renders.iter().enumerate() {
            for (j, i) in pixels_of(r.window(), window) {
                owner[i] = (k as u32, j as u32);
            }
        }
        // Where each input pixel's values start.
        let starts: Vec<Vec<usize>> = images
            .iter()
            .map(|im| {
                let mut at = 0;
                im.counts
                    .iter()
                    .map(|&n| {
                        let s = at;
                        at += n as usize * ch;
                        s
                    })
                    .collect()
            })
            .collect();
        let total: usize = images.iter().map(|im| im.values.len()).sum();
        let (mut counts, mut values) = (Vec::with_capacity(w * h), Vec::with_capacity(total));
        for &(k, j) in &owner {
            let (k, j) = (k as usize, j as usize);
            let (im, at) = (&images[k], starts[k][j]);
            let n = im.counts[j] as usize;
            counts.push(n as u32);
            for s in im.values[at..at + n * ch].chunks_exact(ch) {
                values.extend(order[k].iter().map(|&c| s[c]));
            }
        }
        let settings = merged_settings(renders, &parts, window);
        let first = images.swap_remove(0);
        Ok(MergedDeep {
            image: DeepImage {
                width: w as u32,
                height: h as u32,
                origin: [x0, y0],
                full: renders[0].full,
                channels: first.channels,
                half: first.half,
                counts,
                values,
            },
            settings,
            camera: renders[0].camera,
        })
    }
}
