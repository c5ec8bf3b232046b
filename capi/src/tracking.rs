//! Free-flight sampling and transmittance for one ray, with random numbers from the host
//! (a callback, called as often as the tracker needs: delta tracking's count is unbounded)
//! or from a seeded PCG32 whose state the host owns.

use integrator::rng::{Pcg32, Random};
use integrator::track::{
    decomposition_tracking_in, delta_tracking_in, hero_ratio_tracking_in,
    residual_ratio_tracking_in, track_length_in, Control, Extinction, Flight, SingleRay,
};

use volume_core::walk::Structure;

use crate::intervals::{mix_of, rays_of, PlumeMix, PlumeRay};
use crate::status::{arg, guard, out, Error, PlumeStatus, Result};
use crate::volume::{volume, PlumeVolume};

/// A host's uniform random number generator: returns a float in [0, 1). Values outside are
/// clamped into it (NaN becomes 0). A call that draws more than 2^24 numbers from it (a
/// constant generator can stall a tracker) stops and returns PLUME_STATUS_INVALID_ARGUMENT.
pub type PlumeRandomFn = Option<unsafe extern "C" fn(user: *mut std::ffi::c_void) -> f32>;

/// Where a tracker's random numbers come from: `callback(user)` when `callback` is set,
/// else the PCG32 generator (O'Neill 2014) whose state is `state` and `increment`, advanced
/// in place (seed it with `plume_random_seed`). The caller owns it; use one per thread.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct PlumeRandom {
    pub callback: PlumeRandomFn,
    pub user: *mut std::ffi::c_void,
    pub state: u64,
    pub increment: u64,
}

/// Draws from a host callback after which a call gives up: a degenerate generator (a
/// constant 0 makes every exponential step 0) must not hang the host.
const HOST_DRAW_LIMIT: u64 = 1 << 24;

/// What a tracker draws from: the callback (with the draws made), or the PCG32 state
/// copied out and back.
enum Source {
    Host {
        f: unsafe extern "C" fn(*mut std::ffi::c_void) -> f32,
        user: *mut std::ffi::c_void,
        draws: u64,
    },
    Pcg(Pcg32),
}

impl Random for Source {
    #[inline]
    fn next_f32(&mut self) -> f32 {
        match self {
            Source::Host { f, user, draws } => {
                *draws += 1;
                if *draws > HOST_DRAW_LIMIT {
                    // The largest step: the tracker leaves the ray quickly; the call
                    // then reports the generator.
                    return 1.0 - f32::EPSILON / 2.0;
                }
                // SAFETY: the host promised a callable function for this `user`.
                let u = unsafe { f(*user) };
                if (0.0..1.0).contains(&u) {
                    u
                } else if u >= 1.0 {
                    1.0 - f32::EPSILON / 2.0
                } else {
                    0.0
                }
            }
            Source::Pcg(p) => p.next_f32(),
        }
    }
}

impl Source {
    fn of(r: &PlumeRandom) -> Source {
        match r.callback {
            Some(f) => Source::Host {
                f,
                user: r.user,
                draws: 0,
            },
            None => Source::Pcg(Pcg32::from_parts(r.state, r.increment)),
        }
    }
    /// Writes the generator's state back; an error if a callback ran past the limit.
    fn store(self, r: &mut PlumeRandom) -> Result<()> {
        match self {
            Source::Pcg(p) => {
                (r.state, r.increment) = p.parts();
                Ok(())
            }
            Source::Host { draws, .. } if draws > HOST_DRAW_LIMIT => Err(Error::invalid(format!(
                "random: the callback gave {HOST_DRAW_LIMIT} numbers without the tracker finishing; is it constant or degenerate?"
            ))),
            Source::Host { .. } => Ok(()),
        }
    }
}

/// Seeds `random` as plume's renderer seeds a pixel: PCG32 with `seed` on stream `stream`
/// (streams are independent); clears any callback.
///
/// # Safety
/// `random` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn plume_random_seed(
    random: *mut PlumeRandom,
    seed: u64,
    stream: u64,
) -> PlumeStatus {
    guard("plume_random_seed", || {
        let r = out(random, "random")?;
        let (state, increment) = Pcg32::new(seed, stream).parts();
        *r = PlumeRandom {
            callback: None,
            user: std::ptr::null_mut(),
            state,
            increment,
        };
        Ok(())
    })
}

