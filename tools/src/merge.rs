//! Merging renders of one shot into one EXR (`plume merge`): crops that tile a frame, as a
//! farm splits it, and renders of the same pixels under other seeds, which add samples.
//!
//! Every pixel draws from its own random streams, keyed by the seed
//! ([`integrator::render`]): a crop's pixels are the full render's, and renders under two
//! seeds hold independent samples of a pixel. A merged pixel is then:
//! - `samples`: the sum of its inputs' sample counts;
//! - every other channel but `variance` (colour, alpha, emission, lookups): its inputs'
//!   means weighted by their sample counts, which is the mean over all their samples;
//! - `variance` (of the mean luminance): pooled from each input's sample variance and the
//!   spread of their means about the merged mean, the parallel form of the sample variance
//!   (Chan, Golub & LeVeque 1979, "Updating formulae and a pairwise algorithm for computing
//!   sample variances", eq. 2.1, over k groups): [`pooled_variance`].
//!
//! A pixel that one input alone covers keeps that input's values bit for bit, so crops that
//! tile a frame assemble into the full render exactly. What would make a wrong image is
//! refused, naming the files: renders of different shots (any setting but the seed, the
//! sample count, the time limit, the adaptive threshold and the crop), other display
//! windows or channels, two renders under the same seed that share pixels (their samples
//! are the same ones, so they would count twice), and pixels of the merged window that no
//! input covers.

use integrator::film::{ColorSpace, ExrChannel, ExrCompression, ExrLayer, Film};

pub use crate::rendered::Render;
use crate::rendered::{spp_range, value_at, Part, MERGE_HEADER};

/// The shot settings that may differ between the renders merged: what decides how many
/// samples a pixel has and which ones (the seed), and which pixels (the crop).
pub const FREE_KEYS: [&str; 6] = [
    "render.seed",
    "render.spp",
    "render.time_limit",
    "render.noise_threshold",
    "render.min_spp",
    "camera.crop",
];

/// The first dotted key (not among [`FREE_KEYS`]) at which two shots differ, with each
/// one's value (`None`: absent).
fn first_difference(
    a: &toml::Table,
    b: &toml::Table,
    prefix: &str,
) -> Option<(String, Option<toml::Value>, Option<toml::Value>)> {
    let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
    keys.sort();
    keys.dedup();
    for k in keys {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        if FREE_KEYS.contains(&key.as_str()) {
            continue;
        }
        match (a.get(k), b.get(k)) {
            (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) => {
                if let Some(d) = first_difference(x, y, &key) {
                    return Some(d);
                }
            }
            (x, y) if x != y => return Some((key, x.cloned(), y.cloned())),
            _ => {}
        }
    }
    None
}

/// The variance of the mean of `N = Σ nₖ` samples made of groups of `nₖ` samples, each
/// given by its mean `mₖ` and the variance of that mean `vₖ = sₖ² / nₖ` (what a render's
/// `variance` AOV holds): the sample variance `s² = (Σ (nₖ − 1) sₖ² + Σ nₖ (mₖ − M)²) /
/// (N − 1)` about the overall mean `M = Σ nₖ mₖ / N` (Chan, Golub & LeVeque 1979, eq. 2.1),
/// over `N`. 0 below two samples, as the film gives. [`merge`] sums [`group_squares`] pixel
/// by pixel and ends with [`variance_of_mean`], as this does.
pub fn pooled_variance(groups: &[(f64, f64, f64)]) -> f64 {
    let n: f64 = groups.iter().map(|g| g.0).sum();
    let mean = groups.iter().map(|&(nk, mk, _)| nk * mk).sum::<f64>() / n.max(1.0);
    let squares = groups
        .iter()
        .map(|&(nk, mk, vk)| group_squares(nk, mk, vk, mean))
        .sum();
    variance_of_mean(squares, n)
}

/// One group's share of the pooled sum of squares about the overall mean `mean`:
/// `(nₖ − 1) sₖ² + nₖ (mₖ − M)²`, with `sₖ² = nₖ vₖ` ([`pooled_variance`]).
fn group_squares(nk: f64, mk: f64, vk: f64, mean: f64) -> f64 {
    (nk - 1.0).max(0.0) * vk * nk + nk * (mk - mean) * (mk - mean)
}

