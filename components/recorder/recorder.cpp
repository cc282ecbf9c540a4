#include "recorder.hpp"

#include "AlarmPubSubTypes.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cmath>
#include <sstream>

namespace manyeyes {
Recorder::Recorder(dds::Node& node, RecordOptions options)
    : node_(node), opt_(std::move(options)), writer_(opt_.path, opt_.writer) {
  std::map<std::string, std::uint16_t> schema_ids;
  counts_.resize(opt_.topics.size());
  sequence_.assign(opt_.topics.size(), 0);
  for (std::size_t i = 0; i < opt_.topics.size(); ++i) {
    const auto& t = opt_.topics[i];
    const auto& type = dds::type_info(t.type_name);
    auto it = schema_ids.find(type.name);
    if (it == schema_ids.end())
      it = schema_ids.emplace(type.name, writer_.add_schema(type.name, "omgidl", type.idl)).first;
    channel_ids_.push_back(writer_.add_channel(it->second, t.topic, "cdr", contract_metadata(node.contracts(), t)));
    counts_[i].topic = t.topic;
  }
  thread_ = std::thread([this] { run(); });
  for (std::size_t i = 0; i < opt_.topics.size(); ++i) {
    const auto& t = opt_.topics[i];
    if (t.role == "alarm") {
      // The node's own alarm writer owns this topic with the typed Alarm, so alarms are read
      // typed and serialised again: CDR of the same sample is the same bytes.
      node.reader<AlarmPubSubType>(t.topic, t.role, [this, i](Alarm& a, const dds::SampleMeta& m) {
        dds::RawSample s;
        if (!dds::encode_payload<AlarmPubSubType>(a, s.bytes)) {
          node_.raise(dds::alarm_kind::kRecordDropped, opt_.topics[i].topic, 0, 0, "an alarm sample could not be serialised");
          return;
        }
        enqueue(i, s, m);
      });
      continue;
    }
    node.raw_reader(t.topic, t.role, dds::type_info(t.type_name),
                    [this, i](dds::RawSample& s, const dds::SampleMeta& m) { enqueue(i, s, m); });
  }
}

void Recorder::enqueue(std::size_t i, dds::RawSample& s, const dds::SampleMeta& m) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (queued_bytes_ + s.bytes.size() > opt_.queue_limit_bytes) {
      ++counts_[i].dropped;  // never silently: counted and alarmed
      node_.raise(dds::alarm_kind::kRecordDropped, opt_.topics[i].topic, static_cast<double>(queued_bytes_),
                  static_cast<double>(opt_.queue_limit_bytes), "the recorder's queue is full: the disk is too slow");
      return;
    }
    queued_bytes_ += s.bytes.size();
    max_queued_bytes_ = std::max(max_queued_bytes_, queued_bytes_);
    ++counts_[i].messages;
    counts_[i].bytes += s.bytes.size();
    queue_.push_back({channel_ids_[i], static_cast<std::uint64_t>(m.reception), static_cast<std::uint64_t>(m.source),
                      std::move(s.bytes)});
  }
  cv_.notify_one();
}

Recorder::~Recorder() { stop(); }

void Recorder::run() {
  // Compressing and writing may fall behind for a moment (the queue absorbs it); the cell's
  // own tasks must not. One nice level below them keeps a recorder from delaying the cell.
  if (setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10) != 0)
    node_.raise(dds::alarm_kind::kRecordPriority, "", 0, 10, "could not lower the recorder's writer thread priority");
  std::vector<Pending> batch;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (queue_.empty() && stopping_) return;
      while (!queue_.empty()) {
        batch.push_back(std::move(queue_.front()));
        queue_.pop_front();
      }
    }
    for (auto& p : batch) {
      storage::Message m;
      m.channel_id = p.channel;
      m.log_time = p.log_time;
      m.publish_time = p.publish_time;
      m.sequence = ++sequence_[p.channel - 1];
      m.data = std::move(p.bytes);
      const std::size_t n = m.data.size();
      writer_.write(m);
      std::lock_guard<std::mutex> lock(mutex_);
      queued_bytes_ -= n;
    }
    batch.clear();
    file_bytes_ = writer_.bytes_written();
    uncompressed_bytes_ = writer_.uncompressed_bytes();
  }
}

void Recorder::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) return;
    stopping_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  writer_.close();
  file_bytes_ = writer_.bytes_written();
  uncompressed_bytes_ = writer_.uncompressed_bytes();
}

std::vector<Recorder::TopicCount> Recorder::counts() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counts_;
}

nlohmann::json Recorder::report() const {
  nlohmann::json j;
  std::lock_guard<std::mutex> lock(mutex_);
  long messages = 0, dropped = 0;
  std::uint64_t payload = 0;
  for (const auto& c : counts_) {
    j["topics"][c.topic] = {{"messages", c.messages}, {"dropped", c.dropped}, {"bytes", c.bytes}};
    messages += c.messages;
    dropped += c.dropped;
    payload += c.bytes;
  }
  j["file"] = opt_.path;
  j["messages"] = messages;
  j["dropped"] = dropped;
  j["payload_bytes"] = payload;
  j["file_bytes"] = file_bytes_.load();
  j["compression_ratio"] =
      file_bytes_ ? static_cast<double>(uncompressed_bytes_) / static_cast<double>(file_bytes_) : 0.0;
  j["max_queued_bytes"] = max_queued_bytes_;
  return j;
}

}  // namespace manyeyes
