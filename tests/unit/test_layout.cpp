// The layout the architecture promises (docs/architecture.md): a component never includes
// another component or the command line, and main.cpp only dispatches. The CMake targets make
// a stray include fail to compile; this says which file and line, and keeps the promise
// from being worked around with a relative path.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <string>

namespace fs = std::filesystem;

namespace {

const fs::path kComponents = fs::path(MANYEYES_SOURCE_DIR) / "components";
const std::set<std::string> kComponentDirs = {"world",     "robot",     "camera_array", "occupancy", "tracker",
                                              "commander", "evaluator", "recorder",     "player",    "capture"};

}  // namespace

TEST(Layout, NoComponentIncludesAnotherComponentOrTheCommandLine) {
  std::map<std::string, std::string> header_owner;
  for (const auto& dir : kComponentDirs)
    for (const auto& f : fs::directory_iterator(kComponents / dir))
      if (f.path().extension() == ".hpp") header_owner[f.path().filename().string()] = dir;
  for (const auto& f : fs::directory_iterator(kComponents / "cli"))
    if (f.path().extension() == ".hpp") header_owner[f.path().filename().string()] = "cli";
  const std::regex include(R"re(#include\s+"([^"]+)")re");
  std::size_t checked = 0;
  for (const auto& dir : kComponentDirs) {
    for (const auto& f : fs::directory_iterator(kComponents / dir)) {
      std::ifstream in(f.path());
      std::string line;
      for (int n = 1; std::getline(in, line); ++n) {
        std::smatch m;
        if (!std::regex_search(line, m, include)) continue;
        ++checked;
        const std::string target = m[1];
        EXPECT_EQ(target.find("../"), std::string::npos) << f.path() << ":" << n << " includes " << target;
        const std::string name = fs::path(target).filename().string();
        const auto owner = header_owner.find(name);
        if (owner != header_owner.end()) {
          EXPECT_EQ(owner->second, dir) << f.path() << ":" << n << " includes " << target << " of " << owner->second;
        }
      }
    }
  }
  EXPECT_GT(checked, 50u);
}

TEST(Layout, MainOnlyDispatches) {
  std::ifstream in(kComponents / "cli" / "main.cpp");
  ASSERT_TRUE(in.good());
  int lines = 0;
  for (std::string line; std::getline(in, line);) ++lines;
  EXPECT_LT(lines, 200) << "components/cli/main.cpp: one file per subcommand (verb_*.cpp)";
}
