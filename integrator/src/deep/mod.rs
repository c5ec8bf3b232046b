//! Deep output: each pixel's light and opacity by the camera depth at which they leave the
//! camera ray, for deep compositing (OpenEXR deep images, as "Interpreting OpenEXR Deep
//! Pixels" defines them: samples front to back, each with premultiplied colour, an alpha
//! and a `Z`..`ZBack` span, flattened by compositing them over one another).
//!
//! The camera's depth range over the volumes is cut into slabs of equal depth
//! ([`DeepSlabs`]). A path's light goes to the slab where it left the camera ray: the
//! emission gathered along the camera ray, and the lights' light sent from an equi-angular
//! point on it, where they were gathered; everything a path carries once it has scattered,
//! at its first vertex. The background the camera sees is in no slab (a deep image holds
//! the volume; the background goes under its flattening). So the slabs' light sums to the
//! flat colour less that background: the deep image flattens to the flat one.
//!
//! A slab's opacity is the camera ray's: `1 − T` at each slab's back, as the path's own
//! transmittance estimate gives it. Forced camera rays ratio-track the camera ray, and each
//! tentative collision's drop of the ratio-tracking weight is opacity there, a whole
//! transmittance curve per path; an analog camera ray's collision is opacity 1 where it
//! happens (delta tracking's collision depth has the law `1 − T(z)`). What a path's
//! estimate leaves unplaced (an absorption whose place a spectral-tracking event does not
//! give, a weighted escape) goes to its first vertex, or without one to the last slab, so
//! that each path's opacity sums to `1 −` its transmittance estimate and the slabs' alpha
//! composites to the flat alpha.

pub mod reach;

use glam::DVec3;
use volume_core::WorldRay;

use crate::camera::Camera;
use crate::spectrum::{Spectrum, XyzWeights};

/// Slabs of camera depth (the distance along the camera's view direction, OpenEXR's camera
/// space `z`) from `near` to `far`, `count` of them, of equal depth. A depth outside goes to
/// the first or the last.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeepSlabs {
    pub near: f32,
    pub far: f32,
    pub count: u32,
}

impl DeepSlabs {
    /// The most slabs a render may ask for (a path marks the slabs it touched in 64 bits).
    pub const MAX: u32 = 64;

    /// `count` slabs over the camera depths of `bounds` (world boxes: the volumes'), in
    /// front of the eye; one unit's depth when nothing lies in front.
    pub fn over(camera: &Camera, bounds: &[(DVec3, DVec3)], count: u32) -> DeepSlabs {
        let (eye, fwd) = (camera.eye(), camera.forward());
        let (mut near, mut far) = (f64::INFINITY, f64::NEG_INFINITY);
        for &(lo, hi) in bounds {
            for p in corners(lo, hi) {
                let z = (p - eye).dot(fwd);
                near = near.min(z);
                far = far.max(z);
            }
        }
        let near = near.max(0.0);
        let (near, far) = if far > near && far.is_finite() {
            (near as f32, far as f32)
        } else {
            (0.0, 1.0)
        };
        DeepSlabs {
            near,
            far,
            count: count.clamp(1, Self::MAX),
        }
    }

    /// The slab of camera depth `z`.
    #[inline]
    pub fn slab(&self, z: f32) -> usize {
        let u = (z - self.near) / (self.far - self.near) * self.count as f32;
        // (NaN goes to the first.)
        (u.max(0.0) as usize).min(self.count as usize - 1)
    }

    /// Slab `i`'s front and back depths.
    pub fn span(&self, i: usize) -> (f32, f32) {
        let d = (self.far - self.near) / self.count as f32;
        (self.near + d * i as f32, self.near + d * (i + 1) as f32)
    }
}

/// The slabs marked in `mask` (bit `i`: slab `i`), front to back.
fn marked(mut mask: u64) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (mask != 0).then(|| {
            let i = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            i
        })
    })
}

