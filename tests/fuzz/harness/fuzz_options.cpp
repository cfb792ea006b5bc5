// SPDX-License-Identifier: MIT
// libFuzzer target: the session options codec as the daemon's config file ("session"
// object), StartSession parameters and the store feed it (the first byte picks the source),
// over JSON parsed from the rest. A session the daemon would start (a request over the
// defaults; config input becomes those defaults under an empty request) must survive
// encode → decode as a stored record unchanged: what the daemon persists it can restore.
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string_view>

#include "calib/session/options_codec.hpp"

namespace ses = calib::session;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const auto source = static_cast<ses::OptionsSource>(data[0] % 3);
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  const auto j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return 0;
  auto o = ses::decode_options(j, ses::SessionOptions{}, source);
  if (!o) return 0;
  if (source == ses::OptionsSource::kConfig) {
    o = ses::decode_options(nlohmann::json::object(), *o, ses::OptionsSource::kRequest);
    if (!o) return 0;  // e.g. a default tolerance too wide for the default plan: refused per request
  }
  const auto stored = ses::encode_options(*o);
  auto back = ses::decode_options(stored, ses::SessionOptions{}, ses::OptionsSource::kStored);
  if (!back || ses::encode_options(*back) != stored) std::abort();
  return 0;
}
