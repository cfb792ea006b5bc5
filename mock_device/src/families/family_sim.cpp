// SPDX-License-Identifier: MIT
// Simulator base: pty queue, IMU channels, settings file, fault hooks (see family_sim.hpp).
#include "families/family_sim.hpp"

#include <array>
#include <fstream>

#include "noise.hpp"
#include "stats_writer.hpp"

namespace calib::mock::families {
namespace {

constexpr std::size_t kMaxQueuedBytes = 64 * 1024;
constexpr std::int64_t kResetSilenceNs = 1'500'000'000;

}  // namespace

std::uint64_t family_seed(std::uint64_t seed, int i) {
  return seed + 0x9E3779B97F4A7C15ULL * static_cast<std::uint64_t>(i);
}

TruthParams family_truth(const FamilyConfig& c, int imu, const std::string& serial) {
  TruthOptions to;
  to.counts_per_g = c.counts_per_g;
  to.g_mps2 = c.g_mps2;
  return generate_truth(family_seed(c.seed, imu), to, serial);
}

ImuChannel::ImuChannel(TruthParams truth, const FamilyConfig& c, std::uint64_t noise_seed)
    : sensor_(std::move(truth), SensorConfig{c.range_g, c.counts_per_g, 16.4, 2000.0}, noise_seed),
      counts_per_g_(c.counts_per_g),
      noise_density_(c.noise_ug_rthz) {}

RawReading ImuChannel::read(const Rig& rig, double t_s, double rate_hz) {
  if (rate_hz != rate_hz_) {
    rate_hz_ = rate_hz;
    sensor_.set_noise_counts(Eigen::Vector3d::Constant(noise_sigma_counts(noise_density_, rate_hz, counts_per_g_)));
  }
  const RigKinematics k = rig.kinematics(t_s);
  const TruthParams& t = sensor_.truth();
  return sensor_.read(t.mounting.transpose() * k.specific_force_mps2, t.mounting.transpose() * k.omega_dps, 25.0);
}

Eigen::Matrix3d ImuChannel::matrix_per_unit(double unit_per_count, double out_per_mps2) const {
  return (out_per_mps2 / unit_per_count) * sensor_.truth().matrix;
}

Eigen::Vector3d ImuChannel::bias_units(double unit_per_count) const {
  return sensor_.truth().bias * unit_per_count;
}

std::optional<nlohmann::json> SettingsFile::load() const {
  if (path_.empty()) return std::nullopt;
  std::ifstream in(path_);
  if (!in) return std::nullopt;
  auto j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return std::nullopt;
  return j;
}

Result<void> SettingsFile::store(const nlohmann::json& j) {
  ++saves_;
  if (path_.empty()) return {};
  if (!write_json_atomically(path_, j)) return fail(ErrorCode::kIo, "cannot write " + path_.string());
  return {};
}

FamilySim::FamilySim(const FamilyConfig& config, std::unique_ptr<PtyEndpoint> pty, const Rig& rig, std::int64_t now_ns)
    : config_(config),
      rig_(rig),
      power_on_ns_(now_ns),
      store_(config.settings_file),
      pty_(std::move(pty)),
      slave_path_(pty_->slave_path()),
      fault_rng_(family_seed(config.seed, 99) ^ 0x6661756C74ULL) {}

void FamilySim::send(std::span<const std::uint8_t> bytes, bool droppable) {
  if (droppable && out_.size() > kMaxQueuedBytes) {
    ++dropped_backpressure_;
    return;
  }
  ++messages_sent_;
  out_.insert(out_.end(), bytes.begin(), bytes.end());
}

bool FamilySim::send_reply(std::span<const std::uint8_t> bytes) {
  if (config_.lost_reply_rate > 0.0 &&
      std::uniform_real_distribution<double>(0.0, 1.0)(fault_rng_) < config_.lost_reply_rate) {
    ++replies_lost_;
    return false;
  }
  send(bytes, false);
  return true;
}

bool FamilySim::write_triggers_reset(std::int64_t now_ns) {
  ++writes_;
  if (config_.reset_at_write == 0 || writes_ != config_.reset_at_write) return false;
  start_reset(now_ns, true);
  return true;
}

void FamilySim::start_reset(std::int64_t now_ns, bool drop_output) {
  reset_pending_ = true;
  reset_until_ns_ = now_ns + kResetSilenceNs;
  if (drop_output) out_.clear();  // what was queued dies with the power
  if (reenumerates_on_reset()) {
    if (pty_ && !out_.empty()) (void)pty_->write_some(out_);  // e.g. the reboot ACK, best effort
    out_.clear();
    pty_.reset();  // the USB port vanishes: the host's open descriptor hangs up
  }
}

void FamilySim::on_readable(std::int64_t now_ns) {
  std::array<std::uint8_t, 4096> buf{};
  while (pty_) {
    const std::size_t n = pty_->read_some(buf);
    if (n == 0) break;
    bytes_received_ += n;
    if (reset_pending_) continue;  // a rebooting device hears nothing
    handle_bytes(std::span(buf.data(), n), now_ns);
  }
}

void FamilySim::pump(std::int64_t now_ns) {
  if (reset_pending_ && now_ns >= reset_until_ns_ && !pty_) {
    auto p = PtyEndpoint::create(config_.pty_link.empty() ? std::filesystem::path{}
                                                          : std::filesystem::path(config_.pty_link));
    if (!p) return;  // try again at the next pump
    pty_ = std::move(*p);
    slave_path_ = pty_->slave_path();
    ++reconnects_;
  }
  if (reset_pending_ && now_ns >= reset_until_ns_) {
    reset_pending_ = false;
    ++resets_;
    power_on_ns_ = now_ns;
    on_reset(now_ns);
  }
  if (!reset_pending_) tick(now_ns);
  if (!pty_) {
    out_.clear();
    return;
  }
  if (!out_.empty()) {
    const std::size_t n = pty_->write_some(out_);
    bytes_sent_ += n;
    out_.erase(out_.begin(), out_.begin() + static_cast<std::ptrdiff_t>(n));
  }
}

std::int64_t FamilySim::next_deadline_ns() const {
  if (reset_pending_) return reset_until_ns_;
  return deadline_ns();
}

nlohmann::json FamilySim::stats_json() const {
  nlohmann::json j = {{"serial", serial()},
                      {"messages_sent", messages_sent_},
                      {"bytes_sent", bytes_sent_},
                      {"bytes_received", bytes_received_},
                      {"dropped_backpressure", dropped_backpressure_},
                      {"writes", writes_},
                      {"saves", store_.saves()},
                      {"resets", resets_},
                      {"reconnects", reconnects_},
                      {"faults", {{"replies_lost", replies_lost_}}}};
  j["family"] = family_stats();
  return j;
}

}  // namespace calib::mock::families