/// The next number of `random` in [0, 1) (what the trackers draw), for hosts that share
/// one stream between plume and their own code.
///
/// # Safety
/// `random` is NULL or valid; `out_value` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn plume_random_next(
    random: *mut PlumeRandom,
    out_value: *mut f32,
) -> PlumeStatus {
    guard("plume_random_next", || {
        let r = out(random, "random")?;
        let o = out(out_value, "out_value")?;
        let mut s = Source::of(r);
        *o = s.next_f32();
        s.store(r)
    })
}

/// The medium a tracker sees: extinction `σ_t · (mix.density·density + mix.flame·flame)`
/// per world unit, with `sigma_t` per density unit per world unit (one wavelength: call
/// once per wavelength, or with the maximum over them). The trackers refuse one that makes
/// over 10⁵ collisions a voxel at the volume's peak (`sigma_t` × the mixed channels'
/// largest values × the voxel size), where a flight would not end.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlumeMedium {
    pub sigma_t: f32,
    pub mix: PlumeMix,
}

/// A free-flight sampler.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlumeTracker {
    /// Delta (Woodcock) tracking against the structure's majorants.
    Delta = 0,
    /// Decomposition tracking (Kutz et al. 2017): the minorant as an analytic control,
    /// delta tracking of the residual.
    Decomposition = 1,
}

/// A transmittance estimator.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlumeEstimator {
    /// Ratio tracking (Novák et al. 2014, eq. 5).
    Ratio = 0,
    /// Residual ratio tracking with the minorant as control (eq. 9).
    ResidualRatioMinorant = 1,
    /// Residual ratio tracking with the mean as control.
    ResidualRatioMean = 2,
    /// Track length: 1 if a delta-tracked flight escapes, else 0.
    TrackLength = 3,
}

/// A sampled free flight.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlumeFlight {
    /// 1 if the flight collided within the ray's `t` range (at `t`), 0 if it escaped.
    pub collided: u32,
    pub t: f32,
    /// Density lookups and rejected (null) collisions it took.
    pub lookups: u32,
    pub null_collisions: u32,
}

/// A transmittance estimate.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlumeEstimate {
    pub value: f32,
    pub lookups: u32,
    pub intervals: u32,
}

fn sigma_of(m: &PlumeMedium) -> Result<f32> {
    if m.sigma_t.is_finite() && m.sigma_t >= 0.0 {
        Ok(m.sigma_t)
    } else {
        Err(Error::invalid(format!(
            "medium->sigma_t = {} must be finite and non-negative",
            m.sigma_t
        )))
    }
}

/// Runs `body` on the checked arguments every tracker call shares: the volume's `structure`
/// along `ray` under `medium`, drawing from `random` (its state written back after).
///
/// # Safety
/// As `plume_free_flight`.
unsafe fn with_ray_medium<T>(
    volume: *const PlumeVolume,
    structure: u32,
    medium: *const PlumeMedium,
    ray: *const PlumeRay,
    random: *mut PlumeRandom,
    body: impl FnOnce(&SingleRay<'_, Structure>, &PlumeRay, &mut Source) -> Result<T>,
) -> Result<T> {
    let v = self::volume(volume, "volume")?;
    let m = arg(medium, "medium")?;
    let r = arg(ray, "ray")?;
    let rnd = out(random, "random")?;
    let (world, walk) = rays_of(v, r, "ray")?;
    let mix = mix_of(&m.mix, "medium->mix")?;
    let sigma = sigma_of(m)?;
    let collisions = v.peak_collisions(sigma, mix);
    if collisions > volume_core::walk::MAX_COLLISIONS_PER_VOXEL {
        return Err(Error::invalid(format!(
            "medium->sigma_t = {}: {collisions:.3e} collisions a voxel at the volume's peak \
             under medium->mix, over {:e}: the flight would not end (dense smoke has 1–100)",
            m.sigma_t,
            volume_core::walk::MAX_COLLISIONS_PER_VOXEL
        )));
    }
    let ext = Extinction {
        volume: &v.volume,
        mix,
        sigma: sigma * world.dir.length() as f32,
        // A time-resolved volume at the ray's time, under structures bounding it over the
        // shutter.
        temporal: v.temporal.as_ref().map(|t| (t, r.time)),
    };
    let s = v.structure(structure)?;
    let mut src = Source::of(rnd);
    let result = body(&SingleRay::new(s, &ext, &walk), r, &mut src)?;
    src.store(rnd)?;
    Ok(result)
}

/// Samples a free flight along `ray` with `tracker` (a `PlumeTracker`) over `structure`'s
/// majorants. Unbiased: the collision density is `μ(t)·exp(−∫μ)` within `[t_min, t_max]`.
///
/// # Safety
/// `volume` is NULL or a handle plume returned; the other pointers are NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn plume_free_flight(
    volume: *const PlumeVolume,
    structure: u32,
    tracker: u32,
    medium: *const PlumeMedium,
    ray: *const PlumeRay,
    random: *mut PlumeRandom,
    out_flight: *mut PlumeFlight,
) -> PlumeStatus {
    guard("plume_free_flight", || {
        let o = out(out_flight, "out_flight")?;
        *o = sample_flight(volume, structure, tracker, medium, ray, random)?.1;
        Ok(())
    })
}

