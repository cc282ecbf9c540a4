#pragma once
#include <string>

#include <nlohmann/json.hpp>

namespace manyeyes {

// `manyeyes bench carve`: the occupancy builder's carve with its per-calibration voxel ->
// pixel tables against the baseline that projects every voxel through every camera on every
// frame set, on the same rendered frames in the same run. Returns the figures (docs/performance.md).
nlohmann::json bench_carve(const std::string& config_path, int frame_sets, bool progress);

}  // namespace manyeyes

namespace manyeyes {

// `manyeyes bench record`: records a live workcell (the demo, run as a child process on its
// own domain) for `seconds` and measures the recorder: MB/s written, CPU used by this process
// (a share of one core), compression ratio, dropped and lost samples. Baseline in the same
// run: the same messages written again with and without zstd, timing the writer alone.
nlohmann::json bench_record(const std::string& self, const std::string& config, const std::string& qos, int domain,
                            double seconds, const std::string& out_dir);

}  // namespace manyeyes
