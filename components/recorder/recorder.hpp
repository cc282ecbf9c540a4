#pragma once
// `manyeyes record`: subscribes to workcell topics with their contracts' reader profiles,
// through a raw type that keeps each sample's CDR payload as received, and writes them to an
// MCAP file (schema = the type's IDL text, channel metadata = the topic's QoS contract,
// publish time = the writer's source timestamp, log time = reception). DDS callbacks only
// queue; one thread writes and compresses. A queue over its byte limit drops and counts.
//   in: the chosen topics;  out: the file
#include <atomic>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <thread>

#include "manyeyes/dds/node.hpp"
#include "manyeyes/dds/raw_type.hpp"
#include "manyeyes/storage/mcap.hpp"

namespace manyeyes {

struct RecordOptions {
  std::string path;
  std::vector<dds::TopicSpec> topics;
  std::size_t queue_limit_bytes = 512u << 20;
  storage::WriterOptions writer;
};

class Recorder {
 public:
  Recorder(dds::Node& node, RecordOptions options);
  ~Recorder();
  void stop();  // after the node has stopped its readers: drains the queue and closes the file

  struct TopicCount {
    std::string topic;
    long messages = 0, dropped = 0;
    std::uint64_t bytes = 0;
  };
  std::vector<TopicCount> counts() const;
  nlohmann::json report() const;
  std::uint64_t file_bytes() const { return file_bytes_; }

 private:
  struct Pending {
    std::uint16_t channel;
    std::uint64_t log_time, publish_time;
    std::vector<std::uint8_t> bytes;
  };
  void run();
  void enqueue(std::size_t topic, dds::RawSample& s, const dds::SampleMeta& m);
  dds::Node& node_;
  RecordOptions opt_;
  storage::McapWriter writer_;
  std::vector<std::uint16_t> channel_ids_;  // per topic index
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Pending> queue_;
  std::size_t queued_bytes_ = 0, max_queued_bytes_ = 0;
  std::vector<TopicCount> counts_;
  std::vector<std::uint32_t> sequence_;
  bool stopping_ = false;
  std::thread thread_;
  std::atomic<std::uint64_t> file_bytes_{0}, uncompressed_bytes_{0};
};


}  // namespace manyeyes
