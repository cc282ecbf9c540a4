#pragma once
// `manyeyes timing`: the timing model (docs/timing.md).
#include <iosfwd>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/timing_model.hpp"
#include "plot.hpp"

namespace manyeyes {

struct TimingOptions {
  bool prototype = false;  // the seed prototype's stage durations and buffering
  Buffering buffering = Buffering::kConsecutiveDouble;
  PipelineStages stages = seed_prototype::stages();
  int images = 24;
  std::string svg;        // a timing diagram like the seed's Figures 3.3-3.5
  std::string recording;  // draw and measure a recorded run instead of the model
};

// Runs the model, prints it (beside the seed's published figures with --prototype, beside the
// nominal terms of the loaded contracts otherwise) and returns the JSON report.
nlohmann::json run_timing(const TimingOptions& options, const dds::ContractSet& contracts, std::ostream& out);

// The timing diagram of a run as SVG: one lane per stage, one bar per image.
std::string timing_svg(const PipelineRun& run, const PipelineStages& stages, Buffering buffering, int images);

// `manyeyes timing --recording FILE`: the measured terms of a recorded run, per processed
// image, from the samples' own stamps: capture -> detections written (Δu) -> received by the
// tracker -> the tick that fused it (Δk); printed, as JSON and as the diagram.
nlohmann::json run_timing_recording(const TimingOptions& options, const dds::ContractSet& contracts, std::ostream& out);

}  // namespace manyeyes
