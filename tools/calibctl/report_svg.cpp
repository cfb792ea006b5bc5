// SPDX-License-Identifier: MIT
// Inline SVG plots for `calibctl report` (see report_svg.hpp).
#include "report_svg.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace calib::calibctl::report {
namespace {

constexpr double kWidth = 640.0;
constexpr double kHeight = 260.0;
constexpr double kLeft = 70.0;  // room for the y tick labels
constexpr double kRight = 16.0;
constexpr double kTop = 44.0;     // the title, then the legend line
constexpr double kBottom = 40.0;  // the category labels and the x caption

std::string open_svg(double w, double h, const std::string& title) {
  return fmt::format(
      "<svg width=\"{0:.0f}\" height=\"{1:.0f}\" viewBox=\"0 0 {0:.0f} {1:.0f}\" "
      "role=\"img\" font-family=\"sans-serif\" font-size=\"11\"><title>{2}</title>"
      "<text x=\"{3:.1f}\" y=\"16\" font-size=\"13\" font-weight=\"bold\">{2}</text>",
      w, h, xml_escape(title), 8.0);
}

// A "nice" tick step for a range: 1, 2 or 5 × 10^k, about 5 ticks.
double tick_step(double span) {
  if (!(span > 0.0)) return 1.0;
  const double raw = span / 5.0;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0}) {
    if (m * p >= raw) return m * p;
  }
  return 10.0 * p;
}

// Horizontal grid lines and tick labels between lo and hi, mapped by y(v).
template <typename Map>
std::string y_axis(double lo, double hi, const Map& y, const std::string& unit, double plot_right) {
  std::string s;
  const double step = tick_step(hi - lo);
  for (double v = std::ceil(lo / step) * step; v <= hi + 1e-12 * std::abs(hi); v += step) {
    const double yy = y(v);
    s += fmt::format(
        "<line x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"#ddd\"/>"
        "<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"end\">{:.3g}</text>",
        kLeft, yy, plot_right, yy, kLeft - 4.0, yy + 4.0, std::abs(v) < step * 1e-9 ? 0.0 : v);
  }
  s += fmt::format("<text x=\"12\" y=\"{:.1f}\" transform=\"rotate(-90 12 {:.1f})\" text-anchor=\"middle\">{}</text>",
                   (kTop + kHeight - kBottom) / 2.0, (kTop + kHeight - kBottom) / 2.0, xml_escape(unit));
  return s;
}

}  // namespace

std::string xml_escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string colour_for(double t) {
  t = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0);
  // Piecewise-linear through blue, green, yellow, red.
  static constexpr double kStops[4][3] = {{49, 99, 206}, {46, 160, 67}, {230, 190, 30}, {200, 40, 40}};
  const double pos = t * 3.0;
  const int i = std::min(2, static_cast<int>(pos));
  const double f = pos - i;
  int rgb[3];
  for (int c = 0; c < 3; ++c)
    rgb[c] = static_cast<int>(std::lround(kStops[i][c] + f * (kStops[i + 1][c] - kStops[i][c])));
  return fmt::format("#{:02x}{:02x}{:02x}", rgb[0], rgb[1], rgb[2]);
}

