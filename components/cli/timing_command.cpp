#include "timing_command.hpp"

#include <algorithm>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

#include "ObjectDetectionsPubSubTypes.h"
#include "TrackedObjectPubSubTypes.h"
#include "evaluator.hpp"
#include "manyeyes/dds/raw_type.hpp"
#include "manyeyes/dds/topics.hpp"
#include "manyeyes/errors.hpp"
#include "manyeyes/storage/mcap.hpp"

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
  std::vector<LaneBar> bars;
  for (int i = 0; i < n; ++i) {
    const auto& im = run.images[i];
    const double edges[] = {im.captured_ms,         im.grabbed_ms,        im.transfer_start_ms, im.transfer_end_ms,
                            im.processing_start_ms, im.processing_end_ms, im.display_end_ms};
    for (int l = 0; l < 6; ++l) bars.push_back({l, edges[l], edges[l + 1], i, {}});
  }
  std::ostringstream title;
  title << "timing model, " << to_string(buffering) << " buffering: frame " << st.frame_ms << " ms, transfer "
        << st.transfer_ms << " ms, processing " << st.processing_ms << " ms, display " << st.display_ms << " ms; "
        << f1(run.rate_hz) << " Hz, mean Δl " << f1(run.processing_lag_mean_ms) << " ms";
  return lane_svg(title.str(),
                  {"camera frame (Δs)", "grabber wait (Δwf)", "transfer", "host wait (Δwm)", "processing", "display"},
                  bars, run.images[n - 1].display_end_ms + st.frame_ms);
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

nlohmann::json run_timing_recording(const TimingOptions& o, const dds::ContractSet& contracts, std::ostream& out) {
  struct Stamps {
    TimeNs capture = 0, written = 0;
  };
  std::map<TimeNs, Stamps> detections;  // by capture stamp
  std::vector<TrackedObject> tracks;
  long undecodable = 0;
  storage::McapReader(o.recording)
      .read([&](const storage::Message& m, const storage::Channel& c, const storage::Schema*) {
        if (c.topic == dds::topics::object_detections()) {
          ObjectDetections d;
          if (!dds::decode_payload<ObjectDetectionsPubSubType>(m.data, d)) return void(++undecodable);
          detections[static_cast<TimeNs>(d.capture_ns())] = {static_cast<TimeNs>(d.capture_ns()),
                                                             static_cast<TimeNs>(d.processed_ns())};
        } else if (c.topic == dds::topics::tracked_object()) {
          TrackedObject t;
          if (!dds::decode_payload<TrackedObjectPubSubType>(m.data, t)) return void(++undecodable);
          if (t.valid() && t.fresh()) tracks.push_back(t);
        }
      });
  std::sort(tracks.begin(), tracks.end(),
            [](const TrackedObject& a, const TrackedObject& b) { return a.stamp_ns() < b.stamp_ns(); });
  // one image per fresh estimate: the frame set it fused, through every stage
  struct Image {
    TimeNs capture, written, received, tick;
  };
  std::vector<Image> images;
  for (const auto& t : tracks) {
    const auto d = detections.find(static_cast<TimeNs>(t.capture_ns()));
    if (d == detections.end() || d->second.written == 0) continue;  // the detections were not recorded
    images.push_back({d->second.capture, d->second.written, static_cast<TimeNs>(t.received_ns()),
                      static_cast<TimeNs>(t.stamp_ns())});
  }
  if (images.empty())
    throw InputError(o.recording, dds::topics::tracked_object(), "(no fresh estimate with its detections)",
                     "a recording of a running occupancy builder and tracker (object_detections and tracked_object)");
  const std::size_t n = std::min<std::size_t>(static_cast<std::size_t>(o.images), images.size());
  std::vector<double> du, transport, dk, dl;
  nlohmann::json rows = nlohmann::json::array();
  out << "== measured timing: " << o.recording << " ==\n"
      << " image  detections Δu  to the tracker  pickup Δk  processing lag Δl\n";
  for (std::size_t i = 0; i < images.size(); ++i) {
    const Image& im = images[i];
    du.push_back(ns_to_ms(im.written - im.capture));
    transport.push_back(ns_to_ms(im.received - im.written));
    dk.push_back(ns_to_ms(im.tick - im.received));
    dl.push_back(ns_to_ms(im.received - im.capture));
    if (i < n) {
      out << std::setw(6) << i << std::setw(12) << f1(du.back()) << " ms" << std::setw(13) << f1(transport.back())
          << " ms" << std::setw(8) << f1(dk.back()) << " ms" << std::setw(15) << f1(dl.back()) << " ms\n";
      rows.push_back({{"capture_ns", im.capture},
                      {"detection_ms", du.back()},
                      {"to_tracker_ms", transport.back()},
                      {"pickup_wait_ms", dk.back()},
                      {"processing_lag_ms", dl.back()}});
    }
  }
  nlohmann::json j{{"source", "recording"},
                   {"recording", o.recording},
                   {"images", images.size()},
                   {"undecodable", undecodable},
                   {"per_image", rows},
                   {"detection_ms", distribution_summary(du)},
                   {"to_tracker_ms", distribution_summary(transport)},
                   {"pickup_wait_ms", distribution_summary(dk)},
                   {"processing_lag_ms", distribution_summary(dl)},
                   {"model_ms",
                    {{"detections_budget_from_capture", contracts.role("object_detections").reader.latency_budget_ms},
                     {"dk_max", ns_to_ms(contracts.role("tracked_object").period())},
                     {"seed_processing_lag", seed_prototype::processing_lag_ms()}}}};
  const auto median = [](const nlohmann::json& d) {
    return d.contains("median") ? f1(d["median"].get<double>()) : "-";
  };
  out << "\nover " << images.size() << " images, medians: Δu " << median(j["detection_ms"]) << " ms (budget "
      << f1(j["model_ms"]["detections_budget_from_capture"].get<double>()) << "), to the tracker "
      << median(j["to_tracker_ms"]) << " ms, Δk " << median(j["pickup_wait_ms"]) << " ms (below Δq "
      << f1(j["model_ms"]["dk_max"].get<double>()) << "), Δl " << median(j["processing_lag_ms"])
      << " ms (the seed prototype's " << f1(seed_prototype::processing_lag_ms()) << ")\n";
  if (!o.svg.empty()) {
    std::vector<LaneBar> bars;
    const TimeNs t0 = images.front().capture;
    double t_end = 0;
    for (std::size_t i = 0; i < std::min<std::size_t>(n, 12); ++i) {
      const Image& im = images[i];
      const double c = ns_to_ms(im.capture - t0), w = ns_to_ms(im.written - t0), r = ns_to_ms(im.received - t0),
                   k = ns_to_ms(im.tick - t0);
      const int id = static_cast<int>(i);
      bars.push_back({0, c, w, id, {}});
      bars.push_back({1, w, r, id, {}});
      bars.push_back({2, r, k, id, {}});
      t_end = std::max({t_end, k, r});
    }
    std::ofstream f(o.svg);
    f << lane_svg("measured run: " + o.recording, {"capture to detections (Δu)", "to the tracker", "pickup wait (Δk)"},
                  bars, t_end + 10);
    if (!f) throw std::runtime_error("cannot write " + o.svg);
    out << "timing diagram: " << o.svg << "\n";
    j["svg"] = o.svg;
  }
  return j;
}

}  // namespace manyeyes
