// SPDX-License-Identifier: MIT
// A strict reader for the varlink interface definition language, enough to check that
// proto/control/*.varlink is well formed: every member parses, every named type is
// defined, names follow varlink's rules. Produces the members for contract assertions.
#pragma once

#include <cctype>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace calib::contract {

struct IdlField {
  std::string name;
  std::string type;  // normalised text, e.g. "?[]float"
};

struct IdlInterface {
  std::string name;
  std::map<std::string, std::vector<IdlField>> structs;   // type Name ( a: x )
  std::map<std::string, std::vector<std::string>> enums;  // type Name ( a, b )
  std::map<std::string, std::pair<std::vector<IdlField>, std::vector<IdlField>>> methods;
  std::map<std::string, std::vector<IdlField>> errors;
  std::set<std::string> referenced;  // named types used anywhere
};

class IdlParser {
 public:
  explicit IdlParser(std::string text) : s_(std::move(text)) {}

  IdlInterface parse() {
    expect_word("interface");
    out_.name = interface_name();
    for (skip(); pos_ < s_.size(); skip()) {
      const std::string kw = word();
      const std::string name = word();
      check_name(name, "^[A-Z][A-Za-z0-9]*$");
      if (kw == "type") {
        parse_typedef(name);
      } else if (kw == "method") {
        auto in = fields_of(struct_or_enum());
        expect("->");
        auto out = fields_of(struct_or_enum());
        if (!out_.methods.emplace(name, std::make_pair(in, out)).second) dup(name);
      } else if (kw == "error") {
        if (!out_.errors.emplace(name, fields_of(struct_or_enum())).second) dup(name);
      } else {
        throw error("expected type, method or error, got '" + kw + "'");
      }
    }
    return out_;
  }

 private:
  struct Body {
    bool is_enum = false;
    std::vector<IdlField> fields;
    std::vector<std::string> values;
  };

  std::runtime_error error(const std::string& what) const {
    int line = 1;
    for (std::size_t i = 0; i < pos_ && i < s_.size(); ++i) line += s_[i] == '\n';
    return std::runtime_error("line " + std::to_string(line) + ": " + what);
  }
  void dup(const std::string& name) { throw error("duplicate member " + name); }
  void skip() {
    while (pos_ < s_.size()) {
      if (std::isspace(static_cast<unsigned char>(s_[pos_]))) {
        ++pos_;
      } else if (s_[pos_] == '#') {
        while (pos_ < s_.size() && s_[pos_] != '\n') ++pos_;
      } else {
        break;
      }
    }
  }
  bool peek(const std::string& tok) {
    skip();
    return s_.compare(pos_, tok.size(), tok) == 0;
  }
  void expect(const std::string& tok) {
    if (!peek(tok)) throw error("expected '" + tok + "'");
    pos_ += tok.size();
  }
  std::string word() {
    skip();
    const std::size_t start = pos_;
    while (pos_ < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[pos_])) || s_[pos_] == '_')) ++pos_;
    if (start == pos_) throw error("expected a name");
    return s_.substr(start, pos_ - start);
  }
  void expect_word(const std::string& w) {
    if (word() != w) throw error("expected '" + w + "'");
  }
  std::string interface_name() {
    skip();
    const std::size_t start = pos_;
    while (pos_ < s_.size() &&
           (std::isalnum(static_cast<unsigned char>(s_[pos_])) || s_[pos_] == '.' || s_[pos_] == '-'))
      ++pos_;
    std::string name = s_.substr(start, pos_ - start);
    check_name(name, "^[a-z]([-]*[a-z0-9])*(\\.[a-z0-9]([-]*[a-z0-9])*)+$");
    return name;
  }
  void check_name(const std::string& name, const char* re) {
    if (!std::regex_match(name, std::regex(re))) throw error("bad name '" + name + "'");
  }
  void parse_typedef(const std::string& name) {
    Body b = struct_or_enum();
    const bool fresh =
        b.is_enum ? out_.enums.emplace(name, b.values).second : out_.structs.emplace(name, b.fields).second;
    if (!fresh || out_.structs.contains(name) + out_.enums.contains(name) > 1) dup(name);
  }
  std::vector<IdlField> fields_of(const Body& b) {
    if (b.is_enum) throw error("expected a struct, got an enum");
    return b.fields;
  }
  Body struct_or_enum() {
    expect("(");
    Body b;
    if (peek(")")) {
      ++pos_;
      return b;
    }
    std::set<std::string> seen;
    for (;;) {
      const std::string name = word();
      check_name(name, "^[A-Za-z]([_]?[A-Za-z0-9])*$");
      if (!seen.insert(name).second) throw error("duplicate field " + name);
      if (peek(":")) {
        ++pos_;
        if (b.is_enum && !b.values.empty()) throw error("mixed enum and struct");
        b.fields.push_back({name, type()});
      } else {
        if (!b.fields.empty()) throw error("mixed enum and struct");
        b.is_enum = true;
        b.values.push_back(name);
      }
      if (peek(",")) {
        ++pos_;
        continue;
      }
      expect(")");
      return b;
    }
  }
  std::string type() {
    std::string prefix;
    if (peek("?")) {
      ++pos_;
      prefix = "?";
    }
    if (peek("?")) throw error("double '?'");
    if (peek("[]")) {
      pos_ += 2;
      return prefix + "[]" + type();
    }
    if (peek("[string]")) {
      pos_ += 8;
      return prefix + "[string]" + type();
    }
    if (peek("(")) {
      Body b = struct_or_enum();
      return prefix + (b.is_enum ? "enum" : "struct");
    }
    const std::string name = word();
    static const std::set<std::string> kBuiltin{"bool", "int", "float", "string", "object"};
    if (!kBuiltin.contains(name)) {
      check_name(name, "^[A-Z][A-Za-z0-9]*$");
      out_.referenced.insert(name);
    }
    return prefix + name;
  }

  std::string s_;
  std::size_t pos_ = 0;
  IdlInterface out_;
};

}  // namespace calib::contract

