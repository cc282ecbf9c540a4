#include "plot.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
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

void frame(std::ostringstream& s, const std::string& title, const std::string& y_label, double y_min, double y_max) {
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 " << kWidth << " " << kHeight << "\" width=\"" << kWidth
    << "\" height=\"" << kHeight
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  s << "<text x=\"" << kLeft << "\" y=\"22\" font-size=\"14\">" << escape(title) << "</text>\n";
  const int h = kHeight - kTop - kBottom;
  for (int k = 0; k <= 4; ++k) {
    const double v = y_min + (y_max - y_min) * k / 4.0;
    const int y = kTop + h - static_cast<int>(std::lround(h * k / 4.0));
    s << "<line x1=\"" << kLeft << "\" x2=\"" << kWidth - kRight << "\" y1=\"" << y << "\" y2=\"" << y
      << "\" stroke=\"#ddd\"/>\n<text x=\"" << kLeft - 8 << "\" y=\"" << y + 4 << "\" text-anchor=\"end\">" << v
      << "</text>\n";
  }
  s << "<text transform=\"translate(18," << kTop + h / 2 << ") rotate(-90)\" text-anchor=\"middle\">" << escape(y_label)
    << "</text>\n";
}

std::string tick(double v) {
  std::ostringstream o;
  o << std::setprecision(3) << v;
  return o.str();
}

}  // namespace

std::string line_plot_svg(const LinePlot& p) {
  double x_min = 1e300, x_max = -1e300;
  for (const auto& se : p.series)
    for (const auto& [x, y] : se.points) {
      x_min = std::min(x_min, x);
      x_max = std::max(x_max, x);
    }
  for (const auto& [x, label] : p.markers) x_max = std::max(x_max, x);
  if (!std::isnan(p.x_min)) x_min = p.x_min;
  if (!std::isnan(p.x_max)) x_max = p.x_max;
  if (x_min > x_max) x_min = 0, x_max = 1;
  if (x_max == x_min) x_max = x_min + 1;
  const int w = kWidth - kLeft - kRight, h = kHeight - kTop - kBottom;
  double y_lo = p.y_min, y_hi = p.y_max;
  if (p.equal_aspect) {
    // one metre is as long across as up: widen the narrower range about its centre
    const double scale = std::max((x_max - x_min) / w, (y_hi - y_lo) / h);
    const double xc = 0.5 * (x_min + x_max), yc = 0.5 * (y_lo + y_hi);
    x_min = xc - 0.5 * scale * w, x_max = xc + 0.5 * scale * w;
    y_lo = yc - 0.5 * scale * h, y_hi = yc + 0.5 * scale * h;
  }
  auto px = [&](double x) { return kLeft + w * (x - x_min) / (x_max - x_min); };
  auto py = [&](double y) { return kTop + h - h * (std::clamp(y, y_lo, y_hi) - y_lo) / (y_hi - y_lo); };
  std::ostringstream s;
  frame(s, p.title, p.y_label, y_lo, y_hi);
  for (int k = 0; k <= 5; ++k) {
    const double x = x_min + (x_max - x_min) * k / 5.0;
    s << "<text x=\"" << px(x) << "\" y=\"" << kTop + h + 18 << "\" text-anchor=\"middle\">"
      << (x_max - x_min >= 10 ? std::to_string(std::lround(x)) : tick(x)) << "</text>\n";
  }
  s << "<text x=\"" << kLeft + w / 2 << "\" y=\"" << kHeight - 18 << "\" text-anchor=\"middle\">" << escape(p.x_label)
    << "</text>\n";
  for (const auto& [x, label] : p.markers)
    s << "<line x1=\"" << px(x) << "\" x2=\"" << px(x) << "\" y1=\"" << kTop << "\" y2=\"" << kTop + h
      << "\" stroke=\"#888\" stroke-dasharray=\"4 3\"/>\n<text x=\"" << px(x) - 4 << "\" y=\"" << kTop + 12
      << "\" text-anchor=\"end\" fill=\"#555\">" << escape(label) << "</text>\n";
  for (std::size_t k = 0; k < p.series.size(); ++k) {
    auto pts = p.series[k].points;
    if (p.sort_x) std::sort(pts.begin(), pts.end());
    const char* colour = kColours[k % 6];
    s << "<polyline class=\"mark\" fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"2\" points=\"";
    for (const auto& [x, y] : pts) s << px(x) << "," << py(y) << " ";
    s << "\"/>\n";
    if (p.dots)
      for (const auto& [x, y] : pts)
        s << "<circle class=\"mark\" cx=\"" << px(x) << "\" cy=\"" << py(y) << "\" r=\"3\" fill=\"" << colour
          << "\"/>\n";
    s << "<rect x=\"" << kWidth - kRight + 12 << "\" y=\"" << kTop + 20 * k << "\" width=\"12\" height=\"12\" fill=\""
      << colour << "\"/><text x=\"" << kWidth - kRight + 30 << "\" y=\"" << kTop + 20 * k + 11 << "\">"
      << escape(p.series[k].name) << "</text>\n";
  }
  s << "</svg>\n";
  return s.str();
}

