#pragma once
#include <string>
#include <vector>

namespace manyeyes {

struct RecordCommand {
  std::string config, qos, out, json, recover;
  std::vector<std::string> topics;  // topic names or contract roles; empty = every workcell topic
  int domain = 0;
  double duration = 0;
};
int cmd_record(const RecordCommand& c, const volatile bool& stop);

int cmd_info(const std::string& file, const std::string& json);

}  // namespace manyeyes