/// The variance of the mean of `n` samples whose sum of squares about their mean is
/// `squares` (0 below two samples).
fn variance_of_mean(squares: f64, n: f64) -> f64 {
    if n < 2.0 {
        0.0
    } else {
        squares / (n - 1.0) / n
    }
}

/// The merged render: its layer, and what the summary line and the PNG need.
pub struct Merged {
    pub layer: ExrLayer,
    /// The distinct seeds merged.
    pub seeds: usize,
    /// The fewest and most samples of a pixel.
    pub spp: (u32, u32),
    pub colorspace: ColorSpace,
    /// The shot's PNG exposure and whether it rendered over a transparent background.
    pub exposure: f32,
    pub transparent: bool,
    /// What the merge could do but the user should know.
    pub warnings: Vec<String>,
}

/// Whether the renders include crops of an adaptive render that meet: adaptive sampling
/// decides on each pixel's 3 × 3 neighbourhood, which a crop cuts at its border, so such a
/// crop is a render of its own and the merged frame may show where they meet.
fn adaptive_crops_meet(renders: &[Render]) -> bool {
    let adaptive = |r: &Render| {
        value_at(&r.shot, "render.noise_threshold")
            .and_then(|v| v.as_float())
            .is_some_and(|t| t > 0.0)
    };
    let mut windows: Vec<[u32; 4]> = renders
        .iter()
        .filter(|r| adaptive(r))
        .map(Render::window)
        .collect();
    windows.sort();
    windows.dedup();
    windows.len() > 1
}

