// docs/safety.md's validation table against the systems themselves: every input every system
// of the cell declares (the live cell's systems, make_systems, and the calibrate and collage
// procedures' session) has its row, by system and type, and every row names an input a
// system declares. An input added without saying how it is validated fails here.
#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>

#include "cell_session.hpp"
#include "manyeyes/assembly/cell.hpp"

using namespace manyeyes;

namespace {

std::string trim(std::string s) {
  s.erase(0, s.find_first_not_of(" `"));
  s.erase(s.find_last_not_of(" `") + 1);
  return s;
}

// (system, type) of each row of "## Validation at entry", a row naming several systems
// ("a, b") once for each; the row for every reader ("any" type) is the deserializer's
std::set<std::pair<std::string, std::string>> documented() {
  std::ifstream doc(std::string(MANYEYES_SOURCE_DIR) + "/docs/safety.md");
  EXPECT_TRUE(doc) << "docs/safety.md is missing";
  std::set<std::pair<std::string, std::string>> rows;
  bool in = false;
  for (std::string line; std::getline(doc, line);) {
    if (line.rfind("## ", 0) == 0) in = line == "## Validation at entry";
    if (!in || line.rfind("| ", 0) != 0 || line.rfind("| where", 0) == 0 || line.rfind("|---", 0) == 0) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line.substr(1));
    for (std::string cell; std::getline(ss, cell, '|');) cells.push_back(trim(cell));
    if (cells.size() < 3 || cells[1] == "any") continue;
    std::stringstream where(cells[0]);
    for (std::string name; std::getline(where, name, ',');) rows.insert({trim(name), cells[1]});
  }
  return rows;
}

}  // namespace

TEST(ValidationTable, ListsEveryInputOfEverySystemAndNoOther) {
  const auto contracts = manyeyes::dds::ContractSet::load(std::string(MANYEYES_SOURCE_DIR) + "/qos/manyeyes_profiles.xml");
  manyeyes::dds::RunContext run;
  run.cell = load_cell_config(std::string(MANYEYES_SOURCE_DIR) + "/tests/data/small_cell.yaml");
  run.calibration_dir = std::string(MANYEYES_SOURCE_DIR) + "/tests/data/catch_small_calibration";
  run.collage_dir = std::string(MANYEYES_SOURCE_DIR) + "/tests/data/catch_small_backgrounds";
  run.robot_follows_track = true;  // every input the robot can have: the track and the field too
  ASSERT_TRUE(run.cell.field.enabled);
  std::vector<std::unique_ptr<systems::System>> all;
  for (const auto& name : component_names())
    for (auto& s : make_systems(name, contracts, run, 1'000'000'000'000)) all.push_back(std::move(s));
  for (const char* procedure : {"calibrate", "collage"})
    all.push_back(std::make_unique<CellSession>(run.cell, contracts, procedure));
  std::set<std::pair<std::string, std::string>> declared;
  for (const auto& s : all) {
    for (const auto& in : s->inputs()) declared.insert({s->name(), in.type});
    for (const auto& f : s->input_families()) declared.insert({s->name(), f.type});
  }
  const auto rows = documented();
  ASSERT_FALSE(rows.empty()) << "no table under '## Validation at entry' in docs/safety.md";
  for (const auto& [system, type] : declared)
    EXPECT_TRUE(rows.count({system, type})) << system << " takes " << type
                                            << " but docs/safety.md's validation table has no row for it";
  for (const auto& [system, type] : rows)
    EXPECT_TRUE(declared.count({system, type})) << "docs/safety.md's validation table has a row for " << type << " at "
                                                << system << ", which takes no such input";
}
