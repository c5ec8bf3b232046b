//! Blackbody emission at a point: `ε(x, λ) = w(x) · intensity · B(λ, T(x)) / norm`, as the
//! renderer's fire uses it (integrator `medium::Emission`).

use integrator::medium::{Emission, EmissionWeight, Temperature};
use volume_core::ChannelKind;

use crate::intervals::{mix_of, PlumeMix};
use crate::sampler::finite3;
use crate::status::{arg, guard, Error, PlumeStatus};
use crate::volume::{volume, PlumeVolume};

/// An emission model (see the README's fire section; the shot file's `[emission]`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlumeEmission {
    /// 0: weighted by the flame channel (Blender's form); 1: by the absorption coefficient
    /// `sigma_a[λ] · (mix-weighted density)` (pbrt-v4's form).
    pub weight: u32,
    /// 0: T from flame, `t_min + flame·(t_max − t_min)` kelvin where flame > `cutoff`;
    /// 1: T from the temperature channel, `(value − offset)·scale` kelvin where > `cutoff`.
    pub temperature: u32,
    pub t_min: f32,
    pub t_max: f32,
    pub offset: f32,
    pub scale: f32,
    pub cutoff: f32,
    /// Radiance scale.
    pub intensity: f32,
    /// Normalise Planck's law so a blackbody at this temperature (kelvin) has luminance 1;
    /// 0 for absolute Planck (W·sr⁻¹·m⁻²·nm⁻¹).
    pub normalize_at: f32,
    /// The density mix of the absorption weight.
    pub mix: PlumeMix,
}

/// Emitted radiance per unit length at world point `point` for `count` wavelengths
/// `wavelengths_nm` into `out_radiance`. `sigma_a` holds the absorption coefficient per
/// density unit at each wavelength (needed, and read, only with `weight` 1; else may be
/// NULL). Lookups use the volume's filter. `time` is in frames from the cached frame: a
/// time-resolved volume's flame, temperature and density are read there (it must lie within
/// the volume's shutter); a static volume's do not depend on it.
///
/// # Safety
/// `volume` is NULL or a handle plume returned; arrays hold `count` floats.
#[no_mangle]
pub unsafe extern "C" fn plume_emission(
    volume: *const PlumeVolume,
    emission: *const PlumeEmission,
    point: *const [f32; 3],
    time: f32,
    count: usize,
    wavelengths_nm: *const f32,
    sigma_a: *const f32,
    out_radiance: *mut f32,
) -> PlumeStatus {
    guard("plume_emission", || {
        let v = self::volume(volume, "volume")?;
        let e = arg(emission, "emission")?;
        let p = finite3(arg(point, "point")?, "point")?.as_dvec3();
        crate::volume::check_time_of(v, time, "time")?;
        if count == 0 {
            return Ok(());
        }
        if wavelengths_nm.is_null() {
            return Err(Error::null("wavelengths_nm"));
        }
        if out_radiance.is_null() {
            return Err(Error::null("out_radiance"));
        }
        let weight = match e.weight {
            0 => EmissionWeight::Flame,
            1 => EmissionWeight::Absorption,
            w => {
                return Err(Error::invalid(format!(
                    "emission->weight: {w} is not 0 (flame) or 1 (absorption)"
                )))
            }
        };
        let params = [
            e.t_min,
            e.t_max,
            e.offset,
            e.scale,
            e.cutoff,
            e.intensity,
            e.normalize_at,
        ];
        if params.iter().any(|x| !x.is_finite()) || e.normalize_at < 0.0 {
            return Err(Error::invalid(
                "emission: parameters must be finite, normalize_at ≥ 0",
            ));
        }
        let temperature = match e.temperature {
            0 => Temperature::FromFlame {
                t_min: e.t_min,
                t_max: e.t_max,
                cutoff: e.cutoff,
            },
            1 => Temperature::Channel {
                offset: e.offset,
                scale: e.scale,
                cutoff: e.cutoff,
            },
            t => {
                return Err(Error::invalid(format!(
                    "emission->temperature: {t} is not 0 (from flame) or 1 (channel)"
                )))
            }
        };
        let nm = std::slice::from_raw_parts(wavelengths_nm, count);
        if let Some(i) = nm.iter().position(|x| !(x.is_finite() && *x > 0.0)) {
            return Err(Error::invalid(format!(
                "wavelengths_nm[{i}] = {} is not a positive wavelength",
                nm[i]
            )));
        }
        let sa: &[f32] = match weight {
            EmissionWeight::Absorption => {
                if sigma_a.is_null() {
                    return Err(Error::null("sigma_a (required with weight 1)"));
                }
                std::slice::from_raw_parts(sigma_a, count)
            }
            EmissionWeight::Flame => &[],
        };
        let mix = mix_of(&e.mix, "emission->mix")?;
        let em = Emission::with(
            weight,
            temperature,
            e.intensity,
            (e.normalize_at > 0.0).then_some(e.normalize_at),
            0.0,
        );
        let vol = &v.volume;
        let (lookup, center) = (vol.lookup(), vol.center());
        // Time-resolved channels (flame and temperature move with the smoke) at `time`.
        let at = |k: ChannelKind| match v.temporal.as_ref().and_then(|t| t.get(k)) {
            Some(t) => t.sample_world(p, lookup, center, time),
            None => vol
                .channel(k)
                .map_or(0.0, |c| c.sample_world(p, lookup, center, 0)),
        };
        let flame = at(ChannelKind::Flame);
        let heat = if em.needs_temperature() {
            at(ChannelKind::Temperature)
        } else {
            0.0
        };
        let rho = match weight {
            EmissionWeight::Absorption => {
                mix.weights[0] * at(ChannelKind::Density) + mix.weights[1] * flame
            }
            EmissionWeight::Flame => 0.0,
        };
        let o = std::slice::from_raw_parts_mut(out_radiance, count);
        for (j, (o, &l)) in o.iter_mut().zip(nm).enumerate() {
            let s = sa.get(j).map_or(0.0, |s| s * rho);
            *o = em.radiance_at(flame, heat, s, l);
        }
        Ok(())
    })
}
