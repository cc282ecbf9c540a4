#include "plot.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace manyeyes {

namespace {

constexpr int kWidth = 720, kHeight = 420, kLeft = 70, kRight = 170, kTop = 40, kBottom = 60;
const char* const kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};

std::string escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '&')
      o += "&amp;";
    else
      o += c;
  }
  return o;
}

void save(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
  if (!f) throw std::runtime_error("cannot write " + path);
}

void frame(std::ostringstream& s, const std::string& title, const std::string& y_label, double y_max) {
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << kWidth << "\" height=\"" << kHeight
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  s << "<text x=\"" << kLeft << "\" y=\"22\" font-size=\"14\">" << escape(title) << "</text>\n";
  const int h = kHeight - kTop - kBottom;
  for (int k = 0; k <= 4; ++k) {
    const double v = y_max * k / 4.0;
    const int y = kTop + h - static_cast<int>(std::lround(h * k / 4.0));
    s << "<line x1=\"" << kLeft << "\" x2=\"" << kWidth - kRight << "\" y1=\"" << y << "\" y2=\"" << y
      << "\" stroke=\"#ddd\"/>\n<text x=\"" << kLeft - 8 << "\" y=\"" << y + 4 << "\" text-anchor=\"end\">" << v
      << "</text>\n";
  }
  s << "<text transform=\"translate(18," << kTop + h / 2 << ") rotate(-90)\" text-anchor=\"middle\">" << escape(y_label)
    << "</text>\n";
}

}  // namespace

void write_line_plot(const std::string& path, const LinePlot& p) {
  double x_min = 1e300, x_max = -1e300;
  for (const auto& se : p.series)
    for (const auto& [x, y] : se.points) {
      x_min = std::min(x_min, x);
      x_max = std::max(x_max, x);
    }
  for (const auto& [x, label] : p.markers) x_max = std::max(x_max, x);
  if (x_min > x_max) x_min = 0, x_max = 1;
  if (x_max == x_min) x_max = x_min + 1;
  const int w = kWidth - kLeft - kRight, h = kHeight - kTop - kBottom;
  auto px = [&](double x) { return kLeft + w * (x - x_min) / (x_max - x_min); };
  auto py = [&](double y) { return kTop + h - h * (std::clamp(y, p.y_min, p.y_max) - p.y_min) / (p.y_max - p.y_min); };
  std::ostringstream s;
  frame(s, p.title, p.y_label, p.y_max);
  for (int k = 0; k <= 5; ++k) {
    const double x = x_min + (x_max - x_min) * k / 5.0;
    s << "<text x=\"" << px(x) << "\" y=\"" << kTop + h + 18 << "\" text-anchor=\"middle\">" << std::lround(x)
      << "</text>\n";
  }
  s << "<text x=\"" << kLeft + w / 2 << "\" y=\"" << kHeight - 18 << "\" text-anchor=\"middle\">" << escape(p.x_label)
    << "</text>\n";
  for (const auto& [x, label] : p.markers)
    s << "<line x1=\"" << px(x) << "\" x2=\"" << px(x) << "\" y1=\"" << kTop << "\" y2=\"" << kTop + h
      << "\" stroke=\"#888\" stroke-dasharray=\"4 3\"/>\n<text x=\"" << px(x) - 4 << "\" y=\"" << kTop + 12
      << "\" text-anchor=\"end\" fill=\"#555\">" << escape(label) << "</text>\n";
  for (std::size_t k = 0; k < p.series.size(); ++k) {
    auto pts = p.series[k].points;
    std::sort(pts.begin(), pts.end());
    const char* colour = kColours[k % 6];
    s << "<polyline fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"2\" points=\"";
    for (const auto& [x, y] : pts) s << px(x) << "," << py(y) << " ";
    s << "\"/>\n";
    for (const auto& [x, y] : pts)
      s << "<circle cx=\"" << px(x) << "\" cy=\"" << py(y) << "\" r=\"3\" fill=\"" << colour << "\"/>\n";
    s << "<rect x=\"" << kWidth - kRight + 12 << "\" y=\"" << kTop + 20 * k << "\" width=\"12\" height=\"12\" fill=\""
      << colour << "\"/><text x=\"" << kWidth - kRight + 30 << "\" y=\"" << kTop + 20 * k + 11 << "\">"
      << escape(p.series[k].name) << "</text>\n";
  }
  s << "</svg>\n";
  save(path, s.str());
}

