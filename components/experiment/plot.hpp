#pragma once
// Small SVG charts for the experiments' figures (no plotting library in Debian's C++ set that
// we want as a dependency for a few lines and bars).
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
};

// Writes the chart; throws std::runtime_error naming the file when it cannot be written.
void write_line_plot(const std::string& path, const LinePlot& plot);

struct BarPlot {
  std::string title, y_label;
  double y_max = 100;
  std::vector<std::string> groups;  // one label per group of bars
  std::vector<PlotSeries> series;   // points[g].second is the bar of group g
};

void write_bar_plot(const std::string& path, const BarPlot& plot);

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

void write_heat_map(const std::string& path, const HeatMap& map);

}  // namespace manyeyes
