//! # integrator
//!
//! Hero-wavelength spectral volume path tracing over the majorant walks of `volume-core`:
//! spectra (hero wavelengths, CIE 1931, D65, Planck), the Henyey–Greenstein phase function,
//! trackers (delta tracking; ratio, residual ratio and exact transmittance), a constant
//! environment and a sun, a pinhole camera, the film (EXR and PNG) and the renderer. It
//! depends on `volume-core` only.

pub mod adaptive;
pub mod camera;
pub mod colour;
pub mod deep;
pub mod emitters;
pub mod envmap;
pub mod equiangular;
pub mod film;
pub mod holdout;
pub mod light;
pub mod light_groups;
pub mod medium;
pub mod motion;
mod path;
pub mod phase;
pub mod reflectance;
pub mod render;
pub mod rng;
pub mod spectrum;
pub mod track;