/// Merges `renders` (at least one), or says why they cannot be.
pub fn merge(renders: &[Render]) -> Result<Merged, String> {
    let Some(first) = renders.first() else {
        return Err("nothing to merge".into());
    };
    let name = |r: &Render| r.path.display().to_string();
    for r in &renders[1..] {
        if r.full != first.full {
            return Err(format!(
                "{} is a {}x{} frame and {} a {}x{} one",
                name(first),
                first.full[0],
                first.full[1],
                name(r),
                r.full[0],
                r.full[1]
            ));
        }
        let layout = |r: &Render| {
            let mut c: Vec<(String, bool)> = r
                .channels
                .iter()
                .map(|c| (c.name.clone(), c.half))
                .collect();
            c.sort();
            c
        };
        if layout(r) != layout(first) {
            return Err(format!(
                "{} and {} have other channels (or half floats in one): {:?} and {:?}",
                name(first),
                name(r),
                layout(first),
                layout(r)
            ));
        }
        if let Some((key, a, b)) = first_difference(&first.shot, &r.shot, "") {
            let show = |v: Option<toml::Value>| v.map_or("absent".into(), |v| v.to_string());
            return Err(format!(
                "{} and {} are renders of different shots: {key} is {} in one and {} in the \
                 other (only {} may differ)",
                name(first),
                name(r),
                show(a),
                show(b),
                FREE_KEYS.join(", ")
            ));
        }
    }
    // Two inputs under one seed that share pixels hold the same samples there; a merged
    // input holds each of its parts' samples.
    let parts: Vec<Vec<Part>> = renders.iter().map(Render::parts).collect();
    for (i, a) in renders.iter().enumerate() {
        for (b, b_parts) in renders.iter().zip(&parts).skip(i + 1) {
            for pa in &parts[i] {
                for pb in b_parts {
                    let ([ax0, ay0, ax1, ay1], [bx0, by0, bx1, by1]) = (pa.window, pb.window);
                    let (x0, y0, x1, y1) = (ax0.max(bx0), ay0.max(by0), ax1.min(bx1), ay1.min(by1));
                    if x0 < x1 && y0 < y1 && pa.seed == pb.seed {
                        let within = |p: &Part, r: &Render| {
                            if p.path == name(r) {
                                String::new()
                            } else {
                                format!(" (its input {})", p.path)
                            }
                        };
                        return Err(format!(
                            "{}{} and {}{} share pixels [{x0}, {y0}, {x1}, {y1}) rendered \
                             under the same seed ({}): their samples are the same ones and \
                             would count twice (render one of them with another --seed)",
                            name(a),
                            within(pa, a),
                            name(b),
                            within(pb, b),
                            pa.seed
                        ));
                    }
                }
            }
        }
    }
    // The merged data window: the box around every input's.
    let [mut x0, mut y0, mut x1, mut y1] = first.window();
    for r in renders {
        let [a, b, c, d] = r.window();
        (x0, y0, x1, y1) = (x0.min(a), y0.min(b), x1.max(c), y1.max(d));
    }
    let (w, h) = ((x1 - x0) as usize, (y1 - y0) as usize);
    let npx = w * h;
    let colorspace = value_at(&first.shot, "output.colorspace")
        .and_then(|v| v.as_str())
        .and_then(ColorSpace::from_name)
        .unwrap_or_default();
    let y_row = colorspace.to_xyz_matrix().row(1);
    let names: Vec<&str> = first.channels.iter().map(|c| c.name.as_str()).collect();
    let index = |n: &str| names.iter().position(|&c| c == n);
    let (samples_at, variance_at) = (index("samples"), index("variance"));
    // Each input's channels in the first's order (the layouts are the same), looked up once.
    let columns: Vec<Vec<&[f32]>> = renders
        .iter()
        .map(|r| {
            names
                .iter()
                .map(|n| r.channel(n).unwrap_or_default())
                .collect()
        })
        .collect();
    let rgb_at = [index("R"), index("G"), index("B")];
    let luminance = |cols: &[&[f32]], j: usize| -> f64 {
        let c = |at: Option<usize>| at.map_or(0.0, |a| f64::from(cols[a][j]));
        y_row.dot(glam::DVec3::new(c(rgb_at[0]), c(rgb_at[1]), c(rgb_at[2])))
    };
    let count = |cols: &[&[f32]], j: usize| samples_at.map_or(0.0, |a| f64::from(cols[a][j]));
    // Pass 1: coverage, sample counts, count-weighted sums and luminance sums.
    let mut covered = vec![0u32; npx];
    let mut only = vec![(0usize, 0usize); npx];
    let mut total = vec![0.0f64; npx];
    let mut sums = vec![vec![0.0f64; npx]; names.len()];
    let mut y_sum = vec![0.0f64; npx];
    let pixels = |r: &Render| {
        let [rx0, ry0, rx1, ry1] = r.window();
        (ry0..ry1).flat_map(move |y| {
            (rx0..rx1).map(move |x| {
                let local = ((y - ry0) * (rx1 - rx0) + (x - rx0)) as usize;
                let merged = ((y - y0) as usize) * w + (x - x0) as usize;
                (local, merged)
            })
        })
    };
    for (k, (r, cols)) in renders.iter().zip(&columns).enumerate() {
        for (j, i) in pixels(r) {
            if covered[i] == 0 {
                only[i] = (k, j);
            }
            covered[i] += 1;
            let n = count(cols, j);
            total[i] += n;
            for (sum, col) in sums.iter_mut().zip(cols) {
                sum[i] += n * f64::from(col[j]);
            }
            y_sum[i] += n * luminance(cols, j);
        }
    }
    let gaps = covered.iter().filter(|&&c| c == 0).count();
    if let Some(g) = covered.iter().position(|&c| c == 0) {
        return Err(format!(
            "no input covers {gaps} of the {npx} pixels of the merged window [{x0}, {y0}, {x1}, \
             {y1}), the first at ({}, {}): a crop is missing",
            x0 as usize + g % w,
            y0 as usize + g / w
        ));
    }
    // Pass 2: each input's sample variance and the spread of its mean about the merged one.
    let mut squares = vec![0.0f64; npx];
    if let Some(v) = variance_at {
        for (r, cols) in renders.iter().zip(&columns) {
            for (j, i) in pixels(r) {
                let mean = y_sum[i] / total[i].max(1.0);
                let vk = f64::from(cols[v][j]);
                squares[i] += group_squares(count(cols, j), luminance(cols, j), vk, mean);
            }
        }
    }
    let channels = first
        .channels
        .iter()
        .enumerate()
        .map(|(c, ch)| {
            let values = (0..npx)
                .map(|i| {
                    let (k, j) = only[i];
                    let n = total[i];
                    if covered[i] == 1 {
                        columns[k][c][j]
                    } else if Some(c) == samples_at {
                        n as f32
                    } else if Some(c) == variance_at {
                        variance_of_mean(squares[i], n) as f32
                    } else if n > 0.0 {
                        (sums[c][i] / n) as f32
                    } else {
                        0.0
                    }
                })
                .collect();
            ExrChannel::new(&ch.name, values, ch.half)
        })
        .collect();
    let mut seeds: Vec<&str> = parts.iter().flatten().map(|p| p.seed.as_str()).collect();
    seeds.sort();
    seeds.dedup();
    let spp = spp_range(total.iter().map(|&n| n as u32));
    Ok(Merged {
        layer: ExrLayer {
            size: [w as u32, h as u32],
            origin: [x0, y0],
            full: first.full,
            channels,
            settings: Some(merged_settings(renders, &parts, [x0, y0, x1, y1])),
            camera: first.camera,
            compression: value_at(&first.shot, "output.compression")
                .and_then(|v| v.as_str())
                .and_then(ExrCompression::from_name)
                .unwrap_or_default(),
        },
        seeds: seeds.len(),
        spp,
        colorspace,
        exposure: value_at(&first.shot, "output.exposure")
            .and_then(|v| v.as_float())
            .unwrap_or(0.0) as f32,
        transparent: value_at(&first.shot, "environment.visible_to_camera")
            .and_then(|v| v.as_bool())
            == Some(false),
        warnings: if adaptive_crops_meet(renders) {
            vec![
                "crops of an adaptive render (render.noise_threshold > 0) are merged: \
                  adaptive sampling decides on 3 × 3 neighbourhoods, which each crop cut at \
                  its border, so the merged frame is not the full render and may show where \
                  the crops meet"
                    .to_string(),
            ]
        } else {
            Vec::new()
        },
    })
}

