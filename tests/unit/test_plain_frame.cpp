// The plain camera frame is the IDL CameraFrame byte for byte (so a loan can carry it and the
// recorder, the viewer and another host read it with the generated type), and the path a sample
// takes decides the copies it costs.
#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <stdexcept>
#include <vector>

#include "CameraFramePubSubTypes.h"
#include "manyeyes/dds/plain_camera_frame.hpp"
#include "manyeyes/dds/raw_type.hpp"
#include "manyeyes/dds/sample_path.hpp"

namespace {

using namespace manyeyes;
using eprosima::fastrtps::rtps::SerializedPayload_t;

CameraFrame idl_frame(int w, int h) {
  CameraFrame f;
  f.camera_id(7);
  f.frame_index(123456789012ULL);
  f.capture_ns(1798052971124000001ULL);
  f.width(w);
  f.height(h);
  f.step(w);
  f.pixels().resize(static_cast<std::size_t>(w) * h);
  for (std::size_t i = 0; i < f.pixels().size(); ++i) f.pixels()[i] = static_cast<unsigned char>(i * 31 + 5);
  return f;
}

std::unique_ptr<PlainCameraFrame> plain_frame(int w, int h) {
  std::unique_ptr<PlainCameraFrame> p(new PlainCameraFrame);
  p->camera_id(7);
  p->frame_index(123456789012ULL);
  p->capture_ns(1798052971124000001ULL);
  p->width(w);
  p->height(h);
  p->step(w);
  p->pixel_count(static_cast<std::size_t>(w) * h);
  for (std::size_t i = 0; i < p->pixel_count(); ++i) p->pixels()[i] = static_cast<unsigned char>(i * 31 + 5);
  return p;
}

std::vector<std::uint8_t> bytes_of(PlainCameraFrame& f) {
  PlainCameraFramePubSubType type;
  SerializedPayload_t p(type.getSerializedSizeProvider(&f)());
  EXPECT_TRUE(type.serialize(&f, &p));
  return {p.data, p.data + p.length};
}

}  // namespace

TEST(PlainCameraFrame, IsTheGeneratedTypesSerializationByteForByte) {
  CameraFrame idl = idl_frame(64, 48);
  std::vector<std::uint8_t> generated;
  ASSERT_TRUE(dds::encode_payload<CameraFramePubSubType>(idl, generated));
  auto plain = plain_frame(64, 48);
  EXPECT_EQ(bytes_of(*plain), generated) << "the plain layout is not the IDL type's XCDR1 little-endian bytes";
  // and both ways: the plain frame read as the generated type, the generated read as the plain
  CameraFrame back;
  ASSERT_TRUE(dds::decode_payload<CameraFramePubSubType>(bytes_of(*plain), back));
  EXPECT_EQ(back, idl);
  std::unique_ptr<PlainCameraFrame> read(new PlainCameraFrame);
  ASSERT_TRUE(dds::decode_payload<PlainCameraFramePubSubType>(generated, *read));
  EXPECT_EQ(read->frame_index(), 123456789012ULL);
  EXPECT_EQ(read->capture_ns(), 1798052971124000001ULL);
  EXPECT_EQ(read->camera_id(), 7u);
  EXPECT_TRUE(read->well_formed());
  EXPECT_EQ(std::memcmp(read->pixels(), idl.pixels().data(), idl.pixels().size()), 0);
  // the same bound and the same largest payload: endpoints of the two match as one type
  EXPECT_EQ(PlainCameraFramePubSubType().m_typeSize, CameraFramePubSubType().m_typeSize);
  EXPECT_STREQ(PlainCameraFramePubSubType().getName(), CameraFramePubSubType().getName());
  EXPECT_TRUE(PlainCameraFramePubSubType().is_plain());
}

