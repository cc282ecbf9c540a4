#pragma once
// What every component shares: the node it lives on and the run it belongs to. A component
// declares its inputs, outputs and periods in its constructor (readers, writers and tasks on
// the node, periods read from the contracts); the framework starts and stops it.
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/dds/node.hpp"

namespace manyeyes::dds {

struct RunContext {
  CellConfig cell;
  std::string run_dir;                              // where maps and reports go
  std::vector<int> camera_ids;                      // cameras this process simulates (empty: all)
  TimeNs run_start = 0;                             // the world's t = 0
  std::string capture_source;                       // the capture component's device or video file
  std::string calibration_dir = "var/calibration";  // camera_<id>.yaml (manyeyes calibrate)
  std::string collage_dir = "var/collage";          // background_<id>.png, revealed_<id>.png (manyeyes collage)
  // The robot follows the track (the catch): its supervisor watches tracked_object. A procedure
  // that plans its own moves from the joint state (calibrate, collage) sets this false.
  bool robot_follows_track = true;
};

class Component {
 public:
  virtual ~Component() = default;
  virtual nlohmann::json report() const { return nlohmann::json::object(); }
  // Its work is done and it will publish nothing more (a video file that has ended).
  virtual bool finished() const { return false; }
};

}  // namespace manyeyes::dds
