// SPDX-License-Identifier: MIT
// Stable names of message types and NAK codes, as they appear in logs, traces and the spec.
#include "calib/proto/wire.hpp"

namespace calib::proto {

std::string_view msg_type_name(MsgType type) noexcept {
  switch (type) {
    case MsgType::kGetInfo:
      return "GET_INFO";
    case MsgType::kInfo:
      return "INFO";
    case MsgType::kSetRate:
      return "SET_RATE";
    case MsgType::kStreamStart:
      return "STREAM_START";
    case MsgType::kStreamStop:
      return "STREAM_STOP";
    case MsgType::kSetOutputMode:
      return "SET_OUTPUT_MODE";
    case MsgType::kReboot:
      return "REBOOT";
    case MsgType::kSamples:
      return "SAMPLES";
    case MsgType::kCalRead:
      return "CAL_READ";
    case MsgType::kCalInfo:
      return "CAL_INFO";
    case MsgType::kCalStage:
      return "CAL_STAGE";
    case MsgType::kCalReadStaged:
      return "CAL_READ_STAGED";
    case MsgType::kCalCommit:
      return "CAL_COMMIT";
    case MsgType::kCalConfirm:
      return "CAL_CONFIRM";
    case MsgType::kCalRevert:
      return "CAL_REVERT";
    case MsgType::kAck:
      return "ACK";
    case MsgType::kNak:
      return "NAK";
  }
  return "UNKNOWN";
}

std::string_view nak_code_name(NakCode code) noexcept {
  switch (code) {
    case NakCode::kUnknownType:
      return "unknown_type";
    case NakCode::kBadLength:
      return "bad_length";
    case NakCode::kBadValue:
      return "bad_value";
    case NakCode::kUnsupported:
      return "unsupported";
    case NakCode::kBusy:
      return "busy";
    case NakCode::kNoStaged:
      return "no_staged";
    case NakCode::kRecordInvalid:
      return "record_invalid";
    case NakCode::kFlashError:
      return "flash_error";
    case NakCode::kWriteRefused:
      return "write_refused";
    case NakCode::kGenerationMismatch:
      return "generation_mismatch";
    case NakCode::kVersion:
      return "version";
  }
  return "unknown";
}

}  // namespace calib::proto
