//! The interval iterator (Open VKL's convention): for a ray and a `t` range, front-to-back
//! intervals `(t0, t1, majorant, minorant, mean)` of a chosen majorant structure, covering
//! the ray's overlap with the volume once and skipping empty space. The iterator lives in
//! caller-provided storage (no allocation per ray).

use volume_core::walk::{Interval, MajorantWalk, StructureWalk};
use volume_core::{Mix, WorldRay};

use crate::status::{arg, guard, out, Error, PlumeStatus, Result};
use crate::volume::{volume, PlumeVolume, VolumeData};

/// A ray `x(t) = origin + t·dir` in world space, over `t ∈ [t_min, t_max]` (`t_max` may be
/// +∞). `t` is the ray parameter: distances are `t·|dir|` (use a unit `dir` for `t` in world
/// units). `time` is the path's time (see `plume_sampler_sample`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlumeRay {
    pub origin: [f32; 3],
    pub dir: [f32; 3],
    pub t_min: f32,
    pub t_max: f32,
    pub time: f32,
}

/// How the extinction channels combine: the field is `density·channel_density +
/// flame·channel_flame` (density units). Bounds are stored per channel and combined at
/// query time, so one volume serves every mix.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlumeMix {
    pub density: f32,
    pub flame: f32,
}

/// A piece `[t0, t1)` of the ray with bounds of the mixed field on it, in density units: the
/// host multiplies them by its own σ_t(λ) (per world unit, times |dir|), so per-wavelength
/// majorants need no separate query.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlumeInterval {
    pub t0: f32,
    pub t1: f32,
    /// Upper bound of the field on the interval.
    pub majorant: f32,
    /// Lower bound (the control of decomposition tracking).
    pub minorant: f32,
    /// The field's mean over the region the interval crosses (a control for residual ratio
    /// tracking).
    pub mean: f32,
}

impl From<Interval> for PlumeInterval {
    fn from(iv: Interval) -> PlumeInterval {
        PlumeInterval {
            t0: iv.t0,
            t1: iv.t1,
            majorant: iv.majorant,
            minorant: iv.minorant,
            mean: iv.mean,
        }
    }
}

/// Caller-provided storage for an interval iterator: put it on the stack, one per ray in
/// flight; no allocation, nothing to free. It refers to its volume without holding a
/// reference: keep the volume alive until the iteration ends.
#[repr(C)]
pub struct PlumeIntervalIterator {
    pub opaque: [u64; 128],
}

const ITER_MAGIC: u64 = 0x504C_4954_4552_0001; // "PLITER" v1

/// The iterator's real state, written into the caller's storage (`repr(C)`: the magic
/// comes first).
#[repr(C)]
struct IterState<'a> {
    magic: u64,
    walk: StructureWalk<'a>,
}

const _: () =
    assert!(std::mem::size_of::<IterState>() <= std::mem::size_of::<PlumeIntervalIterator>());
const _: () =
    assert!(std::mem::align_of::<IterState>() <= std::mem::align_of::<PlumeIntervalIterator>());
const _: () = assert!(!std::mem::needs_drop::<IterState>());

/// The mix as the structures take it, checked.
pub(crate) fn mix_of(m: &PlumeMix, argument: &str) -> Result<Mix> {
    if m.density.is_finite() && m.flame.is_finite() && m.density >= 0.0 && m.flame >= 0.0 {
        Ok(Mix {
            weights: [m.density, m.flame],
        })
    } else {
        Err(Error::invalid(format!(
            "{argument} = {{density {}, flame {}}}: weights must be finite and non-negative",
            m.density, m.flame
        )))
    }
}

/// The ray as world and walk rays, checked: finite origin and direction, a non-zero
/// direction, `t_min ≤ t_max`, finite `t_min` and `time`.
pub(crate) fn rays_of(
    v: &VolumeData,
    r: &PlumeRay,
    argument: &str,
) -> Result<(WorldRay, volume_core::WalkRay)> {
    let bad = |what: &str| Error::invalid(format!("{argument}: {what}"));
    if !r.origin.iter().chain(&r.dir).all(|x| x.is_finite()) {
        return Err(bad(&format!(
            "origin {:?} and dir {:?} must be finite",
            r.origin, r.dir
        )));
    }
    if r.dir.iter().all(|&x| x == 0.0) {
        return Err(bad("dir is zero"));
    }
    if !r.t_min.is_finite() || r.t_max.is_nan() || r.t_min > r.t_max {
        return Err(bad(&format!(
            "t range [{}, {}] must have a finite t_min ≤ t_max",
            r.t_min, r.t_max
        )));
    }
    crate::volume::check_time_of(v, r.time, &format!("{argument}.time"))?;
    let world = WorldRay {
        origin: glam::Vec3::from_array(r.origin).as_dvec3(),
        dir: glam::Vec3::from_array(r.dir).as_dvec3(),
    };
    let walk = v.volume.walk_ray(&world).ok_or_else(|| {
        Error::invalid("volume: it has no density or flame channel to bound".to_string())
    })?;
    Ok((world, walk))
}

