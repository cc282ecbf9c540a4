#pragma once
// The seed's timing model (chapter 3) with the prototype's stage durations, in ms.
//   Δl = Δs + Δu + Δw  (computable processing lag; Δk, the pickup wait, comes on top)
//   Δu = PCI transfer + occupancy/tracking + display,  Δw = Δwm + Δwf
namespace manyeyes::seed_prototype {

constexpr double kSensingMs = 33.0;                                                    // Δs
constexpr double kProcessingMs = 19.0 + 30.0 + 14.0;                                   // Δu = 63
constexpr double kWaitMs = 39.0 + 16.0;                                                // Δw = Δwm + mean Δwf = 55
constexpr double processing_lag_ms() { return kSensingMs + kProcessingMs + kWaitMs; }  // Δl = 151

}  // namespace manyeyes::seed_prototype
