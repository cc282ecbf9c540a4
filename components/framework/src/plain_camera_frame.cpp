#include "manyeyes/dds/plain_camera_frame.hpp"

#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include <fastdds/rtps/common/SerializedPayload.h>

namespace manyeyes {

using eprosima::fastrtps::rtps::SerializedPayload_t;

namespace {
constexpr std::uint32_t kEncapsulation = SerializedPayload_t::representation_header_size;
constexpr unsigned char kCdrLittleEndian = 0x01;  // XCDR1 (PLAIN_CDR), little endian
}  // namespace

void PlainCameraFrame::pixel_count(std::size_t n) {
  if (n > kMaxPixels)
    throw std::length_error("camera frame of " + std::to_string(n) + " pixels: the CameraFrame type holds at most " +
                            std::to_string(kMaxPixels));
  put(kPixelCount, static_cast<std::uint32_t>(n));
}

namespace {
// Frames handed back by the copies that held them, for the next copy: a fresh 1.3 MB block comes
// from the system each time (above malloc's mmap threshold, or trimmed off the heap's top) and
// faults in every page the copy touches. Bounded; never destroyed, as a copy may outlive statics.
class FrameBuffers {
 public:
  PlainCameraFrame* take() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!free_.empty()) {
        PlainCameraFrame* f = free_.back();
        free_.pop_back();
        return f;
      }
    }
    return new PlainCameraFrame;
  }
  void give(PlainCameraFrame* f) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (free_.size() < kKept) {
        free_.push_back(f);
        return;
      }
    }
    delete f;
  }

 private:
  static constexpr std::size_t kKept = 64;  // a few sets of a dozen cameras in flight
  std::mutex mutex_;
  std::vector<PlainCameraFrame*> free_;
};
FrameBuffers& frame_buffers() {
  static auto* buffers = new FrameBuffers;
  return *buffers;
}
}  // namespace

std::shared_ptr<const PlainCameraFrame> copy_message(const PlainCameraFrame& f) {
  PlainCameraFrame* c = frame_buffers().take();
  std::memcpy(c->body(), f.body(), f.consistent() ? f.body_bytes() : PlainCameraFrame::kHeaderBytes);
  return std::shared_ptr<const PlainCameraFrame>(
      c, [](const PlainCameraFrame* p) { frame_buffers().give(const_cast<PlainCameraFrame*>(p)); });
}

PlainCameraFramePubSubType::PlainCameraFramePubSubType() {
  setName("CameraFrame");
  m_typeSize = static_cast<uint32_t>(kEncapsulation + sizeof(PlainCameraFrame));
  m_isGetKeyDefined = false;
}

bool PlainCameraFramePubSubType::serialize(void* data, SerializedPayload_t* payload) {
  const auto& f = *static_cast<const PlainCameraFrame*>(data);
  if (!f.consistent()) return false;
  const std::size_t n = f.body_bytes();
  if (kEncapsulation + n > payload->max_size) return false;
  payload->data[0] = 0;
  payload->data[1] = kCdrLittleEndian;
  payload->data[2] = payload->data[3] = 0;
  std::memcpy(payload->data + kEncapsulation, f.body(), n);
  payload->length = static_cast<uint32_t>(kEncapsulation + n);
  payload->encapsulation = CDR_LE;
  return true;
}

bool PlainCameraFramePubSubType::deserialize(SerializedPayload_t* payload, void* data) {
  auto& f = *static_cast<PlainCameraFrame*>(data);
  if (payload->length < kEncapsulation + PlainCameraFrame::kHeaderBytes) return false;
  if (payload->data[1] != kCdrLittleEndian) return false;  // a big-endian or XCDR2 writer: not ours
  std::uint32_t count = 0;
  std::memcpy(&count, payload->data + kEncapsulation + PlainCameraFrame::kPixelCount, sizeof count);
  if (count > PlainCameraFrame::kMaxPixels ||
      payload->length < kEncapsulation + PlainCameraFrame::kHeaderBytes + static_cast<std::size_t>(count))
    return false;
  std::memcpy(f.body(), payload->data + kEncapsulation, PlainCameraFrame::kHeaderBytes + count);
  payload->encapsulation = CDR_LE;
  return true;
}

std::uint32_t PlainCameraFramePubSubType::used_length(const SerializedPayload_t& payload) {
  if (payload.length < kEncapsulation + PlainCameraFrame::kHeaderBytes || payload.data[1] != kCdrLittleEndian)
    return payload.length;
  std::uint32_t count = 0;
  std::memcpy(&count, payload.data + kEncapsulation + PlainCameraFrame::kPixelCount, sizeof count);
  const std::uint64_t used = std::uint64_t{kEncapsulation} + PlainCameraFrame::kHeaderBytes + count;
  return count <= PlainCameraFrame::kMaxPixels && used <= payload.length ? static_cast<std::uint32_t>(used)
                                                                         : payload.length;
}

std::function<uint32_t()> PlainCameraFramePubSubType::getSerializedSizeProvider(void* data) {
  return [data] {
    const auto& f = *static_cast<const PlainCameraFrame*>(data);
    // an inconsistent frame is refused by serialize(); the type's size keeps the pool in bounds
    return f.consistent() ? static_cast<uint32_t>(kEncapsulation + f.body_bytes())
                          : static_cast<uint32_t>(kEncapsulation + sizeof(PlainCameraFrame));
  };
}

void* PlainCameraFramePubSubType::createData() { return new PlainCameraFrame; }

void PlainCameraFramePubSubType::deleteData(void* data) { delete static_cast<PlainCameraFrame*>(data); }

bool PlainCameraFramePubSubType::getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t*, bool) { return false; }

}  // namespace manyeyes
