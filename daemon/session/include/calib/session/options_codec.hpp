// SPDX-License-Identifier: MIT
// The one validated codec of SessionOptions, used by the daemon's config file ("session"
// object: the defaults), io.calibd.StartSession (a request over those defaults) and the
// store (options persisted with a session, decoded again on restore).
//
// Problem: three sources carry the same fields with different subsets; each field must be
// checked once, with one type and range rule, whichever source it comes from. A source may
// only set the fields it owns (a request cannot set the worker uid or the still-detector
// block; a config file cannot choose a plan); unknown fields are ignored, as before, but a
// known field of the wrong type (a "thresholds" that is not an object, a string for a
// number) is an error, never silently skipped.
// Failures name the parameter (dotted for thresholds: "thresholds.still_s") and the reason.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "calib/session/session_types.hpp"

namespace calib::session {

enum class OptionsSource {
  kConfig,   // daemon config file "session": defaults for every session
  kRequest,  // StartSession parameters
  kStored,   // persisted with a session (encode_options)
};

struct OptionsError {
  std::string parameter;
  std::string reason;
};

// Applies the fields of `j` that `source` may carry over `base` and checks the result as a
// whole (model/method pair, plan vs pose tolerance).
std::expected<SessionOptions, OptionsError> decode_options(const nlohmann::json& j, SessionOptions base,
                                                           OptionsSource source);

// The stored form: every field, decodable with OptionsSource::kStored.
nlohmann::json encode_options(const SessionOptions& o);

}  // namespace calib::session
