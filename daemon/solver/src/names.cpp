// SPDX-License-Identifier: MIT
// Names of models and methods as they appear on the command line, in JSON and on the socket,
// and which method can solve which model.
#include <array>
#include <string>

#include "calib/solver/model.hpp"
#include "calib/solver/solve.hpp"
#include "calib/solver/types.hpp"

namespace calib::solver {
namespace {
constexpr std::array<std::pair<Model, std::string_view>, 5> kModels{
    {{Model::kM6, "m6"}, {Model::kM9, "m9"}, {Model::kM12, "m12"}, {Model::kM9q, "m9q"}, {Model::kM12q, "m12q"}}};
constexpr std::array<std::pair<Method, std::string_view>, 5> kMethods{{{Method::kSixPosition, "six-position"},
                                                                       {Method::kKnown, "known"},
                                                                       {Method::kEllipsoid, "ellipsoid"},
                                                                       {Method::kAutocal, "autocal"},
                                                                       {Method::kMle, "mle"}}};
}  // namespace

std::string_view model_name(Model m) noexcept {
  for (const auto& [model, name] : kModels)
    if (model == m) return name;
  return "?";
}

std::string_view method_name(Method m) noexcept {
  for (const auto& [method, name] : kMethods)
    if (method == m) return name;
  return "?";
}

Result<Model> parse_model(std::string_view name) {
  for (const auto& [model, n] : kModels)
    if (n == name) return model;
  return fail(ErrorCode::kInvalidArgument, "unknown model '" + std::string(name) + "' (m6, m9, m12, m9q, m12q)");
}

Result<Method> parse_method(std::string_view name) {
  for (const auto& [method, n] : kMethods)
    if (n == name) return method;
  return fail(ErrorCode::kInvalidArgument,
              "unknown method '" + std::string(name) + "' (six-position, known, ellipsoid, autocal, mle)");
}

bool model_is_quadratic(Model m) noexcept {
  return m == Model::kM9q || m == Model::kM12q;
}
bool model_needs_known_orientation(Model m) noexcept {
  return m == Model::kM12 || m == Model::kM12q;
}

bool pair_is_valid(Model model, Method method, bool temperature) noexcept {
  switch (method) {
    case Method::kSixPosition:
      return (model == Model::kM6 || model == Model::kM12) && !temperature;
    case Method::kKnown:
      return true;
    case Method::kEllipsoid:
      return (model == Model::kM6 || model == Model::kM9) && !temperature;
    case Method::kAutocal:
    case Method::kMle:
      return !model_needs_known_orientation(model);
  }
  return false;
}

}  // namespace calib::solver
