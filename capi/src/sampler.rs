//! Samplers: one channel of a volume under a filter, evaluated at points (one or a batch)
//! and bounded over boxes (RenderMan ImplicitField's `Eval`, `EvalMultiple` and `Range`).

use std::sync::Arc;

use glam::{DVec3, IVec3, Vec3};
use volume_core::{Channel, Lookup};

use crate::handle::{Handle, Kind};
use crate::status::{arg, guard, out, Error, PlumeStatus, Result};
use crate::volume::{
    channel_of, check_time_of, PlumeFilter, PlumeVolume, VolumeData, VolumeHandle,
};

/// One channel of a volume under a filter. Opaque; reference-counted; holds a reference to
/// its volume; immutable, so it may be used from many threads at once.
pub struct PlumeSampler {
    _private: [u8; 0],
}

pub(crate) struct SamplerData {
    volume: Arc<VolumeData>,
    kind: volume_core::ChannelKind,
    /// The channel's index in the volume (found once, not per sample).
    index: usize,
    lookup: Lookup,
}

impl Kind for SamplerData {
    const MAGIC: u32 = 0x504C_534D; // "PLSM"
    const NAME: &'static str = "sampler";
}

type SamplerHandle = Handle<SamplerData>;

impl SamplerData {
    fn channel(&self) -> &Channel {
        // Found at creation; volumes are immutable.
        &self.volume.volume.channels()[self.index]
    }
    fn comps(&self) -> usize {
        self.kind.components()
    }
    /// An error unless `out_count` floats hold one value.
    fn check_count(&self, out_count: usize) -> Result<()> {
        if out_count < self.comps() {
            return Err(Error::new(
                PlumeStatus::WrongSize,
                format!(
                    "out_count = {out_count}; the {} channel has {} components",
                    self.kind.name(),
                    self.comps()
                ),
            ));
        }
        Ok(())
    }
    fn eval(&self, p: Vec3, time: f32, out: &mut [f32]) {
        let c = self.channel();
        let h = c.world_to_walk(p.as_dvec3(), self.lookup, self.volume.volume.center());
        if let Some(t) = self.temporal() {
            // The curves live on their channel's grid: the same walk point.
            out[0] = t.sample_walk(h, self.lookup, time);
            return;
        }
        for (k, o) in out.iter_mut().enumerate().take(self.comps()) {
            *o = c.sample_walk(h, self.lookup, k);
        }
    }
    /// The time-resolved channel this sampler reads, if any.
    fn temporal(&self) -> Option<&volume_core::temporal::TemporalChannel> {
        self.volume.temporal.as_ref().and_then(|t| t.get(self.kind))
    }
}

pub(crate) fn finite3(p: &[f32; 3], argument: &str) -> Result<Vec3> {
    if p.iter().all(|x| x.is_finite()) {
        Ok(Vec3::from_array(*p))
    } else {
        Err(Error::invalid(format!(
            "{argument} = ({}, {}, {}) is not finite",
            p[0], p[1], p[2]
        )))
    }
}

/// A sampler of `channel` (a `PlumeChannel`) of `volume` under `filter` (a `PlumeFilter`;
/// it may differ from the volume's own, which the majorants bound). `*out_sampler` gets a
/// new handle with one reference (NULL on failure).
///
/// # Safety
/// `volume` is NULL or a handle plume returned; `out_sampler` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn plume_sampler_create(
    volume: *const PlumeVolume,
    channel: u32,
    filter: u32,
    out_sampler: *mut *mut PlumeSampler,
) -> PlumeStatus {
    guard("plume_sampler_create", || {
        let o = out(out_sampler, "out_sampler")?;
        *o = std::ptr::null_mut();
        let v = VolumeHandle::share(volume.cast(), "volume")?;
        let kind = channel_of(&v, channel, "channel")?.kind();
        let lookup = PlumeFilter::from_raw(filter, "filter")?;
        let index = v
            .volume
            .channels()
            .iter()
            .position(|c| c.kind() == kind)
            .ok_or_else(|| Error::invalid("channel: not in the volume"))?;
        *o = SamplerHandle::create(Arc::new(SamplerData {
            volume: v,
            kind,
            index,
            lookup,
        }))
        .cast();
        Ok(())
    })
}