/// About the most memory, in bytes, that merging renders holds: every input read
/// (`inputs`, [`crate::rendered::decoded_bytes`]), and six full frames of the channels
/// (`frame`) for the merged channels, the sums they are pooled from and the writer's
/// buffers. Measured on merges of one to three 1600 × 1600 renders of 10 channels (102 MB
/// each read): a peak resident size of 548, 650 and 850 MB, against the 716, 819 and 921 MB
/// this gives.
pub fn bytes_to_merge(inputs: &[u64], frame: u64) -> u64 {
    inputs.iter().sum::<u64>() + 6 * frame
}

/// How many of `inputs` (their bytes once read) fit in `free` bytes beside a merge's own
/// `frame`s ([`bytes_to_merge`]) at a time, the largest first: 0 when not even one does.
pub fn inputs_that_fit(inputs: &[u64], frame: u64, free: u64) -> usize {
    let mut sizes = inputs.to_vec();
    sizes.sort_unstable_by(|a, b| b.cmp(a));
    let mut left = free.saturating_sub(6 * frame);
    sizes
        .iter()
        .take_while(|&&b| {
            let fits = b <= left;
            left = left.saturating_sub(b);
            fits
        })
        .count()
}

/// The merged EXR's `plume/shot`: the first input's settings with the merged window as its
/// crop (none for the whole frame), after comment lines that list what was merged: every
/// render at the bottom, a merged input's own parts in its place ([`Render::parts`]).
fn merged_settings(renders: &[Render], parts: &[Vec<Part>], window: [u32; 4]) -> String {
    let mut shot = renders[0].shot.clone();
    if let Some(toml::Value::Table(camera)) = shot.get_mut("camera") {
        if window == [0, 0, renders[0].full[0], renders[0].full[1]] {
            camera.remove("crop");
        } else {
            camera.insert(
                "crop".into(),
                toml::Value::Array(window.map(|v| toml::Value::from(i64::from(v))).into()),
            );
        }
    }
    let all: Vec<&Part> = parts.iter().flatten().collect();
    let mut text = format!("{MERGE_HEADER}{} renders:\n", all.len());
    for p in all {
        text += &p.line();
    }
    text + &toml::to_string(&shot).unwrap_or_default()
}

impl Merged {
    /// The film of the merged colour and alpha, for the sRGB PNG preview `plume render`
    /// writes ([`Film::write_png`] with [`Merged::exposure`]).
    pub fn preview(&self) -> Result<Film, String> {
        let l = &self.layer;
        let [x0, y0] = l.origin;
        let mut film = Film::window(l.full, [x0, y0, x0 + l.size[0], y0 + l.size[1]]);
        let to_xyz = self.colorspace.to_xyz_matrix();
        let channel = |n: &str| l.channels.iter().find(|c| c.name == n).map(|c| &c.values);
        let (Some(r), Some(g), Some(b)) = (channel("R"), channel("G"), channel("B")) else {
            return Err("the merged render has no R, G and B to preview".into());
        };
        let alpha = channel("A");
        for i in 0..film.xyz.len() {
            let rgb = glam::DVec3::new(r[i].into(), g[i].into(), b[i].into());
            film.xyz[i] = (to_xyz * rgb).to_array();
            film.samples[i] = 1;
            film.transmittance[i] = alpha.map_or(0.0, |a| 1.0 - f64::from(a[i]));
        }
        film.transparent = self.transparent;
        Ok(film)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mean and the variance of the mean of `x`, as a film reports them.
    fn group(x: &[f64]) -> (f64, f64, f64) {
        let n = x.len() as f64;
        let m = x.iter().sum::<f64>() / n;
        let s2 = if n < 2.0 {
            0.0
        } else {
            x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0)
        };
        (n, m, s2 / n)
    }