/// The eight corners of the box from `lo` to `hi`.
pub fn corners(lo: DVec3, hi: DVec3) -> [DVec3; 8] {
    std::array::from_fn(|c| {
        DVec3::new(
            if c & 1 == 0 { lo.x } else { hi.x },
            if c & 2 == 0 { lo.y } else { hi.y },
            if c & 4 == 0 { lo.z } else { hi.z },
        )
    })
}

/// One path's light and opacity by slab, as it gathers them (a scratch each row reuses for
/// its paths).
pub(crate) struct DeepPath<const N: usize> {
    slabs: DeepSlabs,
    camera: (DVec3, DVec3),
    /// The camera ray's `z` at `t = 0` and per unit `t`.
    z0: f32,
    dz: f32,
    pub(crate) light: Vec<Spectrum<N>>,
    pub(crate) opacity: Vec<f32>,
    /// The slabs touched (bit `i`: slab `i`), which alone need clearing.
    pub(crate) touched: u64,
    /// The slab of the path's first vertex, once it has one.
    first: Option<usize>,
    /// Where on the camera ray the lights' light added now was sent from (an equi-angular
    /// point), before the first vertex; `None`: the background, in no slab.
    at: Option<f32>,
    placed: f32,
}

impl<const N: usize> DeepPath<N> {
    pub(crate) fn new(slabs: DeepSlabs, camera: &Camera) -> Self {
        let n = slabs.count as usize;
        DeepPath {
            slabs,
            camera: (camera.eye(), camera.forward()),
            z0: 0.0,
            dz: 1.0,
            light: vec![[0.0; N]; n],
            opacity: vec![0.0; n],
            touched: 0,
            first: None,
            at: None,
            placed: 0.0,
        }
    }

    /// A new path along camera ray `ray`.
    pub(crate) fn begin(&mut self, ray: &WorldRay) {
        for i in marked(self.touched) {
            self.light[i] = [0.0; N];
            self.opacity[i] = 0.0;
        }
        self.touched = 0;
        let (eye, fwd) = self.camera;
        self.z0 = (ray.origin - eye).dot(fwd) as f32;
        self.dz = ray.dir.dot(fwd) as f32;
        self.first = None;
        self.at = None;
        self.placed = 0.0;
    }

    #[inline]
    fn slab_at(&self, t: f32) -> usize {
        self.slabs.slab(self.z0 + t * self.dz)
    }

    /// Light `k · e` in slab `i`. Nothing is recorded of nothing, here and in
    /// [`Self::gathered`] and [`Self::opaque`]: a slab a path touches holds something, so
    /// that the slabs a pixel can touch are those where the volumes hold something
    /// ([`reach`]), not every slab a walk crosses.
    #[inline]
    fn add(&mut self, i: usize, k: &Spectrum<N>, e: &Spectrum<N>) {
        let v: Spectrum<N> = std::array::from_fn(|j| k[j] * e[j]);
        if v.iter().all(|&x| x == 0.0) {
            return;
        }
        self.touched |= 1 << i;
        for (a, v) in self.light[i].iter_mut().zip(v) {
            *a += v;
        }
    }

    /// Emission `e` gathered at `t` along the camera ray, or once the path has scattered,
    /// sent from its first vertex.
    #[inline]
    pub(crate) fn gathered(&mut self, t: f32, e: &Spectrum<N>) {
        if e.iter().all(|&x| x == 0.0) {
            return;
        }
        let i = self.first.unwrap_or_else(|| self.slab_at(t));
        self.touched |= 1 << i;
        for (a, e) in self.light[i].iter_mut().zip(e) {
            *a += e;
        }
    }

    /// `k · e` of a light's: from the first vertex, from the equi-angular point [`Self::at`]
    /// before it, or (neither) the background, in no slab.
    #[inline]
    pub(crate) fn light(&mut self, k: &Spectrum<N>, e: &Spectrum<N>) {
        if let Some(i) = self.first.or_else(|| self.at.map(|t| self.slab_at(t))) {
            self.add(i, k, e);
        }
    }

