#pragma once
// `manyeyes bridge`: joins a running cell on its domain and serves it to Foxglove over the
// WebSocket protocol (foxglove_server.hpp). Every workcell topic is served raw (its CDR
// bytes, schema = the type's IDL as `omgidl`), and beside them the channels viewers draw
// (viewer::FoxgloveConverter): per camera its image and calibration, the occupancy map and
// the detections as cubes, the robot, the track and the truth as primitives, the frames as
// transforms, the alarms as a log.
//   in: every workcell topic of the config (the contracts' reader profiles);  out: the clients
// Conversions run only for channels a client subscribes to, at most at their rate (the rest
// is skipped and counted `throttled`: a viewer needs no more). What a client's queue cannot
// hold is dropped for that client, counted, and alarmed viewer_dropped; the cell never waits.
//
// Within one process Fast DDS delivers a sample on its writer's thread (the commander's 250 Hz
// task, the camera array's): a listener there must be brief. So the readers only admit a
// sample (is any of its channels wanted and due?) and queue a copy, bounded in bytes; one
// worker thread at a lower priority decodes, converts and hands the messages to the server.
// A sample the full queue cannot take is dropped, counted (`queue_dropped`) and alarmed.
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <thread>

#include "foxglove_messages.hpp"
#include "foxglove_server.hpp"
#include "manyeyes/cell_config.hpp"
#include "manyeyes/dds/node.hpp"
#include "manyeyes/pi_mutex.hpp"

namespace manyeyes {

struct BridgeOptions {
  foxglove::ServerOptions server;
  viewer::FoxgloveConverter::Options convert;
  std::size_t queue_bytes = 32u << 20;  // samples waiting for the worker, at most
};
// Throws std::invalid_argument naming the option, its value and the allowed range.
void check(const BridgeOptions& o);

class Bridge {
 public:
  // Readers are attached here (before node.start()); the server listens from start().
  Bridge(dds::Node& node, const CellConfig& cell, BridgeOptions options);
  ~Bridge();
  void start();
  void stop();  // after the node stopped its readers
  int port() const { return server_.port(); }
  long clients_connected() const { return server_.clients_connected(); }
  // docs/viewing.md: the server's clients with what each was sent and dropped per channel,
  // and per channel what was published, throttled and malformed
  nlohmann::json report() const;

 private:
  using ChannelId = foxglove::FoxgloveServer::ChannelId;
  struct Job {
    std::string type;
    ChannelId raw = 0;  // forward the raw bytes too (0: no)
    viewer::FoxgloveConverter::Admission admitted;
    std::vector<std::uint8_t> bytes;
    TimeNs stamp = 0;
  };
  // on the reader's (the publisher's) thread: admit, copy, queue
  void on_sample(const std::string& topic, const std::string& type, ChannelId raw, std::optional<std::uint32_t> camera,
                 const std::vector<std::uint8_t>& bytes, const dds::SampleMeta& m);
  void run();  // the worker
  void work(Job& job);

  dds::Node& node_;
  BridgeOptions opt_;
  foxglove::FoxgloveServer server_;
  viewer::FoxgloveConverter converter_;
  // the server's channel of each converter channel, by its index in converter_.channels()
  std::vector<ChannelId> converted_;
  ChannelId server_channel(const viewer::FoxgloveConverter::ChannelInfo& ch) const {
    return converted_[static_cast<std::size_t>(&ch - converter_.channels().data())];
  }
  // shared by the publishers' threads and the worker: priority inheritance (pi_mutex.hpp)
  mutable PiMutex mutex_;
  std::condition_variable_any cv_;
  std::deque<Job> queue_;
  std::size_t queued_bytes_ = 0, max_queued_bytes_ = 0;
  long queue_dropped_ = 0;
  bool stopping_ = false;
  std::thread worker_;
  std::map<std::string, long> raw_published_;  // per type
};

}  // namespace manyeyes
