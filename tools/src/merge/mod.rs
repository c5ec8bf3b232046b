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

use integrator::film::{ColorSpace, ExrChannel, ExrCompression, ExrLayer, Preview};

pub use crate::rendered::Render;
use crate::rendered::{spp_range, value_at, Part, MERGE_HEADER};

mod deep;
pub use deep::MergedDeep;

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
/// `variance` AOV holds): the sample variance about the overall mean, over `N`, the groups
/// added one at a time ([`Pooled::add`]), as [`Plan::merge`] adds its inputs. 0 below two
/// samples, as the film gives.
pub fn pooled_variance(groups: &[(f64, f64, f64)]) -> f64 {
    let mut p = Pooled::default();
    for &(nk, mk, vk) in groups {
        p.add(nk, mk, vk);
    }
    p.variance_of_mean()
}

/// Samples pooled from groups, one group at a time: their count `n`, mean and sum of
/// squared deviations about that mean.
#[derive(Debug, Clone, Copy, Default)]
struct Pooled {
    n: f64,
    mean: f64,
    squares: f64,
}

impl Pooled {
    /// Adds a group of `nk` samples with mean `mk` and variance of the mean `vk` (its sum of
    /// squares `(nₖ − 1) sₖ²`, `sₖ² = nₖ vₖ`): the pairwise update of Chan, Golub & LeVeque
    /// (1979, "Updating formulae and a pairwise algorithm for computing sample variances",
    /// eq. 2.1), `S = S₁ + S₂ + δ² n₁ n₂ / (n₁ + n₂)` with `δ` the difference of the means.
    fn add(&mut self, nk: f64, mk: f64, vk: f64) {
        if nk <= 0.0 {
            return;
        }
        let n = self.n + nk;
        let delta = mk - self.mean;
        self.squares += (nk - 1.0).max(0.0) * vk * nk + delta * delta * self.n * nk / n;
        self.mean += delta * nk / n;
        self.n = n;
    }

    /// The variance of the mean of the samples pooled (0 below two).
    fn variance_of_mean(&self) -> f64 {
        if self.n < 2.0 {
            0.0
        } else {
            self.squares / (self.n - 1.0) / self.n
        }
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

/// A merge of renders checked and laid out from their headers alone: what would make a
/// wrong image is refused, and the pixels no input covers, before any input is read whole.
/// [`Plan::bytes`] is what merging will hold; [`Plan::merge`] reads the inputs one at a
/// time.
pub struct Plan<'r> {
    renders: &'r [Render],
    parts: Vec<Vec<Part>>,
    /// The merged data window `[x0, y0, x1, y1)`.
    window: [u32; 4],
    /// How many inputs cover each merged pixel.
    coverage: Coverage,
}

/// What a merge holds besides its pixels: the process and its libraries, its threads, and
/// the reader's and writer's buffers (30–35 MB measured on 1600 × 1600 merges).
pub const PROCESS_BYTES: u64 = 64 << 20;

/// The slot of a pixel one input alone covers: it keeps that input's values.
const ONE: u32 = u32::MAX;

/// Plans the merge of `renders` (at least one, read by [`Render::read_header`]), or says
/// why they cannot be merged.
pub fn plan(renders: &[Render]) -> Result<Plan<'_>, String> {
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
    let npx = (x1 - x0) as usize * (y1 - y0) as usize;
    // How many inputs cover each pixel, from their windows alone (nothing a pixel is
    // held before the memory check).
    let coverage = Coverage::of(renders.iter().map(Render::window), [x0, y0, x1, y1]);
    let (gaps, first_gap) = coverage.gaps();
    if let Some([gx, gy]) = first_gap {
        return Err(format!(
            "no input covers {gaps} of the {npx} pixels of the merged window [{x0}, {y0}, {x1}, \
             {y1}), the first at ({gx}, {gy}): a crop is missing"
        ));
    }
    let shared = coverage.shared();
    if shared >= ONE as usize {
        // Slots are 32-bit (plume renders at most 16384 x 16384 pixels a frame).
        return Err(format!(
            "{shared} pixels of the merged window [{x0}, {y0}, {x1}, {y1}) are shared by two \
             or more inputs: plume merges at most {} (merge each crop's renders apart)",
            ONE - 1
        ));
    }
    Ok(Plan {
        renders,
        parts,
        window: [x0, y0, x1, y1],
        coverage,
    })
}

