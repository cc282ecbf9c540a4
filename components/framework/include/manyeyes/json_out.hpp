#pragma once
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "manyeyes/tick_timing.hpp"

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

// A latency histogram as a report gives it: `samples`, `median_ms`, `p99_ms`, `max_ms` (each
// quantile the upper edge of its 10 us bin).
inline nlohmann::json duration_summary(const DurationHistogram& h) {
  return {{"samples", h.count()},
          {"median_ms", ns_to_ms(h.quantile(0.5))},
          {"p99_ms", ns_to_ms(h.quantile(0.99))},
          {"max_ms", ns_to_ms(h.max())}};
}

}  // namespace manyeyes