/// Adds a reference to `sampler`.
///
/// # Safety
/// `sampler` is NULL or a handle plume returned.
#[no_mangle]
pub unsafe extern "C" fn plume_sampler_retain(sampler: *const PlumeSampler) -> PlumeStatus {
    guard("plume_sampler_retain", || {
        SamplerHandle::retain(sampler.cast(), "sampler")
    })
}

/// Drops a reference to `sampler`; the last one frees it and its volume reference.
///
/// # Safety
/// `sampler` is NULL or a handle plume returned; no other thread uses this reference.
#[no_mangle]
pub unsafe extern "C" fn plume_sampler_release(sampler: *const PlumeSampler) -> PlumeStatus {
    guard("plume_sampler_release", || {
        SamplerHandle::release(sampler.cast(), "sampler")
    })
}

/// The channel's value at world point `point` and time `time`: `out_count` must be at least
/// the channel's components (1, or 3 for velocity). Outside the data the value is 0.
/// `time` is in frames from the cached frame: a time-resolved asset (`plume convert
/// --shutter`) evaluates its density curves there and refuses a time outside its shutter;
/// other volumes hold the same values at every finite time.
///
/// # Safety
/// `sampler` is NULL or a handle plume returned; `point` is NULL or 3 floats; `out_values`
/// is NULL or `out_count` writable floats.
#[no_mangle]
pub unsafe extern "C" fn plume_sampler_sample(
    sampler: *const PlumeSampler,
    point: *const [f32; 3],
    time: f32,
    out_values: *mut f32,
    out_count: usize,
) -> PlumeStatus {
    guard("plume_sampler_sample", || {
        let s = SamplerHandle::get(sampler.cast(), "sampler")?;
        let p = finite3(arg(point, "point")?, "point")?;
        check_time_of(&s.volume, time, "time")?;
        if out_values.is_null() {
            return Err(Error::null("out_values"));
        }
        s.check_count(out_count)?;
        s.eval(
            p,
            time,
            std::slice::from_raw_parts_mut(out_values, s.comps()),
        );
        Ok(())
    })
}

/// `count` points at once: `points` holds `3·count` floats (x, y, z per point), `times`
/// `count` floats or NULL (time 0 for all; for a time-resolved volume 0 must lie in its
/// shutter), `out_values` room for `out_count ≥
/// count·components` floats (point-major). All inputs are checked before anything is
/// written.
///
/// # Safety
/// The arrays hold the counts stated.
#[no_mangle]
pub unsafe extern "C" fn plume_sampler_sample_n(
    sampler: *const PlumeSampler,
    count: usize,
    points: *const f32,
    times: *const f32,
    out_values: *mut f32,
    out_count: usize,
) -> PlumeStatus {
    guard("plume_sampler_sample_n", || {
        let s = SamplerHandle::get(sampler.cast(), "sampler")?;
        if count == 0 {
            return Ok(());
        }
        if points.is_null() {
            return Err(Error::null("points"));
        }
        if out_values.is_null() {
            return Err(Error::null("out_values"));
        }
        let need = count.checked_mul(s.comps()).ok_or_else(|| {
            Error::new(PlumeStatus::WrongSize, format!("count = {count} overflows"))
        })?;
        if out_count < need {
            return Err(Error::new(
                PlumeStatus::WrongSize,
                format!("out_count = {out_count}; {count} points need {need} floats"),
            ));
        }
        let pts = std::slice::from_raw_parts(points, 3 * count);
        if let Some(i) = pts.iter().position(|x| !x.is_finite()) {
            return Err(Error::invalid(format!(
                "points[{}] (point {}) is not finite",
                i,
                i / 3
            )));
        }
        let ts: &[f32] = if times.is_null() {
            &[]
        } else {
            std::slice::from_raw_parts(times, count)
        };
        for (i, &t) in ts.iter().enumerate() {
            check_time_of(&s.volume, t, &format!("times[{i}]"))?;
        }
        if ts.is_empty() {
            check_time_of(&s.volume, 0.0, "times (NULL: time 0)")?;
        }
        let o = std::slice::from_raw_parts_mut(out_values, need);
        for (k, (p, o)) in pts
            .chunks_exact(3)
            .zip(o.chunks_exact_mut(s.comps()))
            .enumerate()
        {
            let t = ts.get(k).copied().unwrap_or(0.0);
            s.eval(Vec3::new(p[0], p[1], p[2]), t, o);
        }
        Ok(())
    })
}

