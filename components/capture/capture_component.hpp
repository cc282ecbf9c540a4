#pragma once
#include <opencv2/videoio.hpp>

#include "CameraFramePubSubTypes.h"
#include "CameraInfoPubSubTypes.h"
#include "manyeyes/dds/component.hpp"
#include "manyeyes/dds/conversions.hpp"

namespace manyeyes {

// A real camera behind the same topic as a simulated one: an OpenCV capture device (an index
// such as "0", or a device path) or a video file, grabbed on the shared frame grid (the
// camera_frame contract's period, epoch aligned) and published as 8-bit grey frames stamped
// with the grab instant.
//   out: camera_frame of the camera id given with --cameras, camera_info (durable)
// Its camera info is its calibration file from `manyeyes calibrate` (camera_<id>.yaml in the
// calibration directory), published at start-up when there is one. The end of a
// video file raises `source_ended` once; frames too large for the CameraFrame bound are refused
// at start-up.
class CaptureComponent final : public dds::Component {
 public:
  CaptureComponent(dds::Node& node, const dds::RunContext& run);
  nlohmann::json report() const override;
  bool finished() const override { return ended_; }

 private:
  void grab(TimeNs t);
  dds::Node& node_;
  std::string source_;
  std::unique_ptr<dds::CalibrationPublisher> calibration_;
  int camera_id_;
  cv::VideoCapture capture_;
  dds::Writer<CameraFrame>& frames_;
  TimeNs period_;
  CameraFrame frame_;
  cv::Mat image_, grey_;
  long published_ = 0, failed_ = 0;
  unsigned long long first_index_ = 0, last_index_ = 0;  // frame indices of the first and last published
  bool ended_ = false;
  bool playing_ = false;  // a file source: its first reader has matched (or the wait is over)
  TimeNs wait_started_ = 0;
};

}  // namespace manyeyes
