// SPDX-License-Identifier: MIT
// Device-side request handler (see firmware.hpp).
#include "firmware.hpp"

#include <algorithm>

namespace calib::mock {

using proto::MsgType;
using proto::NakCode;

Firmware::Firmware(FirmwareConfig config, NorFlash& flash)
    : config_(std::move(config)), flash_(flash), info_(config_.info) {
  const cal_flash f = flash_.c_flash();
  store_ok_ = cal_store_init(&store_, &f, kSlot0Addr, kSlot1Addr) == CAL_STORE_OK;
  boot();
}

void Firmware::boot() {
  info_ = config_.info;
  streaming_ = false;
  mode_ = proto::OutputMode::kRaw;
  staged_.reset();
  active_.reset();
  active_slot_ = CAL_STORE_NO_SLOT;
  tx_seq_ = 0;
  cal_store_state st{};
  if (store_ok_ && cal_store_load(&store_, &st) == CAL_STORE_OK) {
    active_ = st.record;
    active_slot_ = st.active_slot;
  }
}

void Firmware::reply(MsgType type, std::uint16_t seq, std::span<const std::uint8_t> payload,
                     std::vector<std::uint8_t>& out) {
  proto::EncodedFrame frame{};
  const auto n = proto::encode_frame(type, seq, payload, frame);
  if (n) out.insert(out.end(), frame.begin(), frame.begin() + static_cast<std::ptrdiff_t>(*n));
}

void Firmware::ack(const proto::FrameView& f, std::vector<std::uint8_t>& out) {
  proto::PayloadBuffer p{};
  const std::size_t n = proto::encode_ack({f.header.type, f.header.seq}, p);
  reply(MsgType::kAck, f.header.seq, std::span(p.data(), n), out);
}

void Firmware::nak(const proto::FrameView& f, NakCode code, std::vector<std::uint8_t>& out) {
  ++naks_sent_;
  proto::PayloadBuffer p{};
  const std::size_t n = proto::encode_nak({f.header.type, f.header.seq, code}, p);
  reply(MsgType::kNak, f.header.seq, std::span(p.data(), n), out);
}

void Firmware::cal_info(const proto::FrameView& f, std::vector<std::uint8_t>& out) {
  proto::CalInfo ci;
  ci.active_slot = active_slot_;
  ci.has_record = active_.has_value();
  ci.generation = active_ ? active_->generation : 0;
  if (active_) ci.record = *active_;
  proto::PayloadBuffer p{};
  const std::size_t n = proto::encode_cal_info(ci, p);
  reply(MsgType::kCalInfo, f.header.seq, std::span(p.data(), n), out);
}

FirmwareEvents Firmware::handle(const proto::FrameView& f, std::vector<std::uint8_t>& out) {
  FirmwareEvents ev;
  if (f.header.version != proto::kProtocolVersion) {
    nak(f, NakCode::kVersion, out);
    return ev;
  }
  const bool empty = f.payload.empty();
  switch (f.header.type) {
    case MsgType::kGetInfo: {
      if (!empty) break;
      proto::PayloadBuffer p{};
      proto::DeviceInfo declared = info_;
      if (config_.declared_rate_hz != 0) declared.rate_hz = config_.declared_rate_hz;
      const std::size_t n = proto::encode_info(declared, p);
      reply(MsgType::kInfo, f.header.seq, std::span(p.data(), n), out);
      return ev;
    }
    case MsgType::kSetRate: {
      const auto rate = proto::parse_u32(f.payload);
      if (!rate) break;
      if (std::find(info_.rates_hz.begin(), info_.rates_hz.end(), *rate) == info_.rates_hz.end()) {
        nak(f, NakCode::kBadValue, out);
        return ev;
      }
      if (streaming_) {
        nak(f, NakCode::kBusy, out);
        return ev;
      }
      ev.rate_changed = *rate != info_.rate_hz;
      info_.rate_hz = *rate;
      ack(f, out);
      return ev;
    }
    case MsgType::kStreamStart:
      if (!empty) break;
      ev.stream_started = !streaming_;
      streaming_ = true;
      ack(f, out);
      return ev;
    case MsgType::kStreamStop:
      if (!empty) break;
      streaming_ = false;
      ack(f, out);
      return ev;
    case MsgType::kSetOutputMode: {
      const auto mode = proto::parse_output_mode(f.payload);
      if (!mode) {
        nak(f, f.payload.size() == 1 ? NakCode::kBadValue : NakCode::kBadLength, out);
        return ev;
      }
      if (*mode == proto::OutputMode::kCalibrated && config_.fail_step == FirmwareConfig::FailStep::kOutput) {
        nak(f, NakCode::kFlashError, out);
        return ev;
      }
      if (*mode == proto::OutputMode::kCalibrated && !active_) {
        nak(f, NakCode::kRecordInvalid, out);  // nothing to apply
        return ev;
      }
      mode_ = *mode;
      ack(f, out);
      return ev;
    }
    case MsgType::kReboot:
      if (!empty) break;
      ack(f, out);
      boot();
      ev.rebooted = true;
      return ev;
    case MsgType::kCalRead:
    case MsgType::kCalStage:
    case MsgType::kCalReadStaged:
    case MsgType::kCalCommit:
    case MsgType::kCalConfirm:
    case MsgType::kCalRevert:
      return handle_cal(f, out);
    default:
      nak(f, NakCode::kUnknownType, out);
      return ev;
  }
  nak(f, NakCode::kBadLength, out);  // a known request with a malformed payload
  return ev;
}

FirmwareEvents Firmware::handle_cal(const proto::FrameView& f, std::vector<std::uint8_t>& out) {
  FirmwareEvents ev;
  switch (f.header.type) {
    case MsgType::kCalRead:
      if (!f.payload.empty()) break;
      if (config_.silent_cal_read) return ev;  // never answered
      cal_info(f, out);
      return ev;
    case MsgType::kCalStage: {
      if (config_.nak_writes) {
        ++writes_refused_;
        nak(f, NakCode::kWriteRefused, out);
        return ev;
      }
      if (f.payload.size() != CAL_RECORD_SIZE) break;
      const auto rec = proto::parse_cal_record(f.payload);
      if (!rec) {
        nak(f, NakCode::kRecordInvalid, out);
        return ev;
      }
      staged_ = *rec;
      ack(f, out);
      return ev;
    }
    case MsgType::kCalReadStaged: {
      if (!f.payload.empty()) break;
      if (!staged_) {
        nak(f, NakCode::kNoStaged, out);
        return ev;
      }
      proto::CalInfo ci;
      ci.active_slot = active_slot_ == 0 ? 1 : 0;  // the slot a commit would write
      ci.generation = staged_->generation;
      ci.has_record = true;
      ci.record = *staged_;
      if (config_.fail_step == FirmwareConfig::FailStep::kReadback) ci.record.bias[0] += 1.0F;
      proto::PayloadBuffer p{};
      const std::size_t n = proto::encode_cal_info(ci, p);
      reply(MsgType::kCalInfo, f.header.seq, std::span(p.data(), n), out);
      return ev;
    }
    case MsgType::kCalCommit: {
      const auto gen = proto::parse_u32(f.payload);
      if (!gen) break;
      if (config_.nak_writes) {
        ++writes_refused_;
        nak(f, NakCode::kWriteRefused, out);
        return ev;
      }
      if (!staged_) {
        nak(f, NakCode::kNoStaged, out);
        return ev;
      }
      if (*gen != staged_->generation || (active_ && *gen <= active_->generation)) {
        nak(f, NakCode::kGenerationMismatch, out);
        return ev;
      }
      if (config_.fail_step == FirmwareConfig::FailStep::kCommit) {
        nak(f, NakCode::kFlashError, out);
        return ev;
      }
      const std::uint64_t before = flash_.ops();
      const int r = store_ok_ ? cal_store_update(&store_, &*staged_) : CAL_STORE_ERR_CONFIG;
      flash_ops_last_update_ = flash_.ops() - before;
      ++commits_;
      ev.committed = true;
      if (r != CAL_STORE_OK) {
        nak(f, r == CAL_STORE_ERR_GENERATION ? NakCode::kGenerationMismatch : NakCode::kFlashError, out);
        return ev;
      }
      staged_.reset();
      cal_store_state st{};
      if (cal_store_load(&store_, &st) == CAL_STORE_OK) {
        active_ = st.record;
        active_slot_ = st.active_slot;
      }
      cal_info(f, out);
      return ev;
    }
    case MsgType::kCalConfirm: {
      const auto gen = proto::parse_u32(f.payload);
      if (!gen) break;
      cal_store_state st{};
      const int r = store_ok_ ? cal_store_load(&store_, &st) : CAL_STORE_ERR_CONFIG;
      active_.reset();
      active_slot_ = CAL_STORE_NO_SLOT;
      if (r == CAL_STORE_OK) {
        active_ = st.record;
        active_slot_ = st.active_slot;
      }
      if (!active_ || active_->generation != *gen) {
        nak(f, NakCode::kGenerationMismatch, out);
        return ev;
      }
      if (config_.fail_step == FirmwareConfig::FailStep::kConfirm) {
        nak(f, NakCode::kFlashError, out);
        return ev;
      }
      cal_info(f, out);
      return ev;
    }
    case MsgType::kCalRevert: {
      const auto gen = proto::parse_u32(f.payload);
      if (!gen) break;
      if (config_.nak_writes) {
        ++writes_refused_;
        nak(f, NakCode::kWriteRefused, out);
        return ev;
      }
      if (!active_ || active_->generation != *gen) {
        nak(f, NakCode::kGenerationMismatch, out);
        return ev;
      }
      const std::uint64_t before = flash_.ops();
      const int r = store_ok_ ? cal_store_revert(&store_, *gen) : CAL_STORE_ERR_CONFIG;
      flash_ops_last_update_ = flash_.ops() - before;
      ++commits_;
      ev.committed = true;
      if (r != CAL_STORE_OK) {
        nak(f, r == CAL_STORE_ERR_GENERATION ? NakCode::kGenerationMismatch : NakCode::kFlashError, out);
        return ev;
      }
      active_.reset();
      active_slot_ = CAL_STORE_NO_SLOT;
      cal_store_state st{};
      if (cal_store_load(&store_, &st) == CAL_STORE_OK) {
        active_ = st.record;
        active_slot_ = st.active_slot;
      }
      if (!active_) mode_ = proto::OutputMode::kRaw;  // nothing left to apply
      cal_info(f, out);
      return ev;
    }
    default:
      break;
  }
  nak(f, NakCode::kBadLength, out);
  return ev;
}

}  // namespace calib::mock