/// A conservative range of the channel over the world box `[box_min, box_max]`: per
/// component, the minimum and maximum of the voxels that influence any point of the box
/// under the sampler's filter (inactive voxels count as 0). `out_count` ≥ components.
///
/// # Safety
/// `box_min`, `box_max` are NULL or 3 floats; `out_min`, `out_max` are NULL or `out_count`
/// writable floats.
#[no_mangle]
pub unsafe extern "C" fn plume_sampler_range(
    sampler: *const PlumeSampler,
    box_min: *const [f32; 3],
    box_max: *const [f32; 3],
    out_min: *mut f32,
    out_max: *mut f32,
    out_count: usize,
) -> PlumeStatus {
    guard("plume_sampler_range", || {
        let s = SamplerHandle::get(sampler.cast(), "sampler")?;
        let lo = finite3(arg(box_min, "box_min")?, "box_min")?;
        let hi = finite3(arg(box_max, "box_max")?, "box_max")?;
        if lo.cmpgt(hi).any() {
            return Err(Error::invalid(format!(
                "box_min {lo} exceeds box_max {hi} on some axis"
            )));
        }
        if out_min.is_null() {
            return Err(Error::null("out_min"));
        }
        if out_max.is_null() {
            return Err(Error::null("out_max"));
        }
        s.check_count(out_count)?;
        let (mn, mx) = range(s, lo.as_dvec3(), hi.as_dvec3());
        let n = s.comps();
        std::slice::from_raw_parts_mut(out_min, n).copy_from_slice(&mn[..n]);
        std::slice::from_raw_parts_mut(out_max, n).copy_from_slice(&mx[..n]);
        Ok(())
    })
}

fn range(s: &SamplerData, lo: DVec3, hi: DVec3) -> ([f32; 3], [f32; 3]) {
    let c = s.channel();
    let center = s.volume.volume.center();
    let mut wlo = Vec3::splat(f32::INFINITY);
    let mut whi = Vec3::splat(f32::NEG_INFINITY);
    for k in 0..8 {
        let p = DVec3::new(
            if k & 4 != 0 { hi.x } else { lo.x },
            if k & 2 != 0 { hi.y } else { lo.y },
            if k & 1 != 0 { hi.z } else { lo.z },
        );
        let h = c.world_to_walk(p, s.lookup, center);
        wlo = wlo.min(h);
        whi = whi.max(h);
    }
    // Nearest: cell floor(h) holds voxel floor(h). Trilinear: cell c blends voxels c … c+1.
    let extra = match s.lookup {
        Lookup::Nearest => 0,
        Lookup::Trilinear => 1,
    };
    let a = wlo.floor().as_ivec3();
    let b = whi.floor().as_ivec3() + IVec3::splat(extra);
    let mut mn = [f32::INFINITY; 3];
    let mut mx = [f32::NEG_INFINITY; 3];
    let zero = match c.voxel_bounds() {
        None => true,
        Some((vlo, vhi)) => {
            let (ca, cb) = (a.max(vlo), b.min(vhi - IVec3::ONE));
            if !ca.cmpgt(cb).any() {
                for x in ca.x..=cb.x {
                    for y in ca.y..=cb.y {
                        for z in ca.z..=cb.z {
                            let v = IVec3::new(x, y, z);
                            for k in 0..s.comps() {
                                let val = c.voxel_component(v, k);
                                mn[k] = mn[k].min(val);
                                mx[k] = mx[k].max(val);
                            }
                        }
                    }
                }
            }
            a.cmplt(vlo).any() || b.cmpge(vhi).any() || ca.cmpgt(cb).any()
        }
    };
    if zero {
        for k in 0..3 {
            mn[k] = mn[k].min(0.0);
            mx[k] = mx[k].max(0.0);
        }
    }
    (mn, mx)
}