namespace calib::contract {

// Checks a JSON value against an IDL type string ("?[]float", "Device", ...). Returns an
// empty string when it conforms, else the path and reason of the first mismatch. Unknown
// fields in objects are allowed (the interface promises only additions); missing non-
// optional fields are not. Enum values must be declared.
inline std::string validate_json(const IdlInterface& idl, const nlohmann::json& v, const std::string& type,
                                 const std::string& path = "$");

inline std::string validate_fields(const IdlInterface& idl, const nlohmann::json& v,
                                   const std::vector<IdlField>& fields, const std::string& path) {
  if (!v.is_object()) return path + ": expected an object";
  for (const auto& f : fields) {
    auto it = v.find(f.name);
    if (it == v.end()) {
      if (f.type.starts_with("?")) continue;
      return path + "." + f.name + ": missing";
    }
    if (auto e = validate_json(idl, *it, f.type, path + "." + f.name); !e.empty()) return e;
  }
  return {};
}

inline std::string validate_json(const IdlInterface& idl, const nlohmann::json& v, const std::string& type,
                                 const std::string& path) {
  if (type.starts_with("?")) return v.is_null() ? std::string() : validate_json(idl, v, type.substr(1), path);
  if (type.starts_with("[]")) {
    if (!v.is_array()) return path + ": expected an array";
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (auto e = validate_json(idl, v[i], type.substr(2), path + "[" + std::to_string(i) + "]"); !e.empty()) return e;
    }
    return {};
  }
  if (type.starts_with("[string]")) {
    if (!v.is_object()) return path + ": expected a map";
    for (const auto& [k, item] : v.items()) {
      if (auto e = validate_json(idl, item, type.substr(8), path + "." + k); !e.empty()) return e;
    }
    return {};
  }
  if (type == "bool") return v.is_boolean() ? std::string() : path + ": expected bool";
  if (type == "int") return v.is_number_integer() ? std::string() : path + ": expected int";
  if (type == "float") return v.is_number() ? std::string() : path + ": expected float";
  if (type == "string") return v.is_string() ? std::string() : path + ": expected string";
  if (type == "object") return v.is_object() ? std::string() : path + ": expected object";
  if (auto e = idl.enums.find(type); e != idl.enums.end()) {
    if (!v.is_string()) return path + ": expected " + type + " (enum string)";
    for (const auto& value : e->second) {
      if (value == v.get<std::string>()) return {};
    }
    return path + ": '" + v.get<std::string>() + "' is not a value of " + type;
  }
  if (auto s = idl.structs.find(type); s != idl.structs.end()) return validate_fields(idl, v, s->second, path);
  return path + ": unknown type " + type;
}

// A method's reply parameters against its declared output.
inline std::string validate_reply(const IdlInterface& idl, const std::string& method, const nlohmann::json& params) {
  auto m = idl.methods.find(method);
  if (m == idl.methods.end()) return "method " + method + " not in the interface";
  return validate_fields(idl, params, m->second.second, method);
}

// An error reply: the error must be declared (io.calibd.*) and its parameters conform.
inline std::string validate_error(const IdlInterface& idl, const std::string& fq_error, const nlohmann::json& params) {
  const std::string prefix = idl.name + ".";
  if (fq_error.starts_with("org.varlink.service.")) return {};
  if (!fq_error.starts_with(prefix)) return "error " + fq_error + " from a foreign interface";
  auto e = idl.errors.find(fq_error.substr(prefix.size()));
  if (e == idl.errors.end()) return "error " + fq_error + " is not declared";
  return validate_fields(idl, params, e->second, fq_error);
}

}  // namespace calib::contract
