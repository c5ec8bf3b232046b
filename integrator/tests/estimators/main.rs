//! The integrator's statistical tests, in one binary so that their long tests overlap on
//! the test threads and the integrator's generic code is compiled for them once.

mod adaptive;
mod analytic;
mod chromatic;
mod common;
mod deep;
mod holdout;
mod instances;
mod motion;
