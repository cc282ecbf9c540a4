#pragma once
// The simulated sensor's response, applied to every pixel of every frame: a per-frame gain
// (the flicker) and additive noise read from a precomputed table,
//   out[i] = clamp(clamp(round(gain * in[i]), 0, 255) + noise[i], 0, 255).
// This is the only full-image pass of a rendered frame, so it runs as one fused, vectorised
// loop: round(gain * v) is taken in fixed point, with a multiplier checked against the exact
// rounded table for all 256 grey levels before use (a gain for which no multiplier is exact
// falls back to the table, so the result never differs from it).
#include <cstddef>
#include <cstdint>

namespace manyeyes {

class SensorResponse {
 public:
  explicit SensorResponse(double gain);
  // The exact response table: clamp(round(gain * v), 0, 255).
  std::uint8_t level(int v) const { return table_[v]; }
  // True when the fused fixed-point loop is exact for this gain (false: the table is used).
  bool fixed_point() const { return multiplier_ != 0; }
  // dst[i] = clamp(level(src[i]) + noise[i]); noise may be null (no noise).
  void apply(const std::uint8_t* src, const std::int8_t* noise, std::uint8_t* dst, std::size_t n) const;

  static constexpr int kShift = 22;  // 255 * 1.5 * 2^22 < 2^31: the product fits 32 bits

 private:
  std::uint8_t table_[256];
  std::uint32_t multiplier_ = 0;  // 0: no exact fixed-point multiplier near gain * 2^kShift
};

}  // namespace manyeyes