std::string svg_bars(const BarChart& chart) {
  double lo = 0.0;
  double hi = 0.0;
  for (const auto& s : chart.series) {
    for (double v : s.values) {
      if (!std::isfinite(v)) continue;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
  if (hi - lo <= 0.0) hi = lo + 1.0;
  const double pad = 0.05 * (hi - lo);
  lo = lo < 0.0 ? lo - pad : lo;
  hi += pad;
  const double plot_right = kWidth - kRight;
  const double plot_bottom = kHeight - kBottom;
  auto y = [&](double v) { return kTop + (hi - v) / (hi - lo) * (plot_bottom - kTop); };
  std::string s = open_svg(kWidth, kHeight, chart.title);
  s += y_axis(lo, hi, y, chart.unit, plot_right);
  const std::size_t groups = std::max<std::size_t>(1, chart.categories.size());
  const double group_w = (plot_right - kLeft) / static_cast<double>(groups);
  const double bar_w = 0.8 * group_w / static_cast<double>(std::max<std::size_t>(1, chart.series.size()));
  for (std::size_t g = 0; g < chart.categories.size(); ++g) {
    const double gx = kLeft + static_cast<double>(g) * group_w + 0.1 * group_w;
    for (std::size_t k = 0; k < chart.series.size(); ++k) {
      const auto& ser = chart.series[k];
      if (g >= ser.values.size() || !std::isfinite(ser.values[g])) continue;
      const double v = ser.values[g];
      const double top = std::min(y(v), y(0.0));
      const double h = std::max(0.5, std::abs(y(v) - y(0.0)));
      s += fmt::format(
          "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"{}\"><title>{} {}: {:.4g} "
          "{}</title></rect>",
          gx + static_cast<double>(k) * bar_w, top, std::max(1.0, bar_w - 1.0), h, ser.colour,
          xml_escape(chart.categories[g]), xml_escape(ser.name), v, xml_escape(chart.unit));
    }
    s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\">{}</text>", gx + 0.4 * group_w,
                     plot_bottom + 14.0, xml_escape(chart.categories[g]));
  }
  s += fmt::format("<line x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"#333\"/>", kLeft, y(0.0),
                   plot_right, y(0.0));
  s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\">{}</text>", (kLeft + plot_right) / 2.0,
                   plot_bottom + 32.0, xml_escape(chart.x_label));
  double lx = kLeft;
  for (const auto& ser : chart.series) {
    s += fmt::format(
        "<rect x=\"{:.1f}\" y=\"24\" width=\"10\" height=\"10\" fill=\"{}\"/><text x=\"{:.1f}\" y=\"33\">{}</text>", lx,
        ser.colour, lx + 14.0, xml_escape(ser.name));
    lx += 24.0 + 7.0 * static_cast<double>(ser.name.size());
  }
  return s + "</svg>";
}

std::string svg_projection(const std::string& title, const std::vector<ProjectedPoint>& points,
                           const std::string& unit) {
  constexpr double kR = 100.0;
  constexpr double kW = 640.0;
  constexpr double kH = 320.0;
  const double cx[2] = {170.0, 450.0};
  constexpr double kCy = 172.0;
  double max_abs = 0.0;
  for (const auto& p : points) max_abs = std::max(max_abs, std::abs(p.value));
  std::string s = open_svg(kW, kH, title);
  const char* names[2] = {"upper hemisphere (z ≥ 0, seen from +z)", "lower hemisphere (z < 0, seen from −z)"};
  for (int h = 0; h < 2; ++h) {
    s += fmt::format(
        "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"{:.1f}\" fill=\"#f7f7f7\" stroke=\"#666\"/>"
        "<line x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"#ccc\"/>"
        "<line x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"#ccc\"/>"
        "<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\">{}</text>"
        "<text x=\"{:.1f}\" y=\"{:.1f}\">+x</text><text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\">{}</text>",
        cx[h], kCy, kR, cx[h] - kR, kCy, cx[h] + kR, kCy, cx[h], kCy - kR, cx[h], kCy + kR, cx[h], kCy + kR + 24.0,
        names[h], cx[h] + kR + 3.0, kCy + 4.0, cx[h], kCy - kR - 4.0, h == 0 ? "+y" : "−y");
  }
  for (const auto& p : points) {
    const int h = p.at.upper ? 0 : 1;
    const double x = cx[h] + kR * p.at.x;
    const double y = kCy - kR * p.at.y;
    s += fmt::format(
        "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"7\" fill=\"{}\" stroke=\"#222\"><title>{}: {:.4g} {}</title></circle>",
        x, y, colour_for(max_abs > 0.0 ? std::abs(p.value) / max_abs : 0.0), xml_escape(p.label), p.value,
        xml_escape(unit));
  }
  // Legend: the colour scale from 0 to max |value|.
  for (int i = 0; i < 10; ++i) {
    s += fmt::format("<rect x=\"{:.1f}\" y=\"26\" width=\"12\" height=\"8\" fill=\"{}\"/>", 80.0 + 12.0 * i,
                     colour_for(i / 9.0));
  }
  s += fmt::format("<text x=\"76\" y=\"34\" text-anchor=\"end\">0</text><text x=\"204\" y=\"34\">{:.3g} {}</text>",
                   max_abs, xml_escape(unit));
  return s + "</svg>";
}

