//! The core's own elementary functions (`flexjoint_core::lane`), evaluated on a numpy array one
//! value at a time (`f64`) or eight side by side (`Wide<8>`), so that tests can measure them
//! against an exact reference and check that both widths give the same bits. Private: not part
//! of the Python API.

use flexjoint_core::lane::{self, Lane, Wide};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// `name` (sin, cos, tanh) of every element of `x`, at lane width 1, 4 or 8.
#[pyfunction]
#[pyo3(name = "_elementary")]
pub fn elementary<'py>(py: Python<'py>, name: &str, x: PyReadonlyArray1<'py, f64>, width: usize) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let x = x.as_slice()?;
    let out = match (name, width) {
        ("sin", 1) => x.iter().map(|&v| lane::sin(v)).collect(),
        ("cos", 1) => x.iter().map(|&v| lane::cos(v)).collect(),
        ("tanh", 1) => x.iter().map(|&v| lane::tanh(v)).collect(),
        ("sin", 4) => wide::<4>(x, lane::sin),
        ("cos", 4) => wide::<4>(x, lane::cos),
        ("tanh", 4) => wide::<4>(x, lane::tanh),
        ("sin", 8) => wide::<8>(x, lane::sin),
        ("cos", 8) => wide::<8>(x, lane::cos),
        ("tanh", 8) => wide::<8>(x, lane::tanh),
        _ => return Err(PyValueError::new_err(format!("_elementary: no function {name:?} at width {width} (sin, cos, tanh; 1, 4, 8)"))),
    };
    Ok(Vec::into_pyarray(out, py))
}

/// `f` on N values at a time; the last group is padded with its first value.
fn wide<const N: usize>(x: &[f64], f: fn(Wide<N>) -> Wide<N>) -> Vec<f64> {
    let mut out = Vec::with_capacity(x.len());
    for group in x.chunks(N) {
        let y = f(Wide::from_fn(|i| *group.get(i).unwrap_or(&group[0])));
        out.extend((0..group.len()).map(|i| y.lane(i)));
    }
    out
}
