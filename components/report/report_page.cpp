#include "report_page.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>
#include <stdexcept>

#include "plot.hpp"

namespace manyeyes::report {

using nlohmann::json;

namespace {

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '&':
        o += "&amp;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

// a key as one JSON pointer token (RFC 6901: ~ is ~0, / is ~1)
std::string escape_pointer(const std::string& key) {
  std::string o;
  for (char c : key) o += c == '~' ? "~0" : c == '/' ? "~1" : std::string(1, c);
  return o;
}

const json* at(const json& j, const std::string& pointer) {
  try {
    const json::json_pointer p(pointer);
    return j.contains(p) ? &j.at(p) : nullptr;
  } catch (const std::exception&) {
    return nullptr;
  }
}
double num(const json& j, const std::string& pointer, double fallback = NAN) {
  const json* v = at(j, pointer);
  return v && v->is_number() ? v->get<double>() : fallback;
}

// One figure of the JSON: its text, and the pointer and exact value a test compares.
std::string field(const json& j, const std::string& pointer, int digits = 1, const std::string& unit = "") {
  const json* v = at(j, pointer);
  std::ostringstream text;
  if (!v || v->is_null())
    text << "—";
  else if (v->is_number_float())
    text << std::fixed << std::setprecision(digits) << v->get<double>();
  else if (v->is_number() || v->is_boolean())
    text << v->dump();
  else if (v->is_string())
    text << v->get<std::string>();
  else
    text << v->dump();
  std::ostringstream o;
  o << "<span class=\"figure\" data-field=\"" << esc(pointer) << "\" data-value=\"" << esc(v ? v->dump() : "null")
    << "\" data-digits=\"" << digits << "\">" << esc(text.str()) << "</span>" << (unit.empty() ? "" : " " + unit);
  return o.str();
}

std::string plot(const std::string& id, const std::string& caption, const std::string& svg,
                 const std::string& empty_reason = "") {
  std::ostringstream o;
  o << "<figure class=\"plot\" data-plot=\"" << esc(id) << "\"";
  if (!empty_reason.empty()) o << " data-empty=\"" << esc(empty_reason) << "\"";
  o << ">\n" << svg << "<figcaption>" << esc(caption) << "</figcaption></figure>\n";
  return o.str();
}

// An SVG that says why a plot has nothing to draw (still a visible element).
std::string empty_svg(const std::string& why) {
  return "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 720 60\" width=\"720\" height=\"60\" "
         "font-family=\"sans-serif\" "
         "font-size=\"13\"><rect class=\"mark\" width=\"100%\" height=\"100%\" fill=\"#f6f6f6\"/><text x=\"12\" "
         "y=\"35\" fill=\"#555\">" +
         esc(why) + "</text></svg>\n";
}

const char* kStyle = R"(
body { font-family: sans-serif; margin: 24px; color: #222; max-width: 1200px; }
h1 { font-size: 22px; } h2 { font-size: 17px; margin-top: 28px; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 8px 0; } td, th { border: 1px solid #ddd; padding: 3px 8px; text-align: left; }
th { background: #f4f4f4; } td.n { text-align: right; }
figure.plot { margin: 12px 0; } figcaption { color: #555; font-size: 12px; }
figure.plot svg { max-width: 100%; height: auto; } h3 { font-size: 15px; }
div.wide { overflow-x: auto; max-width: 100%; }
.ok { color: #1a7f37; } .bad { color: #b42318; } .note { color: #555; font-size: 13px; }
)";

std::string page(const std::string& title, const std::string& body) {
  return "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" + esc(title) +
         "</title>\n<style>" + kStyle + "</style>\n</head>\n<body>\n<h1>" + esc(title) + "</h1>\n" + body +
         "</body>\n</html>\n";
}

// ---- the run page's parts ------------------------------------------------------------------

std::string trajectory_plots(const json& r) {
  const json* tr = at(r, "/trajectory");
  if (!tr || !tr->contains("tool") || (*tr)["tool"].empty())
    return plot("trajectory_top", "the catch seen from above", empty_svg("no joint states were received in this run"),
                "no joint states") +
           plot("trajectory_time", "the lunge over time", empty_svg("no joint states were received in this run"),
                "no joint states");
  LinePlot top;
  top.title = "The catch seen from above (world frame, m)";
  top.x_label = "x (m)";
  top.y_label = "y (m)";
  top.sort_x = false;
  top.dots = false;
  top.equal_aspect = true;
  double lo = 1e9, hi = -1e9;
  for (const char* name : {"tool", "object", "track"}) {
    PlotSeries s;
    s.name = std::string(name) == "tool" ? "bowl (tool)" : std::string(name) == "object" ? "object (truth)" : "track";
    for (const auto& p : (*tr)[name]) {
      s.points.emplace_back(p[1].get<double>(), p[2].get<double>());
      lo = std::min(lo, p[2].get<double>());
      hi = std::max(hi, p[2].get<double>());
    }
    top.series.push_back(std::move(s));
  }
  top.y_min = std::floor(lo * 10) / 10;
  top.y_max = std::max(top.y_min + 0.1, std::ceil(hi * 10) / 10);

  LinePlot time;
  time.title = "The lunge: the bowl's height and its horizontal distance to the object";
  time.x_label = "time since the belt started (s)";
  time.y_label = "m";
  time.dots = false;
  PlotSeries height{"bowl height z", {}}, dist{"bowl to object", {}};
  const auto& obj = (*tr)["object"];
  std::size_t k = 0;
  double top_y = 0;
  for (const auto& p : (*tr)["tool"]) {
    const double t = p[0].get<double>();
    height.points.emplace_back(t, p[3].get<double>());
    top_y = std::max(top_y, p[3].get<double>());
    while (k + 1 < obj.size() && obj[k + 1][0].get<double>() <= t) ++k;
    if (!obj.empty() && std::abs(obj[k][0].get<double>() - t) < 0.2) {
      const double d =
          std::hypot(p[1].get<double>() - obj[k][1].get<double>(), p[2].get<double>() - obj[k][2].get<double>());
      dist.points.emplace_back(t, d);
      top_y = std::max(top_y, d);
    }
  }
  time.series = {height, dist};
  time.y_min = 0;
  time.y_max = std::max(0.1, std::ceil(top_y * 10) / 10);
  const double run_start = num(r, "/run_start_ns");
  const double lunge = num(r, "/components/commander/component/lunge_start_ns", 0);
  if (lunge > 0 && !std::isnan(run_start)) time.markers.emplace_back((lunge - run_start) / 1e9, "lunge");
  if (const double td = num(r, "/touchdown_s"); !std::isnan(td)) time.markers.emplace_back(td, "touchdown");
  return plot("trajectory_top", "Bowl, object and track paths from above; the bowl's path ends at the touchdown.",
              line_plot_svg(top)) +
         plot("trajectory_time", "Dashed lines: the commander's lunge start and the touchdown.", line_plot_svg(time));
}

std::string lags_plot(const json& r) {
  RangePlot p;
  p.title = "Lag distributions beside the model (ms)";
  p.x_label = "ms";
  const std::pair<const char*, const char*> rows[] = {{"processing", "Δl processing"},
                                                      {"detection", "Δu capture to detections"},
                                                      {"pickup_wait", "Δk pickup wait"},
                                                      {"command", "commander reaction (Δc)"},
                                                      {"motion", "Δf motion lag"}};
  for (const auto& [key, label] : rows) {
    const std::string base = std::string("/lags_ms/") + key;
    const json* d = at(r, base + "/distribution");
    if (!d || d->value("samples", 0) == 0) continue;
    RangePlot::Row row;
    row.label = label;
    row.min = num(r, base + "/distribution/min", 0);
    row.median = num(r, base + "/distribution/median", 0);
    row.p95 = num(r, base + "/distribution/p95", 0);
    row.max = num(r, base + "/distribution/max", 0);
    if (const double m = num(r, base + "/model"); !std::isnan(m))
      row.model = m;
    else if (const double b = num(r, base + "/model_max"); !std::isnan(b)) {
      row.model = b;
      row.model_is_bound = true;
    }
    p.rows.push_back(row);
  }
  if (p.rows.empty()) return plot("lags", "lag distributions", empty_svg("no lag was measured in this run"), "no lags");
  return plot("lags",
              "Per lag: min-max box, median (blue) and p95 (orange) of this run; red: the seed's model or the "
              "contract's bound (dashed).",
              range_plot_svg(p));
}

std::string timing_plot(const json& r) {
  // the measured chain of one frame after another, from the run's medians
  double frame_ms = NAN;  // Δs: a camera frame topic's contract period
  const json topics = r.value("topics", json::object());
  for (const auto& [topic, t] : topics.items())
    if (topic.find("frame") != std::string::npos && t.contains("contract_period_ms")) {
      frame_ms = t["contract_period_ms"].get<double>();
      break;
    }
  const double du = num(r, "/lags_ms/detection/measured"), dl = num(r, "/lags_ms/processing/measured"),
               dk = num(r, "/lags_ms/pickup_wait/measured"), dc = num(r, "/lags_ms/command/measured"),
               df = num(r, "/lags_ms/motion/measured", num(r, "/lags_ms/motion/model"));
  if (std::isnan(frame_ms) || std::isnan(du) || std::isnan(dl) || std::isnan(dk) || std::isnan(dc) || std::isnan(df))
    return plot("timing", "timing diagram", empty_svg("the run did not measure every stage of the chain"),
                "stages missing");
  std::vector<LaneBar> bars;
  const int images = 3;
  for (int i = 0; i < images; ++i) {
    const double t0 = i * frame_ms;
    bars.push_back({0, t0, t0 + frame_ms, i, "frame " + std::to_string(i) + " exposure (Δs)"});
    bars.push_back({1, t0, t0 + du, i, "capture to detections (Δu)"});
    bars.push_back({2, t0 + du, t0 + dl, i, "to the tracker (Δl - Δu)"});
    bars.push_back({3, t0 + dl, t0 + dl + dk, i, "pickup wait (Δk)"});
    bars.push_back({4, t0 + dl + dk, t0 + dl + dk + dc, i, "to the first Alter (Δc)"});
    bars.push_back({5, t0 + dl + dk + dc, t0 + dl + dk + dc + df, i, "the arm's motion lag (Δf)"});
  }
  const double end = (images - 1) * frame_ms + dl + dk + dc + df;
  return plot("timing",
              "Three consecutive frames through the chain, each stage at this run's median (Δf: measured, or the "
              "contract's when no motion completed).",
              lane_svg("Timing of this run (medians)",
                       {"exposure Δs", "capture → detections Δu", "→ tracker", "pickup wait Δk", "→ first Alter Δc",
                        "motion lag Δf"},
                       bars, end));
}

std::string alarm_plot(const json& r) {
  const json* eps = at(r, "/alarm_episodes");
  if (!eps || eps->empty())
    return plot("alarms", "alarm timeline", empty_svg("no alarm episode in this run"), "no alarms");
  std::vector<std::string> lanes;
  std::map<std::string, int> lane_of;
  std::vector<LaneBar> bars;
  double end_ms = 1000 * num(r, "/measured_s", 1);
  for (const auto& e : *eps) {
    const std::string key = e.value("topic", std::string()) + " · " + e.value("kind", std::string());
    auto it = lane_of.find(key);
    if (it == lane_of.end()) {
      if (lanes.size() >= 24) continue;  // the first 24 topic-kind pairs (the JSON has them all)
      it = lane_of.emplace(key, static_cast<int>(lanes.size())).first;
      lanes.push_back(key);
    }
    const double start = 1000 * e.value("start_s", 0.0), dur = e.value("duration_ms", 0.0);
    end_ms = std::max(end_ms, start + dur);
    std::ostringstream label;
    label << e.value("source", std::string()) << ": " << e.value("events", 0) << " event(s), worst "
          << e.value("worst", 0.0) << (e.value("steady_state", false) ? ", steady state" : ", warm-up");
    bars.push_back({it->second, start, start + std::max(dur, 1e-3), 0, label.str()});
  }
  return plot("alarms",
              "Alarm episodes by topic and kind over the run (ms since the belt started; hover a bar for its source, "
              "events and worst value).",
              lane_svg("Alarm timeline", lanes, bars, end_ms));
}

std::string rates_svg(const std::vector<std::tuple<std::string, double, double>>& rows) {
  const double left = 300, width = 900, row_h = 22, top = 40, plot_w = width - left - 60;
  double hi = 1;
  for (const auto& [t, m, c] : rows) hi = std::max({hi, m, c});
  const double height = top + row_h * static_cast<double>(rows.size()) + 40;
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 " << width << " " << height << "\" width=\"" << width
    << "\" height=\"" << height
    << "\" font-family=\"sans-serif\" font-size=\"11\"><rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"10\" y=\"22\" font-size=\"14\">Topic rates against their contracts (Hz)</text>\n";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& [topic, measured, contract] = rows[i];
    const double y = top + row_h * static_cast<double>(i);
    s << "<text x=\"10\" y=\"" << y + 14 << "\">" << esc(topic) << "</text>\n<rect class=\"mark\" x=\"" << left
      << "\" y=\"" << y + 3 << "\" width=\"" << std::max(1.0, plot_w * measured / hi) << "\" height=\"" << row_h - 8
      << "\" fill=\"#4d9de0\"><title>" << measured << " Hz measured</title></rect>\n";
    if (contract > 0)
      s << "<line x1=\"" << left + plot_w * contract / hi << "\" x2=\"" << left + plot_w * contract / hi << "\" y1=\""
        << y << "\" y2=\"" << y + row_h - 2 << "\" stroke=\"#d62728\" stroke-width=\"2\"><title>" << contract
        << " Hz by contract</title></line>\n";
  }
  s << "<text x=\"" << left << "\" y=\"" << height - 14 << "\" fill=\"#555\">blue: measured, red: the contract's "
    << "rate (1 / period); the scale ends at " << hi << " Hz</text>\n</svg>\n";
  return s.str();
}

std::string topics_section(const json& r) {
  const json* topics = at(r, "/topics");
  if (!topics || topics->empty())
    return plot("rates", "topic rates", empty_svg("no topic was received in this run"), "no topics");
  std::vector<std::tuple<std::string, double, double>> rows;
  std::ostringstream table;
  table << "<table><tr><th>topic</th><th>samples</th><th>rate (Hz)</th><th>contract period (ms)</th><th>latency "
           "median (ms)</th></tr>\n";
  for (const auto& [topic, t] : topics->items()) {
    const double period = t.value("contract_period_ms", 0.0);
    rows.emplace_back(topic, t.value("rate_hz", 0.0), period > 0 ? 1000.0 / period : 0.0);
    std::string ptr = "/topics/" + escape_pointer(topic);
    table << "<tr><td>" << esc(topic) << "</td><td class=\"n\">" << field(r, ptr + "/samples")
          << "</td><td class=\"n\">" << field(r, ptr + "/rate_hz", 2) << "</td><td class=\"n\">"
          << field(r, ptr + "/contract_period_ms", 1) << "</td><td class=\"n\">"
          << field(r, ptr + "/latency_ms/median", 2) << "</td></tr>\n";
  }
  table << "</table>\n";
  return plot("rates", "Each topic's rate as the evaluator received it, beside its contract.", rates_svg(rows)) +
         table.str();
}

// Figures made with pointers local to `obj` point into the report itself: prefix `pointer`.
std::string rebased(std::string html, const std::string& pointer) {
  const std::string from = "data-field=\"/", to = "data-field=\"" + esc(pointer) + "/";
  for (std::size_t p = 0; (p = html.find(from, p)) != std::string::npos; p += to.size())
    html.replace(p, from.size(), to);
  return html;
}

std::string scalar_table(const json& obj, const std::string& pointer) {
  std::ostringstream o;
  o << "<table>";
  int rows = 0;
  for (const auto& [k, v] : obj.items()) {
    if (!(v.is_number() || v.is_string() || v.is_boolean())) continue;
    o << "<tr><th>" << esc(k) << "</th><td class=\"n\">" << field(obj, "/" + escape_pointer(k), 3) << "</td></tr>";
    ++rows;
  }
  o << "</table>\n";
  return rows ? rebased(o.str(), pointer) : "";
}

// an array of objects as a table of their scalar fields (the calibration's cameras, ...)
std::string rows_table(const json& rows, const std::string& pointer) {
  if (!rows.is_array() || rows.empty()) return "";
  std::vector<std::string> cols;
  std::set<std::string> seen;
  for (const auto& row : rows)
    for (const auto& [k, v] : row.items())
      // file paths are in the summary above (their directory): not a column each
      if ((v.is_number() || (v.is_string() && v.get<std::string>().find('/') == std::string::npos) || v.is_boolean()) &&
          seen.insert(k).second)
        cols.push_back(k);
  std::ostringstream o;
  o << "<div class=\"wide\"><table data-table=\"" << esc(pointer) << "\"><tr>";
  for (const auto& c : cols) o << "<th>" << esc(c) << "</th>";
  o << "</tr>\n";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    o << "<tr>";
    for (const auto& c : cols)
      o << "<td class=\"n\">"
        << (rows[i].contains(c) ? field(rows, "/" + std::to_string(i) + "/" + escape_pointer(c), 2) : std::string("—"))
        << "</td>";
    o << "</tr>\n";
  }
  o << "</table>\n";
  return rebased(o.str(), pointer);
}

std::string setup_section(const json& r) {
  std::ostringstream o;
  bool any = false;
  for (const char* part : {"calibration", "collage"}) {
    const std::string ptr = std::string("/setup/") + part;
    if (const json* s = at(r, ptr)) {
      o << "<h3>" << part << " (made for this run)</h3>\n" << scalar_table(*s, ptr);
      if (s->contains("cameras")) o << rows_table((*s)["cameras"], ptr + "/cameras");
      any = true;
    }
    const std::string sum = std::string("/") + part + "_summary";
    if (const json* s = at(r, sum)) {
      o << "<h3>" << part << " in use</h3>\n" << scalar_table(*s, sum);
      if (s->contains("cameras")) o << rows_table((*s)["cameras"], sum + "/cameras");
      any = true;
    }
  }
  o << "<p class=\"note\">calibration: " << field(r, "/calibration_dir") << ", collage: " << field(r, "/collage_dir")
    << "</p>\n";
  if (!any) o << "<p class=\"note\">No calibration or collage summary is in this report.</p>\n";
  return o.str();
}

}  // namespace

std::string run_page(const json& r) {
  std::ostringstream b;
  const bool caught = r.value("caught", false);
  b << "<p class=\"" << (caught ? "ok" : "bad") << "\"><b>" << (caught ? "Caught" : "Not caught")
    << "</b>: lunge error " << field(r, "/lunge_error_mm", 1, "mm") << " against a tolerance of "
    << field(r, "/catch_tolerance_mm", 1, "mm") << ", touchdown at " << field(r, "/touchdown_s", 2, "s") << ".</p>\n";
  b << "<p class=\"note\">report " << field(r, "/report_file") << ", measured " << field(r, "/measured_s", 1, "s")
    << " on " << field(r, "/platform/cpu_model") << " (" << field(r, "/platform/cpus") << " CPUs)</p>\n";
  b << "<h2>Key figures</h2>\n<table>\n";
  const std::tuple<const char*, const char*, int, const char*> figures[] = {
      {"processing lag Δl, median", "/lags_ms/processing/measured", 1, "ms"},
      {"processing lag Δl, seed's model", "/lags_ms/processing/model", 1, "ms"},
      {"capture to detections Δu, median", "/lags_ms/detection/measured", 1, "ms"},
      {"pickup wait Δk, median", "/lags_ms/pickup_wait/measured", 1, "ms"},
      {"commander reaction, median", "/lags_ms/command/measured", 1, "ms"},
      {"motion lag Δf, measured", "/lags_ms/motion/measured", 1, "ms"},
      {"tracking error, median", "/tracking_error_mm/median", 2, "mm"},
      {"object speed, mean", "/object_speed_mm_s/mean", 1, "mm/s"},
      {"alarm episodes after the warm-up", "/alarm_episodes_steady_state", 0, ""},
      {"alarm episodes in all", "/alarm_episodes_total", 0, ""}};
  for (const auto& [label, ptr, digits, unit] : figures)
    b << "<tr><th>" << label << "</th><td class=\"n\">" << field(r, ptr, digits, unit) << "</td></tr>\n";
  b << "</table>\n";
  b << "<h2>Catch trajectory</h2>\n" << trajectory_plots(r);
  b << "<h2>Lags</h2>\n" << lags_plot(r);
  b << "<h2>Timing diagram</h2>\n" << timing_plot(r);
  b << "<h2>Alarms</h2>\n" << alarm_plot(r);
  if (const json* a = at(r, "/alarms_steady_state"); a && !a->empty())
    b << "<p>After the warm-up, by kind:</p>\n" << scalar_table(*a, "/alarms_steady_state");
  b << "<h2>Topics</h2>\n" << topics_section(r);
  b << "<h2>Calibration and collage</h2>\n" << setup_section(r);
  return page("manyeyes run report", b.str());
}

std::string experiment_page(const std::string& title, const json& result, const std::vector<Table>& tables,
                            const std::map<std::string, std::string>& plot_files) {
  std::ostringstream b;
  b << "<h2>Figures</h2>\n" << scalar_table(result, "");
  for (const auto& t : tables) {
    const json* rows = at(result, t.rows);
    if (!rows || !rows->is_array() || rows->empty()) continue;
    b << "<h2>" << esc(t.title) << "</h2>\n<table data-table=\"" << esc(t.rows) << "\"><tr>";
    for (const auto& [heading, ptr] : t.columns) b << "<th>" << esc(heading) << "</th>";
    b << "</tr>\n";
    for (std::size_t i = 0; i < rows->size(); ++i) {
      b << "<tr>";
      for (const auto& [heading, ptr] : t.columns)
        b << "<td class=\"n\">" << field(result, t.rows + "/" + std::to_string(i) + ptr, 1) << "</td>";
      b << "</tr>\n";
    }
    b << "</table>\n";
  }
  if (!plot_files.empty()) b << "<h2>Plots</h2>\n";
  for (const auto& [name, file] : plot_files) {
    std::ifstream f(file);
    if (!f) throw std::runtime_error("the report page needs the plot " + file + ", which cannot be read");
    std::ostringstream svg;
    svg << f.rdbuf();
    b << plot(name, name + " (" + std::filesystem::path(file).filename().string() + ")", svg.str());
  }
  return page(title, b.str());
}

void write_page(const std::string& path, const std::string& html) {
  std::ofstream f(path);
  f << html;
  if (!f) throw std::runtime_error("cannot write the report page " + path);
}

std::string page_path_for(const std::string& report_json) {
  return (std::filesystem::path(report_json).parent_path() / "report.html").string();
}

void write_run_page(const std::string& report_json, const json& report) {
  write_page(page_path_for(report_json), run_page(report));
}

json scalar_view(const json& j) {
  json out = json::object();
  for (const auto& [k, v] : j.items()) {
    if (v.is_number() || v.is_string() || v.is_boolean()) out[k] = v;
    if (v.is_array() && !v.empty() && v.front().is_object()) {
      json rows = json::array();
      for (const auto& row : v) rows.push_back(scalar_view(row));
      out[k] = rows;
    }
  }
  return out;
}

}  // namespace manyeyes::report
