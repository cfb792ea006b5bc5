// SPDX-License-Identifier: MIT
// libFuzzer target: the varlink call decoder of the control socket (daemon/control
// varlink_message), over NUL-separated messages as a connection frames them. An accepted
// call always has an object for its parameters. Like the connection, it stops at the first
// message the decoder rejects: the daemon closes the connection there and never decodes the
// rest (decoding it anyway only spent the fuzzer's time on error messages).
#include <cstdlib>
#include <string_view>

#include "varlink_message.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  while (!text.empty()) {
    const std::size_t nul = text.find('\0');
    if (nul == std::string_view::npos) break;  // unterminated: the connection waits for more
    auto call = calib::control::decode_call_message(text.substr(0, nul));
    if (!call) break;
    if (!call->parameters.is_object()) std::abort();
    text.remove_prefix(nul + 1);
  }
  return 0;
}