    /// The lights' light added from now on comes from the camera ray's point at `t`
    /// (`None`: it is the background).
    pub(crate) fn set_at(&mut self, t: Option<f32>) {
        self.at = t;
    }

    /// Opacity `o` of the camera ray at `t`.
    #[inline]
    pub(crate) fn opaque(&mut self, t: f32, o: f32) {
        if o == 0.0 {
            return;
        }
        let i = self.slab_at(t);
        self.touched |= 1 << i;
        self.opacity[i] += o;
        self.placed += o;
    }

    /// The path's first vertex, at `t` along the camera ray.
    pub(crate) fn first_vertex(&mut self, t: f32) {
        self.first = Some(self.slab_at(t));
    }

    /// The path's end, its camera ray's transmittance estimate `escaped`: the opacity not
    /// yet placed goes to the first vertex, or to the last slab.
    pub(crate) fn finish(&mut self, escaped: f32) {
        let rest = 1.0 - escaped - self.placed;
        if rest != 0.0 && rest.is_finite() {
            let i = self.first.unwrap_or(self.slabs.count as usize - 1);
            self.touched |= 1 << i;
            self.opacity[i] += rest;
            self.placed += rest;
        }
    }
}

/// One slab's sums over a pixel's samples: XYZ and opacity.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DeepBin {
    pub slab: u16,
    pub xyz: [f32; 3],
    pub opacity: f32,
}

/// A pixel's sums by slab while its samples render.
pub(crate) struct DeepPixel {
    xyz: Vec<[f64; 3]>,
    opacity: Vec<f64>,
    touched: u64,
}

impl DeepPixel {
    pub(crate) fn new(slabs: &DeepSlabs) -> Self {
        let n = slabs.count as usize;
        DeepPixel {
            xyz: vec![[0.0; 3]; n],
            opacity: vec![0.0; n],
            touched: 0,
        }
    }

    /// A path's slabs: its opacity always, its light when `finite` (the film's test of the
    /// whole).
    pub(crate) fn add<const N: usize>(&mut self, p: &DeepPath<N>, k: &XyzWeights<N>, finite: bool) {
        self.touched |= p.touched;
        for i in marked(p.touched) {
            self.opacity[i] += f64::from(p.opacity[i]);
            if finite {
                let c = k.xyz(&p.light[i]);
                if c.iter().all(|v| v.is_finite()) {
                    for (a, v) in self.xyz[i].iter_mut().zip(c) {
                        *a += f64::from(v);
                    }
                }
            }
        }
    }

    /// Moves the pixel's slabs into `out` (front to back) and clears it; how many.
    pub(crate) fn drain_into(&mut self, out: &mut Vec<DeepBin>) -> u32 {
        let mut n = 0;
        for i in marked(self.touched) {
            let x = self.xyz[i];
            out.push(DeepBin {
                slab: i as u16,
                xyz: x.map(|v| v as f32),
                opacity: self.opacity[i] as f32,
            });
            self.xyz[i] = [0.0; 3];
            self.opacity[i] = 0.0;
            n += 1;
        }
        self.touched = 0;
        n
    }
}

/// A film's deep part: each pixel's touched slabs' sums, pixel after pixel (rows from the
/// top), front to back.
#[derive(Debug, Clone, PartialEq)]
pub struct DeepFilm {
    pub slabs: DeepSlabs,
    /// Pixel `i`'s slabs are `bins[offsets[i]..offsets[i + 1]]`.
    pub offsets: Vec<u32>,
    pub bins: Vec<DeepBin>,
}

/// The channels of a deep image plume writes, in the order of [`DeepFilm::samples`]' values.
pub const DEEP_CHANNELS: [&str; 6] = ["R", "G", "B", "A", "Z", "ZBack"];

