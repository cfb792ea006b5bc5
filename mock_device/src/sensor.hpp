// SPDX-License-Identifier: MIT
// The sensor's output stage: specific force → raw counts through the truth model, plus
// white noise, rounded to integer counts and saturated at the accelerometer range
// (two's-complement style: [−range·c, range·c − 1]). Optional gyro (counts of
// gyro_counts_per_dps) and temperature (0.01 °C) channels.
#pragma once

#include <array>
#include <cstdint>

#include "noise.hpp"
#include "truth_model.hpp"

namespace calib::mock {

struct SensorConfig {
  double range_g = 16.0;
  double counts_per_g = 2048.0;
  double gyro_counts_per_dps = 16.4;
  double gyro_range_dps = 2000.0;
};

struct RawReading {
  std::array<std::int32_t, 3> accel{};
  std::array<std::int32_t, 3> gyro{};
  std::int16_t temp_centi_c = 0;
};

std::int32_t quantise_saturate(double counts, double range_g, double counts_per_g) noexcept;

class Sensor {
 public:
  Sensor(TruthParams truth, SensorConfig config, std::uint64_t noise_seed)
      : truth_(std::move(truth)), matrix_inverse_(truth_.matrix.inverse()), config_(config), noise_(noise_seed) {}

  // a_mps2: specific force in the device frame; omega_dps: angular rate, device frame.
  RawReading read(const Eigen::Vector3d& a_mps2, const Eigen::Vector3d& omega_dps, double temp_c);

  const TruthParams& truth() const noexcept { return truth_; }
  void set_noise_counts(const Eigen::Vector3d& sigma) { truth_.noise_counts = sigma; }

 private:
  TruthParams truth_;
  Eigen::Matrix3d matrix_inverse_;  // K⁻¹, fixed for the sensor's life
  SensorConfig config_;
  NoiseSource noise_;
};

}  // namespace calib::mock
