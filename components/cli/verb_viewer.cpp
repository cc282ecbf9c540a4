// `manyeyes bridge` (a live cell to Foxglove) and `manyeyes export --foxglove` (a recording
// with the channels Foxglove draws beside its raw ones): docs/viewing.md.
#include <CLI/CLI.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <set>
#include <thread>

#include "bridge.hpp"
#include "common.hpp"
#include "manyeyes/dds/topics.hpp"
#include "manyeyes/errors.hpp"
#include "manyeyes/json_out.hpp"
#include "manyeyes/storage/mcap.hpp"
#include "report_page.hpp"
#include "viewer_options.hpp"

namespace fs = std::filesystem;

namespace manyeyes::cli {

void add_converter_options(CLI::App* app, ConverterCli& o) {
  app->add_option("--images", o.images, "images as jpeg (foxglove.CompressedImage) or raw (foxglove.RawImage, mono8)")
      ->check(CLI::IsMember({"jpeg", "raw"}))
      ->capture_default_str();
  app->add_option("--image-rate", o.convert.image_hz, "images per second per camera, at most (Hz)")
      ->check(CLI::Range(0.1, 1000.0))
      ->capture_default_str();
  app->add_option("--downscale", o.convert.image.downscale, "divide each image side by 1, 2, 4 or 8")
      ->check(CLI::IsMember({1, 2, 4, 8}))
      ->capture_default_str();
  app->add_option("--jpeg-quality", o.convert.image.jpeg_quality, "JPEG quality 1-100")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app->add_option("--scene-rate", o.convert.scene_hz, "occupancy map scenes per second, at most (Hz)")
      ->check(CLI::Range(0.1, 1000.0))
      ->capture_default_str();
  app->add_option("--motion-rate", o.convert.motion_hz, "robot, track, truth and transforms per second, at most (Hz)")
      ->check(CLI::Range(0.1, 1000.0))
      ->capture_default_str();
  app->add_option("--max-cubes", o.convert.max_cubes, "occupied voxels drawn per map, at most")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
}

viewer::FoxgloveConverter::Options converter_options(const ConverterCli& o) {
  auto c = o.convert;
  c.image.jpeg = o.images == "jpeg";
  viewer::FoxgloveConverter::check(c);
  return c;
}

void print_bridge(const nlohmann::json& r, std::ostream& out) {
  out << "bridge on port " << r["port"] << ": " << r["clients_total"] << " client(s) in all\n";
  for (const auto& c : r["clients"]) {
    long sent = 0, dropped = 0;
    for (const auto& [topic, ch] : c["channels"].items()) {
      sent += ch["sent"].get<long>();
      dropped += ch["dropped"].get<long>();
    }
    out << "  " << c["address"].get<std::string>() << ": " << sent << " messages sent, " << dropped << " dropped\n";
  }
}

namespace {

int cmd_bridge(const Common& c, const BridgeCli& b) {
  SteadyClock clock;
  const auto contracts = dds::ContractSet::load(c.qos);
  const CellConfig cell = load_cell_config(c.config);
  BridgeOptions opt;
  opt.server.port = b.port;
  opt.server.address = b.address;
  opt.server.client_queue_bytes = static_cast<std::size_t>(b.client_queue_mb * (1u << 20));
  opt.convert = converter_options(b.converter);
  dds::Node node("bridge", contracts, c.domain, clock);
  Bridge bridge(node, cell, opt);
  node.start();
  bridge.start();
  std::cerr << "manyeyes bridge: domain " << c.domain << ", ws://" << b.address << ":" << bridge.port()
            << " (Foxglove: Open connection > Foxglove WebSocket)" << (b.duration > 0 ? "" : "; Ctrl-C to stop")
            << "\n";
  const auto t0 = std::chrono::steady_clock::now();
  double next = 1.0;
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (t >= next) {
      const nlohmann::json r = bridge.report();
      long published = 0, dropped = 0;
      for (const auto& [topic, ch] : r["channels"].items()) published += ch["published"].get<long>();
      for (const auto& cl : r["clients"])
        for (const auto& [topic, ch] : cl["channels"].items()) dropped += ch["dropped"].get<long>();
      std::cerr << "  [" << std::fixed << std::setprecision(0) << t << " s] " << r["clients_connected"]
                << " client(s)  " << published << " viewer messages  dropped " << dropped << "\n";
      next += 1.0;
    }
    if (g_stop || (b.duration > 0 && t >= b.duration)) break;
  }
  node.stop();
  bridge.stop();
  nlohmann::json r = bridge.report();
  r["alarms"] = node.alarms().counts();
  print_bridge(r, std::cout);
  write_json(c.json, r);
  return 0;
}

// The export: the raw channels copied, the Foxglove channels converted beside them.
int cmd_export(const std::string& in, const std::string& out, const std::string& config, const ConverterCli& conv,
               const std::string& json) {
  if (fs::absolute(in) == fs::absolute(out)) throw InputError(out, "out", out, "a file other than the recording read");
  const CellConfig cell = load_cell_config(config);
  std::vector<std::uint32_t> cameras;
  std::map<std::string, std::uint32_t> camera_of_topic;  // frames and infos
  for (const auto& cam : cell.cameras) {
    cameras.push_back(static_cast<std::uint32_t>(cam.id));
    camera_of_topic[dds::topics::camera_frame(cam.id)] = static_cast<std::uint32_t>(cam.id);
    camera_of_topic[dds::topics::camera_info(cam.id)] = static_cast<std::uint32_t>(cam.id);
  }
  viewer::FoxgloveConverter converter(converter_options(conv), cell.robot.geometry, cameras);
  if (const auto parent = fs::path(out).parent_path(); !parent.empty()) fs::create_directories(parent);
  storage::WriterOptions wo;
  storage::McapWriter writer(out, wo);
  std::map<std::uint16_t, std::uint16_t> raw_channel;  // input channel -> output channel
  std::map<std::string, std::uint16_t> schema_ids, foxglove_channel;
  std::map<std::uint16_t, std::uint32_t> sequence;
  long raw = 0, converted = 0;
  auto schema = [&](const std::string& name, const std::string& encoding, const std::string& data) {
    auto it = schema_ids.find(encoding + ":" + name);
    if (it == schema_ids.end())
      it = schema_ids.emplace(encoding + ":" + name, writer.add_schema(name, encoding, data)).first;
    return it->second;
  };
  auto put = [&](std::uint16_t ch, std::uint64_t log, std::uint64_t pub, std::vector<std::uint8_t> data) {
    storage::Message m;
    m.channel_id = ch;
    m.sequence = ++sequence[ch];
    m.log_time = log;
    m.publish_time = pub;
    m.data = std::move(data);
    writer.write(m);
  };
  const auto every = [](const viewer::FoxgloveConverter::ChannelInfo&) { return true; };
  storage::McapReader reader(in);
  std::cerr << "manyeyes export: " << in << " -> " << out << "\n";
  const auto result = reader.read([&](const storage::Message& m, const storage::Channel& ch, const storage::Schema* s) {
    if (!s)
      throw InputError(in, "channel " + ch.topic, "(no schema)", "a manyeyes recording (every channel has its IDL)");
    auto rc = raw_channel.find(ch.id);
    if (rc == raw_channel.end())
      rc = raw_channel
               .emplace(ch.id, writer.add_channel(schema(s->name, s->encoding, s->data), ch.topic, ch.message_encoding,
                                                  ch.metadata))
               .first;
    put(rc->second, m.log_time, m.publish_time, m.data);
    ++raw;
    const auto cam = camera_of_topic.find(ch.topic);
    const auto camera = cam == camera_of_topic.end() ? std::nullopt : std::optional<std::uint32_t>(cam->second);
    converter.convert(
        viewer::FoxgloveConverter::sample_kind(ch.topic, s->name), m.data, static_cast<TimeNs>(m.publish_time), every,
        [&](viewer::FoxgloveConverter::Output&& o) {
          auto fc = foxglove_channel.find(o.channel->topic);
          if (fc == foxglove_channel.end()) {
            const auto sid = schema(o.channel->schema_name, "jsonschema", viewer::json_schema(o.channel->schema_name));
            fc =
                foxglove_channel.emplace(o.channel->topic, writer.add_channel(sid, o.channel->topic, "json", {})).first;
          }
          const std::string text = o.message.dump();
          // log time: the source message's, so both sit together on the timeline
          put(fc->second, m.log_time, static_cast<std::uint64_t>(o.stamp),
              std::vector<std::uint8_t>(text.begin(), text.end()));
          ++converted;
        },
        camera);
  });
  writer.close();
  nlohmann::json j{{"file", out},
                   {"source", in},
                   {"raw_messages", raw},
                   {"foxglove_messages", converted},
                   {"source_messages", result.message_count},
                   {"bytes", writer.bytes_written()},
                   {"channels", nlohmann::json::object()}};
  long malformed = 0;
  for (const auto& [topic, c] : converter.counts()) {
    if (c.published == 0 && c.malformed == 0 && c.throttled == 0) continue;
    j["channels"][topic] = {{"published", c.published}, {"throttled", c.throttled}, {"malformed", c.malformed}};
    malformed += c.malformed;
  }
  j["malformed"] = malformed;
  std::cout << "exported " << raw << " raw messages and " << converted << " Foxglove messages to " << out << "\n";
  for (const auto& [topic, c] : j["channels"].items())
    std::cout << "  " << std::left << std::setw(28) << topic << std::right << std::setw(7) << c["published"].get<long>()
              << " messages"
              << (c["malformed"].get<long>() ? "  MALFORMED " + std::to_string(c["malformed"].get<long>()) : "")
              << "\n";
  write_json(json, j);
  return malformed == 0 ? 0 : 1;
}

}  // namespace

