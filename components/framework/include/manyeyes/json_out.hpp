#pragma once
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

namespace manyeyes {

// `--json PATH`: writes the figures a command reports (nothing when PATH is empty).
inline void write_json(const std::string& path, const nlohmann::json& j) {
  if (path.empty()) return;
  if (const auto parent = std::filesystem::path(path).parent_path(); !parent.empty())
    std::filesystem::create_directories(parent);
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write " + path);
  f << j.dump(2) << "\n";
}

}  // namespace manyeyes
