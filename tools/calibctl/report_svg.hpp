// SPDX-License-Identifier: MIT
// Inline SVG plots for `calibctl report`: grouped bars, the two-disc equal-area projection, a
// line trace and a sparkline. Pure string builders: no fonts, images or scripts, nothing
// outside the <svg> element, so the page stays self-contained. Text is XML-escaped. The
// elements carry no xmlns: inline in HTML5 the parser puts them in the SVG namespace, and the
// page holds no URL at all.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "report_model.hpp"

namespace calib::calibctl::report {

// & < > " ' as entities (valid in HTML text, attributes and SVG).
std::string xml_escape(std::string_view text);

// t in [0, 1] → "#rrggbb" on a blue → green → yellow → red scale.
std::string colour_for(double t);

struct BarSeries {
  std::string name;
  std::string colour;  // "#rrggbb"
  std::vector<double> values;
};

struct BarChart {
  std::string title;
  std::string unit;                     // y axis label
  std::vector<std::string> categories;  // one group of bars each (short: they are not rotated)
  std::vector<BarSeries> series;
  std::string x_label;  // caption under the categories
};
std::string svg_bars(const BarChart& chart);

struct ProjectedPoint {
  DiscPoint at;
  double value = 0.0;  // coloured by |value| / max |value|
  std::string label;
};
// Two discs (upper hemisphere z >= 0, lower), points coloured by |value|, with a legend in
// `unit`.
std::string svg_projection(const std::string& title, const std::vector<ProjectedPoint>& points,
                           const std::string& unit);

struct LinePlot {
  std::string title;
  std::string x_unit;
  std::string y_unit;
  std::vector<double> x;
  std::vector<double> y;
  double y_min = 0.0;
  double y_max = 1.0;
};
std::string svg_line(const LinePlot& plot);

// A small trend line with a ±1σ band; empty string for fewer than two values.
std::string svg_sparkline(const std::vector<double>& values, const std::vector<double>& stds);

}  // namespace calib::calibctl::report
