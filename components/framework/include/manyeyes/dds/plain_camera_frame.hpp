#pragma once
// CameraFrame (idl/camera.idl) as a plain type: its bytes are the XCDR1 little-endian body of
// the IDL type, so a Fast DDS loan can hold it. The camera renders into a loan in its writer's
// shared segment and a data-sharing reader reads the pixels there: no serialization, no
// transport copy, no deserialization (the copies per frame: docs/performance.md). Readers and
// writers of the generated type (the recorder, the viewer, a host across the network) interoperate
// with it: same type name, same bytes on the wire.
//
// Fields are read and written with memcpy: a loan starts 4 bytes into its payload (after the
// encapsulation header), so the 64-bit fields are not 8-byte aligned in it.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <memory>
#include <type_traits>

#include <fastdds/rtps/common/SerializedPayload.h>
#include <fastdds/dds/topic/TopicDataType.hpp>

namespace manyeyes {

class PlainCameraFrame {
 public:
  static constexpr std::size_t kMaxPixels = 1310720;  // the IDL's sequence<octet, 1310720>
  // XCDR1 offsets in the body (after the 4-byte encapsulation): u32, 4 bytes of padding, u64, u64,
  // u32 x 3, the sequence's u32 length, the octets
  static constexpr std::size_t kCameraId = 0, kFrameIndex = 8, kCaptureNs = 16, kWidth = 24, kHeight = 28, kStep = 32,
                               kPixelCount = 36, kHeaderBytes = 40;

  // No constructor: an implicit-lifetime type, so a loan's raw memory is one (and a frame made
  // with `new PlainCameraFrame` is not 1.3 MB of zeros). Set every field before publishing.
  std::uint32_t camera_id() const { return get<std::uint32_t>(kCameraId); }
  void camera_id(std::uint32_t v) {
    put<std::uint64_t>(kCameraId, 0);  // the padding too: the bytes go on the wire
    put(kCameraId, v);
  }
  std::uint64_t frame_index() const { return get<std::uint64_t>(kFrameIndex); }
  void frame_index(std::uint64_t v) { put(kFrameIndex, v); }
  std::uint64_t capture_ns() const { return get<std::uint64_t>(kCaptureNs); }
  void capture_ns(std::uint64_t v) { put(kCaptureNs, v); }
  std::uint32_t width() const { return get<std::uint32_t>(kWidth); }
  void width(std::uint32_t v) { put(kWidth, v); }
  std::uint32_t height() const { return get<std::uint32_t>(kHeight); }
  void height(std::uint32_t v) { put(kHeight, v); }
  std::uint32_t step() const { return get<std::uint32_t>(kStep); }
  void step(std::uint32_t v) { put(kStep, v); }
  // The sequence's length as written: at most kMaxPixels in a frame that is consistent().
  std::uint32_t pixel_count() const { return get<std::uint32_t>(kPixelCount); }
  // Throws std::length_error past kMaxPixels.
  void pixel_count(std::size_t n);
  const unsigned char* pixels() const { return bytes_ + kHeaderBytes; }
  unsigned char* pixels() { return bytes_ + kHeaderBytes; }
  // Its sequence fits the type: what a reader checks of a sample it did not deserialize (a loan).
  bool consistent() const { return pixel_count() <= kMaxPixels; }
  // An 8-bit, unpadded image: consistent, width x height pixels, step = width (what a camera sends).
  bool well_formed() const {
    return consistent() && width() > 0 && height() > 0 && step() == width() &&
           pixel_count() == static_cast<std::uint64_t>(width()) * height();
  }
  // The body's used bytes (without the encapsulation): what a serialized copy carries.
  std::size_t body_bytes() const { return kHeaderBytes + pixel_count(); }
  const unsigned char* body() const { return bytes_; }
  unsigned char* body() { return bytes_; }

 private:
  template <class V>
  V get(std::size_t at) const {
    V v;
    std::memcpy(&v, bytes_ + at, sizeof v);
    return v;
  }
  template <class V>
  void put(std::size_t at, V v) {
    std::memcpy(bytes_ + at, &v, sizeof v);
  }
  unsigned char bytes_[kHeaderBytes + kMaxPixels];
};

// A heap copy of its used bytes, not the type's 1.3 MB (systems::copy_message, by ADL).
std::shared_ptr<const PlainCameraFrame> copy_message(const PlainCameraFrame& f);

// Its type support, named "CameraFrame". Plain, so a writer can loan_sample() and a reader take
// on loan; a copy that is not a loan serializes only the used bytes (a 640x480 frame is 300 KB
// on the wire, not the type's 1.3 MB). deserialize() refuses a payload that is not XCDR1 little
// endian or whose sequence does not fit it (SafePubSubType counts the refusal).
class PlainCameraFramePubSubType : public eprosima::fastdds::dds::TopicDataType {
 public:
  using type = PlainCameraFrame;
  static constexpr bool kLoanable = true;
  PlainCameraFramePubSubType();
  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override;
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override;
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override;
  void* createData() override;
  void deleteData(void* data) override;
  bool getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* handle, bool force_md5 = false) override;
  bool is_bounded() const override { return true; }
  bool is_plain() const override { return true; }
  bool construct_sample(void*) const override { return false; }  // loans are taken uninitialised
  // The bytes of a serialized frame that its content uses: a loaned sample's payload is always
  // the type's full size. The payload's length when it is not a consistent little-endian frame.
  static std::uint32_t used_length(const eprosima::fastrtps::rtps::SerializedPayload_t& payload);
};

// Whether a type support's samples may be loaned (a plain type of ours).
template <class PubSub, class = void>
struct is_loanable : std::false_type {};
template <class PubSub>
struct is_loanable<PubSub, std::void_t<decltype(PubSub::kLoanable)>> : std::bool_constant<PubSub::kLoanable> {};

}  // namespace manyeyes
