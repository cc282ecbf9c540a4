#include "capture_component.hpp"

#include <filesystem>
#include <iostream>

#include <opencv2/imgproc.hpp>

#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/dds/topics.hpp"
#include "manyeyes/errors.hpp"

namespace manyeyes {
namespace {

constexpr std::size_t kMaxPixels = 1280 * 1024;  // the CameraFrame IDL bound

bool is_index(const std::string& s) { return !s.empty() && s.find_first_not_of("0123456789") == std::string::npos; }

int single_camera(const dds::RunContext& run) {
  if (run.camera_ids.size() != 1)
    throw InputError("--cameras", "camera ids", std::to_string(run.camera_ids.size()) + " given",
                     "the capture component publishes exactly one camera: --cameras ID");
  return run.camera_ids[0];
}

}  // namespace

CaptureComponent::CaptureComponent(dds::Node& node, const dds::RunContext& run)
    : node_(node),
      source_(run.capture_source),
      camera_id_(single_camera(run)),
      frames_(node.writer<CameraFramePubSubType>(dds::topics::camera_frame(camera_id_), "camera_frame")),
      period_(node.contract("camera_frame").period()) {
  if (source_.empty())
    throw InputError("--source", "source", "(missing)", "a capture device index or path, or a video file");
  if (!is_index(source_) && !std::filesystem::exists(source_))
    throw InputError("--source", "source", source_, "no such device or file");
  const bool ok = is_index(source_) ? capture_.open(std::stoi(source_)) : capture_.open(source_);
  if (!ok || !capture_.isOpened())
    throw InputError("--source", "source", source_, "OpenCV cannot open it as a capture device or video file");
  if (!capture_.read(image_) || image_.empty())
    throw InputError("--source", "source", source_, "opened, but no frame could be read from it");
  if (image_.total() > kMaxPixels)
    throw InputError("--source", "frame size", std::to_string(image_.cols) + "x" + std::to_string(image_.rows),
                     "at most 1280x1024 pixels (the CameraFrame bound)");
  if (!is_index(source_)) capture_.set(cv::CAP_PROP_POS_FRAMES, 0);  // a file starts again at its first frame
  // the camera's calibration, durable for the occupancy builder (none: frames only)
  auto* info_writer = &node.writer<CameraInfoPubSubType>(dds::topics::camera_info(camera_id_), "camera_info");
  calibration_ = std::make_unique<dds::CalibrationPublisher>(
      run.calibration_dir, camera_id_, image_.cols, image_.rows,
      [info_writer](CameraInfo& info) { info_writer->write(info); },
      [this](const std::string& why) {
        node_.raise(dds::alarm_kind::kCalibrationUnreadable, dds::topics::camera_info(camera_id_), 0, 0, why);
      });
  calibration_->poll(node.clock().now());
  node.every("calibration", dds::CalibrationPublisher::kPollPeriod, [this](TimeNs t) { calibration_->poll(t); });
  if (calibration_->source().empty()) {
    std::cerr << "capture camera " << camera_id_ << ": no calibration in " << run.calibration_dir
              << ": frames without camera info\n";
  }
  node.every("grab", period_, [this](TimeNs t) { grab(t); });
}

void CaptureComponent::grab(TimeNs t) {
  if (ended_) return;
  // A video file is played to someone: it waits for its first reader (a live device does not
  // wait: its frames are of the moment), for at most one participant lease, the time in which
  // a reader that is there is discovered.
  if (!is_index(source_) && !playing_) {
    if (wait_started_ == 0) wait_started_ = t;
    const bool timed_out = t - wait_started_ >= node_.participant_lease();
    if (frames_.matched() == 0 && !timed_out) return;
    if (frames_.matched() == 0)
      node_.raise(dds::alarm_kind::kNoReader, dds::topics::camera_frame(camera_id_), ns_to_ms(t - wait_started_),
                  ns_to_ms(node_.participant_lease()),
                  source_ + ": no reader after a participant lease; playing anyway");
    playing_ = true;
  }
  if (!capture_.read(image_) || image_.empty()) {
    if (!is_index(source_)) {
      ended_ = true;
      node_.raise(dds::alarm_kind::kSourceEnded, dds::topics::camera_frame(camera_id_), static_cast<double>(published_), 0,
                  source_ + ": end of the video after " + std::to_string(published_) + " frames");
      return;
    }
    ++failed_;  // a device that did not deliver this period: counted and alarmed
    node_.raise(dds::alarm_kind::kGrabFailed, dds::topics::camera_frame(camera_id_), static_cast<double>(failed_), 0,
                source_ + ": no frame this period");
    return;
  }
  if (image_.channels() == 1)
    grey_ = image_;
  else
    cv::cvtColor(image_, grey_, image_.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  if (!grey_.isContinuous()) grey_ = grey_.clone();
  frame_.camera_id(static_cast<uint32_t>(camera_id_));
  frame_.frame_index(static_cast<unsigned long long>(t / period_));
  frame_.capture_ns(static_cast<unsigned long long>(t));
  frame_.width(static_cast<uint32_t>(grey_.cols));
  frame_.height(static_cast<uint32_t>(grey_.rows));
  frame_.step(static_cast<uint32_t>(grey_.cols));
  frame_.pixels().assign(grey_.datastart, grey_.dataend);
  if (frames_.write(frame_, t)) {
    if (published_++ == 0) first_index_ = frame_.frame_index();
    last_index_ = frame_.frame_index();
  }
}

nlohmann::json CaptureComponent::report() const {
  return {{"source", source_},
          {"camera", camera_id_},
          {"published", published_},
          {"first_frame_index", published_ ? nlohmann::json(first_index_) : nlohmann::json(nullptr)},
          {"last_frame_index", published_ ? nlohmann::json(last_index_) : nlohmann::json(nullptr)},
          {"failed", failed_},
          {"ended", ended_},
          {"camera_info",
           calibration_->source().empty() ? nlohmann::json(nullptr) : nlohmann::json(calibration_->source())}};
}

}  // namespace manyeyes
