#include "timing_command.hpp"

#include <algorithm>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

namespace manyeyes {
namespace {

std::string f1(double v) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(1) << v;
  return s.str();
}

}  // namespace

std::string timing_svg(const PipelineRun& run, const PipelineStages& st, Buffering buffering, int images) {
  const int n = std::min<int>(images, static_cast<int>(run.images.size()));
  const double t_end = run.images[n - 1].display_end_ms + st.frame_ms;
  const double px_per_ms = 1100.0 / t_end, left = 150, lane = 34;
  const char* lanes[] = {"camera frame (Δs)", "grabber wait (Δwf)", "transfer",
                         "host wait (Δwm)",   "processing",         "display"};
  const char* colours[] = {"#8fb8de", "#f2c14e", "#7dcfb6", "#f79256", "#4d9de0", "#b084cc"};
  std::ostringstream s;
  const double width = left + t_end * px_per_ms + 20, height = 60 + 6 * lane + 40;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
    << "\" font-family=\"sans-serif\" font-size=\"11\">\n";
  s << "<text x=\"10\" y=\"20\" font-size=\"14\">timing model, " << to_string(buffering) << " buffering: frame "
    << st.frame_ms << " ms, transfer " << st.transfer_ms << " ms, processing " << st.processing_ms << " ms, display "
    << st.display_ms << " ms; " << f1(run.rate_hz) << " Hz, mean Δl " << f1(run.processing_lag_mean_ms)
    << " ms</text>\n";
  for (int l = 0; l < 6; ++l) s << "<text x=\"10\" y=\"" << 60 + l * lane + 20 << "\">" << lanes[l] << "</text>\n";
  auto bar = [&](int l, double a, double b, int image) {
    if (b - a <= 1e-9) return;
    s << "<rect x=\"" << left + a * px_per_ms << "\" y=\"" << 60 + l * lane + 6 << "\" width=\"" << (b - a) * px_per_ms
      << "\" height=\"" << lane - 12 << "\" fill=\"" << colours[l]
      << "\" stroke=\"#333\" stroke-width=\"0.5\"><title>image " << image << ": " << f1(a) << "-" << f1(b)
      << " ms</title></rect>\n";
    s << "<text x=\"" << left + a * px_per_ms + 2 << "\" y=\"" << 60 + l * lane + 22 << "\" font-size=\"9\">" << image
      << "</text>\n";
  };
  for (int i = 0; i < n; ++i) {
    const auto& im = run.images[i];
    bar(0, im.captured_ms, im.grabbed_ms, i);
    bar(1, im.grabbed_ms, im.transfer_start_ms, i);
    bar(2, im.transfer_start_ms, im.transfer_end_ms, i);
    bar(3, im.transfer_end_ms, im.processing_start_ms, i);
    bar(4, im.processing_start_ms, im.processing_end_ms, i);
    bar(5, im.processing_end_ms, im.display_end_ms, i);
  }
  const double axis_y = 60 + 6 * lane + 10;
  s << "<line x1=\"" << left << "\" y1=\"" << axis_y << "\" x2=\"" << left + t_end * px_per_ms << "\" y2=\"" << axis_y
    << "\" stroke=\"#333\"/>\n";
  for (double t = 0; t <= t_end; t += 100)
    s << "<text x=\"" << left + t * px_per_ms - 8 << "\" y=\"" << axis_y + 15 << "\">" << t << "</text>\n";
  s << "<text x=\"" << left + t_end * px_per_ms - 20 << "\" y=\"" << axis_y + 28 << "\">ms</text>\n</svg>\n";
  return s.str();
}