/// How many of some windows cover each pixel of the box around them, cell by cell of the
/// grid their edges cut the box into (a cell's pixels are covered alike): as many cells as
/// edges squared, however many pixels, so a merge's plan holds nothing a pixel.
struct Coverage {
    /// The cells' edges, increasing, from the box's first to its last.
    xs: Vec<u32>,
    ys: Vec<u32>,
    /// Per cell, row by row: how many windows cover it.
    counts: Vec<u32>,
}

impl Coverage {
    /// The coverage of the box `[x0, y0, x1, y1)` by `windows` (within it): a 2-D
    /// difference array over the cells, summed.
    fn of(windows: impl Iterator<Item = [u32; 4]> + Clone, [x0, y0, x1, y1]: [u32; 4]) -> Self {
        let edges = |lo: u32, hi: u32, pick: fn(&[u32; 4]) -> [u32; 2]| {
            let mut e: Vec<u32> = windows.clone().flat_map(|w| pick(&w)).collect();
            e.extend([lo, hi]);
            e.sort_unstable();
            e.dedup();
            e
        };
        let xs = edges(x0, x1, |w| [w[0], w[2]]);
        let ys = edges(y0, y1, |w| [w[1], w[3]]);
        let (nx, ny) = (xs.len() - 1, ys.len() - 1);
        let at = |e: &[u32], v: u32| e.partition_point(|&x| x < v);
        let mut diff = vec![0i64; (nx + 1) * (ny + 1)];
        for [a, b, c, d] in windows {
            let (i0, i1, j0, j1) = (at(&xs, a), at(&xs, c), at(&ys, b), at(&ys, d));
            diff[j0 * (nx + 1) + i0] += 1;
            diff[j0 * (nx + 1) + i1] -= 1;
            diff[j1 * (nx + 1) + i0] -= 1;
            diff[j1 * (nx + 1) + i1] += 1;
        }
        for j in 0..=ny {
            for i in 1..=nx {
                diff[j * (nx + 1) + i] += diff[j * (nx + 1) + i - 1];
            }
        }
        for j in 1..=ny {
            for i in 0..=nx {
                diff[j * (nx + 1) + i] += diff[(j - 1) * (nx + 1) + i];
            }
        }
        let counts = (0..ny)
            .flat_map(|j| (0..nx).map(move |i| (j, i)))
            .map(|(j, i)| diff[j * (nx + 1) + i].max(0) as u32)
            .collect();
        Coverage { xs, ys, counts }
    }

