//! The rigid-body dynamics of a chain (`flexjoint_core::chain`) for Python: M(q), C(q, q') q'
//! + g(q), g(q), inverse and forward dynamics at one state, for analysis and for the tests
//! against Pinocchio.

use flexjoint_core::chain::{aba::aba, crba::crba, rnea};
use flexjoint_core::schema::robot;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::spec::{guarded, Dict};

/// The joint values `name` as n numbers.
fn joint_values(name: &str, values: &[f64], n: usize) -> PyResult<()> {
    if values.len() != n {
        return Err(PyValueError::new_err(format!("{name}: expected {n} numbers (one per joint), got {}", values.len())));
    }
    Ok(())
}

/// The dynamics of the chain `robot` ({"gravity": [3 floats], "joints": [joint tables]}, as a
/// scenario's `robot.gravity` and `[[joints]]`) at (q, dq): {"M": (n, n), "nle": C dq + g,
/// "g": g, "rnea": M ddq + C dq + g, "aba": the ddq that `tau` gives}.
#[pyfunction]
pub fn chain_dynamics<'py>(
    py: Python<'py>,
    robot: &Bound<'py, PyDict>,
    q: Vec<f64>,
    dq: Vec<f64>,
    ddq: Vec<f64>,
    tau: Vec<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    guarded(|| {
        use flexjoint_core::schema::Tree;
        let tree = Dict(robot.clone());
        let error = |e: String| PyValueError::new_err(e);
        let joints = tree.get("joints").ok_or_else(|| PyValueError::new_err("joints: missing; the chain's joint tables, base to tip"))?;
        let tables = robot::joint_tables(joints).map_err(error)?;
        let chain = robot::chain(&tables, robot::gravity_of(tree.get("gravity"), "gravity").map_err(error)?).map_err(error)?;
        let n = chain.n();
        for (name, values) in [("q", &q), ("dq", &dq), ("ddq", &ddq), ("tau", &tau)] {
            joint_values(name, values, n)?;
        }
        let m = crba(&chain, &q);
        let rows: Vec<Vec<f64>> = m[..n].iter().map(|row| row[..n].to_vec()).collect();
        let out = PyDict::new(py);
        out.set_item("M", PyArray2::from_vec2(py, &rows)?)?;
        let vector = |v: [f64; flexjoint_core::chain::MAX_JOINTS]| PyArray1::from_slice(py, &v[..n]);
        out.set_item("nle", vector(rnea::bias(&chain, &q, &dq)))?;
        out.set_item("g", vector(rnea::gravity(&chain, &q)))?;
        out.set_item("rnea", vector(rnea::rnea(&chain, &q, &dq, &ddq)))?;
        out.set_item("aba", vector(aba(&chain, &q, &dq, &tau)))?;
        Ok(out)
    })
}