void write_line_plot(const std::string& path, const LinePlot& p) { save(path, line_plot_svg(p)); }

std::string bar_plot_svg(const BarPlot& p) {
  const int w = kWidth - kLeft - kRight, h = kHeight - kTop - kBottom;
  const double group_w = p.groups.empty() ? w : static_cast<double>(w) / static_cast<double>(p.groups.size());
  const double bar_w = group_w * 0.8 / static_cast<double>(std::max<std::size_t>(1, p.series.size()));
  std::ostringstream s;
  frame(s, p.title, p.y_label, 0, p.y_max);
  for (std::size_t g = 0; g < p.groups.size(); ++g)
    s << "<text x=\"" << kLeft + group_w * (g + 0.5) << "\" y=\"" << kTop + h + 18 << "\" text-anchor=\"middle\">"
      << escape(p.groups[g]) << "</text>\n";
  for (std::size_t k = 0; k < p.series.size(); ++k) {
    const char* colour = kColours[k % 6];
    for (std::size_t g = 0; g < p.series[k].points.size() && g < p.groups.size(); ++g) {
      const double v = std::clamp(p.series[k].points[g].second, 0.0, p.y_max);
      const double bh = h * v / p.y_max;
      s << "<rect class=\"mark\" x=\"" << kLeft + group_w * g + group_w * 0.1 + bar_w * k << "\" y=\"" << kTop + h - bh
        << "\" width=\"" << bar_w * 0.95 << "\" height=\"" << bh << "\" fill=\"" << colour << "\"/>\n";
    }
    s << "<rect x=\"" << kWidth - kRight + 12 << "\" y=\"" << kTop + 20 * k << "\" width=\"12\" height=\"12\" fill=\""
      << colour << "\"/><text x=\"" << kWidth - kRight + 30 << "\" y=\"" << kTop + 20 * k + 11 << "\">"
      << escape(p.series[k].name) << "</text>\n";
  }
  s << "</svg>\n";
  return s.str();
}

void write_bar_plot(const std::string& path, const BarPlot& p) { save(path, bar_plot_svg(p)); }

void write_heat_map(const std::string& path, const HeatMap& m) {
  if (m.xs.empty() || m.ys.empty()) throw std::runtime_error("heat map " + path + ": an empty grid");
  save(path, heat_map_svg(m));
}

std::string heat_map_svg(const HeatMap& m) {
  if (m.xs.empty() || m.ys.empty()) throw std::runtime_error("heat map " + m.title + ": an empty grid");
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 " << kWidth << " " << kHeight << "\" width=\"" << kWidth
    << "\" height=\"" << kHeight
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
      s << "<rect class=\"mark\" x=\"" << x << "\" y=\"" << y << "\" width=\"" << cw << "\" height=\"" << ch
        << "\" fill=\"" << shade(v) << "\" stroke=\"#fff\"/>\n<text x=\"" << x + cw / 2 << "\" y=\"" << y + ch / 2 + 4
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
  return s.str();
}

}  // namespace manyeyes

