#pragma once
// The seed's timing model (chapter 3): the sensing/processing pipeline as a discrete-event
// model, for single, double and consecutive double buffering (the seed's Figures 3.3-3.5).
//
//   Δs  a camera frame (exposure and transfer to the grabber)
//   Δwf grabber wait: a complete frame waiting in the grabber for the transfer to the host
//   Δwm host-memory wait: a transferred image waiting for the processor
//   Δu  processing: transfer to the host + occupancy/tracking + display
//   Δl = Δs + Δu + Δw, Δw = Δwf + Δwm: the computable processing lag (Δk comes on top)
//
// The pipeline: frames complete every Δs. The grabber holds complete frames (one buffer: it
// grabs again only once its frame is transferred; two: it always holds the newest). A
// transfer starts when a host buffer is free and a frame newer than the last one taken is
// complete, and takes the newest. The processor takes the oldest transferred image, processes
// it, then displays; a host buffer is free again when the processing of its image ends (the
// display uses the results, not the image).
#include <vector>

namespace manyeyes {

struct PipelineStages {
  double frame_ms = 33;       // Δs
  double transfer_ms = 19;    // grabber -> host (the prototype's PCI transfer)
  double processing_ms = 30;  // occupancy and tracking
  double display_ms = 14;
};

enum class Buffering { kSingle, kDouble, kConsecutiveDouble };
const char* to_string(Buffering b);

struct ProcessedImage {
  int frame = 0;           // camera frame index; captured during [frame Δs, (frame + 1) Δs)
  double captured_ms = 0;  // frame start
  double grabbed_ms = 0;   // frame complete in the grabber
  double transfer_start_ms = 0, transfer_end_ms = 0;
  double processing_start_ms = 0, processing_end_ms = 0, display_end_ms = 0;
  double grabber_wait_ms() const { return transfer_start_ms - grabbed_ms; }      // Δwf
  double host_wait_ms() const { return processing_start_ms - transfer_end_ms; }  // Δwm
  double processing_lag_ms() const { return display_end_ms - captured_ms; }      // Δl
};

struct PipelineRun {
  std::vector<ProcessedImage> images;
  double rate_hz = 0;                 // steady state: processed images per second
  double processing_lag_mean_ms = 0;  // over the steady state
  int steady_from = 0;                // first image of the steady state (waits repeat)
  int repeat_period = 0;              // images after which the waits repeat
};

// Simulates `images` processed images from t = 0 (empty buffers).
PipelineRun simulate_pipeline(const PipelineStages& stages, Buffering buffering, int images);

// The seed prototype's published figures: 23 Hz, Δwf repeating 5, 16, 27 ms, Δwm 39 ms after
// four iterations, Δl 151 ms.
namespace seed_prototype {
constexpr double kSensingMs = 33.0;                                                    // Δs
constexpr double kProcessingMs = 19.0 + 30.0 + 14.0;                                   // Δu = 63
constexpr double kWaitMs = 39.0 + 16.0;                                                // Δw = Δwm + mean Δwf = 55
constexpr double processing_lag_ms() { return kSensingMs + kProcessingMs + kWaitMs; }  // Δl = 151
constexpr double kRateHz = 23.0;
inline PipelineStages stages() { return {33, 19, 30, 14}; }
}  // namespace seed_prototype

}  // namespace manyeyes
