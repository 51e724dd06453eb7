//! The per-step controller of a robot with n joints for Python (`flexjoint.Controller` of a
//! scenario with `[[joints]]`): the core's `ChainController`, one guarded controller per joint.

use flexjoint_core::chain::controller::{ChainController, NO_OUTPUT};
use flexjoint_core::chain::MAX_JOINTS;
use flexjoint_core::control::guard::GuardedOutput;
use flexjoint_core::schema::joints::read_chain;
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::spec::{guarded, Dict};

#[pyclass(name = "CoreChainController", module = "flexjoint._core")]
pub struct CoreChainController {
    controller: ChainController,
    last: [GuardedOutput; MAX_JOINTS],
    last_status: u32,
}

/// `values` as one number per joint, or a ValueError naming `name`.
fn per_joint(name: &str, values: &[f64], n: usize) -> PyResult<()> {
    if values.len() != n {
        return Err(PyValueError::new_err(format!("{name}: expected {n} numbers (one per joint), got {}", values.len())));
    }
    Ok(())
}

#[pymethods]
impl CoreChainController {
    /// The controllers of a scenario with `[[joints]]` (nested dicts, as its TOML file).
    #[new]
    fn new(scenario: &Bound<PyDict>) -> PyResult<Self> {
        guarded(|| {
            let read = read_chain(&Dict(scenario.clone())).map_err(PyValueError::new_err)?;
            let controller = read.controller().map_err(|e| PyValueError::new_err(e.to_string()))?;
            Ok(CoreChainController { controller, last: [NO_OUTPUT; MAX_JOINTS], last_status: 0 })
        })
    }

    /// Number of joints.
    #[getter]
    fn n(&self) -> usize {
        self.controller.n()
    }

    /// Every joint back to its initial state with no fault; the next step is t0.
    fn reset(&mut self) {
        self.controller.reset();
        (self.last, self.last_status) = ([NO_OUTPUT; MAX_JOINTS], 0);
    }

    /// One control period: the joints' measured q, q', th, th' (n numbers each) at `t`; returns
    /// tau_m, one per joint, always finite (see `status`).
    fn step<'py>(&mut self, py: Python<'py>, t: f64, q: Vec<f64>, dq: Vec<f64>, th: Vec<f64>, dth: Vec<f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guarded(|| {
            let n = self.controller.n();
            for (name, values) in [("q", &q), ("dq", &dq), ("th", &th), ("dth", &dth)] {
                per_joint(name, values, n)?;
            }
            let mut x = [[0.0; 4]; MAX_JOINTS];
            for (j, x) in x.iter_mut().enumerate().take(n) {
                *x = [q[j], dq[j], th[j], dth[j]];
            }
            self.last_status = self.controller.step(t, &x[..n], &mut self.last[..n]) as u32;
            Ok(PyArray1::from_iter(py, self.last[..n].iter().map(|o| o.out.tau_m)))
        })
    }

    /// The latched fault as its code (0 ok, 1 bad measurement, 2 bad time, 3 bad signal).
    fn status(&self) -> u32 {
        self.controller.fault().map_or(0, |f| f.cause as u32)
    }

    /// The joint whose input or signal caused the latched fault, or None.
    fn fault_joint(&self) -> Option<usize> {
        self.controller.fault().map(|f| f.joint)
    }

    /// Joint `joint`'s discretised DOB filters as {"Q": (A, B, C, D), "QGinv": (A, B, C, D)},
    /// or None without a DOB.
    fn dob_filters<'py>(&self, py: Python<'py>, joint: usize) -> PyResult<Option<Bound<'py, PyDict>>> {
        let n = self.controller.n();
        if joint >= n {
            return Err(PyValueError::new_err(format!("joint = {joint}: allowed values are 0 ..= {}", n - 1)));
        }
        crate::dob_filters_dict(py, self.controller.joint(joint).controller())
    }

    /// The signals of the last step, each one number per joint (q_d, th_d, tau, u0, u_d,
    /// tau_m, sigma, dhat), and the step's status code (0-4).
    fn last<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let n = self.controller.n();
        let outputs = &self.last[..n];
        let d = PyDict::new(py);
        let signals: [(&str, fn(&GuardedOutput) -> f64); 8] = [
            ("q_d", |o| o.out.q_d),
            ("th_d", |o| o.out.th_d),
            ("tau", |o| o.out.tau),
            ("u0", |o| o.out.u0),
            ("u_d", |o| o.out.u_d),
            ("tau_m", |o| o.out.tau_m),
            ("sigma", |o| o.out.sigma),
            ("dhat", |o| o.out.dhat),
        ];
        for (name, signal) in signals {
            d.set_item(name, PyArray1::from_iter(py, outputs.iter().map(signal)))?;
        }
        d.set_item("status", self.last_status)?;
        Ok(d)
    }
}