/// `plume_free_flight`'s flight, and as the ABI reports it.
///
/// # Safety
/// As `plume_free_flight`.
unsafe fn sample_flight(
    volume: *const PlumeVolume,
    structure: u32,
    tracker: u32,
    medium: *const PlumeMedium,
    ray: *const PlumeRay,
    random: *mut PlumeRandom,
) -> Result<(Flight, PlumeFlight)> {
    with_ray_medium(volume, structure, medium, ray, random, |rm, r, src| {
        let f = match tracker {
            0 => delta_tracking_in(rm, r.t_min, r.t_max, src),
            1 => decomposition_tracking_in(rm, r.t_min, r.t_max, src),
            t => {
                return Err(Error::invalid(format!(
                    "tracker: no tracker {t} (0 delta, 1 decomposition)"
                )))
            }
        };
        let reported = PlumeFlight {
            collided: f.t.is_some() as u32,
            t: f.t.unwrap_or(r.t_max),
            lookups: f.lookups,
            null_collisions: f.null_collisions,
        };
        Ok((f, reported))
    })
}

/// The wavelengths' extinction scales of a spectral call: `count` values at `scales`, each
/// finite and positive, and the `count` outputs at `out_ratios`.
///
/// # Safety
/// `scales` and `out_ratios` are NULL or hold `count` floats.
unsafe fn spectral_args<'a>(
    scales: *const f32,
    count: u32,
    out_ratios: *mut f32,
) -> Result<(&'a [f32], &'a mut [f32])> {
    if scales.is_null() {
        return Err(Error::null("scales"));
    }
    if out_ratios.is_null() {
        return Err(Error::null("out_ratios"));
    }
    if count == 0 || count > 64 {
        return Err(Error::invalid(format!("count = {count} must be 1 to 64")));
    }
    let s = std::slice::from_raw_parts(scales, count as usize);
    if let Some(i) = s.iter().position(|x| !(x.is_finite() && *x > 0.0)) {
        return Err(Error::invalid(format!(
            "scales[{i}] = {} must be finite and positive",
            s[i]
        )));
    }
    Ok((
        s,
        std::slice::from_raw_parts_mut(out_ratios, count as usize),
    ))
}

