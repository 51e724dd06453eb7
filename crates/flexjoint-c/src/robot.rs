//! The C ABI of a robot with n joints: the core's `ChainController` (one guarded controller per
//! joint, one fault for the robot; docs/deploy_faults.md) behind a handle created from a
//! scenario TOML with `[[joints]]`, stepped once per control period without allocating.
//!
//! The entry points follow the single-joint ones (`flexjoint_controller_*`): panics are caught,
//! pointers and sizes checked, [`FlexjointResult`] codes returned.

use core::ffi::{c_char, CStr};
use core::mem::size_of;

use flexjoint_core::chain::controller::{ChainController, NO_OUTPUT};
use flexjoint_core::chain::MAX_JOINTS;
use flexjoint_core::control::GuardedOutput;

use super::{free_handle, guard, new_handle, with_handle, FlexjointOutput, FlexjointResult};

/// An opaque robot controller handle: created by `flexjoint_robot_new`, freed by
/// `flexjoint_robot_free`.
pub struct FlexjointRobot {
    controller: ChainController,
}

fn create(scenario_toml: *const c_char) -> Result<Box<FlexjointRobot>, String> {
    if scenario_toml.is_null() {
        return Err("scenario_toml: null pointer".into());
    }
    let text = unsafe { CStr::from_ptr(scenario_toml) }.to_str().map_err(|e| format!("scenario TOML: not UTF-8 ({e})"))?;
    Ok(Box::new(FlexjointRobot { controller: super::scenario::chain_controller(text)? }))
}

/// Creates the controller of a robot from a scenario with `[robot]` and `[[joints]]` given as
/// TOML text (NUL-terminated UTF-8, as `flexjoint.load_scenario` reads it, checked by the same
/// schema). Returns the handle, or null with a message naming the key (and the joint) written
/// into `error` (`error_len` bytes at most, NUL included; `error` may be null).
#[no_mangle]
pub unsafe extern "C" fn flexjoint_robot_new(scenario_toml: *const c_char, error: *mut c_char, error_len: usize) -> *mut FlexjointRobot {
    new_handle("the robot", error, error_len, || create(scenario_toml))
}

/// The robot's number of joints n (0 for a null handle).
#[no_mangle]
pub unsafe extern "C" fn flexjoint_robot_joints(robot: *const FlexjointRobot) -> usize {
    guard(0, || if robot.is_null() { 0 } else { (*robot).controller.n() })
}

/// One control period at time `t` [s] for the joints' measured q, dq, th, dth (arrays of `n`
/// values each, `n` the robot's joints): writes one output per joint into `out[0..n]`, whose
/// element size the caller passes (`sizeof(FlexjointOutput)`). Allocation-free. Returns a
/// [`FlexjointResult`] code (`BAD_LENGTH` if `n` is not the robot's joints); on success each
/// joint's status is `out[i].status`, and a fault of any joint gives every joint its policy's torque.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn flexjoint_robot_step(
    robot: *mut FlexjointRobot,
    t: f64,
    q: *const f64,
    dq: *const f64,
    th: *const f64,
    dth: *const f64,
    n: usize,
    out: *mut FlexjointOutput,
    out_size: usize,
) -> i32 {
    guard(FlexjointResult::Internal as i32, || {
        if robot.is_null() || out.is_null() || [q, dq, th, dth].iter().any(|p| p.is_null()) {
            return FlexjointResult::NullPointer as i32;
        }
        if out_size < size_of::<FlexjointOutput>() {
            return FlexjointResult::BadSize as i32;
        }
        let controller = &mut (*robot).controller;
        if n != controller.n() {
            return FlexjointResult::BadLength as i32;
        }
        let mut x = [[0.0; 4]; MAX_JOINTS];
        for (i, x) in x.iter_mut().enumerate().take(n) {
            *x = [*q.add(i), *dq.add(i), *th.add(i), *dth.add(i)];
        }
        let mut outputs: [GuardedOutput; MAX_JOINTS] = [NO_OUTPUT; MAX_JOINTS];
        controller.step(t, &x[..n], &mut outputs[..n]);
        for (i, o) in outputs[..n].iter().enumerate() {
            // The caller's elements are `out_size` bytes apart (its struct may be larger).
            let slot = (out as *mut u8).add(i * out_size) as *mut FlexjointOutput;
            slot.write_unaligned(FlexjointOutput::new(&o.out, o.status as u32));
        }
        FlexjointResult::Ok as i32
    })
}

/// The joint whose input or signal caused the robot's latched fault, written into `*joint`
/// (-1: no fault). Returns a [`FlexjointResult`] code.
#[no_mangle]
pub unsafe extern "C" fn flexjoint_robot_fault_joint(robot: *const FlexjointRobot, joint: *mut i32) -> i32 {
    guard(FlexjointResult::Internal as i32, || {
        if robot.is_null() || joint.is_null() {
            return FlexjointResult::NullPointer as i32;
        }
        joint.write((*robot).controller.fault().map_or(-1, |f| f.joint as i32));
        FlexjointResult::Ok as i32
    })
}

/// Returns every joint to its initial state with no fault: the next step is t0.
#[no_mangle]
pub unsafe extern "C" fn flexjoint_robot_reset(robot: *mut FlexjointRobot) -> i32 {
    with_handle(robot, |r| {
        r.controller.reset();
        FlexjointResult::Ok as i32
    })
}

