// SPDX-License-Identifier: MIT
// Deterministic "fuzz smoke": the libFuzzer entry function over 200 000 inputs — random
// bytes and mutations (bit flips, insertions, deletions, splices, truncations) of the golden
// frames in all three modes — under the normal compiler, so CI without clang still runs it.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "calib/proto/golden.hpp"
#include "calib/proto/hid_report.hpp"
#include "wire_fuzz_entry.hpp"

namespace calib::proto::fuzz {
namespace {

std::vector<std::vector<std::uint8_t>> golden_frames() {
  std::vector<std::vector<std::uint8_t>> out;
  for (const auto& entry : std::filesystem::directory_iterator(golden_dir())) {
    if (entry.path().extension() != ".hex") continue;
    auto bytes = load_hex_file(entry.path());
    EXPECT_TRUE(bytes) << entry.path();
    if (bytes) out.push_back(std::move(*bytes));
  }
  return out;
}

void mutate(std::vector<std::uint8_t>& v, const std::vector<std::vector<std::uint8_t>>& corpus, std::mt19937_64& rng) {
  const int steps = 1 + static_cast<int>(rng() % 4);
  for (int s = 0; s < steps; ++s) {
    switch (rng() % 6) {
      case 0:
        if (!v.empty()) v[rng() % v.size()] ^= static_cast<std::uint8_t>(1U << (rng() % 8));
        break;
      case 1:
        if (!v.empty()) v[rng() % v.size()] = static_cast<std::uint8_t>(rng());
        break;
      case 2:
        v.insert(v.begin() + static_cast<std::ptrdiff_t>(rng() % (v.size() + 1)), static_cast<std::uint8_t>(rng()));
        break;
      case 3:
        if (!v.empty()) v.erase(v.begin() + static_cast<std::ptrdiff_t>(rng() % v.size()));
        break;
      case 4: {
        const auto& other = corpus[rng() % corpus.size()];
        v.insert(v.begin() + static_cast<std::ptrdiff_t>(rng() % (v.size() + 1)), other.begin(), other.end());
        break;
      }
      default:
        if (!v.empty()) v.resize(rng() % v.size());
        break;
    }
  }
}

TEST(FuzzSmoke, TwoHundredThousandInputs) {
  const auto corpus = golden_frames();
  ASSERT_GE(corpus.size(), 16U);
  std::mt19937_64 rng(71);
  FuzzOutcome total;
  std::vector<std::uint8_t> input;
  for (int i = 0; i < 200000; ++i) {
    input.clear();
    const unsigned kind = static_cast<unsigned>(rng() % 4);
    const std::uint8_t mode = static_cast<std::uint8_t>(rng() % 3);
    input.push_back(mode);
    if (kind == 0) {  // random bytes
      input.resize(1 + rng() % 1200);
      for (std::size_t k = 1; k < input.size(); ++k) input[k] = static_cast<std::uint8_t>(rng());
    } else {  // mutated golden frames, laid out for the mode
      std::vector<std::uint8_t> data;
      const int frames = 1 + static_cast<int>(rng() % 3);
      for (int f = 0; f < frames; ++f) {
        const auto& g = corpus[rng() % corpus.size()];
        data.insert(data.end(), g.begin(), g.end());
      }
      if (mode == 1) {  // as HID reports
        std::vector<std::uint8_t> reports;
        for (const auto& r : hid_pack_stream(data)) reports.insert(reports.end(), r.begin(), r.end());
        data = std::move(reports);
      } else if (mode == 2) {  // a raw payload: type byte, then a golden frame's decoded payload region
        data.insert(data.begin(), static_cast<std::uint8_t>(rng() % 0x80));
      } else {
        data.insert(data.begin(), static_cast<std::uint8_t>(rng()));  // split point
      }
      if (kind != 1) mutate(data, corpus, rng);  // kind 1: unmutated baseline
      input.insert(input.end(), data.begin(), data.end());
    }
    const FuzzOutcome o = run_one(input.data(), input.size());
    total.frames += o.frames;
    total.parsed += o.parsed;
    total.violations += o.violations;
    ASSERT_EQ(o.violations, 0U) << "input " << i;
  }
  std::printf("fuzz smoke: 200000 inputs, %zu frames accepted, %zu payloads parsed, %zu violations\n", total.frames,
              total.parsed, total.violations);
  EXPECT_GT(total.frames, 10000U) << "the mutator must reach the parsers";
  EXPECT_GT(total.parsed, 10000U);
}

}  // namespace
}  // namespace calib::proto::fuzz
