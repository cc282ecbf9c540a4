#include "manyeyes/dds/plain_camera_frame.hpp"

#include <stdexcept>
#include <string>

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

std::shared_ptr<const PlainCameraFrame> copy_message(const PlainCameraFrame& f) {
  auto* c = new PlainCameraFrame;
  std::memcpy(c->body(), f.body(), f.consistent() ? f.body_bytes() : PlainCameraFrame::kHeaderBytes);
  return std::shared_ptr<const PlainCameraFrame>(c);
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
