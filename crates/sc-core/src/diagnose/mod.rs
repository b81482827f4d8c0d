//! Diagnosis (`sc diagnose`): fit the baseline, show what it gets wrong on held-out data, name
//! the physical cause from the catalogue of effects, extend the model and measure the gain.

pub mod curves;

pub use curves::{CandidateBar, Curves, HoldoutCurves};
