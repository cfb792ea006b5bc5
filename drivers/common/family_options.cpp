// SPDX-License-Identifier: MIT
// Typed device-spec options resolved against a family's option list (see family.hpp).
// Problem: option values come from operators and config files as text; a typo in a key or a
// value must be an error naming the option, and a family must never see an unchecked value.
// Survives: unknown keys, non-numbers, out-of-range numbers, a choice outside its list, a
// hex value with or without 0x.
#include <array>
#include <charconv>
#include <cmath>
#include <optional>

#include "calib/drivers/family.hpp"

namespace calib::drivers {
namespace {

constexpr std::array<OptionSpec, 7> kTransportOptions = {{
    {"family", OptionType::kString, "", "device family to open (default: probe the port; text: specs: text-stream)"},
    {"baud", OptionType::kUnsigned, "115200", "serial line speed"},
    {"rtscts", OptionType::kBool, "0", "RTS/CTS hardware flow control"},
    {"interface", OptionType::kInteger, "0", "usb: interface number"},
    {"ep_in", OptionType::kHex, "81", "usb: bulk IN endpoint"},
    {"ep_out", OptionType::kHex, "01", "usb: bulk OUT endpoint"},
    {"detach", OptionType::kBool, "0", "usb: detach a kernel driver bound to the interface"},
}};

template <typename T>
bool parse_number(std::string_view s, T& out, int base = 10) {
  if (base == 16 && (s.starts_with("0x") || s.starts_with("0X"))) s.remove_prefix(2);
  if (s.empty()) return false;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), out, base);
  return ec == std::errc() && p == s.data() + s.size();
}

bool parse_double(std::string_view s, double& out) {
  if (s.empty()) return false;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && p == s.data() + s.size() && std::isfinite(out);
}

std::optional<bool> parse_bool(std::string_view v) {
  if (v == "1" || v == "true" || v == "yes") return true;
  if (v == "0" || v == "false" || v == "no") return false;
  return std::nullopt;
}

bool in_choices(std::string_view choices, std::string_view v) {
  while (true) {
    const std::size_t bar = choices.find('|');
    if (choices.substr(0, bar) == v) return true;
    if (bar == std::string_view::npos) return false;
    choices.remove_prefix(bar + 1);
  }
}

// "a|b|c" → "a, b or c"
std::string choice_list(std::string_view choices) {
  std::string out(choices);
  const std::size_t last = out.rfind('|');
  if (last == std::string::npos) return out;
  out.replace(last, 1, " or ");  // the last first: the other replacements shift the indices
  for (std::size_t bar = out.find('|'); bar != std::string::npos; bar = out.find('|', bar)) out.replace(bar, 1, ", ");
  return out;
}

const OptionSpec* find_in(std::span<const OptionSpec> list, std::string_view key) {
  for (const auto& o : list) {
    if (o.key == key) return &o;
  }
  return nullptr;
}

}  // namespace

std::span<const OptionSpec> transport_options() {
  return kTransportOptions;
}

Result<void> check_option_value(const OptionSpec& option, std::string_view value) {
  const std::string what = "option " + std::string(option.key) + "=" + std::string(value);
  switch (option.type) {
    case OptionType::kString:
      return {};
    case OptionType::kUnsigned: {
      std::uint32_t v = 0;
      if (!parse_number(value, v)) return fail(ErrorCode::kInvalidArgument, what + " is not a number");
      return {};
    }
    case OptionType::kInteger: {
      int v = 0;
      if (!parse_number(value, v)) return fail(ErrorCode::kInvalidArgument, what + " is not a number");
      return {};
    }
    case OptionType::kNumber: {
      double v = 0.0;
      if (!parse_double(value, v)) return fail(ErrorCode::kInvalidArgument, what + " is not a number");
      return {};
    }
    case OptionType::kBool:
      if (!parse_bool(value)) return fail(ErrorCode::kInvalidArgument, what + " is not a boolean");
      return {};
    case OptionType::kHex: {
      std::uint8_t v = 0;
      if (!parse_number(value, v, 16)) return fail(ErrorCode::kInvalidArgument, what + " is not a number");
      return {};
    }
    case OptionType::kChoice:
      if (!in_choices(option.choices, value)) {
        return fail(ErrorCode::kInvalidArgument, what + " (expected " + choice_list(option.choices) + ")");
      }
      return {};
  }
  return fail(ErrorCode::kInternal, what + ": unknown option type");
}

Result<FamilyOptions> FamilyOptions::resolve(const DeviceSpec& spec, std::span<const OptionSpec> family_options) {
  for (const auto& [key, value] : spec.options) {
    const OptionSpec* o = find_in(family_options, key);
    if (o == nullptr) o = find_in(kTransportOptions, key);
    if (o == nullptr) return fail(ErrorCode::kInvalidArgument, "unknown option '" + key + "' for this family");
    if (auto r = check_option_value(*o, value); !r) return std::unexpected(r.error());
  }
  return FamilyOptions(spec, family_options);
}

const OptionSpec* FamilyOptions::find(std::string_view key) const {
  const OptionSpec* o = find_in(family_options_, key);
  return o != nullptr ? o : find_in(kTransportOptions, key);
}

std::string FamilyOptions::raw(std::string_view key) const {
  if (auto it = spec_.options.find(std::string(key)); it != spec_.options.end()) return it->second;
  const OptionSpec* o = find(key);
  return o != nullptr ? std::string(o->default_value) : std::string();
}

bool FamilyOptions::given(std::string_view key) const {
  return spec_.options.contains(std::string(key));
}

std::string FamilyOptions::text(std::string_view key) const {
  return raw(key);
}

std::uint32_t FamilyOptions::unsigned_value(std::string_view key) const {
  std::uint32_t v = 0;
  parse_number(raw(key), v);
  return v;
}

int FamilyOptions::integer(std::string_view key) const {
  int v = 0;
  parse_number(raw(key), v);
  return v;
}

double FamilyOptions::number(std::string_view key) const {
  double v = 0.0;
  parse_double(raw(key), v);
  return v;
}

bool FamilyOptions::flag(std::string_view key) const {
  return parse_bool(raw(key)).value_or(false);
}

std::uint8_t FamilyOptions::hex_byte(std::string_view key) const {
  std::uint8_t v = 0;
  parse_number(raw(key), v, 16);
  return v;
}

}  // namespace calib::drivers
