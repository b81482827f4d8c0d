//! # sc-core
//!
//! Physics and identification core of **sc**, the slider-crank servo toolkit. It models a
//! slider-crank driven by a field-oriented PM servomotor, reduced by Hamilton's principle with a
//! Lagrange multiplier to the single coordinate theta (the paper's Eq. 35):
//!
//! ```text
//! M(th) th_dd + (1/2) M'(th) th_d^2 + Bm th_d + (1/2) m2 g r cos th = Kt iq + (F_E + F_B) xB'(th)
//! ```
//!
//! Modules:
//! - [`params`]: typed parameters with units, the JSON keys of docs/formats.md#params-json, validation;
//! - [`kinematics`]: the slider-crank geometry, Eqs. 4-9;
//! - [`mechanism`]: the trait shared by every mechanism kind (inertia, its slope, gravity, lever);
//! - [`axis`]: the direct-drive axis kind (EMPS benchmark), its effects and identification;
//! - [`dynamics`]: M(theta), (1/2) M'(theta), gravity, the generalised forces, the crank acceleration;
//! - [`effects`]: the catalogue of extra physical effects;
//! - [`regressor`]: the linear-in-parameters form y = X p (correct Appendix C);
//! - [`input`]: iq(t) profiles and their discontinuities;
//! - [`integrate`]: the `System` trait, fixed-step RK4 and an adaptive Dormand-Prince pair,
//!   with event location for friction stick/slip;
//! - [`mod@simulate`]: the slider-crank as a `System`, sampled into a [`trace::Trace`];
//! - [`trace`]: the trace type, its CSV format and the reader;
//! - [`derivative`]: Savitzky-Golay smoothing differentiators for omega and alpha;
//! - [`preprocess`]: IDIM-LS preprocessing of a measured axis record (zero-phase Butterworth
//!   low-pass, central differences, trimming, decimation), as in the EMPS benchmark
//!   (Janot, Gautier, Brunot 2019);
//! - [`identify`]: equation error, least squares, RLS, varpro, both RGAs, polish, refinement,
//!   uncertainty and the result report.
//!
//! ```
//! use sc_core::{simulate, Input, Params, SimOptions};
//! let params = Params::paper();
//! let input = Input::parse("const:0.4", 2.0).unwrap();
//! let sim = simulate(&params, &input, &SimOptions::default()).unwrap();
//! let theta_end = *sim.trace.theta.last().unwrap();
//! assert!((theta_end - 29.3825037).abs() < 1e-5); // docs/physics.md#reference-run
//! ```
#![warn(missing_docs)]

pub mod axis;
pub mod cancel;
pub mod derivative;
pub mod diagnose;
pub mod dynamics;
pub mod effects;
pub mod encoder;
pub mod error;
pub mod experiment;
pub mod identify;
pub mod input;
pub mod integrate;
pub mod kinematics;
pub mod measure;
pub mod mechanism;
pub mod parallel;
pub mod params;
pub mod preprocess;
pub mod regressor;
pub mod selection;
pub mod simulate;
pub mod trace;

pub use dynamics::Model;
pub use error::{ParamError, SimError};
pub use input::{Input, InputError};
pub use integrate::{Method, Stats};
pub use params::Params;
pub use simulate::{simulate, SimOptions, Simulation};
pub use trace::{ReadOptions, Trace, TraceError};
