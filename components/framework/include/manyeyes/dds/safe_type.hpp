#pragma once
// A generated type support whose deserializer never throws. fastddsgen's deserialize catches
// only NotEnoughMemoryException: a crafted sample (a bool byte that is neither 0 nor 1, a
// string without its terminator) makes Fast CDR throw BadParamException, which would leave
// Fast DDS's listener thread and end the process. Here every exception refuses the sample (the
// reader never sees it) and is counted; the node alarms the count as malformed_sample.
#include <atomic>
#include <string>

#include <fastdds/rtps/common/SerializedPayload.h>

namespace manyeyes::dds {

template <class PubSub>
class SafePubSubType final : public PubSub {
 public:
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      if (PubSub::deserialize(payload, data)) return true;
    } catch (...) {
    }
    ++refused_;
    return false;
  }
  // refused since creation; shared with whoever watches it (the node)
  const std::atomic<long>& refused() const { return refused_; }

 private:
  std::atomic<long> refused_{0};
};

}  // namespace manyeyes::dds
