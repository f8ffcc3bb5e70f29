//! The experiments svdist exists for, above the trainer: they generate datasets (or render
//! online), train, evaluate and report. `generalisation`: with and without C_t on a dataset's
//! seen and held-out lenses; `lens_diversity`: camera input × number of training lenses, tested
//! on the training region, an interpolation band and an extrapolation shell of lens space.

pub mod chart;
pub mod generalisation;
pub mod lens_diversity;
pub mod stats;