    /// Each cell as its pixels `[x0, y0, x1, y1)` and how many windows cover it, row by row.
    fn cells(&self) -> impl Iterator<Item = ([u32; 4], u32)> + Clone + '_ {
        let nx = self.xs.len() - 1;
        self.counts.iter().enumerate().map(move |(k, &n)| {
            let (i, j) = (k % nx, k / nx);
            ([self.xs[i], self.ys[j], self.xs[i + 1], self.ys[j + 1]], n)
        })
    }

    /// The pixels no window covers, and the first of them in row order.
    fn gaps(&self) -> (u64, Option<[u32; 2]>) {
        let area = |[a, b, c, d]: [u32; 4]| u64::from(c - a) * u64::from(d - b);
        let empty = || self.cells().filter(|&(_, n)| n == 0);
        let count = empty().map(|(w, _)| area(w)).sum();
        // Cells run row band by row band, each band left to right: the first empty cell
        // holds the first pixel in row order.
        (count, empty().map(|(w, _)| [w[0], w[1]]).next())
    }

    /// The pixels two or more windows cover.
    fn shared(&self) -> usize {
        self.cells()
            .filter(|&(_, n)| n >= 2)
            .map(|([a, b, c, d], _)| (c - a) as usize * (d - b) as usize)
            .sum()
    }

    /// Per pixel of the box, row by row: its slot among the pixels two or more windows
    /// cover, in row order, or [`ONE`].
    fn slots(&self) -> Vec<u32> {
        let (x0, x1) = (self.xs[0], self.xs[self.xs.len() - 1]);
        let (y0, y1) = (self.ys[0], self.ys[self.ys.len() - 1]);
        let w = (x1 - x0) as usize;
        let mut slots = vec![ONE; w * (y1 - y0) as usize];
        let nx = self.xs.len() - 1;
        let mut next = 0u32;
        for y in y0..y1 {
            let j = self.ys.partition_point(|&v| v <= y) - 1;
            for i in 0..nx {
                if self.counts[j * nx + i] < 2 {
                    continue;
                }
                let row = (y - y0) as usize * w;
                for x in self.xs[i]..self.xs[i + 1] {
                    slots[row + (x - x0) as usize] = next;
                    next = next.saturating_add(1);
                }
            }
        }
        slots
    }
}

/// Each pixel of the data window `of` as its index in that window and in the merged
/// window `into` (which holds it).
fn pixels_of(of: [u32; 4], into: [u32; 4]) -> impl Iterator<Item = (usize, usize)> {
    let ([rx0, ry0, rx1, ry1], [x0, y0, x1, _]) = (of, into);
    let w = (x1 - x0) as usize;
    (ry0..ry1).flat_map(move |y| {
        (rx0..rx1).map(move |x| {
            let local = ((y - ry0) * (rx1 - rx0) + (x - rx0)) as usize;
            let merged = ((y - y0) as usize) * w + (x - x0) as usize;
            (local, merged)
        })
    })
}

