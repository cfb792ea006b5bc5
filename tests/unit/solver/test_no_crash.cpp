// SPDX-License-Identifier: MIT
// Property: no input crashes the solver or the detector. Random pose sets (wild scales, offsets,
// indefinite or zero covariances, NaN/Inf sprinkled, tiny n, every model × method) and random
// recordings either give an error value or a result whose verdict is consistent with its reasons.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "calib/solver/solve.hpp"
#include "calib/solver/static_detector.hpp"

namespace calib::solver {
namespace {

double wild(std::mt19937_64& rng) {
  std::uniform_int_distribution<int> kind(0, 19);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  switch (kind(rng)) {
    case 0:
      return std::numeric_limits<double>::quiet_NaN();
    case 1:
      return std::numeric_limits<double>::infinity();
    case 2:
      return 0.0;
    case 3:
      return 1e300 * u(rng);
    case 4:
      return 1e-300 * u(rng);
    default:
      return std::pow(10.0, 4.0 * u(rng)) * u(rng);
  }
}

TEST(NoCrash, RandomPoseSets) {
  std::mt19937_64 rng(99);
  std::uniform_int_distribution<int> count(0, 30), model(0, 4), method(0, 4), nsamp(-1, 300);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int results = 0;
  for (int iter = 0; iter < 1500; ++iter) {
    const bool sane = iter % 2 == 0;  // half: plausible sensors with random flaws
    const double scale = std::pow(10.0, 4.0 * u(rng));
    std::vector<PoseWindow> poses(static_cast<std::size_t>(count(rng)));
    for (auto& p : poses) {
      for (int i = 0; i < 3; ++i) {
        p.mean(i) = sane ? scale * (u(rng) + 0.01 * u(rng)) : wild(rng);
        for (int j = 0; j < 3; ++j)
          p.cov(i, j) = sane ? (i == j ? 1e-4 * scale * scale * std::abs(u(rng)) : 0.0) : wild(rng);
      }
      if (sane && u(rng) > 0.9) p.cov(0, 1) = p.cov(1, 0) = 10.0 * scale * scale;  // indefinite
      p.n = sane ? std::max(1, nsamp(rng)) : nsamp(rng);
      p.temp_c = 20.0 + 10.0 * u(rng);
      if (u(rng) > 0.5) p.gravity_dir = Eigen::Vector3d(u(rng), u(rng), u(rng));
    }
    SolveOptions opt;
    opt.model = static_cast<Model>(model(rng));
    opt.method = static_cast<Method>(method(rng));
    opt.temperature_terms = u(rng) > 0.7;
    opt.robust = u(rng) > 0.5;
    opt.compute_lopo = u(rng) > 0.9;
    auto r = solve(poses, opt);
    if (r.has_value()) {
      ++results;
      EXPECT_EQ(r->accepted, r->reasons.empty());
      EXPECT_EQ(r->poses.size(), poses.size());
    } else {
      EXPECT_FALSE(r.error().message.empty());
    }
  }
  EXPECT_GT(results, 0);
}

TEST(NoCrash, RandomRecordings) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> len(0, 3000);
  for (int iter = 0; iter < 200; ++iter) {
    Recording rec;
    const int n = len(rng);
    double t = 0.0;
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    for (int k = 0; k < n; ++k) {
      t += iter % 7 == 0 ? std::abs(u(rng)) : 0.01 * (1.0 + (u(rng) > 0.99 ? 50.0 : 0.0));
      if (iter % 3 == 0)
        x += Eigen::Vector3d(u(rng), u(rng), u(rng));  // random walk
      else if (k % 300 == 0)
        x = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 1000.0;  // steps
      rec.t_s.push_back(t);
      rec.accel.push_back(x + Eigen::Vector3d(u(rng), u(rng), u(rng)) * (iter % 5 == 0 ? 0.0 : 3.0));
    }
    StaticDetectorOptions det;
    det.range_units = iter % 4 == 0 ? 900.0 : 0.0;
    auto rep = detect_static(rec, det);
    if (!rep) continue;
    for (const auto& p : rep->poses) {
      EXPECT_GT(p.n, 0);
      EXPECT_TRUE(p.mean.allFinite());
      EXPECT_LE(p.t_start_s, p.t_end_s);
    }
    auto r = solve(rep->poses, {});
    if (r) {
      EXPECT_EQ(r->accepted, r->reasons.empty());
    }
  }
}

}  // namespace
}  // namespace calib::solver
