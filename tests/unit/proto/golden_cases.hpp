// SPDX-License-Identifier: MIT
// The message values behind the frozen golden frames in proto/wire/examples/. The generator
// (make_golden) encodes them once; the tests check the frozen bytes both ways against them.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "calib/proto/wire.hpp"

namespace calib::proto::golden {

DeviceInfo info();
SampleBatch samples_accel();      // 4 accel-only samples at 1 kHz
SampleBatch samples_gyro_temp();  // 2 samples with gyro and temperature
cal_record record();              // an m9 record, generation 3
CalInfo cal_info();               // active slot 1 holding record()
CalInfo cal_info_empty();         // factory state: no valid record
Ack ack();
Nak nak();
constexpr std::uint32_t kRateHz = 8000;
constexpr std::uint32_t kCommitGeneration = 4;

struct Case {
  std::string name;  // file stem in proto/wire/examples
  MsgType type;
  std::uint16_t seq;
  std::string direction;              // "host → device" or "device → host"
  std::vector<std::string> fields;    // human-readable description of the payload
  std::vector<std::uint8_t> payload;  // encoded payload
};

// Every golden case, at least one per message type.
std::vector<Case> all_cases();

}  // namespace calib::proto::golden
