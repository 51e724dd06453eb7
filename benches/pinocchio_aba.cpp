// Pinocchio's articulated-body algorithm (pinocchio::aba, C++) on a robot given as URDF, timed
// at the states of `flexjoint-bench ROUNDS chain` (benches/src/chain.rs, `state`): the same
// formula, so that q'' of state 0 can be compared with ours. benches/run.py writes the URDF from
// the scenario's [[joints]], compiles this file against the `pin` wheel's headers and libraries
// and alternates it with the Rust timing.
//
//     pinocchio_aba URDF ROUNDS GX GY GZ
//
// Prints one JSON line: the median over ROUNDS rounds (after one warm-up round) of the cost of
// one pinocchio::aba call [ns], nq, and q'' at state 0.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include <pinocchio/algorithm/aba.hpp>  // with pinocchio/multibody.hpp: Model, Data (Pinocchio 4)
#include <pinocchio/parsers/urdf.hpp>

namespace {

constexpr int kStates = 1000;  // chain.rs: STATES
constexpr int kPasses = 50;    // chain.rs: PASSES

// State k of joint i: q, q', tau (chain.rs, `state`).
void state(int k, int i, double& q, double& dq, double& tau) {
  const double kk = k, ii = i;
  q = 1.2 * std::sin(0.7 * kk + 1.3 * ii);
  dq = std::cos(0.3 * kk + 0.9 * ii + 0.5);
  tau = 5.0 * std::sin(0.11 * kk + 2.1 * ii + 1.0);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 6) {
    std::fprintf(stderr, "usage: %s URDF ROUNDS GX GY GZ\n", argv[0]);
    return 2;
  }
  const int rounds = std::atoi(argv[2]);
  pinocchio::Model model;
  pinocchio::urdf::buildModel(argv[1], model);
  model.gravity.linear() << std::atof(argv[3]), std::atof(argv[4]), std::atof(argv[5]);
  pinocchio::Data data(model);
  if (model.nq != model.nv) {
    std::fprintf(stderr, "nq = %d != nv = %d: the URDF's joints must be revolute\n", model.nq, model.nv);
    return 1;
  }
  const int n = model.nv;
  std::vector<Eigen::VectorXd> qs(kStates, Eigen::VectorXd(n)), dqs(kStates, Eigen::VectorXd(n)),
      taus(kStates, Eigen::VectorXd(n));
  for (int k = 0; k < kStates; ++k)
    for (int i = 0; i < n; ++i) state(k, i, qs[k][i], dqs[k][i], taus[k][i]);

  pinocchio::aba(model, data, qs[0], dqs[0], taus[0]);
  const Eigen::VectorXd ddq0 = data.ddq;

  std::vector<double> per_call;
  double sink = 0.0;
  for (int round = 0; round <= rounds; ++round) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int pass = 0; pass < kPasses; ++pass)
      for (int k = 0; k < kStates; ++k) pinocchio::aba(model, data, qs[k], dqs[k], taus[k]);
    const auto t1 = std::chrono::steady_clock::now();
    sink += data.ddq[0];
    if (round > 0)  // round 0 warms caches
      per_call.push_back(std::chrono::duration<double>(t1 - t0).count() / (double(kPasses) * kStates));
  }
  std::sort(per_call.begin(), per_call.end());
  const double median = per_call[per_call.size() / 2];

  std::printf("{\"pinocchio\": \"%s\", \"nq\": %d, \"states\": %d, \"rounds\": %d, \"aba_ns\": %.3f, \"ddq0\": [",
              PINOCCHIO_VERSION, n, kStates, rounds, median * 1e9);
  for (int i = 0; i < n; ++i) std::printf("%s%.17e", i ? ", " : "", ddq0[i]);
  std::printf("], \"sink\": %.3e}\n", sink);
  return 0;
}
