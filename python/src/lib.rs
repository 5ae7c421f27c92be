//! `hawkswarm._hawkswarm`: hawk's command line inside the Python process, and Python layers as
//! safety methods. The Python package (`hawkswarm/`) wraps it: DataFrames, the PettingZoo
//! environment, errors as exceptions.
//!
//! Every command runs the same Rust code as the `hawk` binary (`hawk_launcher::cli::run_args`),
//! so a run from Python writes the same bytes as the CLI.

mod env;
mod layer;

use hawk_agent::safety::methods;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// `hawk ARGS…` in this process, without the GIL (a campaign's workers call Python layers
/// from their own threads). Returns (exit code, message): 0 success, 1 mission failed, 130
/// interrupted, each with an empty message; 2 bad input and 3 runtime failure with the
/// one-line reason.
#[pyfunction]
fn cli(py: Python<'_>, args: Vec<String>) -> (u8, String) {
    layer::install();
    let argv: Vec<String> = std::iter::once("hawk".to_owned()).chain(args).collect();
    match py.detach(|| hawk_launcher::cli::run_args(argv)) {
        Ok(code) => (code, String::new()),
        Err(failure) => (failure.exit_code(), failure.to_string()),
    }
}

/// The scenario file `path` with its `KEY=VALUE` overrides, validated as `hawk run` reads it,
/// as JSON.
#[pyfunction]
#[pyo3(signature = (path, sets = Vec::new()))]
fn load(path: &str, sets: Vec<String>) -> PyResult<String> {
    layer::install();
    let scenario = hawk_launcher::input::load_scenario(std::path::Path::new(path), &sets)
        .map_err(|e| PyValueError::new_err(format!("{e:#}")))?;
    serde_json::to_string(&scenario).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// Registers the Python callable `layer` as the safety method `name`. It flies in-process
/// (`run`, `compare`, `sweep`, the environment); a multi-process run's agents find a method
/// by its `py:module:callable` name.
#[pyfunction]
#[pyo3(signature = (name, layer, doc = String::new()))]
fn register(py: Python<'_>, name: &str, layer: Py<PyAny>, doc: String) -> PyResult<String> {
    layer::install();
    let made = layer::PyLayer::new(py, name, layer).map_err(PyValueError::new_err)?;
    let doc = if doc.is_empty() {
        "a Python layer".to_owned()
    } else {
        doc
    };
    methods::register(name, &doc, Box::new(made))
        .map(|m| m.name().to_owned())
        .map_err(|e| PyValueError::new_err(e.to_string()))
}

/// Every method this process knows: (name, one line).
#[pyfunction]
fn methods_list() -> Vec<(String, String)> {
    methods::all()
        .iter()
        .map(|e| (e.method.name().to_owned(), e.doc.to_owned()))
        .collect()
}

/// The program and first arguments a multi-process run starts its world and agents with
/// (`python -m hawkswarm`), instead of this executable.
#[pyfunction]
fn set_child_command(argv: Vec<String>) -> PyResult<()> {
    hawk_runtime::process::set_child_command(argv).map_err(PyValueError::new_err)
}

#[pymodule]
fn _hawkswarm(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(cli, m)?)?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(register, m)?)?;
    m.add_function(wrap_pyfunction!(methods_list, m)?)?;
    m.add_function(wrap_pyfunction!(set_child_command, m)?)?;
    m.add_class::<env::Episode>()?;
    Ok(())
}
