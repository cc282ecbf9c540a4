#pragma once
#include <iosfwd>
#include <string>
#include <vector>

#include "manyeyes/occupancy_grid.hpp"

#include <nlohmann/json.hpp>

namespace manyeyes {

// `manyeyes bench carve`: the occupancy builder's carve with its per-calibration voxel ->
// pixel tables against the baseline that projects every voxel through every camera on every
// frame set, on the same rendered frames in the same run. Returns the figures (docs/performance.md).
nlohmann::json bench_carve(const std::string& config_path, int frame_sets, bool progress);

// `manyeyes bench occupancy`: OccupancyBuilder::process (differencing, robot mask, voxel
// sweep, regions) on generated 640x480 frames of `cameras` cameras on the cube frame, for each
// voxel size over the whole cell, with one and two threads; each configuration in its own
// process (peak memory), against the projecting baseline. One row per configuration
// (docs/performance.md lists the fields).
nlohmann::json bench_occupancy(const std::string& config_path, int frame_sets, const std::vector<int>& cameras,
                               const std::vector<double>& voxels_cm, std::ostream& progress);

// The baseline of both: the same fusion rule, projecting each voxel centre through each camera
// model on every frame set instead of reading a table built once per calibration. Returns the
// voxels it finds occupied (before the robot is removed).
std::size_t carve_by_projection(const OccupancyGrid& grid, const std::vector<CameraModel>& cams,
                                const std::vector<cv::Mat>& masks, int min_cameras);

}  // namespace manyeyes

namespace manyeyes {

// `manyeyes bench record`: records a live workcell (the demo, run as a child process on its
// own domain) for `seconds` and measures the recorder: MB/s written, CPU used by this process
// (a share of one core), compression ratio, dropped and lost samples. Baseline in the same
// run: the same messages written again with and without zstd, timing the writer alone.
nlohmann::json bench_record(const std::string& self, const std::string& config, const std::string& qos, int domain,
                            double seconds, const std::string& out_dir);

}  // namespace manyeyes

namespace manyeyes {

// `manyeyes bench render`: the camera array's incremental renderer against today's full
// renderer on the same scenes and frame indices (time per set of the cell's cameras, every
// pixel compared, noise and flicker statistics of both), and the array's cameras rendered
// concurrently on a pool of `threads` (docs/performance.md lists the fields).
nlohmann::json bench_render(const std::string& config_path, int frame_sets, int threads, std::ostream& progress);

}  // namespace manyeyes
