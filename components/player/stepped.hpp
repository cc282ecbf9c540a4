#pragma once
// The stepped replay: a recording drives the pipeline's own logic (OccupancyBuilder ->
// TrackerLogic -> CommanderLogic) on a SimulatedClock set from the recorded log times, with
// no DDS and no threads, so the same recording gives the same result on every run. Frame sets
// are processed when every calibrated camera's frame of that set has been read; the tracking
// line ticks every Δq and the commander every Δc of recorded time (periods from the contracts).
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/commander_logic.hpp"
#include "manyeyes/dds/contracts.hpp"
#include "manyeyes/tracker_logic.hpp"

namespace manyeyes {

struct SteppedDetection {
  std::uint64_t frame_index = 0;
  TimeNs capture = 0;
  std::vector<DetectedRegion> regions;
};

struct SteppedResult {
  std::vector<SteppedDetection> detections;
  std::vector<TrackEstimate> tracks;  // valid estimates, one per Δq tick
  std::vector<std::pair<TimeNs, CommandPhase>> phases;
  std::optional<Vec3> lunge_target;  // where the committed lunge put the bowl (its last step)
  TimeNs last_step = 0;              // when the last non-zero Alter step went out
  Vec3 final_commanded = Vec3::Zero();
  long frame_sets = 0, alters = 0;
  TimeNs start = 0;  // the first message's log time
  nlohmann::json to_json() const;
};

// backgrounds: the directory holding background_<id>.png of the recorded cell.
SteppedResult replay_stepped(const std::string& mcap, const CellConfig& cell, const dds::ContractSet& contracts,
                             const std::string& backgrounds);

}  // namespace manyeyes