impl Plan<'_> {
    /// About the most memory, in bytes, that [`Plan::merge`] and writing its result hold,
    /// with or without a `preview` (the PNG's pixels): while merging, the largest input's
    /// pixels once read (the inputs are read one at a time), the merged channels (4 bytes a
    /// value), a slot a pixel, and for each pixel two or more inputs cover the sums it is
    /// pooled from (8 bytes a channel and 24 for its variance); then, the sums let go, the
    /// merged channels, the writer's half floats and the preview's film and 8-bit RGBA;
    /// and [`PROCESS_BYTES`] throughout. Measured against peak resident sizes in
    /// BENCHMARKS.md.
    pub fn bytes(&self, preview: bool) -> u64 {
        let channels = self.renders[0].channels.len() as u64;
        let halves = self.renders[0].channels.iter().filter(|c| c.half).count() as u64;
        let largest = self
            .renders
            .iter()
            .map(|r| u64::from(r.size[0]) * u64::from(r.size[1]))
            .max()
            .unwrap_or(0);
        let [x0, y0, x1, y1] = self.window;
        let npx = u64::from(x1 - x0) * u64::from(y1 - y0);
        let merged = npx * (channels * 4 + 4);
        let shared = self.shared() as u64;
        let merging = largest * channels * 4 + merged + shared * (channels * 8 + 24);
        let png = if preview { (16 + 4) * npx } else { 0 };
        let writing = merged + npx * halves * 2 + png;
        merging.max(writing) + PROCESS_BYTES
    }

    /// The pixels two or more inputs cover (they are pooled; the rest keep their input's
    /// values bit for bit).
    pub fn shared(&self) -> usize {
        self.coverage.shared()
    }

    /// The merged data window `[x0, y0, x1, y1)`.
    pub fn window(&self) -> [u32; 4] {
        self.window
    }

    /// Merges the inputs, reading each one's pixels with `pixels` one at a time and adding
    /// them in: what [`Render::pixels`] gives, which has checked them against the header
    /// (every channel the plan compared, each of the window's size).
    pub fn merge(
        self,
        mut pixels: impl FnMut(&Render) -> Result<Vec<ExrChannel>, String>,
    ) -> Result<Merged, String> {
        let shared = self.shared();
        let Plan {
            renders,
            parts,
            window,
            coverage,
        } = self;
        // Per merged pixel: its slot among the pixels two or more inputs cover (whose sums
        // are kept), or ONE for a pixel one input alone covers.
        let slots = coverage.slots();
        drop(coverage);
        let first = &renders[0];
        let [x0, y0, x1, y1] = window;
        let (w, h) = ((x1 - x0) as usize, (y1 - y0) as usize);
        let colorspace = value_at(&first.shot, "output.colorspace")
            .and_then(|v| v.as_str())
            .and_then(ColorSpace::from_name)
            .unwrap_or_default();
        let y_row = colorspace.to_xyz_matrix().row(1);
        let names: Vec<&str> = first.channels.iter().map(|c| c.name.as_str()).collect();
        let index = |n: &str| names.iter().position(|&c| c == n);
        let (samples_at, variance_at) = (index("samples"), index("variance"));
        let rgb_at = [index("R"), index("G"), index("B")];
        // The merged channels: a pixel one input covers gets its values as they are.
        let mut out = vec![vec![0.0f32; w * h]; names.len()];
        // Per shared pixel: each channel's count-weighted sum, and the pooled luminance.
        let mut sums = vec![0.0f64; shared * names.len()];
        let mut pooled = vec![Pooled::default(); shared];
        // The inputs an interrupt cut short: some of their pixels have no samples.
        let mut cut = Vec::new();
        for r in renders {
            let mut cols = pixels(r)?;
            // The layouts are the same (planned); put this input's channels in the first's
            // order.
            cols.sort_by_key(|c| index(&c.name));
            if samples_at.is_some_and(|c| cols[c].values.contains(&0.0)) {
                cut.push(r.path.display().to_string());
            }
            let at = |c: Option<usize>, j: usize| c.map_or(0.0, |c| f64::from(cols[c].values[j]));
            for (j, i) in pixels_of(r.window(), window) {
                let slot = slots[i];
                if slot == ONE {
                    for (o, c) in out.iter_mut().zip(&cols) {
                        o[i] = c.values[j];
                    }
                    continue;
                }
                let s = slot as usize;
                let n = at(samples_at, j);
                for (sum, c) in sums[s * names.len()..(s + 1) * names.len()]
                    .iter_mut()
                    .zip(&cols)
                {
                    *sum += n * f64::from(c.values[j]);
                }
                let y = y_row.dot(glam::DVec3::new(
                    at(rgb_at[0], j),
                    at(rgb_at[1], j),
                    at(rgb_at[2], j),
                ));
                pooled[s].add(n, y, at(variance_at, j));
            }
        }
        for (i, &slot) in slots.iter().enumerate() {
            if slot == ONE {
                continue;
            }
            let s = slot as usize;
            let p = pooled[s];
            for (c, o) in out.iter_mut().enumerate() {
                o[i] = if Some(c) == samples_at {
                    p.n as f32
                } else if Some(c) == variance_at {
                    p.variance_of_mean() as f32
                } else if p.n > 0.0 {
                    (sums[s * names.len() + c] / p.n) as f32
                } else {
                    0.0
                };
            }
        }
        drop((sums, pooled));
        let spp = samples_at.map_or((0, 0), |c| spp_range(out[c].iter().map(|&n| n as u32)));
        // Holes: pixels no input rendered (an interrupt cut every render that covers them).
        let holes = samples_at.map_or(0, |c| out[c].iter().filter(|&&n| n == 0.0).count());
        let channels = first
            .channels
            .iter()
            .zip(out)
            .map(|(ch, values)| ExrChannel::new(&ch.name, values, ch.half))
            .collect();
        let mut seeds: Vec<&str> = parts.iter().flatten().map(|p| p.seed.as_str()).collect();
        seeds.sort();
        seeds.dedup();
        Ok(Merged {
            layer: ExrLayer {
                size: [w as u32, h as u32],
                origin: [x0, y0],
                full: first.full,
                channels,
                settings: Some(merged_settings(renders, &parts, window)),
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
            warnings: merge_warnings(renders, holes, w * h, &cut),
        })
    }
}

