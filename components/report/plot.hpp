#pragma once
// Small SVG charts for the experiments' figures and the run report pages (no plotting library
// in Debian's C++ set that we want as a dependency for a few lines and bars). Each chart is
// an SVG string (`*_svg`), or written to a file (`write_*`, which throws std::runtime_error
// naming the file when it cannot be written).
#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace manyeyes {

struct PlotSeries {
  std::string name;
  std::vector<std::pair<double, double>> points;  // (x, y), drawn in x order
};

struct LinePlot {
  std::string title, x_label, y_label;
  double y_min = 0, y_max = 100;
  std::vector<PlotSeries> series;
  std::vector<std::pair<double, std::string>> markers;  // vertical lines: x and a label
  bool sort_x = true;               // false: a path drawn in the order given (a trajectory seen from above)
  bool dots = true;                 // a dot at every point
  double x_min = NAN, x_max = NAN;  // NAN: from the points
  bool equal_aspect = false;        // the same scale on both axes (a map); the ranges widen to fit
};

std::string line_plot_svg(const LinePlot& plot);
void write_line_plot(const std::string& path, const LinePlot& plot);

struct BarPlot {
  std::string title, y_label;
  double y_max = 100;
  std::vector<std::string> groups;  // one label per group of bars
  std::vector<PlotSeries> series;   // points[g].second is the bar of group g
};

std::string bar_plot_svg(const BarPlot& plot);
void write_bar_plot(const std::string& path, const BarPlot& plot);

// Distributions beside their model: per row a box from min to max with the median and p95
// marked, and the model's value as a tick (a bound drawn as a dashed tick).
struct RangePlot {
  std::string title, x_label;
  struct Row {
    std::string label;
    double min = 0, median = 0, p95 = 0, max = 0;
    double model = NAN;
    bool model_is_bound = false;
  };
  std::vector<Row> rows;
};
std::string range_plot_svg(const RangePlot& plot);

// A timing diagram: lanes of bars (ms from the diagram's start), as the seed's Figures 3.3-3.5.
struct LaneBar {
  int lane = 0;
  double begin = 0, end = 0;
  int image = 0;
  std::string label;  // the bar's tooltip ("" : "image <image>")
};
std::string lane_svg(const std::string& title, const std::vector<std::string>& lanes, const std::vector<LaneBar>& bars,
                     double t_end_ms);

}  // namespace manyeyes

namespace manyeyes {

// A predicted surface over a grid (value in %, drawn as shaded cells from white at 0 to blue at
// 100, with the value printed), and observed points on it (a circle filled by their own value).
struct HeatMap {
  std::string title, x_label, y_label;
  std::vector<double> xs, ys;              // the grid's columns and rows
  std::vector<std::vector<double>> value;  // value[row][column], %
  struct Observed {
    double x = 0, y = 0, value = 0;
    std::string label;
  };
  std::vector<Observed> observed;
};

std::string heat_map_svg(const HeatMap& map);
void write_heat_map(const std::string& path, const HeatMap& map);

}  // namespace manyeyes
