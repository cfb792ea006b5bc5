// SPDX-License-Identifier: MIT
// Traffic log reader and recorder (see traffic_log.hpp).
#include "traffic_log.hpp"

#include <charconv>
#include <memory>
#include <string_view>

namespace calib::mock {
namespace {

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  return s;
}

}  // namespace

Result<TrafficLog> read_traffic_log(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return fail(ErrorCode::kNotFound, "cannot open traffic log " + path.string());
  TrafficLog log;
  std::string raw;
  std::size_t line_no = 0;
  bool saw_magic = false;
  while (std::getline(in, raw)) {
    ++line_no;
    const std::string_view line = trim(raw);
    const std::string where = path.string() + ":" + std::to_string(line_no) + ": ";
    if (line.empty()) continue;
    if (line.front() == '#') {
      const std::string_view body = trim(line.substr(1));
      if (body == "calibd-traffic v1") saw_magic = true;
      for (auto [key, field] : {std::pair{"device:", &log.device}, std::pair{"firmware:", &log.firmware},
                                std::pair{"scenario:", &log.scenario}}) {
        const std::string_view k(key);
        if (body.substr(0, k.size()) == k) *field = std::string(trim(body.substr(k.size())));
      }
      continue;
    }
    if (!saw_magic) return fail(ErrorCode::kInvalidArgument, where + "missing '# calibd-traffic v1' header");
    TrafficChunk chunk;
    const std::size_t sp1 = line.find(' ');
    if (sp1 == std::string_view::npos) return fail(ErrorCode::kInvalidArgument, where + "expected: t_us dir hex");
    const auto [p, ec] = std::from_chars(line.data(), line.data() + sp1, chunk.t_us);
    if (ec != std::errc() || p != line.data() + sp1) return fail(ErrorCode::kInvalidArgument, where + "bad t_us");
    std::string_view rest = trim(line.substr(sp1 + 1));
    const std::size_t sp2 = rest.find(' ');
    const std::string_view dir = rest.substr(0, sp2);
    if (dir == "h2d") {
      chunk.dir = Direction::kHostToDevice;
    } else if (dir == "d2h") {
      chunk.dir = Direction::kDeviceToHost;
    } else {
      return fail(ErrorCode::kInvalidArgument, where + "direction must be h2d or d2h");
    }
    const std::string_view hex = sp2 == std::string_view::npos ? std::string_view{} : trim(rest.substr(sp2 + 1));
    if (hex.size() % 2 != 0) return fail(ErrorCode::kInvalidArgument, where + "odd hex digit count");
    for (std::size_t i = 0; i < hex.size(); i += 2) {
      const int hi = hex_digit(hex[i]);
      const int lo = hex_digit(hex[i + 1]);
      if (hi < 0 || lo < 0) return fail(ErrorCode::kInvalidArgument, where + "bad hex digit");
      chunk.bytes.push_back(static_cast<std::uint8_t>(hi * 16 + lo));
    }
    if (!log.chunks.empty() && chunk.t_us < log.chunks.back().t_us) {
      return fail(ErrorCode::kInvalidArgument, where + "time goes backwards");
    }
    log.chunks.push_back(std::move(chunk));
  }
  if (!saw_magic) return fail(ErrorCode::kInvalidArgument, path.string() + ": missing '# calibd-traffic v1' header");
  return log;
}

Result<std::unique_ptr<TrafficRecorder>> TrafficRecorder::open(const std::filesystem::path& path,
                                                               const std::string& device, const std::string& firmware,
                                                               const std::string& scenario) {
  auto rec = std::make_unique<TrafficRecorder>();
  rec->out_.open(path, std::ios::trunc);
  if (!rec->out_) return fail(ErrorCode::kIo, "cannot write traffic log " + path.string());
  rec->out_ << "# calibd-traffic v1\n# device: " << device << "\n# firmware: " << firmware
            << "\n# scenario: " << scenario << "\n# columns: t_us h2d|d2h hex\n";
  rec->out_.flush();
  return rec;
}

void TrafficRecorder::add(std::uint64_t t_us, Direction dir, const std::uint8_t* data, std::size_t len) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string line = std::to_string(t_us) + (dir == Direction::kHostToDevice ? " h2d " : " d2h ");
  line.reserve(line.size() + 2 * len + 1);
  for (std::size_t i = 0; i < len; ++i) {
    line.push_back(kHex[data[i] >> 4]);
    line.push_back(kHex[data[i] & 0xF]);
  }
  line.push_back('\n');
  out_ << line;
  out_.flush();
}

}  // namespace calib::mock