/// A slab's transmittance below which what lies behind it is folded into the sample in
/// front: colour there would be divided by nearly nothing.
const OPAQUE: f64 = 1e-6;

impl DeepFilm {
    /// About the most memory, in bytes, that rendering `pixels` pixels with `slabs` deep
    /// slabs holds beyond the flat film ([`crate::film::Film::bytes_to_render`]): every
    /// slab of every pixel touched (a ray through all of the volumes' depth), its sums
    /// three times over (the rows, the pass and the film added to) and its deep sample
    /// written (6 floats); nothing without slabs.
    pub fn bytes_to_render(pixels: u64, slabs: u32) -> u64 {
        if slabs == 0 {
            return 0;
        }
        Self::bytes_for(pixels, pixels * u64::from(slabs))
    }

    /// [`Self::bytes_to_render`] of `pixels` pixels whose slabs filled are at most `bins`
    /// in all ([`reach::reach`]).
    pub fn bytes_for(pixels: u64, bins: u64) -> u64 {
        let bin = std::mem::size_of::<DeepBin>() as u64;
        4 * pixels + bins * (3 * bin + 24)
    }

    /// An empty deep film of `pixels` pixels.
    pub fn new(slabs: DeepSlabs, pixels: usize) -> Self {
        DeepFilm {
            slabs,
            offsets: vec![0; pixels + 1],
            bins: Vec::new(),
        }
    }

