#include "manyeyes/dds/raw_type.hpp"

#include <cmath>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include "AlarmPubSubTypes.h"
#include "AlterCommandPubSubTypes.h"
#include "CameraFramePubSubTypes.h"
#include "CameraInfoPubSubTypes.h"
#include "JointStatePubSubTypes.h"
#include "LampCommandPubSubTypes.h"
#include "ObjectDetectionsPubSubTypes.h"
#include "ProtectiveFieldPubSubTypes.h"
#include "OccupancyMapPubSubTypes.h"
#include "SimTruthPubSubTypes.h"
#include "SupervisorStatusPubSubTypes.h"
#include "TrackedObjectPubSubTypes.h"
#include "manyeyes/dds/plain_camera_frame.hpp"

namespace manyeyes::idl {
const std::map<std::string, std::string>& texts();  // idl_texts.cpp, generated from idl/
}

namespace manyeyes::dds {

RawPubSubType::RawPubSubType(const std::string& type_name, std::uint32_t max_serialized_size, bool bounded)
    : bounded_(bounded), camera_frame_(type_name == "CameraFrame") {
  setName(type_name.c_str());
  m_typeSize = max_serialized_size;
  m_isGetKeyDefined = false;
  auto_fill_type_object(false);
  auto_fill_type_information(false);
}

bool RawPubSubType::serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) {
  const auto& b = static_cast<RawSample*>(data)->bytes;
  if (b.size() < 4 || b.size() > payload->max_size) return false;
  std::memcpy(payload->data, b.data(), b.size());
  payload->length = static_cast<std::uint32_t>(b.size());
  payload->encapsulation = b[1] == 1 ? CDR_LE : CDR_BE;  // the recorded encapsulation
  return true;
}

bool RawPubSubType::deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) {
  auto& b = static_cast<RawSample*>(data)->bytes;
  // a camera frame written on a loan arrives as the type's whole 1.3 MB: its used bytes are kept
  const std::uint32_t n = camera_frame_ ? PlainCameraFramePubSubType::used_length(*payload) : payload->length;
  b.assign(payload->data, payload->data + n);
  return true;
}

std::function<uint32_t()> RawPubSubType::getSerializedSizeProvider(void* data) {
  return [data] { return static_cast<uint32_t>(static_cast<RawSample*>(data)->bytes.size()); };
}

namespace {
template <class PubSub>
TypeInfo info() {
  PubSub t;
  return {t.getName(), t.m_typeSize, t.is_bounded(), idl::texts().at(t.getName())};
}
}  // namespace

const std::vector<TypeInfo>& all_types() {
  static const std::vector<TypeInfo> types = {
      info<AlarmPubSubType>(),        info<AlterCommandPubSubType>(),    info<CameraFramePubSubType>(),
      info<CameraInfoPubSubType>(),   info<JointStatePubSubType>(),      info<ObjectDetectionsPubSubType>(),
      info<OccupancyMapPubSubType>(), info<SimTruthPubSubType>(),        info<TrackedObjectPubSubType>(),
      info<LampCommandPubSubType>(),  info<SupervisorStatusPubSubType>(), info<ProtectiveFieldPubSubType>()};
  return types;
}

namespace {

template <class PubSub>
bool retime_as(std::vector<std::uint8_t>& bytes, const std::function<void(typename PubSub::type&)>& shift) {
  PubSub type;
  typename PubSub::type sample;
  if (!decode_payload<PubSub>(bytes, sample)) return false;
  shift(sample);
  eprosima::fastrtps::rtps::SerializedPayload_t out(type.getSerializedSizeProvider(&sample)());
  if (!type.serialize(&sample, &out)) return false;
  bytes.assign(out.data, out.data + out.length);
  return true;
}

}  // namespace

