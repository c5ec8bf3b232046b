//! A depth holdout: the depth of the CG a volume is composited into, per pixel, ending the
//! camera rays there. The volume in front of the CG is rendered, what lies behind it is not,
//! and the alpha is the camera ray's opacity up to it, so that `rgb + (1 − alpha) · plate`
//! puts the volume into the CG plate with the right parts in front (a matte: the holdout
//! casts no shadow on the volume and is not seen by its scattered light).

use volume_core::WorldRay;

use crate::camera::Camera;

/// What a depth map's values measure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DepthMeasure {
    /// The camera-space depth: the distance along the view axis from the eye's plane
    /// (Cycles' and RenderMan's Z).
    Planar,
    /// The distance from the eye along the ray.
    Distance,
}

/// A depth map over the whole frame, `width × height` pixels row by row from the top, in
/// world units; +∞ where no CG is.
#[derive(Debug, Clone)]
pub struct Holdout {
    width: u32,
    height: u32,
    depth: Vec<f32>,
    measure: DepthMeasure,
}

/// A depth map the holdout cannot use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HoldoutError {
    #[error("{width}×{height} pixels need {need} depths, the map has {got}")]
    Size {
        width: u32,
        height: u32,
        need: usize,
        got: usize,
    },
    #[error("the depth at pixel ({x}, {y}) is {value}: depths are ≥ 0 (+inf: no holdout)")]
    Value { x: u32, y: u32, value: f32 },
}

impl Holdout {
    /// The holdout of `depth` (`width × height`, row by row from the top), each value
    /// measured as `measure` says: ≥ 0, +∞ where nothing holds the volume out.
    pub fn new(
        width: u32,
        height: u32,
        depth: Vec<f32>,
        measure: DepthMeasure,
    ) -> Result<Holdout, HoldoutError> {
        let need = width as usize * height as usize;
        if depth.len() != need || need == 0 {
            return Err(HoldoutError::Size {
                width,
                height,
                need,
                got: depth.len(),
            });
        }
        if let Some(i) = depth.iter().position(|d| d.is_nan() || *d < 0.0) {
            return Err(HoldoutError::Value {
                x: (i % width as usize) as u32,
                y: (i / width as usize) as u32,
                value: depth[i],
            });
        }
        Ok(Holdout {
            width,
            height,
            depth,
            measure,
        })
    }

    /// Where camera ray `ray` through film point `(x, y)` in [0, 1]² (y down, the point
    /// the ray was drawn through, [`Camera::ray_through_lens`]) ends: the distance along it
    /// to the depth of the map's pixel holding that point (clamped to the frame). A planar
    /// depth `z` is reached at `t = z / (d · forward)` for any ray from the lens plane; a
    /// distance is taken from the ray's origin.
    pub fn far(&self, camera: &Camera, x: f64, y: f64, ray: &WorldRay) -> f32 {
        let px = ((x * f64::from(self.width)) as i64).clamp(0, i64::from(self.width) - 1);
        let py = ((y * f64::from(self.height)) as i64).clamp(0, i64::from(self.height) - 1);
        let d = self.depth[py as usize * self.width as usize + px as usize];
        if d == f32::INFINITY {
            return d;
        }
        match self.measure {
            DepthMeasure::Distance => d,
            DepthMeasure::Planar => {
                let cos = ray.dir.dot(camera.forward());
                if cos <= 0.0 {
                    f32::INFINITY
                } else {
                    (f64::from(d) / cos) as f32
                }
            }
        }
    }
}
