// SPDX-License-Identifier: MIT
// CSV recording reader (see csv_recording.hpp for the formats and the failures it survives).
// One pass over the text, read in one go: lines found with memchr, the columns up to the last
// one used read where they stand (plain decimals by hand, the rest with std::from_chars: no
// locale, no allocation per field).
#include "calib/solver_io/csv_recording.hpp"

#include <fmt/format.h>
#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>

#include "calib/errno_text.hpp"
#include "csv_header.hpp"

namespace calib::solver_io {
namespace {

using namespace detail;

// Plain decimals ("-812", "0.029840": what nearly every logger writes) without from_chars: with
// at most 15 digits the mantissa m is an exact double below 2^53 and 10^k (k ≤ 15) is exact, so
// m / 10^k is one correctly rounded division, the very double from_chars returns (Clinger's fast
// path). Anything else (exponents, more digits, nan) is left to from_chars.
// Reads a plain decimal from p on; returns where it ends (the first character that is not part
// of it), or nullptr when there is none or it is not plain (more than 15 digits, "5.").
const char* scan_plain_decimal(const char* p, const char* const end, double& v) {
  static constexpr double kPow10[] = {1e0, 1e1, 1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                      1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15};
  const bool negative = p < end && *p == '-';
  p += negative ? 1 : 0;
  std::uint64_t m = 0;  // wraps harmlessly past 19 digits: more than 15 are refused below
  auto digits = [&] {
    const char* const first = p;
    for (; p < end && static_cast<unsigned>(*p - '0') <= 9; ++p) m = 10 * m + static_cast<std::uint64_t>(*p - '0');
    return p - first;
  };
  const auto whole = digits();
  std::ptrdiff_t fraction = 0;
  if (p < end && *p == '.') {
    ++p;
    fraction = digits();
    if (fraction == 0) return nullptr;
  }
  if (whole == 0 || whole + fraction > 15) return nullptr;
  const double x = static_cast<double>(m) / kPow10[fraction];
  v = negative ? -x : x;
  return p;
}

bool parse_plain_decimal(std::string_view s, double& v) {
  const char* const end = s.data() + s.size();
  return scan_plain_decimal(s.data(), end, v) == end;
}

bool parse_double(std::string_view s, double& v) {
  if (s.empty()) return false;
  if (s.front() == '+') s.remove_prefix(1);
  if (parse_plain_decimal(s, v)) return true;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec == std::errc() && ptr == s.data() + s.size()) return true;
  if (s == "nan" || s == "NaN" || s == "NAN") {
    v = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  return false;
}

class Lines {
 public:
  explicit Lines(std::string_view text) : text_(text) {
    if (text_.starts_with("\xEF\xBB\xBF")) text_.remove_prefix(3);  // UTF-8 BOM
  }
  // Next non-blank line (without its line end); false at the end.
  bool next(std::string_view& line) {
    while (pos_ < text_.size()) {
      const char* b = text_.data() + pos_;
      const void* nl = std::memchr(b, '\n', text_.size() - pos_);
      const std::size_t len = nl ? static_cast<std::size_t>(static_cast<const char*>(nl) - b) : text_.size() - pos_;
      line = std::string_view(b, len);
      pos_ += len + 1;
      ++number_;
      // A lone CR (old Mac line ends) inside: only the part before it is this line.
      if (const std::size_t cr = line.find('\r'); cr != std::string_view::npos && cr + 1 < line.size()) {
        pos_ -= len + 1 - cr - 1;
        line = line.substr(0, cr);
      }
      while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.remove_suffix(1);
      if (!line.empty()) return true;
    }
    return false;
  }
  int number() const { return number_; }
  std::size_t remaining_bytes() const { return text_.size() - std::min(pos_, text_.size()); }
  std::size_t remaining_newlines() const {
    std::size_t n = 0;
    for (std::size_t p = std::min(pos_, text_.size()); p < text_.size(); ++n) {
      const void* nl = std::memchr(text_.data() + p, '\n', text_.size() - p);
      if (nl == nullptr) break;
      p = static_cast<std::size_t>(static_cast<const char*>(nl) - text_.data()) + 1;
    }
    return n;
  }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  int number_ = 0;
};

// A data row converted in one walk, without a field list: the columns up to the last one used
// (column_of[c] = the kColumns slot of column c, −1 unused), at a one-character separator. A used
// field is read where it starts and must end at the separator (or the line's end); an unused one
// is skipped to the next separator. false sends the row down the general path (split_fields:
// fields to trim or unquote, exponents, short rows, non-numbers), which reads the same values and
// words any error.
bool read_row(std::string_view line, char sep, const std::vector<int>& column_of, std::array<double, kColumns>& v) {
  auto untrimmed = [](char c) { return c != ' ' && c != '\t' && c != '\r' && c != '"' && c != '\''; };
  const char* p = line.data();
  const char* const end = p + line.size();
  for (std::size_t c = 0; c < column_of.size(); ++c) {
    const char* field_end = nullptr;
    if (column_of[c] >= 0) {
      field_end = scan_plain_decimal(p, end, v[static_cast<std::size_t>(column_of[c])]);
      if (field_end == nullptr || (field_end != end && *field_end != sep)) return false;
    } else {
      const void* at = std::memchr(p, sep, static_cast<std::size_t>(end - p));
      field_end = at != nullptr ? static_cast<const char*>(at) : end;
      if (field_end > p && !(untrimmed(*p) && untrimmed(field_end[-1]))) return false;
    }
    if (field_end == end && c + 1 < column_of.size()) return false;  // short row
    p = field_end + (field_end == end ? 0 : 1);
  }
  return true;
}

bool all_numeric(const std::vector<std::string_view>& f) {
  double v = 0.0;
  for (auto s : f)
    if (!parse_double(s, v)) return false;
  return !f.empty();
}

// Columns of a header-less file from its field count (csv_recording.hpp).
Result<HeaderMap> headerless(std::size_t fields, int line) {
  HeaderMap h;
  if (fields == 3 || fields == 6) {
    h.col = {-1, 0, 1, 2, -1};
  } else if (fields == 4 || fields == 7) {
    h.col = {0, 1, 2, 3, -1};
  } else {
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("line {}: no header and {} columns: add a header naming t, ax, ay, az (3 or 6 "
                            "columns are read as ax ay az [gx gy gz], 4 or 7 as t ax ay az [gx gy gz])",
                            line, fields));
  }
  return h;
}

double unit_seconds(const std::string& u) {
  if (u == "ms") return 1e-3;
  if (u == "us") return 1e-6;
  if (u == "ns") return 1e-9;
  return 1.0;
}

// The time unit that puts the median spacing at a rate between 2 Hz and 20 kHz.
std::string infer_time_unit(const solver::SampleArray<double>& t) {
  if (t.size() < 3) return "s";
  std::vector<double> dt;
  dt.reserve(t.size() - 1);
  for (std::size_t i = 1; i < t.size(); ++i) dt.push_back(t[i] - t[i - 1]);
  std::nth_element(dt.begin(), dt.begin() + static_cast<long>(dt.size() / 2), dt.end());
  const double m = dt[dt.size() / 2];
  if (!(m > 0.0)) return "s";
  for (const char* u : {"s", "ms", "us", "ns"}) {
    const double s = m * unit_seconds(u);
    if (s >= 5e-5 && s <= 0.5) return u;
  }
  return "s";
}

}  // namespace