    #[test]
    fn a_merge_needs_its_inputs_and_six_frames_and_says_how_many_fit() {
        let mb = 1_000_000u64;
        assert_eq!(bytes_to_merge(&[102 * mb; 3], 102 * mb), 918 * mb);
        // 1 GB free beside six frames of 100 MB: four inputs of 100 MB fit, not five.
        assert_eq!(inputs_that_fit(&[100 * mb; 8], 100 * mb, 1000 * mb), 4);
        assert_eq!(inputs_that_fit(&[100 * mb; 2], 100 * mb, 1000 * mb), 2);
        assert_eq!(inputs_that_fit(&[100 * mb; 2], 200 * mb, 1000 * mb), 0);
        // The largest first: a 300 MB input and three of 50 leave no room for the last.
        assert_eq!(
            inputs_that_fit(&[50 * mb, 300 * mb, 50 * mb, 50 * mb], 0, 420 * mb),
            3
        );
    }

    #[test]
    fn pooled_variance_is_the_variance_of_the_mean_of_all_samples() {
        // Groups of 1, 2, 7 and 16 samples of a skewed variable, with different means.
        let mut rng = integrator::rng::Pcg32::new(7, 3);
        let groups: Vec<Vec<f64>> = [1usize, 2, 7, 16]
            .iter()
            .enumerate()
            .map(|(k, &n)| {
                (0..n)
                    .map(|_| (k as f64) + f64::from(rng.next_f32()).powi(3) * 10.0)
                    .collect()
            })
            .collect();
        let all: Vec<f64> = groups.iter().flatten().copied().collect();
        let direct = group(&all).2;
        let pooled = pooled_variance(&groups.iter().map(|g| group(g)).collect::<Vec<_>>());
        assert!(
            (pooled - direct).abs() <= 1e-12 * direct,
            "{pooled} vs {direct}"
        );
        // One group is its own variance; no samples or one give 0.
        assert_eq!(pooled_variance(&[group(&groups[3])]), group(&groups[3]).2);
        assert_eq!(pooled_variance(&[group(&groups[0])]), 0.0);
        assert_eq!(pooled_variance(&[]), 0.0);
    }

    #[test]
    fn shots_differ_only_outside_the_free_keys() {
        let a: toml::Table = "[render]\nseed = 1\nspp = 8\n[camera]\ncrop = [0, 0, 4, 4]\nfov = 30.0\n[medium]\nsigma_t = 60.0"
            .parse()
            .expect("toml");
        let b: toml::Table = "[render]\nseed = 2\nspp = 16\ntime_limit = 3.0\n[camera]\nfov = 30.0\n[medium]\nsigma_t = 60.0"
            .parse()
            .expect("toml");
        assert_eq!(first_difference(&a, &b, ""), None);
        let c: toml::Table = "[render]\nseed = 1\n[camera]\nfov = 30.0\n[medium]\nsigma_t = 40.0"
            .parse()
            .expect("toml");
        let d = first_difference(&a, &c, "").expect("a difference");
        assert_eq!(
            (d.0.as_str(), d.1, d.2),
            (
                "medium.sigma_t",
                Some(toml::Value::Float(60.0)),
                Some(toml::Value::Float(40.0))
            )
        );
    }

    #[test]
    fn a_colour_read_back_goes_to_the_xyz_it_came_from() {
        for space in [ColorSpace::LinearSrgb, ColorSpace::AcesCg] {
            let xyz = [0.3f32, 0.5, 0.2];
            let back =
                space.to_xyz_matrix() * glam::DVec3::from(space.from_xyz(xyz).map(f64::from));
            for c in 0..3 {
                assert!(
                    (back[c] - f64::from(xyz[c])).abs() < 1e-6,
                    "{space:?}: {back}"
                );
            }
        }
    }
}
