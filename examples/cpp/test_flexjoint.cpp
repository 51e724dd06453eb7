// Tests of flexjoint.hpp (RAII, move-only, errors) and the ros2_control-shaped adapter, run by
// make test:  test_flexjoint_cpp SCENARIO.toml
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <type_traits>

#include "flexjoint.hpp"
#include "flexjoint_joint_controller.hpp"

static int failures = 0;
#define CHECK(cond)                                                              \
    do {                                                                         \
        if (!(cond)) {                                                           \
            std::fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
            ++failures;                                                          \
        }                                                                        \
    } while (0)

static_assert(!std::is_copy_constructible<flexjoint::Controller>::value, "move-only");
static_assert(!std::is_copy_assignable<flexjoint::Controller>::value, "move-only");
static_assert(std::is_nothrow_move_constructible<flexjoint::Controller>::value, "movable");
static_assert(std::is_nothrow_move_assignable<flexjoint::Controller>::value, "movable");

static std::string read(const char* path) {
    std::ifstream file(path, std::ios::binary);
    std::ostringstream text;
    text << file.rdbuf();
    return text.str();
}

// The plant of eq. 1 (Table 2), semi-implicit Euler at Ts, no disturbance.
static void plant_step(std::array<double, 4>& x, double tau_m, double h) {
    const double M = 0.441, MGL = 41.16, K = 100.0, D = 1.232, B = 0.55;
    double joint = K * (x[2] - x[0]) + D * (x[3] - x[1]);
    x[1] += h * (joint - MGL * std::sin(x[0])) / M;
    x[3] += h * (tau_m - joint) / B;
    x[0] += h * x[1];
    x[2] += h * x[3];
}

int main(int argc, char** argv) {
    if (argc < 2) return 2;
    const std::string scenario = read(argv[1]);
    const double ts = 1e-4;

    CHECK(!flexjoint::Controller::version().empty());
    CHECK(flexjoint::Controller::footprint() > 0);

    // Bad input: an exception naming the key.
    std::string bad = scenario;
    bad.replace(bad.find("B0 = 0.11"), 9, "B0 = -1.0");
    try {
        flexjoint::Controller c(bad);
        CHECK(false);
    } catch (const flexjoint::Error& e) {
        CHECK(std::strstr(e.what(), "controller.B0") != nullptr);
    }

    // Move-only ownership: the moved-from wrapper holds nothing and its step is an error code.
    flexjoint::Controller a = flexjoint::Controller::from_file(argv[1]);
    flexjoint::Controller b(std::move(a));
    CHECK(!a && b);
    int32_t result = 0;
    a.step(0.0, {0.0, 0.0, 0.0, 0.0}, result);
    CHECK(result == FLEXJOINT_RESULT_NULL_POINTER);
    try {
        a.step(0.0, {0.0, 0.0, 0.0, 0.0});
        CHECK(false);
    } catch (const flexjoint::Error&) {
    }
    a = std::move(b);
    CHECK(a && !b);

    // The adapter closes the loop; its commands are the wrapper's, bit for bit.
    flexjoint::FlexJointController adapter;
    CHECK(adapter.on_configure(bad) == flexjoint::return_type::ERROR && !adapter.error().empty());
    CHECK(adapter.on_configure(scenario) == flexjoint::return_type::OK);
    CHECK(adapter.on_activate() == flexjoint::return_type::OK);
    std::array<double, 4> x{};
    bool all_ok = true, same = true;
    for (long k = 0; k < 30000; ++k) {
        double t = k * ts;
        adapter.state_interfaces = x;
        all_ok &= adapter.update(t, ts) == flexjoint::return_type::OK;
        flexjoint::Output direct = a.step(t, x);
        same &= std::memcmp(&direct.tau_m, &adapter.command_interfaces[0], sizeof(double)) == 0;
        plant_step(x, adapter.command_interfaces[0], ts);
    }
    CHECK(all_ok);
    CHECK(same);
    CHECK(std::fabs(x[0] - 1.0) < 0.1);  // q near q_d = 1 rad after 3 s

    // A NaN sensor reading: ERROR, a finite command, latched until on_activate.
    adapter.state_interfaces = {NAN, 0.0, 0.0, 0.0};
    CHECK(adapter.update(3.0, ts) == flexjoint::return_type::ERROR);
    CHECK(adapter.last().status == FLEXJOINT_STATUS_BAD_MEASUREMENT);
    CHECK(std::isfinite(adapter.command_interfaces[0]));
    adapter.state_interfaces = x;
    CHECK(adapter.update(3.0 + ts, ts) == flexjoint::return_type::ERROR);
    CHECK(adapter.last().status == FLEXJOINT_STATUS_LATCHED);
    CHECK(adapter.on_activate() == flexjoint::return_type::OK);
    CHECK(adapter.update(0.0, ts) == flexjoint::return_type::OK);

    // A jump of the clock is a bad time.
    CHECK(adapter.update(0.5, ts) == flexjoint::return_type::ERROR);
    CHECK(adapter.last().status == FLEXJOINT_STATUS_BAD_TIME);

    if (failures == 0) std::printf("flexjoint C++ wrapper and adapter: all checks passed\n");
    return failures == 0 ? 0 : 1;
}
