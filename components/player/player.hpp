#pragma once
// `manyeyes replay`: republishes a recording on its original topics, each with the writer
// profile of the contract role recorded in its channel metadata, at the recorded timing
// (scaled by a rate factor, from a start offset, optionally looping, for chosen topics), so
// any component runs on recorded input unchanged. Payloads go out byte for byte as recorded;
// each sample's source timestamp keeps its recorded latency (publish -> log time) relative to
// the moment it is sent again. Nothing is ever sent that the file does not hold.
// With `retime` (the default) the stamps inside payloads move with the replay: recorded time
// t maps to start + (t - t0) / rate, the same map for every topic.
//   in: the file;  out: the recorded topics
#include <map>
#include <string>
#include <vector>

#include "manyeyes/dds/node.hpp"
#include "manyeyes/storage/mcap.hpp"

namespace manyeyes {

struct ReplayOptions {
  std::string file;
  double rate = 1.0;            // 2 = twice as fast
  double start_offset_s = 0.0;  // skip this much of the recording
  bool loop = false;
  std::vector<std::string> topics;  // topic names or roles; empty = every recorded topic
  // Map every time stamp (inside payloads and the source timestamps) from recorded time to
  // replay time, so live components see a consistent present. Off: bytes exactly as recorded.
  bool retime = true;
};

class Player {
 public:
  // Checks the whole file and creates one writer per replayed channel; throws McapError or
  // InputError (unknown schema, channel without a manyeyes role, contract mismatch).
  Player(dds::Node& node, ReplayOptions options);
  // Streams until the end (or forever with loop) or until `stop`.
  void run(const volatile bool& stop);
  nlohmann::json report() const;
  const std::vector<std::string>& notes() const { return notes_; }

 private:
  struct Out {
    dds::Writer<dds::RawSample>* writer = nullptr;
    std::string topic;
    std::string type;
    long sent = 0, undecodable = 0;
  };
  dds::Node& node_;
  ReplayOptions opt_;
  std::map<std::uint16_t, Out> out_;  // by channel id
  std::uint64_t first_log_time_ = 0, last_log_time_ = 0;
  std::vector<std::string> notes_;
  long loops_ = 0;
};

}  // namespace manyeyes