std::string svg_line(const LinePlot& plot) {
  const double plot_right = kWidth - kRight;
  const double plot_bottom = kHeight - kBottom;
  double x0 = 0.0;
  double x1 = 1.0;
  if (!plot.x.empty()) {
    x0 = *std::min_element(plot.x.begin(), plot.x.end());
    x1 = *std::max_element(plot.x.begin(), plot.x.end());
    if (x1 <= x0) x1 = x0 + 1.0;
  }
  const double lo = plot.y_min;
  const double hi = plot.y_max > plot.y_min ? plot.y_max : plot.y_min + 1.0;
  auto y = [&](double v) { return kTop + (hi - v) / (hi - lo) * (plot_bottom - kTop); };
  auto x = [&](double v) { return kLeft + (v - x0) / (x1 - x0) * (plot_right - kLeft); };
  std::string s = open_svg(kWidth, kHeight, plot.title);
  s += y_axis(lo, hi, y, plot.y_unit, plot_right);
  const double step = tick_step(x1 - x0);
  for (double v = std::ceil(x0 / step) * step; v <= x1; v += step) {
    s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\">{:.3g}</text>", x(v), plot_bottom + 14.0,
                     v);
  }
  s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\">{}</text>", (kLeft + plot_right) / 2.0,
                   plot_bottom + 32.0, xml_escape(plot.x_unit));
  std::string pts;
  for (std::size_t i = 0; i < plot.x.size() && i < plot.y.size(); ++i) {
    pts += fmt::format("{:.1f},{:.1f} ", x(plot.x[i]), y(std::clamp(plot.y[i], lo, hi)));
  }
  s += fmt::format("<polyline points=\"{}\" fill=\"none\" stroke=\"#3163ce\" stroke-width=\"1.5\"/>", pts);
  return s + "</svg>";
}

std::string svg_sparkline(const std::vector<double>& values, const std::vector<double>& stds) {
  if (values.size() < 2) return "";
  constexpr double kW = 140.0;
  constexpr double kH = 28.0;
  double lo = values[0];
  double hi = values[0];
  for (std::size_t i = 0; i < values.size(); ++i) {
    const double sd = i < stds.size() && std::isfinite(stds[i]) ? stds[i] : 0.0;
    lo = std::min(lo, values[i] - sd);
    hi = std::max(hi, values[i] + sd);
  }
  if (hi <= lo) {
    hi += 0.5;
    lo -= 0.5;
  }
  auto x = [&](std::size_t i) {
    return 3.0 + (kW - 6.0) * static_cast<double>(i) / static_cast<double>(values.size() - 1);
  };
  auto y = [&](double v) { return 3.0 + (hi - v) / (hi - lo) * (kH - 6.0); };
  std::string upper;
  std::string lower;
  std::string line;
  for (std::size_t i = 0; i < values.size(); ++i) {
    const double sd = i < stds.size() && std::isfinite(stds[i]) ? stds[i] : 0.0;
    upper += fmt::format("{:.1f},{:.1f} ", x(i), y(values[i] + sd));
    lower = fmt::format("{:.1f},{:.1f} ", x(i), y(values[i] - sd)) + lower;
    line += fmt::format("{:.1f},{:.1f} ", x(i), y(values[i]));
  }
  return fmt::format(
      "<svg width=\"{0:.0f}\" height=\"{1:.0f}\" viewBox=\"0 0 {0:.0f} {1:.0f}\">"
      "<polygon points=\"{2}{3}\" fill=\"#c9d6f2\"/><polyline points=\"{4}\" fill=\"none\" stroke=\"#3163ce\"/>"
      "<circle cx=\"{5:.1f}\" cy=\"{6:.1f}\" r=\"2.5\" fill=\"#c82828\"/></svg>",
      kW, kH, upper, lower, line, x(values.size() - 1), y(values.back()));
}

}  // namespace calib::calibctl::report
