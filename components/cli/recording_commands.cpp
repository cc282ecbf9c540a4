#include "recording_commands.hpp"
#include "manyeyes/json_out.hpp"

#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <thread>

#include "manyeyes/assembly/stepped_replay.hpp"
#include "manyeyes/cell_config.hpp"
#include "manyeyes/dds/topics.hpp"
#include "player.hpp"
#include "recorder.hpp"

namespace fs = std::filesystem;

namespace manyeyes {
namespace {

std::string mb(double bytes) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(1) << bytes / 1e6 << " MB";
  return s.str();
}

std::vector<dds::TopicSpec> choose(const CellConfig& cell, const std::vector<std::string>& wanted) {
  const auto all = dds::topics::workcell(cell);
  if (wanted.empty()) return all;
  std::vector<dds::TopicSpec> out;
  for (const auto& w : wanted) {
    bool found = false;
    for (const auto& t : all)
      if (t.topic == w || t.role == w) {
        out.push_back(t);
        found = true;
      }
    if (!found) {
      std::string known;
      for (const auto& t : all) known += "\n  " + t.topic + " (" + t.role + ")";
      throw InputError("--topics", "topic", w, "not a topic or role of this cell; known:" + known);
    }
  }
  return out;
}

}  // namespace

int cmd_record(const RecordCommand& c, const volatile bool& stop) {
  if (!c.recover.empty()) {
    if (c.out.empty())
      throw InputError("--recover", "--out", "(missing)", "give the path of the rebuilt file with --out");
    storage::Statistics st;
    const std::uint64_t readable = storage::McapReader::recover(c.recover, c.out, &st);
    std::cout << "recovered " << st.message_count << " messages in " << st.chunk_count << " chunks from " << c.recover
              << " (readable up to byte " << readable << " of " << fs::file_size(c.recover) << ") into " << c.out
              << "\n";
    write_json(c.json, {{"file", c.out},
                        {"source", c.recover},
                        {"messages", st.message_count},
                        {"chunks", st.chunk_count},
                        {"readable_bytes", readable},
                        {"source_bytes", fs::file_size(c.recover)}});
    return 0;
  }
  SteadyClock clock;
  const auto contracts = dds::ContractSet::load(c.qos);
  const CellConfig cell = load_cell_config(c.config);
  RecordOptions opt;
  opt.writer.zstd_level = c.zstd_level;
  opt.topics = choose(cell, c.topics);
  opt.path = c.out;
  if (opt.path.empty()) {
    const std::time_t t = std::time(nullptr);
    char buf[64];
    std::strftime(buf, sizeof buf, "runs/%Y%m%d-%H%M%S.mcap", std::localtime(&t));
    opt.path = buf;
  }
  if (const auto parent = fs::path(opt.path).parent_path(); !parent.empty()) fs::create_directories(parent);
  dds::Node node("recorder", contracts, c.domain, clock);
  Recorder recorder(node, opt);
  node.start();
  std::cerr << "manyeyes record: " << opt.topics.size() << " topics on domain " << c.domain << " -> " << opt.path
            << (c.duration > 0 ? "" : " (Ctrl-C to stop)") << "\n";
  const auto t0 = std::chrono::steady_clock::now();
  double next = 1.0;
  long last_messages = 0;
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (t >= next) {
      long messages = 0, dropped = 0, active = 0;
      for (const auto& tc : recorder.counts()) {
        messages += tc.messages;
        dropped += tc.dropped;
        active += tc.messages > 0;
      }
      const auto counts = node.alarms().counts();
      const long lost = counts.count("sample_lost") ? counts.at("sample_lost") : 0;
      std::cerr << "  [" << std::fixed << std::setprecision(0) << t << " s] " << active << "/" << opt.topics.size()
                << " topics  " << messages << " messages (" << (messages - last_messages) << "/s)  "
                << mb(static_cast<double>(recorder.file_bytes())) << " written  dropped " << dropped
                << "  lost in transport " << lost << "\n";
      last_messages = messages;
      next += 1.0;
    }
    if (stop || (c.duration > 0 && t >= c.duration)) break;
  }
  node.stop();
  recorder.stop();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  nlohmann::json j = recorder.report();
  j["seconds"] = seconds;
  j["mb_per_s"] = static_cast<double>(j["file_bytes"].get<std::uint64_t>()) / 1e6 / seconds;
  j["alarms"] = node.alarms().counts();
  std::cout << "recorded " << j["messages"] << " messages on " << opt.topics.size() << " topics in " << std::fixed
            << std::setprecision(1) << seconds << " s: " << mb(j["file_bytes"].get<double>()) << " ("
            << j["mb_per_s"].get<double>() << " MB/s, compression " << j["compression_ratio"].get<double>()
            << "x), dropped " << j["dropped"] << "\n";
  for (const auto& [topic, t] : j["topics"].items())
    std::cout << "  " << std::left << std::setw(34) << topic << std::right << std::setw(7) << t["messages"].get<long>()
              << " messages"
              << (t["dropped"].get<long>() ? "  DROPPED " + std::to_string(t["dropped"].get<long>()) : "") << "\n";
  write_json(c.json, j);
  return j["dropped"].get<long>() == 0 ? 0 : 1;
}

