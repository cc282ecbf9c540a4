#pragma once
#include <cmath>
#include <vector>

namespace manyeyes {

// Mean and (population) standard deviation of a series; {0, 0} when empty.
struct MeanStdev {
  double mean = 0, stdev = 0;
};

inline MeanStdev mean_stdev(const std::vector<double>& v) {
  if (v.empty()) return {};
  double sum = 0, sq = 0;
  for (double x : v) sum += x;
  const double mean = sum / static_cast<double>(v.size());
  for (double x : v) sq += (x - mean) * (x - mean);
  return {mean, std::sqrt(sq / static_cast<double>(v.size()))};
}

}  // namespace manyeyes