bool retime(const std::string& type_name, std::vector<std::uint8_t>& bytes,
            const std::function<std::uint64_t(std::uint64_t)>& map) {
  auto m = [&](unsigned long long v) { return v ? static_cast<unsigned long long>(map(v)) : 0ull; };
  if (type_name == "CameraFrame")
    return retime_as<CameraFramePubSubType>(bytes, [&](CameraFrame& x) { x.capture_ns(m(x.capture_ns())); });
  if (type_name == "CameraInfo")
    return retime_as<CameraInfoPubSubType>(bytes, [&](CameraInfo& x) { x.stamp_ns(m(x.stamp_ns())); });
  if (type_name == "JointState")
    return retime_as<JointStatePubSubType>(bytes, [&](JointState& x) {
      x.stamp_ns(m(x.stamp_ns()));
      x.last_alter_ns(m(x.last_alter_ns()));
    });
  if (type_name == "AlterCommand")
    return retime_as<AlterCommandPubSubType>(bytes, [&](AlterCommand& x) {
      x.stamp_ns(m(x.stamp_ns()));
      if (x.basis_ns()) x.basis_ns(m(x.basis_ns()));  // 0 means none
      if (x.committed_until_ns()) x.committed_until_ns(m(x.committed_until_ns()));
    });
  if (type_name == "ObjectDetections")
    return retime_as<ObjectDetectionsPubSubType>(bytes, [&](ObjectDetections& x) {
      x.capture_ns(m(x.capture_ns()));
      x.processed_ns(m(x.processed_ns()));
    });
  if (type_name == "ProtectiveField")
    return retime_as<ProtectiveFieldPubSubType>(bytes, [&](ProtectiveField& x) {
      x.capture_ns(m(x.capture_ns()));
      x.processed_ns(m(x.processed_ns()));
    });
  if (type_name == "TrackedObject")
    return retime_as<TrackedObjectPubSubType>(bytes, [&](TrackedObject& x) {
      x.stamp_ns(m(x.stamp_ns()));
      x.capture_ns(m(x.capture_ns()));
      x.received_ns(m(x.received_ns()));
    });
  if (type_name == "OccupancyMap")
    return retime_as<OccupancyMapPubSubType>(bytes, [&](OccupancyMap& x) { x.capture_ns(m(x.capture_ns())); });
  if (type_name == "SimTruth")
    return retime_as<SimTruthPubSubType>(bytes, [&](SimTruth& x) { x.stamp_ns(m(x.stamp_ns())); });
  if (type_name == "LampCommand")  // the blink schedule's origin is a time too
    return retime_as<LampCommandPubSubType>(bytes, [&](LampCommand& x) {
      x.stamp_ns(m(x.stamp_ns()));
      x.origin_ns(m(x.origin_ns()));
    });
  if (type_name == "Alarm") return retime_as<AlarmPubSubType>(bytes, [&](Alarm& x) { x.stamp_ns(m(x.stamp_ns())); });
  return false;
}

const TypeInfo& type_info(const std::string& name) {
  for (const auto& t : all_types())
    if (t.name == name) return t;
  std::string known;
  for (const auto& t : all_types()) known += (known.empty() ? "" : ", ") + t.name;
  throw std::invalid_argument("unknown type '" + name + "' (known: " + known + ")");
}

namespace {

std::string num(double v) {
  if (std::isinf(v)) return "infinite";
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

std::map<std::string, std::string> contract_metadata(const ContractSet& contracts, const TopicSpec& t) {
  const auto& c = contracts.role(t.role);
  const char* live[] = {"automatic", "manual_by_participant", "manual_by_topic"};
  const char* dur[] = {"volatile", "transient_local", "transient", "persistent"};
  return {{"role", t.role},
          {"type", t.type_name},
          {"qos_writer_profile", c.writer.profile},
          {"qos_reader_profile", c.reader.profile},
          {"qos_file", contracts.file()},
          {"period_ms", c.period_ms ? num(*c.period_ms) : "event"},
          {"deadline_ms", num(c.writer.deadline_ms)},
          {"latency_budget_ms", num(c.reader.latency_budget_ms)},
          {"reliability", c.writer.reliable ? "reliable" : "best_effort"},
          {"durability", dur[c.writer.durability]},
          {"history", c.writer.keep_all ? "keep_all" : "keep_last " + std::to_string(c.writer.depth)},
          {"liveliness", live[c.writer.liveliness]},
          {"lease_ms", num(c.writer.lease_ms)},
          {"capture_stamped", c.capture_stamped ? "true" : "false"}};
}

}  // namespace manyeyes::dds
