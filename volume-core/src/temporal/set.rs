//! The time-resolved channels of one volume: density, and for fire the flame and the
//! temperature (the motion-blur issue: "temperature is time-resolved too"), over one shutter.

use crate::channel::{Channel, ChannelKind};
use crate::volume::{Mix, Volume, VolumeError, EXTINCTION};

use super::TemporalChannel;

/// Time-resolved channels of distinct kinds sharing one shutter.
#[derive(Debug, Clone, PartialEq)]
pub struct TemporalSet {
    channels: Vec<TemporalChannel>,
}

/// Why channels do not make a [`TemporalSet`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TemporalSetError {
    #[error("no time-resolved channel")]
    Empty,
    #[error("two time-resolved {0} channels")]
    Duplicate(&'static str),
    #[error("the time-resolved {kind} covers the shutter {found:?}, the others {expected:?}")]
    Shutters {
        kind: &'static str,
        found: [f32; 2],
        expected: [f32; 2],
    },
    #[error("a time-resolved {0} channel: only scalar channels vary over the shutter")]
    NotScalar(&'static str),
    #[error("time-resolved bounds: {0}")]
    Bounds(String),
}

impl TemporalSet {
    /// The set of `channels`: at least one, distinct scalar kinds, one shutter.
    pub fn new(channels: Vec<TemporalChannel>) -> Result<TemporalSet, TemporalSetError> {
        let first = channels.first().ok_or(TemporalSetError::Empty)?;
        let shutter = first.shutter();
        for (i, c) in channels.iter().enumerate() {
            let kind = c.kind();
            if kind.components() != 1 {
                return Err(TemporalSetError::NotScalar(kind.name()));
            }
            if channels[..i].iter().any(|o| o.kind() == kind) {
                return Err(TemporalSetError::Duplicate(kind.name()));
            }
            if c.shutter() != shutter {
                return Err(TemporalSetError::Shutters {
                    kind: kind.name(),
                    found: c.shutter(),
                    expected: shutter,
                });
            }
        }
        Ok(TemporalSet { channels })
    }

    /// The time-resolved channel of `kind`, if that channel varies.
    #[inline]
    pub fn get(&self, kind: ChannelKind) -> Option<&TemporalChannel> {
        self.channels.iter().find(|c| c.kind() == kind)
    }

    /// Channel `kind` of `volume` at voxel `v` and `time`: its curve where it varies, the
    /// static channel otherwise (0 without either).
    #[inline]
    pub fn voxel(&self, volume: &Volume, kind: ChannelKind, v: glam::IVec3, time: f32) -> f32 {
        match self.get(kind) {
            Some(t) => t.voxel_at(v, time),
            None => volume.channel(kind).map_or(0.0, |c| c.voxel(v)),
        }
    }

    /// The mixed extinction field of `volume` (density units) at walk-space point `h` and
    /// `time`: [`Volume::extinction_walk`] with the varying channels on their curves.
    #[inline]
    pub fn extinction_walk(&self, volume: &Volume, h: glam::Vec3, mix: Mix, time: f32) -> f32 {
        let mut sum = 0.0;
        for (k, w) in EXTINCTION.into_iter().zip(mix.weights) {
            if w == 0.0 {
                continue;
            }
            sum += w * match self.get(k) {
                Some(t) => t.sample_walk(h, volume.lookup(), time),
                None => volume
                    .channel(k)
                    .map_or(0.0, |c| c.sample_walk(h, volume.lookup(), 0)),
            };
        }
        sum
    }

    pub fn channels(&self) -> &[TemporalChannel] {
        &self.channels
    }

    /// The shutter `[open, close]` (frames from the cached frame) every channel covers.
    pub fn shutter(&self) -> [f32; 2] {
        self.channels[0].shutter()
    }

    /// Bytes of every channel's curves and bounds.
    pub fn bytes(&self) -> usize {
        self.channels.iter().map(TemporalChannel::bytes).sum()
    }

    /// `volume` with each time-resolved channel replaced by its per-voxel maxima, and by its
    /// minima: what `CellBounds::over_time` takes, so that the structures bound the field at
    /// every time (the other channels as they are).
    pub fn bounds_volumes(&self, volume: &Volume) -> Result<(Volume, Volume), VolumeError> {
        let pick = |f: fn(&TemporalChannel) -> &Channel| self.channels.iter().map(f).cloned();
        Ok((
            self.with(volume, pick(TemporalChannel::max))?,
            self.with(volume, pick(TemporalChannel::min))?,
        ))
    }

    /// [`TemporalSet::bounds_volumes`] over the part `[t0, t1]` of the shutter only (one
    /// time bin).
    pub fn bounds_volumes_over(
        &self,
        volume: &Volume,
        bin: [f32; 2],
    ) -> Result<(Volume, Volume), TemporalSetError> {
        let (mut max, mut min) = (Vec::new(), Vec::new());
        for c in &self.channels {
            let (hi, lo) = c
                .bounds_over(bin)
                .map_err(|e| TemporalSetError::Bounds(e.to_string()))?;
            max.push(hi);
            min.push(lo);
        }
        let volume_of = |channels: Vec<Channel>| {
            self.with(volume, channels.into_iter())
                .map_err(|e| TemporalSetError::Bounds(e.to_string()))
        };
        Ok((volume_of(max)?, volume_of(min)?))
    }

    /// `volume` with its time-resolved channels replaced by `replacements`.
    fn with(
        &self,
        volume: &Volume,
        replacements: impl Iterator<Item = Channel>,
    ) -> Result<Volume, VolumeError> {
        let mut channels: Vec<Channel> = volume
            .channels()
            .iter()
            .filter(|x| self.get(x.kind()).is_none())
            .cloned()
            .collect();
        channels.extend(replacements);
        Volume::new(channels, volume.lookup(), volume.center())
    }

    /// Every channel rounded to half precision ([`TemporalChannel::to_half`]).
    pub fn to_half(&self) -> Result<TemporalSet, crate::builder::BuildError> {
        let channels = self
            .channels
            .iter()
            .map(TemporalChannel::to_half)
            .collect::<Result<_, _>>()?;
        Ok(TemporalSet { channels })
    }
}

impl From<TemporalChannel> for TemporalSet {
    fn from(c: TemporalChannel) -> TemporalSet {
        TemporalSet { channels: vec![c] }
    }
}