nlohmann::json run_timing(const TimingOptions& o, const dds::ContractSet& contracts, std::ostream& out) {
  const PipelineStages st = o.prototype ? seed_prototype::stages() : o.stages;
  const Buffering buf = o.prototype ? Buffering::kConsecutiveDouble : o.buffering;
  const PipelineRun run = simulate_pipeline(st, buf, o.images);
  nlohmann::json j{{"buffering", to_string(buf)},
                   {"stages_ms",
                    {{"frame", st.frame_ms},
                     {"transfer", st.transfer_ms},
                     {"processing", st.processing_ms},
                     {"display", st.display_ms}}},
                   {"images", o.images},
                   {"steady_from", run.steady_from},
                   {"repeat_period", run.repeat_period},
                   {"rate_hz", run.rate_hz},
                   {"processing_lag_mean_ms", run.processing_lag_mean_ms}};
  nlohmann::json frames = nlohmann::json::array(), gw = nlohmann::json::array(), hw = nlohmann::json::array(),
                 lag = nlohmann::json::array();
  for (const auto& im : run.images) {
    frames.push_back(im.frame);
    gw.push_back(im.grabber_wait_ms());
    hw.push_back(im.host_wait_ms());
    lag.push_back(im.processing_lag_ms());
  }
  j["frame"] = frames;
  j["grabber_wait_ms"] = gw;
  j["host_wait_ms"] = hw;
  j["processing_lag_ms"] = lag;
  // the other terms, nominal, from the loaded contracts
  const double dq = ns_to_ms(contracts.role("tracked_object").period());
  j["terms_ms"] = {{"ds", ns_to_ms(contracts.role("camera_frame").period())},
                   {"dq", dq},
                   {"dc", ns_to_ms(contracts.role("alter_command").period())},
                   {"df", contracts.number("alter_command", "manyeyes.motion_lag_ms")},
                   {"dk_max", dq},
                   {"detections_budget_from_capture", contracts.role("object_detections").reader.latency_budget_ms}};

  out << "== timing model: " << to_string(buf) << " buffering ==\n"
      << "stages: frame (Δs) " << st.frame_ms << " ms, transfer " << st.transfer_ms << " ms, processing "
      << st.processing_ms << " ms, display " << st.display_ms << " ms\n\n";
  out << " image  frame  grabber wait Δwf  host wait Δwm  processing lag Δl\n";
  for (std::size_t i = 0; i < run.images.size(); ++i) {
    const auto& im = run.images[i];
    out << std::setw(6) << i << std::setw(7) << im.frame << std::setw(15) << f1(im.grabber_wait_ms()) << " ms"
        << std::setw(12) << f1(im.host_wait_ms()) << " ms" << std::setw(16) << f1(im.processing_lag_ms()) << " ms"
        << (static_cast<int>(i) == run.steady_from ? "   <- steady state from here" : "") << "\n";
  }
  out << "\nrate " << f1(run.rate_hz) << " Hz; mean Δl over the steady state " << f1(run.processing_lag_mean_ms)
      << " ms; the waits repeat every " << run.repeat_period << " image(s)\n";
  if (o.prototype) {
    double wf = 0;
    for (int i = run.steady_from; i < run.steady_from + run.repeat_period; ++i) wf += run.images[i].grabber_wait_ms();
    wf /= run.repeat_period;
    const double wm = run.images.back().host_wait_ms();
    out << "\n              model      seed (published)\n"
        << "rate        " << std::setw(6) << f1(run.rate_hz) << " Hz      " << seed_prototype::kRateHz << " Hz\n"
        << "Δwf mean    " << std::setw(6) << f1(wf) << " ms      16 ms (repeating 5, 16, 27)\n"
        << "Δwm         " << std::setw(6) << f1(wm) << " ms      39 ms (constant after 4 iterations; here from image "
        << run.steady_from << ")\n"
        << "Δl mean     " << std::setw(6) << f1(run.processing_lag_mean_ms) << " ms      "
        << seed_prototype::processing_lag_ms() << " ms (Δs + Δu + Δw = 33 + 63 + 55)\n";
    j["seed"] = {{"rate_hz", seed_prototype::kRateHz},
                 {"grabber_wait_ms", {5, 16, 27}},
                 {"host_wait_ms", 39},
                 {"processing_lag_ms", seed_prototype::processing_lag_ms()}};
  }
  const auto& t = j["terms_ms"];
  out << "\nthe other terms, from the contracts: Δs " << f1(t["ds"].get<double>()) << " ms, Δq "
      << f1(t["dq"].get<double>()) << " ms (so 0 <= Δk < Δq), Δc " << f1(t["dc"].get<double>()) << " ms, Δf "
      << f1(t["df"].get<double>()) << " ms\n";
  if (!o.svg.empty()) {
    std::ofstream f(o.svg);
    f << timing_svg(run, st, buf, std::min(o.images, 12));
    if (!f) throw std::runtime_error("cannot write " + o.svg);
    out << "timing diagram: " << o.svg << "\n";
    j["svg"] = o.svg;
  }
  return j;
}

}  // namespace manyeyes
