//! Python bindings of pmcts: the extension module `pmcts._pmcts`, wrapped by the pure-Python
//! package `pmcts` (`python/pmcts/`).
//!
//! One Rust module per Python submodule: [`gp`] is `pmcts.gp` (`GaussianProcess`), [`pareto`]
//! is `pmcts.pareto` (`non_dominated`, `hypervolume`), [`planner`] is `pmcts.planner`
//! (`Planner`, the online planner, and its `Plan`), [`experiment`] is `pmcts.experiment`
//! (`run_experiment`, the experiment harness). Each has a `register` function that adds
//! its classes and functions to a module object; [`_pmcts`] creates the submodule objects with
//! their dotted names, so every function's `__module__` is the public one. Two modules are
//! shared by all: [`convert`] reads NumPy arrays into Rust vectors (dtype and shape checked,
//! messages naming the argument), and [`errors`] maps the crates' error types to Python
//! exceptions (`ValueError` for bad input, `pmcts.PmctsError` otherwise).
//!
//! The central rule: nothing panics across the boundary. Input is validated before the Rust
//! call (shapes here, values by the crates, which return errors), and every long call copies its
//! inputs, then releases the GIL.

mod convert;
mod errors;
mod experiment;
mod gp;
mod pareto;
mod planner;

use pyo3::prelude::*;

/// The compiled core of the ``pmcts`` package; import ``pmcts`` instead.
#[pymodule]
fn _pmcts(module: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = module.py();
    module.add("__version__", env!("CARGO_PKG_VERSION"))?;
    module.add("PmctsError", py.get_type::<errors::PmctsError>())?;
    module.add("StuckError", py.get_type::<errors::StuckError>())?;
    add_submodule(module, "gp", gp::register)?;
    add_submodule(module, "pareto", pareto::register)?;
    add_submodule(module, "planner", planner::register)?;
    add_submodule(module, "experiment", experiment::register)?;
    Ok(())
}

/// Creates the submodule `pmcts.<name>`, fills it with `register`, and adds it to `parent` as
/// the attribute `<name>` (the package's `pmcts/<name>.py` re-exports its contents).
fn add_submodule(
    parent: &Bound<'_, PyModule>,
    name: &str,
    register: fn(&Bound<'_, PyModule>) -> PyResult<()>,
) -> PyResult<()> {
    let child = PyModule::new(parent.py(), &format!("pmcts.{name}"))?;
    register(&child)?;
    parent.add(name, child)
}