/// Hero-wavelength MIS for a host's chromatic medium, whose extinction is the density times
/// σ_t(λ) (the null-scattering path integral, Miller, Georgiev & Jarosz 2019): samples a
/// free flight as `plume_free_flight` does, with `medium->sigma_t` the hero wavelength's
/// σ_t, and writes to `out_ratios[j]`, for each of the `count` (1–64) extinction scales
/// `scales[j]` = σ_t(λ_j) / σ_t(hero) (finite, positive), the flight's PDF had the
/// extinction and majorants been `scales[j]` times the hero's over its PDF as sampled, up
/// to one factor common to all of them (the largest is 1), which a balance heuristic over
/// the wavelengths cancels. Multiply a path's throughput and PDF ratio of wavelength j by
/// `out_ratios[j]` alike (and the throughput by the albedo at a collision); a light then
/// adds throughput_j · L_j / mean_k ratio_k.
///
/// # Safety
/// As `plume_free_flight`; `scales` and `out_ratios` are NULL or hold `count` floats.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn plume_free_flight_spectral(
    volume: *const PlumeVolume,
    structure: u32,
    tracker: u32,
    medium: *const PlumeMedium,
    ray: *const PlumeRay,
    random: *mut PlumeRandom,
    scales: *const f32,
    count: u32,
    out_flight: *mut PlumeFlight,
    out_ratios: *mut f32,
) -> PlumeStatus {
    guard("plume_free_flight_spectral", || {
        let o = out(out_flight, "out_flight")?;
        let (scales, ratios) = spectral_args(scales, count, out_ratios)?;
        let (f, reported) = sample_flight(volume, structure, tracker, medium, ray, random)?;
        f.rescaled_pdf_ratios(scales, ratios);
        *o = reported;
        Ok(())
    })
}

/// The shadow rays of `plume_free_flight_spectral`'s hero-wavelength MIS: ratio tracking at
/// the hero's rate (`medium->sigma_t`) along `ray` over `[t_min, t_max]`. Writes the hero's
/// ratio-tracking product Π(1 − μ/μ̄) to `out_product` and, as `plume_free_flight_spectral`
/// does, its tentative collisions' PDF ratios for the `count` scales to `out_ratios`.
/// Wavelength j's light through the ray is throughput_j · product · `ratios[j]` · L_j over
/// mean_k (path ratio_k · `ratios[k]`): the path and its shadow ray are one sample of the
/// balance heuristic.
///
/// # Safety
/// As `plume_free_flight_spectral`; `out_product` is NULL or valid.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn plume_transmittance_spectral(
    volume: *const PlumeVolume,
    structure: u32,
    medium: *const PlumeMedium,
    ray: *const PlumeRay,
    random: *mut PlumeRandom,
    scales: *const f32,
    count: u32,
    out_product: *mut f32,
    out_ratios: *mut f32,
) -> PlumeStatus {
    guard("plume_transmittance_spectral", || {
        let o = out(out_product, "out_product")?;
        let (scales, ratios) = spectral_args(scales, count, out_ratios)?;
        let (product, f): (f32, Flight) =
            with_ray_medium(volume, structure, medium, ray, random, |rm, r, src| {
                Ok(hero_ratio_tracking_in(rm, r.t_min, r.t_max, src))
            })?;
        f.rescaled_pdf_ratios(scales, ratios);
        *o = product;
        Ok(())
    })
}

/// Estimates the transmittance along `ray` over `[t_min, t_max]` with `estimator` (a
/// `PlumeEstimator`) over `structure`'s majorants; unbiased.
///
/// # Safety
/// As `plume_free_flight`.
#[no_mangle]
pub unsafe extern "C" fn plume_transmittance(
    volume: *const PlumeVolume,
    structure: u32,
    estimator: u32,
    medium: *const PlumeMedium,
    ray: *const PlumeRay,
    random: *mut PlumeRandom,
    out_estimate: *mut PlumeEstimate,
) -> PlumeStatus {
    guard("plume_transmittance", || {
        let o = out(out_estimate, "out_estimate")?;
        let control = match estimator {
            0 => Some(Control::Zero),
            1 => Some(Control::Minorant),
            2 => Some(Control::Mean),
            3 => None,
            e => {
                return Err(Error::invalid(format!(
                    "estimator: no estimator {e} (0 ratio, 1 residual ratio with minorant, 2 with mean, 3 track length)"
                )))
            }
        };
        *o = with_ray_medium(volume, structure, medium, ray, random, |rm, r, src| {
            let e = match control {
                Some(c) => residual_ratio_tracking_in(rm, c, r.t_min, r.t_max, src),
                None => track_length_in(rm, r.t_min, r.t_max, src),
            };
            Ok(PlumeEstimate {
                value: e.value,
                lookups: e.lookups,
                intervals: e.intervals,
            })
        })?;
        Ok(())
    })
}