/// Frees a handle from `flexjoint_robot_new`; null is ignored.
#[no_mangle]
pub unsafe extern "C" fn flexjoint_robot_free(robot: *mut FlexjointRobot) {
    free_handle(robot)
}

#[cfg(test)]
mod tests {
    use super::*;
    use flexjoint_core::control::FaultStatus;

    const TWO_LINK: &str = include_str!("../../../scenarios/n_joints/two_link.toml");

    fn new(text: &str) -> (*mut FlexjointRobot, String) {
        let source = std::ffi::CString::new(text).unwrap();
        let mut buf = [0 as c_char; 256];
        let h = unsafe { flexjoint_robot_new(source.as_ptr(), buf.as_mut_ptr(), buf.len()) };
        (h, unsafe { CStr::from_ptr(buf.as_ptr()) }.to_str().unwrap().to_string())
    }

    fn step(h: *mut FlexjointRobot, t: f64, x: &[[f64; 2]; 4], out: &mut [FlexjointOutput; 2]) -> i32 {
        unsafe { flexjoint_robot_step(h, t, x[0].as_ptr(), x[1].as_ptr(), x[2].as_ptr(), x[3].as_ptr(), 2, out.as_mut_ptr(), size_of::<FlexjointOutput>()) }
    }

    #[test]
    fn the_robot_steps_as_the_cores_chain_controller() {
        let (h, message) = new(TWO_LINK);
        assert!(!h.is_null(), "{message}");
        assert_eq!(unsafe { flexjoint_robot_joints(h) }, 2);
        let mut reference = super::super::scenario::chain_controller(TWO_LINK).unwrap();
        let mut out = [FlexjointOutput::default(); 2];
        let mut expected = [NO_OUTPUT; 2];
        for k in 0..500 {
            let s = k as f64 * 0.01;
            let x = [[0.3 + 0.1 * s.sin(), 0.2 - 0.05 * s], [0.1 * s.cos(), -0.05], [0.34 + 0.1 * s.sin(), 0.2], [0.0, 0.01 * s]];
            let t = k as f64 * 1e-3;
            assert_eq!(step(h, t, &x, &mut out), 0);
            let measured: [[f64; 4]; 2] = core::array::from_fn(|j| [x[0][j], x[1][j], x[2][j], x[3][j]]);
            reference.step(t, &measured, &mut expected);
            for j in 0..2 {
                assert_eq!(out[j], FlexjointOutput::new(&expected[j].out, expected[j].status as u32), "joint {j}, period {k}");
            }
        }
        unsafe { flexjoint_robot_free(h) };
    }

    #[test]
    fn a_bad_measurement_of_one_joint_stops_the_robot() {
        let (h, _) = new(TWO_LINK);
        let mut out = [FlexjointOutput::default(); 2];
        let good = [[0.3, 0.2], [0.0; 2], [0.35, 0.25], [0.0; 2]];
        assert_eq!(step(h, 0.0, &good, &mut out), 0);
        assert!(out.iter().all(|o| o.tau_m != 0.0 && o.status == 0));
        let mut bad = good;
        bad[2][1] = f64::NAN;
        assert_eq!(step(h, 1e-3, &bad, &mut out), 0);
        assert!(out.iter().all(|o| o.tau_m == 0.0 && o.status == FaultStatus::BadMeasurement as u32));
        let mut joint = -2;
        assert_eq!(unsafe { flexjoint_robot_fault_joint(h, &mut joint) }, 0);
        assert_eq!(joint, 1);
        assert_eq!(unsafe { flexjoint_robot_reset(h) }, 0);
        assert_eq!(unsafe { flexjoint_robot_fault_joint(h, &mut joint) }, 0);
        assert_eq!(joint, -1);
        unsafe { flexjoint_robot_free(h) };
    }

    #[test]
    fn bad_input_is_named_and_pointers_lengths_and_sizes_are_checked() {
        let (h, message) = new(&TWO_LINK.replace("K = 100.0                      # [N m/rad] source paper Table 2\n", "K = -1.0\n"));
        assert!(h.is_null());
        assert_eq!(message, "joints[1].K = -1.0: allowed values are finite numbers > 0");
        let (h, _) = new(TWO_LINK);
        let x = [0.0; 2];
        let mut out = [FlexjointOutput::default(); 2];
        let size = size_of::<FlexjointOutput>();
        unsafe {
            assert_eq!(flexjoint_robot_step(h, 0.0, x.as_ptr(), core::ptr::null(), x.as_ptr(), x.as_ptr(), 2, out.as_mut_ptr(), size), -1);
            assert_eq!(flexjoint_robot_step(h, 0.0, x.as_ptr(), x.as_ptr(), x.as_ptr(), x.as_ptr(), 2, out.as_mut_ptr(), size - 1), -2);
            assert_eq!(flexjoint_robot_step(h, 0.0, x.as_ptr(), x.as_ptr(), x.as_ptr(), x.as_ptr(), 1, out.as_mut_ptr(), size), -4);
            assert_eq!(out, [FlexjointOutput::default(); 2]);
            assert_eq!(flexjoint_robot_joints(core::ptr::null()), 0);
            assert_eq!(flexjoint_robot_reset(core::ptr::null_mut()), -1);
            flexjoint_robot_free(core::ptr::null_mut());
            flexjoint_robot_free(h);
        }
    }
}
