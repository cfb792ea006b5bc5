// SPDX-License-Identifier: MIT
// Test helper: one mock_device --family process in a private directory (pty, truth, flash).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "mock_harness.hpp"

namespace calib::drivers::test {

struct FamilyProcess {
  FamilyProcess(const std::string& family, std::vector<std::string> extra = {}, const std::string& flash = "") {
    std::vector<std::string> args{
        "--family",         family,   "--pty", dir / "pty", "--truth-out",
        dir / "truth.json", "--seed", "5",     "--flash",   flash.empty() ? dir / "flash.json" : flash};
    args.insert(args.end(), extra.begin(), extra.end());
    proc = std::make_unique<mock::test::MockProcess>(args);
  }
  std::string path(const std::string& name) const { return dir / name; }
  mock::test::TempDir dir;
  std::unique_ptr<mock::test::MockProcess> proc;
};

}  // namespace calib::drivers::test
