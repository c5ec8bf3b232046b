//! Adaptive sampling: every pixel takes `min_spp` samples, then further passes sample only
//! the pixels whose estimated error is still above a threshold, so the render's samples go
//! where the noise is (the flames' dim halo, thin smoke edges) rather than to sky pixels and
//! converged cores.
//!
//! The error of a pixel is the standard error of its mean luminance Y (the sample variance
//! over the count, [`Film::mean_y_variance`]) carried to the sRGB-encoded value by the
//! transfer curve's slope at the pixel's mean: the noise a viewer sees in the preview at
//! exposure 0, in units of the encoded value (0.01 ≈ 2.5 of 255 code values at one standard
//! error). Linear radiance errors would spend every sample on the brightest flame; relative
//! errors would spend them on near-black pixels; the encoded value weighs them as the eye
//! does.
//!
//! A pixel stops on its own estimate, so a pixel whose first samples happened to miss a rare
//! bright contribution stops early with a mean that is low: adaptive sampling is
//! consistent, not unbiased. `min_spp` bounds how often that happens; `plume bench
//! adaptive` measures the net effect against a reference.

use std::time::{Duration, Instant};

use volume_core::walk::MajorantWalk;

use crate::film::Film;
use crate::render::{render_pass, Checkpoints, Scene, SceneError, Settings, Stats};

/// Adaptive sampling's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adaptive {
    /// The target error of each pixel: the standard error of its sRGB-encoded luminance.
    pub threshold: f32,
    /// Samples every pixel takes before its error estimate is trusted (at least 2).
    pub min_spp: u32,
}

impl Adaptive {
    /// Samples an unconverged pixel takes in each pass after the first: a quarter of
    /// `min_spp`, so a pixel's estimate is re-read after every quarter of its first count.
    pub fn step(&self) -> u32 {
        (self.min_spp / 4).max(1)
    }
}

/// What an adaptive render did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveReport {
    pub passes: u32,
    /// The threshold reached at the end (under a time budget it halves each time every
    /// pixel meets it).
    pub threshold: f32,
    /// Pixels whose error was still above the final threshold.
    pub unconverged: usize,
}

/// The slope of the sRGB transfer curve at `y`.
pub fn srgb_slope(y: f64) -> f64 {
    if y <= 0.003_130_8 {
        12.92
    } else {
        1.055 / 2.4 * y.powf(1.0 / 2.4 - 1.0)
    }
}

/// Pixel `i`'s error: the standard error of its mean luminance in sRGB-encoded units.
pub fn pixel_error(film: &Film, i: usize) -> f64 {
    let n = f64::from(film.samples[i].max(1));
    let mean = (film.xyz[i][1] / n).max(0.0);
    film.mean_y_variance(i).sqrt() * srgb_slope(mean)
}

/// Each pixel's error as the decision reads it: the mean of [`pixel_error`] over the pixel's
/// 3 × 3 neighbourhood (clipped at the film's edges). One pixel's estimate from a few
/// samples is itself noisy (and with heavy tails often too low); the neighbours' share the
/// pixel's noise level but not its samples, so the decision rests on nine estimates, of
/// which one is correlated with the pixel's own mean: the stopping bias shrinks with it.
pub fn neighbourhood_error(film: &Film) -> Vec<f64> {
    let (w, h) = (film.width as usize, film.height as usize);
    let e: Vec<f64> = (0..w * h).map(|i| pixel_error(film, i)).collect();
    let mut out = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let (mut sum, mut n) = (0.0, 0.0);
            for yy in y.saturating_sub(1)..(y + 2).min(h) {
                for xx in x.saturating_sub(1)..(x + 2).min(w) {
                    sum += e[yy * w + xx];
                    n += 1.0;
                }
            }
            out[y * w + x] = sum / n;
        }
    }
    out
}

