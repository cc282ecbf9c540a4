#include "bridge.hpp"

#include "AlarmPubSubTypes.h"
#include "manyeyes/dds/raw_type.hpp"
#include "manyeyes/dds/topics.hpp"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <stdexcept>

namespace manyeyes {

void check(const BridgeOptions& o) {
  viewer::FoxgloveConverter::check(o.convert);
  if (o.server.port < 0 || o.server.port > 65535)
    throw std::invalid_argument("port " + std::to_string(o.server.port) + ": allowed is 0-65535 (0: any free port)");
  if (o.server.client_queue_bytes < (1u << 20))
    throw std::invalid_argument("client queue " + std::to_string(o.server.client_queue_bytes) +
                                " bytes: at least 1 MiB (one image)");
}

namespace {
std::vector<std::uint32_t> camera_ids(const CellConfig& cell) {
  std::vector<std::uint32_t> ids;
  for (const auto& c : cell.cameras) ids.push_back(static_cast<std::uint32_t>(c.id));
  return ids;
}
}  // namespace

Bridge::Bridge(dds::Node& node, const CellConfig& cell, BridgeOptions options)
    : node_(node),
      opt_((check(options), std::move(options))),
      server_(opt_.server),
      converter_(opt_.convert, cell.robot.geometry, camera_ids(cell)) {
  server_.on_drop = [this](const std::string& client, const std::string& topic, long n) {
    node_.raise(dds::alarm_kind::kViewerDropped, topic, static_cast<double>(n),
                static_cast<double>(opt_.server.client_queue_bytes),
                "client " + client + ": its queue is full (a slow viewer or link); dropped for it, the cell goes on");
  };
  converter_.on_malformed = [this](const viewer::FoxgloveConverter::ChannelInfo& ch, const std::string& why) {
    node_.raise(dds::alarm_kind::kMalformedSample, ch.topic, 0, 0, "the bridge cannot show a sample: " + why);
  };
  for (const auto& ch : converter_.channels())
    converted_.push_back(
        server_.add_channel({ch.topic, "json", ch.schema_name, viewer::json_schema(ch.schema_name), "jsonschema"}));

  for (const auto& t : dds::topics::workcell(cell)) {
    const auto& type = dds::type_info(t.type_name);
    const ChannelId raw = server_.add_channel({t.topic, "cdr", type.name, type.idl, "omgidl"});
    if (t.role == "alarm") {
      // the node's own alarm writer owns this topic with the typed Alarm (as in the recorder)
      node.reader<AlarmPubSubType>(t.topic, t.role, [this, raw, topic = t.topic](Alarm& a, const dds::SampleMeta& m) {
        std::vector<std::uint8_t> bytes;
        if (!dds::encode_payload<AlarmPubSubType>(a, bytes)) return;
        on_sample(topic, "Alarm", raw, std::nullopt, bytes, m);
      });
      continue;
    }
    std::optional<std::uint32_t> camera;  // a camera frame's or info's topic: its camera
    for (const auto& c : cell.cameras)
      if (t.topic == dds::topics::camera_frame(c.id) || t.topic == dds::topics::camera_info(c.id))
        camera = static_cast<std::uint32_t>(c.id);
    node.raw_reader(
        t.topic, t.role, type,
        [this, topic = t.topic, name = viewer::FoxgloveConverter::sample_kind(t.topic, type.name), raw, camera](
            dds::RawSample& s, const dds::SampleMeta& m) { on_sample(topic, name, raw, camera, s.bytes, m); });
  }
}

Bridge::~Bridge() { stop(); }

void Bridge::start() {
  server_.start();
  worker_ = std::thread([this] { run(); });
}

void Bridge::stop() {
  {
    std::lock_guard<PiMutex> lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  if (worker_.joinable()) worker_.join();
  server_.stop();
}

void Bridge::on_sample(const std::string& topic, const std::string& type, ChannelId raw,
                       std::optional<std::uint32_t> camera, const std::vector<std::uint8_t>& bytes,
                       const dds::SampleMeta& m) {
  Job job;
  job.admitted = converter_.admit(
      type, m.source,
      [this](const viewer::FoxgloveConverter::ChannelInfo& ch) { return server_.subscribed(server_channel(ch)); },
      camera);
  job.raw = server_.subscribed(raw) ? raw : 0;
  if (!job.raw && !job.admitted.any()) return;  // nobody watches it: nothing copied
  job.type = type;
  job.stamp = m.source;
  job.bytes = bytes;  // the copy outside the lock
  {
    std::lock_guard<PiMutex> lock(mutex_);
    if (queued_bytes_ + bytes.size() > opt_.queue_bytes) {
      ++queue_dropped_;
    } else {
      queued_bytes_ += bytes.size();
      max_queued_bytes_ = std::max(max_queued_bytes_, queued_bytes_);
      queue_.push_back(std::move(job));
      cv_.notify_one();
      return;
    }
  }
  node_.raise(dds::alarm_kind::kViewerDropped, topic, static_cast<double>(opt_.queue_bytes),
              static_cast<double>(opt_.queue_bytes), "the bridge's worker is behind: a sample for the viewers dropped");
}

void Bridge::run() {
  // the viewers' work must not delay the cell's own tasks (as the recorder's writer)
  if (setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10) != 0) {
    // normal priority then: the readers' side stays brief either way
  }
  for (;;) {
    Job job;
    {
      std::unique_lock<PiMutex> lock(mutex_);
      cv_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopping, and everything queued was sent
      job = std::move(queue_.front());
      queue_.pop_front();
      queued_bytes_ -= job.bytes.size();
    }
    // nothing thrown by a conversion leaves the worker: it is counted as malformed there
    try {
      work(job);
    } catch (const std::exception& e) {
      node_.raise(dds::alarm_kind::kHandlerFailed, job.type, 0, 0, std::string("the bridge's worker: ") + e.what());
    }
  }
}

void Bridge::work(Job& job) {
  if (job.raw) {
    server_.publish(job.raw, static_cast<std::uint64_t>(job.stamp), std::string(job.bytes.begin(), job.bytes.end()));
    std::lock_guard<PiMutex> lock(mutex_);
    ++raw_published_[job.type];
  }
  converter_.convert(job.type, job.bytes, job.stamp, job.admitted, [this](viewer::FoxgloveConverter::Output&& out) {
    const ChannelId id = server_channel(*out.channel);
    const std::string text = out.message.dump();
    if (out.latched)
      server_.publish_latched(id, static_cast<std::uint64_t>(out.stamp), text);
    else
      server_.publish(id, static_cast<std::uint64_t>(out.stamp), text);
  });
}

nlohmann::json Bridge::report() const {
  nlohmann::json j = server_.report();
  nlohmann::json ch = nlohmann::json::object();
  for (const auto& [topic, c] : converter_.counts()) {
    ch[topic] = {{"published", c.published}, {"throttled", c.throttled}, {"malformed", c.malformed}};
    if (!c.last_malformed.empty()) ch[topic]["last_malformed"] = c.last_malformed;
  }
  j["channels"] = ch;
  {
    std::lock_guard<PiMutex> lock(mutex_);
    j["raw_published"] = raw_published_;
    j["queue_dropped"] = queue_dropped_;
    j["queue_bytes"] = opt_.queue_bytes;
    j["max_queued_bytes"] = max_queued_bytes_;
  }
  j["occupancy_truncated"] = converter_.occupancy_truncated();
  j["image"] = {{"schema", viewer::image_schema_name(opt_.convert.image)},
                {"downscale", opt_.convert.image.downscale},
                {"rate_hz", opt_.convert.image_hz}};
  return j;
}

}  // namespace manyeyes