Result<CsvRead> parse_csv(std::string_view text, const CsvOptions& opt) {
  CsvRead out;
  CsvInfo& info = out.info;
  Lines lines(text);
  std::string_view line;
  std::vector<std::string_view> f;
  HeaderMap h;
  // Header, metadata lines before it, or the first data line of a header-less file.
  bool first_data_pending = false;
  constexpr int kMaxMetadataLines = 64;
  while (true) {
    if (!lines.next(line))
      return fail(ErrorCode::kInsufficientData,
                  info.metadata_lines > 0 ? "the file has no acceleration header or data" : "the file is empty");
    info.separator = detect_separator(line);
    split_fields(line, info.separator, f);
    if (all_numeric(f)) {
      auto hl = headerless(f.size(), lines.number());
      if (!hl) return std::unexpected(hl.error());
      h = *hl;
      info.has_header = false;
      for (std::size_t i = 0; i < f.size(); ++i) info.columns.push_back(fmt::format("column{}", i + 1));
      first_data_pending = true;
      break;
    }
    h = map_header(f);
    if (h.has_accel()) {
      info.header_line = lines.number();
      for (auto s : f) info.columns.emplace_back(s);
      break;
    }
    if (h.col[kTime] >= 0 || h.col[kAx] >= 0 || h.col[kAy] >= 0 || h.col[kAz] >= 0)
      return fail(ErrorCode::kInvalidArgument,
                  fmt::format("line {}: the header '{}' names some but not all of ax, ay, az", lines.number(), line));
    // A metadata line ("Fs,100"): remember a sample rate, skip the rest.
    if (f.size() >= 2) {
      std::string key(f[0]);
      for (char& c : key) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      double v = 0.0;
      if ((key == "fs" || key == "rate" || key == "sample_rate" || key == "samplerate" || key == "rate_hz" ||
           key == "sampling rate") &&
          parse_double(f[1], v) && v > 0.0)
        info.rate_hz = v;
    }
    if (++info.metadata_lines > kMaxMetadataLines || f.size() > 3)
      return fail(ErrorCode::kInvalidArgument,
                  fmt::format("line {}: no acceleration columns in the header '{}': name them ax, ay, az (or x/y/z, "
                              "accX, acc_x, ...) and the time t (or time, timestamp)",
                              lines.number(), line));
  }
  info.has_time = h.col[kTime] >= 0 && !(opt.rate_hz > 0.0);
  if (opt.rate_hz > 0.0) info.rate_hz = opt.rate_hz;
  if (!info.has_time && !(info.rate_hz > 0.0))
    return fail(ErrorCode::kInvalidArgument, "the file has no time column: give the sample rate (calibctl --rate HZ)");
  info.accel_unit = h.accel_unit == "mg" ? "g" : h.accel_unit;
  info.accel_from_mg = h.accel_unit == "mg";
  const std::size_t needed = static_cast<std::size_t>(*std::max_element(h.col.begin(), h.col.end())) + 1;
  solver::Recording& rec = out.rec;
  // Room for as many rows as the rest of the text can hold (each used field at least one
  // character, its separators and a line end): reserved, not touched, so the arrays never move
  // and the text is not read twice. Past 64 MiB of text, where that bound could ask for
  // gigabytes of address space, the rows are counted instead.
  const auto used = static_cast<std::size_t>(std::count_if(h.col.begin(), h.col.end(), [](int c) { return c >= 0; }));
  constexpr std::size_t kBoundedUpTo = std::size_t{64} << 20;
  const std::size_t rows = lines.remaining_bytes() <= kBoundedUpTo ? lines.remaining_bytes() / (used + needed) + 2
                                                                   : lines.remaining_newlines() + 1;
  rec.t_s.reserve(rows);
  rec.accel.reserve(rows);
  if (h.col[kTemp] >= 0) rec.temp_c.reserve(rows);
  const double accel_scale = info.accel_from_mg ? 1e-3 : 1.0;
  std::array<double, kColumns> v{};
  std::vector<int> column_of(needed, -1);  // which of kTime … kTemp a column is
  for (std::size_t k = 0; k < kColumns; ++k)
    if (h.col[k] >= 0) column_of[static_cast<std::size_t>(h.col[k])] = static_cast<int>(k);
  while (first_data_pending || lines.next(line)) {
    const bool fast = !first_data_pending && info.separator != ' ' && read_row(line, info.separator, column_of, v);
    if (!first_data_pending && !fast) split_fields(line, info.separator, f, needed);
    first_data_pending = false;
    if (!fast && f.size() < needed)
      return fail(ErrorCode::kInvalidArgument, fmt::format("line {}: {} fields, the columns used need {} ('{}')",
                                                           lines.number(), f.size(), needed, info.columns[needed - 1]));
    for (std::size_t k = 0; k < kColumns && !fast; ++k) {
      const int c = h.col[k];
      if (c < 0) continue;
      if (!parse_double(f[static_cast<std::size_t>(c)], v[k]))
        return fail(ErrorCode::kInvalidArgument,
                    fmt::format("line {}, column {} ('{}'): '{}' is not a number", lines.number(), c + 1,
                                info.columns[static_cast<std::size_t>(c)], f[static_cast<std::size_t>(c)]));
    }
    if (info.has_time && !rec.t_s.empty() && v[kTime] < rec.t_s.back())
      return fail(ErrorCode::kInvalidArgument,
                  fmt::format("line {}, column {} ('{}'): time {} goes backwards (previous {})", lines.number(),
                              h.col[kTime] + 1, info.columns[static_cast<std::size_t>(h.col[kTime])], v[kTime],
                              rec.t_s.back()));
    rec.t_s.push_back(info.has_time ? v[kTime] : static_cast<double>(rec.t_s.size()) / info.rate_hz);
    rec.accel.emplace_back(accel_scale * v[kAx], accel_scale * v[kAy], accel_scale * v[kAz]);
    if (h.col[kTemp] >= 0) rec.temp_c.push_back(v[kTemp]);
  }
  if (rec.accel.empty()) return fail(ErrorCode::kInsufficientData, "the file has a header but no samples");
  if (!info.has_time) {
    info.time_unit = "s";
    info.time_unit_source = "rate";
  } else if (!h.time_unit.empty()) {
    info.time_unit = h.time_unit;
    info.time_unit_source = "header";
  } else {
    info.time_unit = infer_time_unit(rec.t_s);
    info.time_unit_source = "inferred";
  }
  if (info.has_time && info.time_unit != "s") {
    const double k = unit_seconds(info.time_unit);
    for (double& t : rec.t_s) t *= k;
  }
  return out;
}

