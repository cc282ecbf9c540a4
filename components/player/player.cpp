#include "player.hpp"

#include <algorithm>
#include <cmath>

#include "manyeyes/dds/raw_type.hpp"
#include "manyeyes/errors.hpp"

namespace manyeyes {

Player::Player(dds::Node& node, ReplayOptions options) : node_(node), opt_(std::move(options)) {
  if (!(opt_.rate > 0) || !std::isfinite(opt_.rate))
    throw InputError("--rate", "rate", std::to_string(opt_.rate), "must be a positive number");
  if (opt_.start_offset_s < 0)
    throw InputError("--start", "start offset", std::to_string(opt_.start_offset_s), "must be >= 0 seconds");
  storage::McapReader reader(opt_.file);
  bool first = true;
  const auto res = reader.read([&](const storage::Message& m, const storage::Channel&, const storage::Schema*) {
    if (first) first_log_time_ = m.log_time;
    first = false;
    first_log_time_ = std::min(first_log_time_, m.log_time);
    last_log_time_ = std::max(last_log_time_, m.log_time);
  });
  std::map<std::uint16_t, std::string> schema_names;
  for (const auto& s : res.schemas) schema_names[s.id] = s.name;
  std::vector<std::string> unmatched = opt_.topics;
  for (const auto& ch : res.channels) {
    const auto role_it = ch.metadata.find("role");
    if (role_it == ch.metadata.end())
      throw InputError(opt_.file, "channel " + ch.topic + " metadata 'role'", "(missing)",
                       "a manyeyes recording names each channel's contract role");
    const std::string& role = role_it->second;
    const bool wanted = opt_.topics.empty() ||
                        std::find(opt_.topics.begin(), opt_.topics.end(), ch.topic) != opt_.topics.end() ||
                        std::find(opt_.topics.begin(), opt_.topics.end(), role) != opt_.topics.end();
    unmatched.erase(std::remove_if(unmatched.begin(), unmatched.end(),
                                   [&](const std::string& t) { return t == ch.topic || t == role; }),
                    unmatched.end());
    if (!wanted) continue;
    if (role == "alarm") {
      notes_.push_back("not republishing " + ch.topic + ": recorded alarms would read as live ones");
      continue;
    }
    // Alters move a robot: a replay sends them only when asked for by name
    if (role == "alter_command" && opt_.topics.empty()) {
      notes_.push_back("not republishing " + ch.topic +
                       ": recorded Alters would move a live robot (name alter_command or the topic in --topics to)");
      continue;
    }
    const dds::TypeInfo* type = nullptr;
    try {
      type = &dds::type_info(schema_names[ch.schema_id]);
    } catch (const std::invalid_argument& e) {
      throw InputError(opt_.file, "channel " + ch.topic + " schema", schema_names[ch.schema_id], e.what());
    }
    if (!node.contracts().roles().count(role))
      throw InputError(opt_.file, "channel " + ch.topic + " metadata 'role'", role,
                       "not a contract role of " + node.contracts().file());
    // the recorded contract against the one in force: differences are said, not hidden
    const auto now = contract_metadata(node.contracts(), {ch.topic, role, type->name});
    for (const auto& [k, v] : now) {
      if (k == "qos_file") continue;
      const auto rec = ch.metadata.find(k);
      if (rec != ch.metadata.end() && rec->second != v)
        notes_.push_back(ch.topic + ": recorded " + k + " = " + rec->second + ", replayed with " + v + " (" +
                         node.contracts().file() + ")");
    }
    out_[ch.id] = {&node.raw_writer(ch.topic, role, *type), ch.topic, type->name, 0, 0};
  }
  if (!unmatched.empty()) throw InputError("--topics", "topic", unmatched.front(), "not recorded in " + opt_.file);
  if (out_.empty()) throw InputError("--topics", "topics", "(none)", "nothing in " + opt_.file + " to replay");
}

void Player::run(const volatile bool& stop) {
  Clock& clock = node_.clock();
  const std::uint64_t skip = static_cast<std::uint64_t>(opt_.start_offset_s * 1e9);
  do {
    const TimeNs wall_start = clock.now();
    const std::uint64_t t0 = first_log_time_ + skip;
    storage::McapReader reader(opt_.file);
    try {
      reader.read([&](const storage::Message& m, const storage::Channel&, const storage::Schema*) {
        if (stop) throw std::runtime_error("stopped");
        if (m.log_time < t0) return;
        const auto it = out_.find(m.channel_id);
        if (it == out_.end()) return;
        const TimeNs due = wall_start + static_cast<TimeNs>(static_cast<double>(m.log_time - t0) / opt_.rate);
        clock.sleep_until(due);
        dds::RawSample s;
        s.bytes = m.data;
        TimeNs source;
        if (opt_.retime) {
          // recorded time t -> replay time: one affine map for every stamp of every topic
          const auto map = [&](std::uint64_t t) {
            return static_cast<std::uint64_t>(
                wall_start + static_cast<TimeNs>((static_cast<double>(t) - static_cast<double>(t0)) / opt_.rate));
          };
          if (!dds::retime(it->second.type, s.bytes, map)) {
            ++it->second.undecodable;  // counted and alarmed, never sent altered
            node_.raise(dds::alarm_kind::kReplayUndecodable, it->second.topic, 0, 0,
                        "a recorded sample does not decode as " + it->second.type);
            return;
          }
          source = static_cast<TimeNs>(map(m.publish_time));
        } else {
          // keep the recorded latency: the source stamp is as far before the send as it was
          source = clock.now() - (m.log_time > m.publish_time ? static_cast<TimeNs>(m.log_time - m.publish_time) : 0);
        }
        if (it->second.writer->write(s, source)) ++it->second.sent;
      });
    } catch (const std::runtime_error& e) {
      if (!stop) throw;
    }
    ++loops_;
  } while (opt_.loop && !stop);
}

nlohmann::json Player::report() const {
  nlohmann::json j;
  j["file"] = opt_.file;
  j["rate"] = opt_.rate;
  j["start_offset_s"] = opt_.start_offset_s;
  j["loops"] = loops_;
  j["retime"] = opt_.retime;
  j["recording_s"] = (last_log_time_ - first_log_time_) / 1e9;
  long sent = 0;
  for (const auto& [id, o] : out_) {
    j["topics"][o.topic] = {{"sent", o.sent}, {"undecodable", o.undecodable}};
    sent += o.sent;
  }
  j["sent"] = sent;
  j["notes"] = notes_;
  return j;
}

}  // namespace manyeyes
