//! The presentation of sc's results, shared by the `sc` command (crates/sc-cli) and the Python
//! wheel (crates/sc-py):
//!
//! - [`plots`]: the figures of `sc diagnose --plots DIR`, drawn with plotters, written as PNG
//!   and SVG files, or rendered to SVG text for a page;
//! - [`html`]: one self-contained HTML page (inline CSS and SVG, no external request) of a
//!   diagnosis report (slider-crank or axis) or an identification result, rendered from the
//!   report's JSON, with the figures the caller has curves for.

pub mod html;
pub mod plots;
