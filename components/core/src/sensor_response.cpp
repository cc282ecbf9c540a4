#include "manyeyes/sensor_response.hpp"

#include <algorithm>
#include <cmath>

namespace manyeyes {
namespace {

constexpr std::uint32_t kHalf = 1u << (SensorResponse::kShift - 1);

inline __attribute__((always_inline)) void fused_body(const std::uint8_t* src, const std::int8_t* noise,
                                                      std::uint8_t* dst, std::size_t n, std::uint32_t m) {
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t t = (src[i] * m + kHalf) >> SensorResponse::kShift;
    t = t > 255u ? 255u : t;
    const int v = static_cast<int>(t) + noise[i];
    dst[i] = static_cast<std::uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v));
  }
}

// The loop is written to vectorise (-O3 on this file: 32-bit products, no table look-ups),
// compiled for AVX2 and for the baseline, and picked once by what the CPU runs. (A plain
// function pointer, not an ifunc: a sanitizer's runtime is not up when ifunc resolvers run.)
__attribute__((target("avx2"))) void fused_avx2(const std::uint8_t* src, const std::int8_t* noise, std::uint8_t* dst,
                                                std::size_t n, std::uint32_t m) {
  fused_body(src, noise, dst, n, m);
}
void fused_baseline(const std::uint8_t* src, const std::int8_t* noise, std::uint8_t* dst, std::size_t n,
                    std::uint32_t m) {
  fused_body(src, noise, dst, n, m);
}
using FusedPass = void (*)(const std::uint8_t*, const std::int8_t*, std::uint8_t*, std::size_t, std::uint32_t);
FusedPass fused_pass() {
  static const FusedPass pass = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") ? &fused_avx2 : &fused_baseline;
  }();
  return pass;
}

}  // namespace

SensorResponse::SensorResponse(double gain) {
  for (int v = 0; v < 256; ++v) table_[v] = static_cast<std::uint8_t>(std::clamp(std::lround(gain * v), 0L, 255L));
  if (!(gain > 0) || gain > 1.5) return;  // outside the fixed-point range: the table
  const auto nominal = static_cast<long>(std::lround(std::ldexp(gain, kShift)));
  for (long m = nominal - 4; m <= nominal + 4; ++m) {
    bool exact = true;
    for (std::uint32_t v = 0; v < 256 && exact; ++v) {
      const std::uint32_t t = std::min<std::uint32_t>((v * static_cast<std::uint32_t>(m) + kHalf) >> kShift, 255u);
      exact = t == table_[v];
    }
    if (exact) {
      multiplier_ = static_cast<std::uint32_t>(m);
      return;
    }
  }
}

void SensorResponse::apply(const std::uint8_t* src, const std::int8_t* noise, std::uint8_t* dst, std::size_t n) const {
  if (noise == nullptr) {
    for (std::size_t i = 0; i < n; ++i) dst[i] = table_[src[i]];
    return;
  }
  if (multiplier_ != 0) return fused_pass()(src, noise, dst, n, multiplier_);
  for (std::size_t i = 0; i < n; ++i) {
    const int v = table_[src[i]] + noise[i];
    dst[i] = static_cast<std::uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v));
  }
}

}  // namespace manyeyes
