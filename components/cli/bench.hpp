#pragma once
#include <string>

#include <nlohmann/json.hpp>

namespace manyeyes {

// `manyeyes bench carve`: the occupancy builder's carve with its per-calibration voxel ->
// pixel tables against the baseline that projects every voxel through every camera on every
// frame set, on the same rendered frames in the same run. Returns the figures (docs/performance.md).
nlohmann::json bench_carve(const std::string& config_path, int frame_sets, bool progress);

}  // namespace manyeyes
