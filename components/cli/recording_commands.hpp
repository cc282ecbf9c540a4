#pragma once
#include <string>
#include <vector>

namespace manyeyes {

struct RecordCommand {
  std::string config, qos, out, json, recover;
  std::vector<std::string> topics;  // topic names or contract roles; empty = every workcell topic
  int domain = 0;
  double duration = 0;
  int zstd_level = 1;
};
int cmd_record(const RecordCommand& c, const volatile bool& stop);

int cmd_info(const std::string& file, const std::string& json);

struct ReplayCommand {
  std::string qos, file, json;
  std::vector<std::string> topics;
  int domain = 0;
  double rate = 1.0, start = 0.0;
  bool loop = false;
  bool as_recorded = false;
  bool stepped = false;
  std::string config = "config/cell.yaml", backgrounds;
};
int cmd_replay(const ReplayCommand& c, const volatile bool& stop);

}  // namespace manyeyes