namespace manyeyes {

namespace {
// a tick step of 1, 2 or 5 times a power of ten giving at most about ten ticks
double nice_step(double span) {
  const double raw = span / 10.0;
  const double p = std::pow(10.0, std::floor(std::log10(raw > 0 ? raw : 1)));
  for (double m : {1.0, 2.0, 5.0})
    if (m * p >= raw) return m * p;
  return 10 * p;
}
}  // namespace

std::string lane_svg(const std::string& title, const std::vector<std::string>& lanes, const std::vector<LaneBar>& bars,
                     double t_end) {
  if (!(t_end > 0)) t_end = 1;
  std::size_t longest = 0;
  for (const auto& l : lanes) longest = std::max(longest, l.size());
  // the labels' column: about 6.5 px per character at 11 px
  const double left = std::max(170.0, 20 + 6.5 * static_cast<double>(longest)), lane = 34;
  const double px_per_ms = (1270.0 - left) / t_end;
  const char* colours[] = {"#8fb8de", "#f2c14e", "#7dcfb6", "#f79256", "#4d9de0", "#b084cc"};
  const int n_lanes = static_cast<int>(lanes.size());
  std::ostringstream s;
  const double width = left + t_end * px_per_ms + 20, height = 60 + n_lanes * lane + 40;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 " << width << " " << height << "\" width=\"" << width
    << "\" height=\"" << height << "\" font-family=\"sans-serif\" font-size=\"11\">\n";
  s << "<text x=\"10\" y=\"20\" font-size=\"14\">" << escape(title) << "</text>\n";
  for (int l = 0; l < n_lanes; ++l)
    s << "<text x=\"10\" y=\"" << 60 + l * lane + 20 << "\">" << escape(lanes[l]) << "</text>\n";
  for (const auto& b : bars) {
    if (b.end - b.begin <= 1e-9) continue;
    // at least 2 px, so an instant's event shows
    const double w = std::max(2.0, (b.end - b.begin) * px_per_ms);
    s << "<rect class=\"mark\" x=\"" << left + b.begin * px_per_ms << "\" y=\"" << 60 + b.lane * lane + 6
      << "\" width=\"" << w << "\" height=\"" << lane - 12 << "\" fill=\"" << colours[b.lane % 6]
      << "\" stroke=\"#333\" stroke-width=\"0.5\"><title>"
      << escape(b.label.empty() ? "image " + std::to_string(b.image) : b.label) << ": " << tick(b.begin) << "-"
      << tick(b.end) << " ms</title></rect>\n";
    if (b.label.empty())
      s << "<text x=\"" << left + b.begin * px_per_ms + 2 << "\" y=\"" << 60 + b.lane * lane + 22
        << "\" font-size=\"9\">" << b.image << "</text>\n";
  }
  const double axis_y = 60 + n_lanes * lane + 10;
  s << "<line x1=\"" << left << "\" y1=\"" << axis_y << "\" x2=\"" << left + t_end * px_per_ms << "\" y2=\"" << axis_y
    << "\" stroke=\"#333\"/>\n";
  const double step = nice_step(t_end);
  for (double t = 0; t <= t_end + 1e-9; t += step)
    s << "<text x=\"" << left + t * px_per_ms - 8 << "\" y=\"" << axis_y + 15 << "\">" << tick(t) << "</text>\n";
  s << "<text x=\"" << left + t_end * px_per_ms - 20 << "\" y=\"" << axis_y + 28 << "\">ms</text>\n</svg>\n";
  return s.str();
}

std::string range_plot_svg(const RangePlot& p) {
  const double left = 230, right = 40, row_h = 34, top = 50;
  const double width = 900, plot_w = width - left - right;
  double hi = 0;
  for (const auto& r : p.rows) {
    hi = std::max({hi, r.max, r.p95});
    if (!std::isnan(r.model)) hi = std::max(hi, r.model);
  }
  if (!(hi > 0)) hi = 1;
  const double step = nice_step(hi);
  hi = std::ceil(hi / step) * step;
  auto px = [&](double v) { return left + plot_w * std::clamp(v, 0.0, hi) / hi; };
  const double height = top + row_h * static_cast<double>(p.rows.size()) + 50;
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 " << width << " " << height << "\" width=\"" << width
    << "\" height=\"" << height
    << "\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  s << "<text x=\"10\" y=\"22\" font-size=\"14\">" << escape(p.title) << "</text>\n";
  for (double t = 0; t <= hi + 1e-9; t += step)
    s << "<line x1=\"" << px(t) << "\" x2=\"" << px(t) << "\" y1=\"" << top - 6 << "\" y2=\"" << height - 44
      << "\" stroke=\"#eee\"/><text x=\"" << px(t) << "\" y=\"" << height - 30 << "\" text-anchor=\"middle\">"
      << tick(t) << "</text>\n";
  s << "<text x=\"" << left + plot_w / 2 << "\" y=\"" << height - 12 << "\" text-anchor=\"middle\">"
    << escape(p.x_label) << "</text>\n";
  for (std::size_t i = 0; i < p.rows.size(); ++i) {
    const auto& r = p.rows[i];
    const double y = top + row_h * static_cast<double>(i);
    s << "<text x=\"10\" y=\"" << y + 15 << "\">" << escape(r.label) << "</text>\n";
    s << "<rect class=\"mark\" x=\"" << px(r.min) << "\" y=\"" << y + 4 << "\" width=\""
      << std::max(2.0, px(r.max) - px(r.min)) << "\" height=\"" << row_h - 14
      << "\" fill=\"#cfe3f5\" stroke=\"#1f77b4\"><title>min " << tick(r.min) << ", max " << tick(r.max)
      << "</title></rect>\n";
    s << "<line class=\"mark\" x1=\"" << px(r.median) << "\" x2=\"" << px(r.median) << "\" y1=\"" << y + 2 << "\" y2=\""
      << y + row_h - 8 << "\" stroke=\"#1f77b4\" stroke-width=\"3\"><title>median " << tick(r.median)
      << "</title></line>\n";
    s << "<line x1=\"" << px(r.p95) << "\" x2=\"" << px(r.p95) << "\" y1=\"" << y + 4 << "\" y2=\"" << y + row_h - 10
      << "\" stroke=\"#ff7f0e\" stroke-width=\"2\"><title>p95 " << tick(r.p95) << "</title></line>\n";
    if (!std::isnan(r.model))
      s << "<line x1=\"" << px(r.model) << "\" x2=\"" << px(r.model) << "\" y1=\"" << y << "\" y2=\"" << y + row_h - 6
        << "\" stroke=\"#d62728\" stroke-width=\"2\"" << (r.model_is_bound ? " stroke-dasharray=\"3 2\"" : "")
        << "><title>" << (r.model_is_bound ? "bound " : "model ") << tick(r.model) << "</title></line>\n";
  }
  s << "<text x=\"" << left << "\" y=\"" << top - 14 << "\" fill=\"#555\">box: min-max, blue: median, orange: p95, "
    << "red: model (dashed: a bound)</text>\n</svg>\n";
  return s.str();
}

}  // namespace manyeyes
