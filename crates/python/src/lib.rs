//! The Python extension module `emt._emt` (built by maturin; the public API is the Python package
//! `emt` in `python/emt/`, which wraps these functions). Wires the library crates to Python: no
//! simulation, case or analysis logic of its own. Simulations run with the GIL released; the run
//! loop polls for Ctrl-C and calls the progress callback (`poll.rs`). Errors become the exceptions
//! of `errors.rs`; a panic becomes `emt.SimulationError`, never a Python `PanicException`.

use pyo3::prelude::*;

mod analysis;
mod cases;
mod design;
mod errors;
mod poll;
mod sim;
mod sweep;

#[pymodule]
fn _emt(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sim::load, m)?)?;
    m.add_function(wrap_pyfunction!(cases::run_case, m)?)?;
    m.add_function(wrap_pyfunction!(cases::check, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::thd, m)?)?;
    m.add_function(wrap_pyfunction!(design::design_imc, m)?)?;
    m.add_function(wrap_pyfunction!(design::design_imc_pid, m)?)?;
    m.add_function(wrap_pyfunction!(design::design_cohen_coon, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