Result<CsvRead> read_csv(const std::string& path, const CsvOptions& opt) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), std::fclose);
  if (!f) return fail(ErrorCode::kNotFound, fmt::format("cannot open '{}': {}", path, calib::errno_message(errno)));
  // Read in one go into sample storage (huge pages for a large file, sample_array.hpp), sized
  // from the file so it never moves: mapping the file instead costs a page fault per 16 pages
  // of page cache, and a fresh buffer of small pages one per page, on a virtual machine each
  // more than the copy (docs/solver.md, "Speed"). Pipes and the like grow it as they go.
  solver::SampleArray<char> text;
  struct stat st {};
  if (::fstat(::fileno(f.get()), &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0)
    text.reserve(static_cast<std::size_t>(st.st_size));
  std::array<char, std::size_t{1} << 16> buf{};
  while (std::size_t n = std::fread(buf.data(), 1, buf.size(), f.get()))
    text.insert(text.end(), buf.data(), buf.data() + n);
  if (std::ferror(f.get())) return fail(ErrorCode::kIo, fmt::format("reading '{}' failed", path));
  return parse_csv(std::string_view(text.data(), text.size()), opt);
}

Result<solver::Recording> parse_csv_recording(std::string_view text) {
  auto r = parse_csv(text);
  if (!r) return std::unexpected(r.error());
  return std::move(r->rec);
}

Result<solver::Recording> read_csv_recording(const std::string& path) {
  auto r = read_csv(path);
  if (!r) return std::unexpected(r.error());
  return std::move(r->rec);
}

}  // namespace calib::solver_io
