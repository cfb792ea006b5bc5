// SPDX-License-Identifier: MIT
// Where the tests find the source tree (fixtures, the IDL) and the build tree (the binaries).
// The paths live in one small translation unit (test_paths.cpp) instead of a -D on every test
// unit, so the other units' compile commands do not depend on where the checkout is and
// ccache serves them across clones and worktrees.
#pragma once

#include <string>

namespace calib::test {

std::string source_dir();
std::string binary_dir();

}  // namespace calib::test
