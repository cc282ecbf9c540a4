#pragma once
// What the benchmarks share: wall time, this process's CPU time, and the catch's scene.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <vector>

#include "manyeyes/cell_config.hpp"
#include "manyeyes/rx130.hpp"
#include "manyeyes/scene_renderer.hpp"

namespace manyeyes::bench_util {

using WallClock = std::chrono::steady_clock;

inline double ms_since(WallClock::time_point t0) {
  return std::chrono::duration<double, std::milli>(WallClock::now() - t0).count();
}

// The median of a series of timings (0 for none).
inline double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// User + system CPU seconds of this process so far.
inline double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_utime.tv_usec / 1e6 + u.ru_stime.tv_sec + u.ru_stime.tv_usec / 1e6;
}

// The arm with its tool down over `tool` (its home pose where that is out of reach).
inline LinkCylinders arm_over(const CellConfig& cell, const Vec3& tool) {
  Rx130Kinematics kin(cell.robot.geometry);
  const IkResult ik = kin.inverse({tool, tool_down_rotation()}, cell.robot.home);
  return kin.links(ik.status == IkStatus::kOk ? ik.q : cell.robot.home);
}

// Frame set `f` of the catch: the 70 mm object on the belt at `floor_z`, 3 mm further each
// set, under `robot`.
inline Vec3 belt_object(int f, double floor_z) { return Vec3(0.85, -0.3 + 0.003 * f, floor_z); }
inline Scene catch_scene(const LinkCylinders& robot, int f, double floor_z) {
  return workcell_scene(&robot, false, {{0, belt_object(f, floor_z), Vec3::Zero(), 0.035, 0.06, 30}});
}

}  // namespace manyeyes::bench_util
