// SPDX-License-Identifier: MIT
// The list of device families: one line per family, naming the namespace of its folder
// (drivers/<folder>/family.cpp defines `const FamilyDescriptor kFamily` in
// calib::drivers::<folder>). Order matters for discovery: within each probe kind (listening
// first, then queries) the probe chain tries families top to bottom, so the most specific
// family goes first and the most permissive (text-stream) last.
#include <array>

#include "calib/drivers/registry.hpp"

#define CALIB_DRIVER_FAMILIES(FAMILY) \
  FAMILY(calibd_wire)                 \
  FAMILY(mavlink)                     \
  FAMILY(x_imu3)                      \
  FAMILY(witmotion)                   \
  FAMILY(text_stream)

namespace calib::drivers {

#define CALIB_DECLARE_FAMILY(folder)     \
  namespace folder {                     \
  extern const FamilyDescriptor kFamily; \
  }
CALIB_DRIVER_FAMILIES(CALIB_DECLARE_FAMILY)
#undef CALIB_DECLARE_FAMILY

namespace {
#define CALIB_LIST_FAMILY(folder) &folder::kFamily,
constexpr std::array kFamilies = {CALIB_DRIVER_FAMILIES(CALIB_LIST_FAMILY)};
#undef CALIB_LIST_FAMILY
}  // namespace

FamilyList device_families() {
  return kFamilies;
}

}  // namespace calib::drivers