void write_bar_plot(const std::string& path, const BarPlot& p) {
  const int w = kWidth - kLeft - kRight, h = kHeight - kTop - kBottom;
  const double group_w = p.groups.empty() ? w : static_cast<double>(w) / static_cast<double>(p.groups.size());
  const double bar_w = group_w * 0.8 / static_cast<double>(std::max<std::size_t>(1, p.series.size()));
  std::ostringstream s;
  frame(s, p.title, p.y_label, p.y_max);
  for (std::size_t g = 0; g < p.groups.size(); ++g)
    s << "<text x=\"" << kLeft + group_w * (g + 0.5) << "\" y=\"" << kTop + h + 18 << "\" text-anchor=\"middle\">"
      << escape(p.groups[g]) << "</text>\n";
  for (std::size_t k = 0; k < p.series.size(); ++k) {
    const char* colour = kColours[k % 6];
    for (std::size_t g = 0; g < p.series[k].points.size() && g < p.groups.size(); ++g) {
      const double v = std::clamp(p.series[k].points[g].second, 0.0, p.y_max);
      const double bh = h * v / p.y_max;
      s << "<rect x=\"" << kLeft + group_w * g + group_w * 0.1 + bar_w * k << "\" y=\"" << kTop + h - bh
        << "\" width=\"" << bar_w * 0.95 << "\" height=\"" << bh << "\" fill=\"" << colour << "\"/>\n";
    }
    s << "<rect x=\"" << kWidth - kRight + 12 << "\" y=\"" << kTop + 20 * k << "\" width=\"12\" height=\"12\" fill=\""
      << colour << "\"/><text x=\"" << kWidth - kRight + 30 << "\" y=\"" << kTop + 20 * k + 11 << "\">"
      << escape(p.series[k].name) << "</text>\n";
  }
  s << "</svg>\n";
  save(path, s.str());
}

void write_heat_map(const std::string& path, const HeatMap& m) {
  if (m.xs.empty() || m.ys.empty()) throw std::runtime_error("heat map " + path + ": an empty grid");
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << kWidth << "\" height=\"" << kHeight
    << "\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  s << "<text x=\"" << kLeft << "\" y=\"22\" font-size=\"14\">" << escape(m.title) << "</text>\n";
  const double w = kWidth - kLeft - kRight, h = kHeight - kTop - kBottom;
  const double cw = w / m.xs.size(), ch = h / m.ys.size();
  auto shade = [](double pct) {
    const double f = std::clamp(pct / 100.0, 0.0, 1.0);
    std::ostringstream c;
    c << "rgb(" << std::lround(255 - 224 * f) << "," << std::lround(255 - 136 * f) << "," << std::lround(255 - 75 * f)
      << ")";
    return c.str();
  };
  for (std::size_t r = 0; r < m.ys.size(); ++r)
    for (std::size_t c = 0; c < m.xs.size(); ++c) {
      const double x = kLeft + c * cw, y = kTop + h - (r + 1) * ch, v = m.value.at(r).at(c);
      s << "<rect x=\"" << x << "\" y=\"" << y << "\" width=\"" << cw << "\" height=\"" << ch << "\" fill=\""
        << shade(v) << "\" stroke=\"#fff\"/>\n<text x=\"" << x + cw / 2 << "\" y=\"" << y + ch / 2 + 4
        << "\" text-anchor=\"middle\" fill=\"" << (v > 60 ? "#fff" : "#333") << "\">" << std::lround(v) << "</text>\n";
    }
  for (std::size_t c = 0; c < m.xs.size(); ++c)
    s << "<text x=\"" << kLeft + (c + 0.5) * cw << "\" y=\"" << kTop + h + 16 << "\" text-anchor=\"middle\">" << m.xs[c]
      << "</text>\n";
  for (std::size_t r = 0; r < m.ys.size(); ++r)
    s << "<text x=\"" << kLeft - 6 << "\" y=\"" << kTop + h - (r + 0.5) * ch + 4 << "\" text-anchor=\"end\">" << m.ys[r]
      << "</text>\n";
  s << "<text x=\"" << kLeft + w / 2 << "\" y=\"" << kHeight - 18 << "\" text-anchor=\"middle\">" << escape(m.x_label)
    << "</text>\n<text transform=\"translate(16," << kTop + h / 2 << ") rotate(-90)\" text-anchor=\"middle\">"
    << escape(m.y_label) << "</text>\n";
  // observed points at their place in the grid's coordinates (cells are evenly spaced: interpolate)
  auto place = [](const std::vector<double>& axis, double v, double cell) {
    if (axis.size() == 1) return 0.5 * cell;
    std::size_t k = 0;
    while (k + 2 < axis.size() && v > axis[k + 1]) ++k;
    const double f = (v - axis[k]) / (axis[k + 1] - axis[k]);
    return (k + 0.5 + f) * cell;
  };
  for (const auto& o : m.observed) {
    const double x = kLeft + place(m.xs, o.x, cw), y = kTop + h - place(m.ys, o.y, ch);
    s << "<circle cx=\"" << x << "\" cy=\"" << y << "\" r=\"9\" fill=\"" << shade(o.value)
      << "\" stroke=\"#d62728\" stroke-width=\"2\"><title>" << escape(o.label) << "</title></circle>\n";
  }
  const int lx = kWidth - kRight + 14;
  s << "<text x=\"" << lx << "\" y=\"" << kTop + 10 << "\">predicted success %</text>\n<circle cx=\"" << lx + 6
    << "\" cy=\"" << kTop + 30 << "\" r=\"6\" fill=\"white\" stroke=\"#d62728\" stroke-width=\"2\"/><text x=\""
    << lx + 18 << "\" y=\"" << kTop + 34 << "\">observed set</text>\n";
  s << "</svg>\n";
  save(path, s.str());
}

}  // namespace manyeyes
