#pragma once
// Test helper: every sample of one topic of a recording, decoded as its generated type.
#include <string>
#include <vector>

#include "manyeyes/dds/raw_type.hpp"
#include "manyeyes/storage/mcap.hpp"

namespace manyeyes::test_support {

template <class PubSub>
std::vector<typename PubSub::type> decode_topic(const std::string& file, const std::string& topic) {
  std::vector<typename PubSub::type> out;
  storage::McapReader(file).read([&](const storage::Message& m, const storage::Channel& c, const storage::Schema*) {
    if (c.topic != topic) return;
    typename PubSub::type x;
    if (dds::decode_payload<PubSub>(m.data, x)) out.push_back(x);
  });
  return out;
}

}  // namespace manyeyes::test_support