TEST(PlainCameraFrame, RefusesWhatDoesNotFitAndSerializesOnlyTheUsedBytes) {
  auto f = plain_frame(8, 6);
  const auto bytes = bytes_of(*f);
  EXPECT_EQ(bytes.size(), 4u + PlainCameraFrame::kHeaderBytes + 48u);
  std::unique_ptr<PlainCameraFrame> out(new PlainCameraFrame);
  // one byte short of the pixels it says it has
  EXPECT_FALSE(dds::decode_payload<PlainCameraFramePubSubType>({bytes.begin(), bytes.end() - 1}, *out));
  // a sequence longer than the bound
  auto lying = bytes;
  const std::uint32_t too_many = PlainCameraFrame::kMaxPixels + 1;
  std::memcpy(lying.data() + 4 + PlainCameraFrame::kPixelCount, &too_many, sizeof too_many);
  EXPECT_FALSE(dds::decode_payload<PlainCameraFramePubSubType>(lying, *out));
  // big endian (a writer of another byte order): not read as if it were little
  auto big = bytes;
  big[1] = 0x00;
  EXPECT_FALSE(dds::decode_payload<PlainCameraFramePubSubType>(big, *out));
  EXPECT_THROW(f->pixel_count(PlainCameraFrame::kMaxPixels + 1), std::length_error);
  // an inconsistent frame is not serialized
  std::memcpy(f->body() + PlainCameraFrame::kPixelCount, &too_many, sizeof too_many);
  EXPECT_FALSE(f->consistent());
  PlainCameraFramePubSubType type;
  SerializedPayload_t p(type.m_typeSize);
  EXPECT_FALSE(type.serialize(f.get(), &p));
  // a heap copy carries the used bytes
  auto g = plain_frame(8, 6);
  const auto c = copy_message(*g);
  EXPECT_EQ(std::memcmp(c->body(), g->body(), g->body_bytes()), 0);
}

// A frame written on a loan arrives as the type's whole payload; the recorder's raw reader keeps
// the bytes it uses, which are those a serialized frame carries.
TEST(PlainCameraFrame, ARawReaderKeepsALoanedFramesUsedBytes) {
  auto f = plain_frame(8, 6);
  PlainCameraFramePubSubType type;
  SerializedPayload_t loaned(type.m_typeSize);  // as loan_sample leaves it: the type's full size
  std::memset(loaned.data, 0xAB, loaned.max_size);
  loaned.data[0] = 0;
  loaned.data[1] = 1;
  loaned.data[2] = loaned.data[3] = 0;
  std::memcpy(loaned.data + 4, f->body(), f->body_bytes());
  loaned.length = type.m_typeSize;
  EXPECT_EQ(PlainCameraFramePubSubType::used_length(loaned), 4u + f->body_bytes());
  dds::RawPubSubType raw("CameraFrame", type.m_typeSize, true);
  dds::RawSample sample;
  ASSERT_TRUE(raw.deserialize(&loaned, &sample));
  EXPECT_EQ(sample.bytes, bytes_of(*f));
  // a frame whose count does not fit what came is kept whole, for the decoder to refuse
  const std::uint32_t too_many = PlainCameraFrame::kMaxPixels + 1;
  std::memcpy(loaned.data + 4 + PlainCameraFrame::kPixelCount, &too_many, sizeof too_many);
  EXPECT_EQ(PlainCameraFramePubSubType::used_length(loaned), loaned.length);
  // another type's raw reader keeps everything
  dds::RawPubSubType other("JointState", type.m_typeSize, true);
  ASSERT_TRUE(other.deserialize(&loaned, &sample));
  EXPECT_EQ(sample.bytes.size(), loaned.length);
}

TEST(SamplePath, IntraprocessFirstThenDataSharingOnOneHostThenTheNetwork) {
  using dds::PathFacts;
  using dds::SamplePath;
  EXPECT_EQ(dds::sample_path(PathFacts{true, true, true, true, true}), SamplePath::kIntraprocess);
  EXPECT_EQ(dds::sample_path(PathFacts{true, true, false, true, true}), SamplePath::kDataSharing);
  EXPECT_EQ(dds::sample_path(PathFacts{false, true, true, true, true}), SamplePath::kDataSharing);
  EXPECT_EQ(dds::sample_path(PathFacts{false, true, true, true, false}), SamplePath::kNetwork);
  EXPECT_EQ(dds::sample_path(PathFacts{false, true, true, false, true}), SamplePath::kNetwork);
  EXPECT_EQ(dds::sample_path(PathFacts{false, false, true, true, true}), SamplePath::kNetwork);
  EXPECT_EQ(dds::path_copies(SamplePath::kDataSharing), 0);
  EXPECT_EQ(dds::path_copies(SamplePath::kIntraprocess), 1);
  EXPECT_EQ(dds::path_copies(SamplePath::kNetwork), 2);
}