/// Renders `scene` adaptively. Without `limit`: a first pass of `min_spp` samples in every
/// pixel, then passes of [`Adaptive::step`] samples in each pixel whose error exceeds the
/// threshold and that has room for them under `settings.spp`, until none is left. With
/// `limit`: passes until the time would be exceeded (`settings.spp` does not cap a pixel),
/// the threshold halving whenever fewer than 1 pixel in 20 exceeds it, so the whole budget
/// is spent where the error is largest. `progress` gets the fraction done (of the pixels converged, or of
/// the time) before each pass and says whether to go on: `false` ends the render there
/// (an interrupt), with the passes done. Each pass draws from its own streams; a pixel's hero wavelengths continue its
/// stratified sequence, so the first pass is exactly a uniform render of `min_spp`.
/// `checkpoints`, when given, get the passes so far between two passes as they fall due.
pub fn render_adaptive<W: MajorantWalk + Sync, const N: usize>(
    scene: &Scene<'_, W>,
    settings: &Settings,
    adaptive: &Adaptive,
    limit: Option<Duration>,
    progress: &dyn Fn(f64) -> bool,
    checkpoints: Option<&Checkpoints<'_>>,
) -> Result<(Film, Stats, AdaptiveReport), SceneError> {
    scene.check()?;
    let start = Instant::now();
    let mut last_checkpoint = start;
    let min_spp = adaptive.min_spp.max(2);
    let first_pass = Settings {
        spp: min_spp,
        ..*settings
    };
    let (mut film, mut stats) =
        render_pass::<W, N>(scene, &first_pass, 0, &|_| Some(0), &|| true, None);
    let step = adaptive.step();
    let later = Settings {
        spp: step,
        ..*settings
    };
    let pixels = film.samples.len();
    let mut threshold = f64::from(adaptive.threshold);
    let mut passes = 1u32;
    // Seconds per path of the last pass: the next pass's time is predicted from it and the
    // number of paths it will trace (later passes sample few pixels, briefly).
    let mut per_path = start.elapsed().as_secs_f64() / stats.paths.max(1) as f64;
    // Which pixels take the next pass.
    let active = |film: &Film, threshold: f64| -> Vec<bool> {
        let error = neighbourhood_error(film);
        (0..pixels)
            .map(|i| {
                let room = limit.is_some() || film.samples[i] + step <= settings.spp;
                room && error[i] > threshold
            })
            .collect()
    };
    let mut next = active(&film, threshold);
    loop {
        let left = next.iter().filter(|&&a| a).count();
        match limit {
            Some(limit) => {
                if !progress(start.elapsed().as_secs_f64() / limit.as_secs_f64()) {
                    break;
                }
                // The threshold halves once fewer than 1 pixel in 20 is above it: waiting
                // for every pixel would leave the budget to the few whose heavy-tailed
                // samples keep their estimates high (a firefly and its neighbours).
                if left * 20 < pixels {
                    threshold *= 0.5;
                    next = active(&film, threshold);
                    continue;
                }
                let predicted = per_path * (left as f64 * f64::from(step));
                if start.elapsed().as_secs_f64() + predicted > limit.as_secs_f64() {
                    break;
                }
            }
            None => {
                if !progress(1.0 - left as f64 / pixels.max(1) as f64) || left == 0 {
                    break;
                }
            }
        }
        if let Some(c) = checkpoints {
            c.offer(&mut last_checkpoint, || film.clone());
        }
        let t = Instant::now();
        let samples = &film.samples;
        let first = |i: usize| next[i].then_some(samples[i]);
        let (f, s) = render_pass::<W, N>(scene, &later, passes, &first, &|| true, None);
        film.add(&f);
        stats.add(&s);
        passes += 1;
        per_path = t.elapsed().as_secs_f64() / s.paths.max(1) as f64;
        next = active(&film, threshold);
    }
    let unconverged = neighbourhood_error(&film)
        .iter()
        .filter(|&&e| e > threshold)
        .count();
    Ok((
        film,
        stats,
        AdaptiveReport {
            passes,
            threshold: threshold as f32,
            unconverged,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::film::srgb_transfer;

    #[test]
    fn the_slope_is_the_transfer_curves_derivative() {
        for y in [0.001, 0.01, 0.1, 0.5, 1.0] {
            let h = 1e-3 * y;
            let numeric = f64::from(srgb_transfer((y + h) as f32) - srgb_transfer((y - h) as f32))
                / (2.0 * h);
            assert!(
                (srgb_slope(y) - numeric).abs() < 2e-3 * srgb_slope(y),
                "{y}: {} vs {numeric}",
                srgb_slope(y)
            );
        }
    }

    #[test]
    fn a_pixels_error_is_its_standard_error_on_the_encoded_scale() {
        // Four samples of Y: 0.1, 0.3, 0.1, 0.3: mean 0.2, sample variance 1/75.
        let mut f = Film::new(1, 1);
        f.samples[0] = 4;
        f.xyz[0] = [0.0, 0.8, 0.0];
        f.y_squared[0] = 2.0 * 0.01 + 2.0 * 0.09;
        let var = (0.2f64 - 0.16) / 3.0;
        assert!((f.mean_y_variance(0) - var / 4.0).abs() < 1e-12);
        let want = (var / 4.0).sqrt() * srgb_slope(0.2);
        assert!((pixel_error(&f, 0) - want).abs() < 1e-12);
    }
}