/// What the merge tells of its result: crops of an adaptive render, which do not make the
/// full render, and `holes` of the merged `pixels` without samples (`cut`: the inputs with
/// some).
fn merge_warnings(renders: &[Render], holes: usize, pixels: usize, cut: &[String]) -> Vec<String> {
    let mut warnings = Vec::new();
    if adaptive_crops_meet(renders) {
        warnings.push(
            "crops of an adaptive render (render.noise_threshold > 0) are merged: adaptive \
             sampling decides on 3 × 3 neighbourhoods, which each crop cut at its border, so \
             the merged frame is not the full render and may show where the crops meet"
                .to_string(),
        );
    }
    if holes > 0 {
        warnings.push(format!(
            "{holes} of {pixels} merged pixels have no samples (0 samples, alpha 0): no input \
             rendered them, as an interrupt cut {} short; plume render --skip-rendered \
             finishes a cut render, to merge again",
            cut.join(", ")
        ));
    }
    warnings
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
    /// The merged colour and alpha as the sRGB PNG preview `plume render` writes
    /// ([`Preview::write_png`] with [`Merged::exposure`]).
    pub fn preview(&self) -> Result<Preview, String> {
        let l = &self.layer;
        let channel = |n: &str| {
            l.channels
                .iter()
                .find(|c| c.name == n)
                .map(|c| &c.values[..])
        };
        let (Some(r), Some(g), Some(b)) = (channel("R"), channel("G"), channel("B")) else {
            return Err("the merged render has no R, G and B to preview".into());
        };
        Ok(Preview::of_exr(
            l.size,
            self.transparent,
            self.colorspace,
            [r, g, b],
            channel("A"),
        ))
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
    fn coverage_from_window_edges_is_the_count_pixel_by_pixel() {
        // Random windows in a 23 x 17 box (gaps, overlaps, shared edges), against counting
        // every pixel.
        let mut rng = integrator::rng::Pcg32::new(11, 5);
        let mut pick = |n: u32| (rng.next_f32() * n as f32) as u32 % n;
        let bbox = [2u32, 3, 25, 20];
        for _ in 0..200 {
            let k = 1 + pick(5) as usize;
            let mut windows: Vec<[u32; 4]> = (0..k)
                .map(|_| {
                    let (a, b) = (2 + pick(23), 2 + pick(23));
                    let (c, d) = (3 + pick(17), 3 + pick(17));
                    [a.min(b), c.min(d), a.max(b) + 1, c.max(d) + 1]
                })
                .collect();
            windows.push([2, 3, 3, 4]);
            windows.push([24, 19, 25, 20]);
            let cov = Coverage::of(windows.iter().copied(), bbox);
            let mut count = Vec::new();
            for y in bbox[1]..bbox[3] {
                for x in bbox[0]..bbox[2] {
                    let inside = |w: &&[u32; 4]| w[0] <= x && x < w[2] && w[1] <= y && y < w[3];
                    count.push((x, y, windows.iter().filter(inside).count()));
                }
            }
            let empty: Vec<_> = count.iter().filter(|c| c.2 == 0).collect();
            let (gaps, first) = cov.gaps();
            assert_eq!(gaps, empty.len() as u64, "{windows:?}");
            assert_eq!(first, empty.first().map(|c| [c.0, c.1]), "{windows:?}");
            let shared: Vec<bool> = count.iter().map(|c| c.2 >= 2).collect();
            assert_eq!(cov.shared(), shared.iter().filter(|&&s| s).count());
            // Slots number the shared pixels in row order.
            let mut next = 0;
            for (slot, s) in cov.slots().into_iter().zip(shared) {
                if s {
                    assert_eq!(slot, next);
                    next += 1;
                } else {
                    assert_eq!(slot, ONE);
                }
            }
        }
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