Verb add_report(CLI::App& app, Common&) {
  auto file = std::make_shared<std::string>();
  auto* cmd = app.add_subcommand("report", "write a run's report.html again from its report.json (docs/viewing.md)");
  cmd->add_option("report_json", *file, "a run's report.json")->required()->check(CLI::ExistingFile);
  return {cmd, [file](const Common&) {
            std::ifstream in(*file);
            const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
            if (j.is_discarded() || !j.is_object())
              throw InputError(*file, "(json)", "(does not parse)", "a run report (report.json)");
            report::write_run_page(*file, j);
            std::cout << "report page: " << report::page_path_for(*file) << "\n";
            return 0;
          }};
}

Verb add_bridge(CLI::App& app, Common& common) {
  auto b = std::make_shared<BridgeCli>();
  auto* cmd =
      app.add_subcommand("bridge", "serve a running cell to Foxglove over its WebSocket protocol (docs/viewing.md)");
  add_common(cmd, common);
  add_secure(cmd, common.secure);
  cmd->add_option("--port", b->port, "WebSocket port (0: any free port)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  cmd->add_option("--address", b->address, "address to listen on")->capture_default_str();
  cmd->add_option("--client-queue-mb", b->client_queue_mb, "per client: MiB queued before messages to it are dropped")
      ->check(CLI::Range(1.0, 1024.0))
      ->capture_default_str();
  cmd->add_option("--duration", b->duration, "stop after this many seconds (default: until Ctrl-C)");
  add_converter_options(cmd, b->converter);
  return {cmd, [b](const Common& c) {
            apply_secure(c.secure);
            install_signals();
            return cmd_bridge(c, *b);
          }};
}

Verb add_export(CLI::App& app, Common& common) {
  struct Args {
    std::string in, out, config = "config/cell.yaml";
    bool foxglove = false;
    ConverterCli converter;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("export", "write a recording again with the channels Foxglove draws (--foxglove)");
  cmd->add_option("in", a->in, "the recording (MCAP)")->required()->check(CLI::ExistingFile);
  cmd->add_option("out", a->out, "the file to write")->required();
  cmd->add_flag("--foxglove", a->foxglove, "add foxglove.* channels beside the raw ones (the only export so far)")
      ->required();
  cmd->add_option("--config", a->config, "cell configuration (YAML): the cameras and the robot's geometry")
      ->capture_default_str();
  cmd->add_option("--json", common.json, "write the figures here");
  add_converter_options(cmd, a->converter);
  return {cmd, [a](const Common& c) { return cmd_export(a->in, a->out, a->config, a->converter, c.json); }};
}

}  // namespace manyeyes::cli
