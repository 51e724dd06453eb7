// flexjoint.hpp: a C++17 RAII wrapper of the flexjoint C ABI (flexjoint.h).
//
// flexjoint::Controller owns one controller handle: created from a scenario TOML (throws
// flexjoint::Error with the library's message, naming the key, on bad input), move-only, freed
// by its destructor. step() is noexcept and allocation-free: it returns the output struct, whose
// status says whether the measurement was good (FLEXJOINT_STATUS_OK) or the torque is the fault
// policy's (docs/deploy_faults.md).
#ifndef FLEXJOINT_HPP
#define FLEXJOINT_HPP

#include <array>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "flexjoint.h"

namespace flexjoint {

using Output = FlexjointOutput;

class Error : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

class Controller {
  public:
    /// A controller from a scenario given as TOML text.
    explicit Controller(const std::string& scenario_toml) {
        char message[512] = {0};
        handle_ = flexjoint_controller_new(scenario_toml.c_str(), message, sizeof message);
        if (handle_ == nullptr) throw Error(std::string("flexjoint: ") + message);
    }

    /// A controller from a scenario file.
    static Controller from_file(const std::string& path) {
        std::ifstream file(path, std::ios::binary);
        if (!file) throw Error("flexjoint: cannot read " + path);
        std::ostringstream text;
        text << file.rdbuf();
        return Controller(text.str());
    }

    Controller(const Controller&) = delete;
    Controller& operator=(const Controller&) = delete;
    Controller(Controller&& other) noexcept : handle_(std::exchange(other.handle_, nullptr)) {}
    Controller& operator=(Controller&& other) noexcept {
        if (this != &other) {
            flexjoint_controller_free(handle_);
            handle_ = std::exchange(other.handle_, nullptr);
        }
        return *this;
    }
    ~Controller() { flexjoint_controller_free(handle_); }

    /// False once moved from.
    explicit operator bool() const noexcept { return handle_ != nullptr; }

    /// One control period at time t [s] for the measured state x = (q, dq, th, dth). The call's
    /// result code is returned through `result` (FLEXJOINT_RESULT_OK, or a negative code: a
    /// moved-from controller gives FLEXJOINT_RESULT_NULL_POINTER and a zero output).
    Output step(double t, const std::array<double, 4>& x, int32_t& result) noexcept {
        Output out{};
        result = flexjoint_controller_step(handle_, t, x[0], x[1], x[2], x[3], &out, sizeof out);
        return out;
    }

    /// As above, throwing Error when the call itself fails (never for a fault status).
    Output step(double t, const std::array<double, 4>& x) {
        int32_t result = 0;
        Output out = step(t, x, result);
        if (result != FLEXJOINT_RESULT_OK) throw Error("flexjoint: step failed with code " + std::to_string(result));
        return out;
    }

    /// Back to the initial state: the next step is t0.
    void reset() {
        if (flexjoint_controller_reset(handle_) != FLEXJOINT_RESULT_OK) throw Error("flexjoint: reset failed");
    }

    /// Bytes one controller owns.
    static std::size_t footprint() noexcept { return flexjoint_controller_footprint(); }
    static std::string version() { return flexjoint_version(); }

  private:
    FlexjointController* handle_ = nullptr;
};

}  // namespace flexjoint

#endif  // FLEXJOINT_HPP
