#pragma once
// The stepped replay: a recording drives the live cell's own pipeline systems (the occupancy
// builder's assembler, table builder and carver, the tracker, the commander), built by the
// same make_systems() as live, on the discrete-event executor: no DDS, no threads, so a
// recording gives the same result on every run.
//
// The recorded camera infos, frames and joint states are delivered at their log times (when
// the recorder received them, as the live builder did). The transport model replays the live
// run's own delivery times: the detections of a frame set reach the tracker when the live
// tracker's detections of that set were recorded, and a set the live builder never published
// (it fell behind, or dropped it) is not delivered; an estimate reaches the commander when the
// live estimate of that stamp was recorded. A recording without them delivers at once.
#include <map>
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
  std::vector<SteppedDetection> detections;  // every frame set the carver processed
  std::vector<TrackEstimate> tracks;         // valid estimates, one per Δq tick
  std::vector<std::pair<TimeNs, CommandPhase>> phases;
  std::optional<Vec3> lunge_target;  // where the committed lunge put the bowl (its last step)
  TimeNs last_step = 0;              // when the last non-zero Alter step went out
  Vec3 final_commanded = Vec3::Zero();
  long frame_sets = 0, alters = 0;
  long detections_not_delivered = 0;   // sets the live builder never published
  std::map<std::string, long> alarms;  // raised by the pipeline's systems, kind -> events
  TimeNs start = 0;                    // the first message's log time
  nlohmann::json to_json() const;
};

// backgrounds: the directory holding the recorded cell's collage (background_<id>.png).
SteppedResult replay_stepped(const std::string& mcap, const CellConfig& cell, const dds::ContractSet& contracts,
                             const std::string& backgrounds);

}  // namespace manyeyes
