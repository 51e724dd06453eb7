// A flexible-joint controller in the shape of a ros2_control controller, without ROS: the
// lifecycle calls on_configure / on_activate / on_deactivate and the real-time update(time,
// period) returning OK or ERROR, with the state and command interfaces as plain arrays that the
// hardware side fills and reads (in ROS 2 they would be the loaned interfaces:
// joint/position, joint/velocity, motor/position, motor/velocity; motor/effort).
//
// update() never allocates or throws. It returns ERROR when the step's status is not OK (a bad
// measurement or time, a bad signal, or a fault latched until on_activate): the command is then
// the fault policy's torque, still finite, written all the same.
#ifndef FLEXJOINT_JOINT_CONTROLLER_HPP
#define FLEXJOINT_JOINT_CONTROLLER_HPP

#include <array>
#include <optional>
#include <string>

#include "flexjoint.hpp"

namespace flexjoint {

enum class return_type { OK, ERROR };

class FlexJointController {
  public:
    /// State interfaces: q, dq (link), th, dth (motor) [rad, rad/s].
    std::array<double, 4> state_interfaces{};
    /// Command interface: the motor torque tau_m [N m].
    std::array<double, 1> command_interfaces{};

    /// Creates the controller from a scenario TOML; ERROR with `error()` set on bad input.
    return_type on_configure(const std::string& scenario_toml) {
        try {
            controller_.emplace(scenario_toml);
            return return_type::OK;
        } catch (const Error& e) {
            error_ = e.what();
            return return_type::ERROR;
        }
    }

    /// Resets the controller (clears a latched fault): the next update is t0.
    return_type on_activate() {
        if (!controller_) return return_type::ERROR;
        controller_->reset();
        command_interfaces[0] = 0.0;
        return return_type::OK;
    }

    return_type on_deactivate() {
        command_interfaces[0] = 0.0;
        return return_type::OK;
    }

    /// One control period at `time` [s]; `period` [s] is what the controller manager measured
    /// (the guarded controller checks the time itself: t must advance by Ts).
    return_type update(double time, double /*period*/) noexcept {
        if (!controller_) return return_type::ERROR;
        int32_t result = 0;
        last_ = controller_->step(time, state_interfaces, result);
        if (result != FLEXJOINT_RESULT_OK) return return_type::ERROR;
        command_interfaces[0] = last_.tau_m;
        return last_.status == FLEXJOINT_STATUS_OK ? return_type::OK : return_type::ERROR;
    }

    /// Every signal of the last update, with its status.
    const Output& last() const noexcept { return last_; }
    const std::string& error() const noexcept { return error_; }

  private:
    std::optional<Controller> controller_;
    Output last_{};
    std::string error_;
};

}  // namespace flexjoint

#endif  // FLEXJOINT_JOINT_CONTROLLER_HPP
