#include "manyeyes/timing_model.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace manyeyes {

const char* to_string(Buffering b) {
  switch (b) {
    case Buffering::kSingle:
      return "single";
    case Buffering::kDouble:
      return "double";
    case Buffering::kConsecutiveDouble:
      return "consecutive-double";
  }
  return "?";
}

PipelineRun simulate_pipeline(const PipelineStages& st, Buffering buffering, int images) {
  if (st.frame_ms <= 0 || st.transfer_ms < 0 || st.processing_ms < 0 || st.display_ms < 0 || images < 1)
    throw std::invalid_argument("simulate_pipeline: stage durations must be >= 0 (the frame > 0), images >= 1");
  const bool grabber_double = buffering != Buffering::kSingle;
  const int host_buffers = buffering == Buffering::kConsecutiveDouble ? 2 : 1;
  const double ds = st.frame_ms;
  constexpr double kEps = 1e-9;
  PipelineRun run;
  std::vector<double> host_free(static_cast<std::size_t>(host_buffers), 0.0);
  double cpu_free = 0, grabber_free = 0;
  int last_frame = -1;
  for (int i = 0; i < images; ++i) {
    ProcessedImage im;
    const auto hb = static_cast<std::size_t>(std::min_element(host_free.begin(), host_free.end()) - host_free.begin());
    int k;
    if (grabber_double) {
      // the newest complete frame once a host buffer is free, and newer than the last taken
      const double t = std::max(host_free[hb], (last_frame + 2) * ds);
      k = std::max(last_frame + 1, static_cast<int>(std::floor(t / ds + kEps)) - 1);
      im.transfer_start_ms = t;
    } else {
      // one grabber buffer: the next frame that starts once the buffer is free
      k = std::max(last_frame + 1, static_cast<int>(std::ceil(grabber_free / ds - kEps)));
      im.transfer_start_ms = std::max(host_free[hb], (k + 1) * ds);
    }
    im.frame = k;
    im.captured_ms = k * ds;
    im.grabbed_ms = (k + 1) * ds;
    im.transfer_end_ms = im.transfer_start_ms + st.transfer_ms;
    grabber_free = im.transfer_end_ms;
    im.processing_start_ms = std::max(im.transfer_end_ms, cpu_free);
    im.processing_end_ms = im.processing_start_ms + st.processing_ms;
    im.display_end_ms = im.processing_end_ms + st.display_ms;
    cpu_free = im.display_end_ms;
    host_free[hb] = im.processing_end_ms;
    last_frame = k;
    run.images.push_back(im);
  }
  // the steady state: from the first image whose host wait no longer changes
  const auto& v = run.images;
  int steady = static_cast<int>(v.size()) - 1;
  for (int i = static_cast<int>(v.size()) - 2; i >= 0; --i) {
    if (std::abs(v[i].host_wait_ms() - v.back().host_wait_ms()) > 1e-6) break;
    steady = i;
  }
  run.steady_from = steady;
  const int n = static_cast<int>(v.size()) - steady;
  if (n >= 2) {
    // the grabber waits repeat (frames on the Δs grid, processing on its own cycle): average
    // over whole repetitions
    int period = 1;
    for (; period < n / 2; ++period) {
      bool repeats = true;
      for (int i = steady; i + period < static_cast<int>(v.size()) && repeats; ++i)
        repeats = std::abs(v[i].grabber_wait_ms() - v[i + period].grabber_wait_ms()) < 1e-6;
      if (repeats) break;
    }
    const int used = std::max(1, n / period) * period;
    const int span = used < n ? used : used - 1;  // images between the first and the last start
    run.rate_hz = 1000.0 * span / (v[steady + span].processing_start_ms - v[steady].processing_start_ms);
    double lag = 0;
    for (int i = steady; i < steady + used; ++i) lag += v[i].processing_lag_ms();
    run.processing_lag_mean_ms = lag / used;
    run.repeat_period = period;
  }
  return run;
}

}  // namespace manyeyes
