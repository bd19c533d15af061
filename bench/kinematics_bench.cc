#include "bench/kinematics_bench.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "robot/kinematics.h"
#include "robot/reference_kinematics.h"

namespace vigil::bench {

namespace {

// Uniform in the joint limits; unbounded joints (the omni base) in ±2 m or ±π.
std::vector<Eigen::VectorXd> RandomConfigurations(const robot::Model& model,
                                                  int count, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Eigen::VectorXd> out;
  for (int i = 0; i < count; ++i) {
    Eigen::VectorXd q(model.num_dofs());
    for (int d = 0; d < model.num_dofs(); ++d) {
      const robot::Dof& dof = model.dofs[d];
      const double span = dof.type == robot::DofType::kRevolute ? M_PI : 2.0;
      const double lo = std::max(dof.q_min, -span);
      const double hi = std::min(dof.q_max, span);
      q[d] = std::uniform_real_distribution<double>(lo, hi)(rng);
    }
    out.push_back(std::move(q));
  }
  return out;
}

}  // namespace

Report RunKinematicsBench(const robot::Model& model,
                          const KinematicsBenchOptions& options) {
  constexpr int kConfigurations = 1024;
  const std::vector<Eigen::VectorXd> qs =
      RandomConfigurations(model, kConfigurations, options.seed);
  const auto q_at = [&](int i) -> const Eigen::VectorXd& {
    return qs[i % kConfigurations];
  };
  const int n = options.iterations;
  const int warmup = std::max(1, n / 10);
  robot::Data data(model);

  Report report;
  report.benchmark = "kinematics";
  report.results.push_back(TimeEach("fk_links", "us", warmup, n, [&](int i) {
    robot::ForwardKinematics(model, data, q_at(i));
  }));
  report.results.push_back(
      TimeEach("fk_spheres_jacobians", "us", warmup, n, [&](int i) {
        robot::ForwardKinematics(model, data, q_at(i));
        robot::ComputeSphereCentres(model, data);
        robot::ComputeSphereJacobians(model, data);
      }));
  report.results.push_back(TimeEach("all_kinematics", "us", warmup, n, [&](int i) {
    robot::ComputeAllKinematics(model, data, q_at(i));
  }));

  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(model.num_dofs(), model.num_dofs());
  const Eigen::Vector3d w(0.3, -0.2, 0.9);
  report.results.push_back(TimeEach("sphere_hessians", "us", warmup, n, [&](int i) {
    robot::ForwardKinematics(model, data, q_at(i));
    robot::ComputeSphereCentres(model, data);
    H.setZero();
    for (int s = 0; s < model.num_spheres(); ++s) {
      robot::AddPointHessian(model, data, model.spheres[s].link,
                             data.p_WS.col(s), w, H);
    }
  }));

  // The reference is ~100x slower: fewer calls keep the run short.
  const int reference_n = std::max(50, n / 50);
  report.results.push_back(TimeEach(
      "reference_fk_spheres_jacobians", "us", std::max(1, reference_n / 10),
      reference_n, [&](int i) {
        const robot::ReferenceKinematics ref =
            robot::ComputeReferenceKinematics(model, q_at(i));
        H(0, 0) += ref.p_WS(0, 0);  // keep the result alive
      }));
  report.AddRatio("fk_spheres_jacobians", "reference_fk_spheres_jacobians");
  return report;
}

}  // namespace vigil::bench