    /// Pixel `i`'s slabs.
    pub fn pixel(&self, i: usize) -> &[DeepBin] {
        &self.bins[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// Adds another deep film's sums of the same pixels (a further pass).
    pub fn add(&mut self, o: &DeepFilm) {
        let pixels = self.offsets.len() - 1;
        let mut bins = Vec::with_capacity(self.bins.len().max(o.bins.len()));
        let mut offsets = Vec::with_capacity(pixels + 1);
        offsets.push(0);
        for i in 0..pixels {
            let (a, b) = (self.pixel(i), o.pixel(i));
            let (mut j, mut k) = (0, 0);
            while j < a.len() || k < b.len() {
                let next = match (a.get(j), b.get(k)) {
                    (Some(x), Some(y)) if x.slab == y.slab => {
                        (j, k) = (j + 1, k + 1);
                        DeepBin {
                            slab: x.slab,
                            xyz: std::array::from_fn(|c| x.xyz[c] + y.xyz[c]),
                            opacity: x.opacity + y.opacity,
                        }
                    }
                    (Some(x), Some(y)) if x.slab < y.slab => {
                        j += 1;
                        *x
                    }
                    (_, Some(y)) => {
                        k += 1;
                        *y
                    }
                    (Some(x), None) => {
                        j += 1;
                        *x
                    }
                    (None, None) => break,
                };
                bins.push(next);
            }
            offsets.push(bins.len() as u32);
        }
        self.bins = bins;
        self.offsets = offsets;
    }

    /// Pixel `i`'s deep samples over `samples` path samples, front to back, each the
    /// [`DEEP_CHANNELS`] `[R, G, B, A, Z, ZBack]` (colour by `rgb` from XYZ, premultiplied:
    /// compositing them front to back gives the pixel's mean), appended to `out`; how many.
    ///
    /// A slab's mean opacity `O_i` (of the pixel's transmittance) becomes the sample's alpha
    /// `α_i = O_i / T_i` with `T_i = 1 − Σ_{j<i} O_j` the transmittance in front of it, and
    /// its mean light `C_i` the colour `C_i / T_i`, so that `Σ_i T_i c_i = Σ_i C_i`. The
    /// running opacity is kept within [0, 1] and never falling (a weight that Russian
    /// roulette raised can make a slab's sum negative). Behind an opaque front (`T_i` below
    /// 10⁻⁶), light goes into the last sample before it. Slabs with neither light nor
    /// opacity are left out.
    pub fn samples(
        &self,
        i: usize,
        samples: u32,
        rgb: impl Fn([f32; 3]) -> [f32; 3],
        out: &mut Vec<f32>,
    ) -> u32 {
        if samples == 0 {
            return 0;
        }
        let n = f64::from(samples);
        let mut shown = 0.0f64;
        let mut written = 0u32;
        // The transmittance in front of the last sample written.
        let mut t_last = 1.0f64;
        for b in self.pixel(i) {
            let t_front = 1.0 - shown;
            let c = rgb(b.xyz.map(|v| (f64::from(v) / n) as f32));
            let reached = (shown + f64::from(b.opacity) / n).clamp(shown, 1.0);
            if t_front < OPAQUE {
                if written > 0 {
                    let at = out.len() - DEEP_CHANNELS.len();
                    for (k, v) in c.iter().enumerate() {
                        out[at + k] += (f64::from(*v) / t_last) as f32;
                    }
                }
                continue;
            }
            let alpha = (reached - shown) / t_front;
            shown = reached;
            if alpha == 0.0 && c.iter().all(|&v| v == 0.0) {
                continue;
            }
            let (z, zb) = self.slabs.span(usize::from(b.slab));
            out.extend(c.map(|v| (f64::from(v) / t_front) as f32));
            out.extend([alpha as f32, z, zb]);
            t_last = t_front;
            written += 1;
        }
        written
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flatten(s: &[f32]) -> [f32; 4] {
        let mut o = [0.0f32; 4];
        for x in s.chunks_exact(6) {
            let t = 1.0 - o[3];
            for c in 0..3 {
                o[c] += t * x[c];
            }
            o[3] += t * x[3];
        }
        o
    }

    #[test]
    fn samples_composite_to_the_sums_and_fold_light_behind_an_opaque_front() {
        let slabs = DeepSlabs {
            near: 1.0,
            far: 5.0,
            count: 4,
        };
        assert_eq!(slabs.slab(0.0), 0);
        assert_eq!(slabs.slab(2.5), 1);
        assert_eq!(slabs.slab(9.0), 3);
        assert_eq!(slabs.span(1), (2.0, 3.0));
        let bin = |slab, y, opacity| DeepBin {
            slab,
            xyz: [0.0, y, 0.0],
            opacity,
        };
        // Over 4 samples: opacity 0.5, then 0.25 more, then light with none, then light
        // behind a front made opaque.
        let film = DeepFilm {
            slabs,
            offsets: vec![0, 3, 5],
            bins: vec![
                bin(0, 0.8, 2.0),
                bin(1, 0.4, 1.0),
                bin(3, 0.2, 0.0),
                bin(0, 0.4, 4.0),
                bin(2, 0.4, 0.0),
            ],
        };
        let y = |x: [f32; 3]| [x[1]; 3];
        let mut out = Vec::new();
        assert_eq!(film.samples(0, 4, y, &mut out), 3);
        let f = flatten(&out);
        assert!(
            (f[1] - 0.35).abs() < 1e-6 && (f[3] - 0.75).abs() < 1e-6,
            "{f:?}"
        );
        assert_eq!(&out[4..6], &[1.0, 2.0]);
        assert_eq!(&out[6 * 2 + 4..6 * 2 + 6], &[4.0, 5.0]);
        let mut out = Vec::new();
        assert_eq!(film.samples(1, 4, y, &mut out), 1);
        let f = flatten(&out);
        assert!((f[1] - 0.2).abs() < 1e-6 && f[3] == 1.0, "{f:?}");
        // A second pass adds slab by slab.
        let mut sum = film.clone();
        sum.add(&film);
        let mut out = Vec::new();
        sum.samples(0, 8, y, &mut out);
        assert!((flatten(&out)[1] - 0.35).abs() < 1e-6);
        assert_eq!(sum.offsets, vec![0, 3, 5]);
    }
}
