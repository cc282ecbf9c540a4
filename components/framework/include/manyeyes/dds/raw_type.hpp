#pragma once
// A DDS type that carries a sample's serialized CDR payload untouched: the recorder reads,
// and the player writes, any workcell topic through it without decoding. It takes the
// recorded type's name so it matches that type's endpoints.
#include <cstdint>
#include <cstring>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <fastdds/dds/topic/TopicDataType.hpp>

#include "manyeyes/dds/contracts.hpp"

namespace manyeyes::dds {

struct RawSample {
  std::vector<std::uint8_t> bytes;  // encapsulation header + CDR body, as on the wire
};

class RawPubSubType final : public eprosima::fastdds::dds::TopicDataType {
 public:
  using type = RawSample;
  // `bounded`: the recorded type is bounded, so the raw type may use data-sharing like it.
  RawPubSubType(const std::string& type_name, std::uint32_t max_serialized_size, bool bounded);
  bool is_bounded() const override { return bounded_; }
  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override;
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override;
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override;
  void* createData() override { return new RawSample(); }
  void deleteData(void* data) override { delete static_cast<RawSample*>(data); }
  bool getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t*, bool) override { return false; }

 private:
  bool bounded_;
  bool camera_frame_;  // CameraFrame: a loaned sample's payload is trimmed to its used bytes
};

// What the workcell's types are: name, largest serialized size, IDL text.
struct TypeInfo {
  std::string name;
  std::uint32_t max_serialized_size = 0;
  bool bounded = false;
  std::string idl;
};
// Throws std::invalid_argument naming the known types for an unknown name.
const TypeInfo& type_info(const std::string& name);
const std::vector<TypeInfo>& all_types();

// Decodes a serialized payload (encapsulation + CDR, as recorded) as the generated type.
template <class PubSub>
bool decode_payload(const std::vector<std::uint8_t>& bytes, typename PubSub::type& out) {
  PubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t p(static_cast<std::uint32_t>(bytes.size()));
  if (!bytes.empty()) std::memcpy(p.data, bytes.data(), bytes.size());
  p.length = static_cast<std::uint32_t>(bytes.size());
  return type.deserialize(&p, &out);
}

// Serializes a sample of the generated type as it goes on the wire (encapsulation + CDR): for
// topics a node reads typed but forwards raw (the alarms, whose topic the node's own typed
// writer owns). False when the type cannot serialize it.
template <class PubSub>
bool encode_payload(typename PubSub::type& sample, std::vector<std::uint8_t>& out) {
  PubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&sample)());
  if (!type.serialize(&sample, &payload)) return false;
  out.assign(payload.data, payload.data + payload.length);
  return true;
}

// Rewrites every time stamp inside a serialized sample of workcell type `type_name` through
// `map` (recorded time -> replay time), so a replayed stream is consistent with the clock of
// the components that consume it. Returns false when the bytes do not decode as that type.
bool retime(const std::string& type_name, std::vector<std::uint8_t>& bytes,
            const std::function<std::uint64_t(std::uint64_t)>& map);

// A workcell topic: its name, its contract role and its type.
struct TopicSpec {
  std::string topic;
  std::string role;
  std::string type_name;
};

// The channel metadata of a recorded topic: its contract, as recorded (docs/recording.md).
std::map<std::string, std::string> contract_metadata(const ContractSet& contracts, const TopicSpec& t);

}  // namespace manyeyes::dds
