//! Python bindings of sc: the compiled module `slidercrank._slidercrank`.
//!
//! The public Python API is the pure-Python package `slidercrank` (python/slidercrank), which
//! re-exports what is defined here; `_slidercrank.pyi` beside it documents every function.
//! The wrappers only convert: arguments to sc-core types ([`convert`]), sc-core errors to
//! Python exceptions ([`errors`]), results to dicts of numpy arrays. All physics is sc-core's.
//!
//! Layout, so the API grows by one module per area:
//! - [`simulate`]: `simulate`, `paper_params`;
//! - [`identify`]: `identify` (the computation of `sc identify`);
//! - [`diagnose`]: `diagnose` (the computation of `sc diagnose`);
//! - [`axis`]: `diagnose_axis` (the computation of `sc diagnose --mechanism axis`);
//! - [`closed_loop`]: `simulate_closed_loop` and `identify_axis` (`sc simulate` of an axis
//!   under its controller, and `sc identify --mechanism axis`: IDIM-LS, IDIM-IV, DIDIM);
//! - [`catalog`]: `effects`, `check_params`, `read_trace`;
//! - [`html`]: `report_html` (the page of `sc diagnose --html`, from a result) and `Figures`
//!   (the curves a result's page draws, which `identify`, `diagnose` and `diagnose_axis`
//!   return beside the result).

use pyo3::prelude::*;

mod axis;
mod catalog;
mod closed_loop;
mod convert;
mod design;
mod diagnose;
mod errors;
mod html;
mod identify;
mod interrupt;
mod simulate;

/// Slider-crank servo toolkit (compiled core). Use the `slidercrank` package, not this module.
#[pymodule]
fn _slidercrank(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add(
        "SimulationError",
        m.py().get_type::<errors::SimulationError>(),
    )?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::paper_params, m)?)?;
    m.add_function(wrap_pyfunction!(identify::identify, m)?)?;
    m.add_function(wrap_pyfunction!(diagnose::diagnose, m)?)?;
    m.add_function(wrap_pyfunction!(design::design_input, m)?)?;
    m.add_function(wrap_pyfunction!(axis::diagnose_axis, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop::simulate_closed_loop, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop::identify_axis, m)?)?;
    m.add_function(wrap_pyfunction!(catalog::effects, m)?)?;
    m.add_function(wrap_pyfunction!(catalog::check_params, m)?)?;
    m.add_function(wrap_pyfunction!(catalog::read_trace, m)?)?;
    m.add_function(wrap_pyfunction!(html::report_html, m)?)?;
    m.add_class::<html::Figures>()?;
    m.add_function(wrap_pyfunction!(panic_for_test, m)?)?;
    Ok(())
}

/// Panic inside Rust with `message`: a test hook showing that a Rust panic in any call
/// surfaces as a Python exception (`pyo3_runtime.PanicException`) and leaves the interpreter
/// usable. Not part of the API.
#[pyfunction]
#[pyo3(name = "_panic_for_test")]
fn panic_for_test(message: &str) -> PyResult<()> {
    panic!("{message}");
}