int cmd_info(const std::string& file, const std::string& json) {
  struct Seen {
    std::uint64_t count = 0, first = 0, last = 0, max_gap = 0, gaps = 0;
    std::uint64_t bytes = 0;
  };
  std::map<std::uint16_t, Seen> seen;
  std::map<std::uint16_t, double> period_ns;
  storage::McapReader reader(file);
  const auto r = reader.read([&](const storage::Message& m, const storage::Channel& ch, const storage::Schema*) {
    auto& s = seen[m.channel_id];
    if (!period_ns.count(ch.id)) {
      const auto it = ch.metadata.find("period_ms");
      period_ns[ch.id] = (it == ch.metadata.end() || it->second == "event") ? 0.0 : std::stod(it->second) * 1e6;
    }
    if (s.count) {
      const std::uint64_t gap = m.log_time > s.last ? m.log_time - s.last : 0;
      s.max_gap = std::max(s.max_gap, gap);
      if (period_ns[ch.id] > 0 && gap > 2 * period_ns[ch.id]) ++s.gaps;  // a gap: over two periods
    } else {
      s.first = m.log_time;
    }
    s.last = m.log_time;
    ++s.count;
    s.bytes += m.data.size();
  });
  nlohmann::json j;
  j["file"] = file;
  j["bytes"] = r.file_bytes;
  j["messages"] = r.message_count;
  j["chunks"] = r.statistics.chunk_count;
  const double duration = r.statistics.message_end_time > r.statistics.message_start_time
                              ? (r.statistics.message_end_time - r.statistics.message_start_time) / 1e9
                              : 0.0;
  j["duration_s"] = duration;
  std::uint64_t uncompressed = 0, compressed = 0;
  for (const auto& c : r.chunks) {
    uncompressed += c.uncompressed_size;
    compressed += c.compressed_size;
  }
  j["compression_ratio"] = compressed ? static_cast<double>(uncompressed) / static_cast<double>(compressed) : 1.0;
  std::cout << file << ": " << mb(static_cast<double>(r.file_bytes)) << ", " << r.message_count << " messages, "
            << std::fixed << std::setprecision(2) << duration << " s, " << r.statistics.chunk_count << " chunks (zstd "
            << j["compression_ratio"].get<double>() << "x), every CRC and index checked\n";
  std::map<std::uint16_t, std::string> schema_names;
  for (const auto& s : r.schemas) schema_names[s.id] = s.name;
  for (const auto& ch : r.channels) {
    const Seen& s = seen[ch.id];
    const double span = s.count > 1 ? (s.last - s.first) / 1e9 : 0.0;
    const double rate = span > 0 ? (s.count - 1) / span : 0.0;
    auto meta = [&](const char* k) {
      const auto it = ch.metadata.find(k);
      return it == ch.metadata.end() ? std::string("?") : it->second;
    };
    std::cout << "  " << std::left << std::setw(34) << ch.topic << std::setw(17) << schema_names[ch.schema_id]
              << std::right << std::setw(7) << s.count << " msgs " << std::setw(7) << std::setprecision(1) << rate
              << " Hz  " << meta("reliability") << ", " << meta("history") << ", deadline " << meta("deadline_ms")
              << " ms";
    if (s.gaps) std::cout << "  GAPS " << s.gaps << " (longest " << std::setprecision(0) << s.max_gap / 1e6 << " ms)";
    std::cout << "\n";
    j["topics"][ch.topic] = {{"type", schema_names[ch.schema_id]},
                             {"messages", s.count},
                             {"rate_hz", rate},
                             {"bytes", s.bytes},
                             {"gaps", s.gaps},
                             {"longest_gap_ms", s.max_gap / 1e6},
                             {"qos", ch.metadata}};
  }
  write_json(json, j);
  return 0;
}

int cmd_replay(const ReplayCommand& c, const volatile bool& stop) {
  const auto contracts = dds::ContractSet::load(c.qos);
  if (c.stepped) {
    if (c.backgrounds.empty())
      throw InputError("--backgrounds", "directory", "(missing)",
                       "the stepped replay needs the recorded cell's backgrounds");
    const CellConfig cell = load_cell_config(c.config);
    const SteppedResult r = replay_stepped(c.file, cell, contracts, c.backgrounds);
    std::cout << "stepped replay of " << c.file << ": " << r.frame_sets << " frame sets, " << r.detections.size()
              << " detection sets, " << r.tracks.size() << " valid track estimates, " << r.alters << " Alter steps\n";
    for (const auto& [t, p] : r.phases)
      std::cout << "  " << to_string(p) << " at " << std::fixed << std::setprecision(2) << ns_to_s(t - r.start)
                << " s into the recording\n";
    if (r.lunge_target)
      std::cout << std::fixed << std::setprecision(1) << "  lunge target (" << r.lunge_target->x() * 1e3 << ", "
                << r.lunge_target->y() * 1e3 << ", " << r.lunge_target->z() * 1e3 << ") mm\n";
    write_json(c.json, r.to_json());
    return 0;
  }
  SteadyClock clock;
  dds::Node node("player", contracts, c.domain, clock);
  ReplayOptions opt{c.file, c.rate, c.start, c.loop, c.topics, !c.as_recorded};
  Player player(node, opt);
  for (const auto& n : player.notes()) std::cerr << "  note: " << n << "\n";
  node.start();
  // give late subscribers' discovery a moment before the first sample
  clock.sleep_until(clock.now() + kNsPerSec);
  std::cerr << "manyeyes replay: " << c.file << " on domain " << c.domain << " at " << c.rate << "x"
            << (c.loop ? ", looping" : "") << "\n";
  player.run(stop);
  node.stop();
  const auto j = player.report();
  std::cout << "replayed " << j["sent"] << " messages from " << c.file << " (" << std::fixed << std::setprecision(1)
            << j["recording_s"].get<double>() << " s recorded, " << j["loops"] << " pass(es))\n";
  for (const auto& [topic, t] : j["topics"].items())
    std::cout << "  " << std::left << std::setw(34) << topic << std::right << std::setw(7) << t["sent"].get<long>()
              << " sent\n";
  write_json(c.json, j);
  return 0;
}

}  // namespace manyeyes