/// The storage size `plume_intervals_begin` needs, in bytes (≤ sizeof(PlumeIntervalIterator)).
#[no_mangle]
pub extern "C" fn plume_interval_iterator_size() -> usize {
    std::mem::size_of::<IterState>()
}

/// Starts iterating the intervals of `structure` (a `PlumeStructure`) along `ray` under
/// `mix`, in `iterator` (`iterator_size` = `sizeof(PlumeIntervalIterator)`, checked). The
/// first call for a structure the volume does not store builds it (thread-safe).
///
/// # Safety
/// `volume` is NULL or a handle plume returned and outlives the iteration; `ray` and `mix`
/// are NULL or valid; `iterator` is NULL or `iterator_size` writable bytes, 8-aligned.
#[no_mangle]
pub unsafe extern "C" fn plume_intervals_begin(
    volume: *const PlumeVolume,
    structure: u32,
    mix: *const PlumeMix,
    ray: *const PlumeRay,
    iterator: *mut PlumeIntervalIterator,
    iterator_size: usize,
) -> PlumeStatus {
    guard("plume_intervals_begin", || {
        let v = self::volume(volume, "volume")?;
        let it = out(iterator, "iterator")?;
        if (it as *mut PlumeIntervalIterator as usize) % 8 != 0 {
            return Err(Error::invalid("iterator: storage is not 8-byte aligned"));
        }
        let state = it as *mut PlumeIntervalIterator as *mut IterState;
        // Unusable until fully set up, so a failed begin makes `next` an error.
        if iterator_size >= std::mem::size_of::<u64>() {
            std::ptr::addr_of_mut!((*state).magic).write(0);
        }
        if iterator_size < std::mem::size_of::<IterState>() {
            return Err(Error::new(
                PlumeStatus::WrongSize,
                format!(
                    "iterator_size = {iterator_size}; the iterator needs {} bytes",
                    std::mem::size_of::<IterState>()
                ),
            ));
        }
        let mix = mix_of(arg(mix, "mix")?, "mix")?;
        let r = arg(ray, "ray")?;
        let (_, walk_ray) = rays_of(v, r, "ray")?;
        let s = v.structure(structure)?;
        let walk = s.walk(&walk_ray, r.t_min, r.t_max, mix);
        std::ptr::write(
            state,
            IterState {
                magic: ITER_MAGIC,
                walk,
            },
        );
        Ok(())
    })
}

/// The next interval into `*out_interval`, with `*out_found` = 1; at the end `*out_found`
/// = 0 (and it stays at the end).
///
/// # Safety
/// `iterator` was set up by `plume_intervals_begin` (or is NULL); its volume is alive.
#[no_mangle]
pub unsafe extern "C" fn plume_intervals_next(
    iterator: *mut PlumeIntervalIterator,
    out_interval: *mut PlumeInterval,
    out_found: *mut u32,
) -> PlumeStatus {
    guard("plume_intervals_next", || {
        let it = out(iterator, "iterator")?;
        let found = out(out_found, "out_found")?;
        let o = out(out_interval, "out_interval")?;
        let state = it as *mut PlumeIntervalIterator as *mut IterState;
        if (state as usize) % 8 != 0 || std::ptr::addr_of!((*state).magic).read() != ITER_MAGIC {
            return Err(Error::new(
                PlumeStatus::InvalidHandle,
                "iterator was not started by plume_intervals_begin (or its begin failed)",
            ));
        }
        let state = &mut *state;
        match state.walk.next() {
            Some(iv) => {
                *o = iv.into();
                *found = 1;
            }
            None => *found = 0,
        }
        Ok(())
    })
}

/// Convenience for hosts that want them all: writes up to `capacity` intervals of the ray
/// to `out_intervals` and their number to `*out_count`; `PLUME_STATUS_WRONG_SIZE` (with
/// `*out_count` = the intervals written so far) if more remain.
///
/// # Safety
/// As `plume_intervals_begin`; `out_intervals` holds `capacity` writable intervals.
#[no_mangle]
pub unsafe extern "C" fn plume_intervals_collect(
    volume: *const PlumeVolume,
    structure: u32,
    mix: *const PlumeMix,
    ray: *const PlumeRay,
    out_intervals: *mut PlumeInterval,
    capacity: usize,
    out_count: *mut usize,
) -> PlumeStatus {
    guard("plume_intervals_collect", || {
        let v = self::volume(volume, "volume")?;
        let count = out(out_count, "out_count")?;
        *count = 0;
        if out_intervals.is_null() && capacity > 0 {
            return Err(Error::null("out_intervals"));
        }
        let mix = mix_of(arg(mix, "mix")?, "mix")?;
        let r = arg(ray, "ray")?;
        let (_, walk_ray) = rays_of(v, r, "ray")?;
        let s = v.structure(structure)?;
        for iv in s.walk(&walk_ray, r.t_min, r.t_max, mix) {
            if *count == capacity {
                return Err(Error::new(
                    PlumeStatus::WrongSize,
                    format!("capacity = {capacity}: the ray has more intervals"),
                ));
            }
            *out_intervals.add(*count) = iv.into();
            *count += 1;
        }
        Ok(())
    })
}
