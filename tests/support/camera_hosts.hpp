// Cameras that plug in: six more simulated cameras (ids 6-11) on the cube frame's lower
// edges, the config a camera host runs them with, and the measured state (calibration and
// collage) the setup test makes for them.
#pragma once
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "support/cli.hpp"

namespace manyeyes_test {

// The placements of the cameras no default config lists, aimed at the work area like the six.
inline const std::map<int, std::string>& extra_camera_lines() {
  static const std::map<int, std::string> lines = {
      {6,
       "  - {id: 6, position_m: [-1.2, -1.5, 1.25], look_at_m: [0.85, 0.0, 0.1], focal_px: 520, principal_point_px: "
       "[320.5, 239.0], distortion: [-0.090, 0.012, 0, 0, 0]}"},
      {7,
       "  - {id: 7, position_m: [-1.2, 1.5, 1.25], look_at_m: [0.85, 0.0, 0.1], focal_px: 520, principal_point_px: "
       "[318.9, 240.6], distortion: [-0.086, 0.010, 0, 0, 0]}"},
      {8,
       "  - {id: 8, position_m: [0.4, -1.5, 1.25], look_at_m: [0.85, 0.0, 0.1], focal_px: 520, principal_point_px: "
       "[321.8, 237.9], distortion: [-0.092, 0.013, 0, 0, 0]}"},
      {9,
       "  - {id: 9, position_m: [0.4, 1.5, 1.25], look_at_m: [0.85, 0.0, 0.1], focal_px: 520, principal_point_px: "
       "[317.2, 241.9], distortion: [-0.083, 0.009, 0, 0, 0]}"},
      {10,
       "  - {id: 10, position_m: [2.0, -0.75, 2.5], look_at_m: [0.85, 0.0, 0.1], focal_px: 520, principal_point_px: "
       "[322.4, 238.8], distortion: [-0.097, 0.014, 0, 0, 0]}"},
      {11,
       "  - {id: 11, position_m: [2.0, 0.75, 2.5], look_at_m: [0.85, 0.0, 0.1], focal_px: 520, principal_point_px: "
       "[319.6, 240.2], distortion: [-0.089, 0.011, 0, 0, 0]}"},
  };
  return lines;
}

// config/cell.yaml with its cameras replaced by `ids` (the default's 0-5 and the extra 6-11):
// what a camera host runs. With fewer than occupancy.min_cameras cameras the host's config
// lowers it (it runs no occupancy builder).
inline std::string camera_host_config(const std::string& name, const std::vector<int>& ids) {
  std::istringstream in(read(kConfig));
  std::map<int, std::string> lines = extra_camera_lines();
  std::vector<std::string> rest;
  bool placed = false;
  for (std::string l; std::getline(in, l);) {
    if (l.rfind("  - {id: ", 0) == 0 && l.find("position_m") != std::string::npos) {
      lines[std::stoi(l.substr(9))] = l;
      if (!placed) rest.push_back("@cameras@");
      placed = true;
      continue;
    }
    if (ids.size() < 3 && l.rfind("  min_cameras: ", 0) == 0) l = "  min_cameras: 1";
    rest.push_back(l);
  }
  std::string out;
  for (const auto& l : rest) {
    if (l != "@cameras@") {
      out += l + "\n";
      continue;
    }
    for (int id : ids) {
      if (!lines.count(id)) throw std::invalid_argument("no placement for camera " + std::to_string(id));
      out += lines.at(id) + "\n";
    }
  }
  return write(name, out);
}

// The calibration and collage of cameras 6-11, made by the setup test (cell_state fixture).
inline const std::string kPlugInState = (fs::temp_directory_path() / "manyeyes_cell_state_plug_in").string();
inline const std::string kPlugInCalibration = kPlugInState + "/calibration";
inline const std::string kPlugInCollage = kPlugInState + "/collage";

// One collage directory with the default cameras' and the extra ones' (links), for the carver.
inline std::string merged_collage(const std::string& name) {
  const std::string dir = tmp(name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  for (const auto& from : {kCollage, kPlugInCollage})
    for (const auto& e : fs::directory_iterator(from))
      if (e.path().extension() == ".png") fs::create_symlink(e.path(), fs::path(dir) / e.path().filename());
  return dir;
}

}  // namespace manyeyes_test
