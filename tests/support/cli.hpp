// The manyeyes program as a test runs it: its paths, a run with captured output, and the
// common options (config, contracts, domain, the cell state the setup fixture made).
#pragma once
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace manyeyes_test {

namespace fs = std::filesystem;

inline const std::string kSrc = MANYEYES_SOURCE_DIR;
inline const std::string kBin = MANYEYES_BINARY;
inline const std::string kConfig = kSrc + "/config/cell.yaml";
inline const std::string kQos = kSrc + "/qos/manyeyes_profiles.xml";

inline std::string tmp(const std::string& name) {
  const auto dir = fs::temp_directory_path() / "manyeyes_cli_tests";
  fs::create_directories(dir);
  return (dir / name).string();
}

inline std::string read(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

struct Result {
  int code;
  std::string out, err;
};

// Runs `manyeyes ARGS`, capturing stdout and stderr. With `within_s` > 0, a run still going
// after that long is a hang: its threads' stacks are taken (gdb) and it is killed, and the
// test fails naming what did not come, with the stacks and the end of its progress, instead of
// ctest's timeout ending the test with nothing to go on.
inline Result run_cli(const std::string& args, const std::string& tag, int within_s = 0) {
  const std::string out = tmp(tag + ".out"), err = tmp(tag + ".err"), stacks = tmp(tag + ".stacks");
  fs::remove(stacks);
  std::string command = kBin + " " + args + " > " + out + " 2> " + err;
  // The program's end is waited for, or the bound, whichever comes first (wait -n): no polling.
  if (within_s > 0)
    command =
        "bash -c '" + command + " & p=$!; sleep " + std::to_string(within_s) +
        " & s=$!; wait -n $p $s; if kill -0 $p 2>/dev/null; then gdb -p $p -batch -ex \"thread apply all bt\" > " +
        stacks + " 2>&1; kill -9 $p; fi; kill $s 2>/dev/null; wait $p; rc=$?; exit $rc'";
  const int status = std::system(command.c_str());
  Result r{WIFEXITED(status) ? WEXITSTATUS(status) : -1, read(out), read(err)};
  if (fs::exists(stacks)) {
    const std::string progress = r.err.size() > 4000 ? r.err.substr(r.err.size() - 4000) : r.err;
    ADD_FAILURE() << "`manyeyes " << args.substr(0, args.find(' ')) << "` had not ended within " << within_s
                  << " s; it was killed. The end of its stderr:\n"
                  << progress << "\nits threads (" << stacks << "):\n"
                  << read(stacks).substr(0, 60000);
    r.code = -1;
  }
  return r;
}

inline nlohmann::json load_json(const std::string& path) {
  std::ifstream f(path);
  EXPECT_TRUE(f) << path;
  return nlohmann::json::parse(f);
}

// Shared-memory files of killed processes (tools/manyeyes shm-clean: `fastdds shm clean`, then
// the data-sharing pools and ports no live process has open or mapped).
inline void clean_shm() { EXPECT_EQ(std::system((kSrc + "/tools/manyeyes shm-clean").c_str()), 0); }

inline std::string write(const std::string& name, const std::string& text) {
  const auto path = tmp(name);
  std::ofstream(path) << text;
  return path;
}

// The cell's measured state, made once by tests/setup (the cell_state fixture): every run
// here uses that calibration and collage, as a real cell would after `manyeyes calibrate`
// and `manyeyes collage`.
inline const std::string kCellState = (fs::temp_directory_path() / "manyeyes_cell_state").string();
inline const std::string kCalibration = kCellState + "/calibration";
inline const std::string kCollage = kCellState + "/collage";

inline std::string cell_state() {
  EXPECT_TRUE(fs::exists(kCalibration + "/calibration_report.json") && fs::exists(kCollage + "/collage_report.json"))
      << "run the setup test first (ctest runs it as the cell_state fixture)";
  return " --calibration " + kCalibration + " --collage " + kCollage;
}

inline std::string without_cell_state(int domain) {
  return " --config " + kConfig + " --qos " + kQos + " --domain " + std::to_string(domain);
}

inline std::string common(int domain) { return without_cell_state(domain) + cell_state(); }

// A cell state measured once and kept (tests/data/cell_state, tests/data/README.md): a test on
// the simulated clock over it gives the same figures on every machine and every run.
inline const std::string kRecordedCellState = kSrc + "/tests/data/cell_state";
inline std::string recorded_cell_state(int domain) {
  return without_cell_state(domain) + " --calibration " + kRecordedCellState + "/calibration --collage " +
         kRecordedCellState + "/collage";
}

// A report page in Debian's chromium (tests/viewer-check/page-check.mjs, playwright-core):
// it loads with no console error and nothing fetched, every plot renders with marks (the
// `plots` named among them, comma-separated), every figure equals the JSON's. Its summary.
inline nlohmann::json check_page(const std::string& page, const std::string& report, const std::string& plots,
                                 const std::string& tag) {
  const std::string out = tmp(tag + "_page.json"), log = tmp(tag + "_page.txt");
  fs::remove(out);
  // bounded: a browser that never answers fails the check (exit 124) rather than the test's timeout
  const int rc = std::system(("timeout -k 10 300 node " + kSrc + "/tests/viewer-check/page-check.mjs " + page + " " +
                              report + " --expect-plots " + plots + " --json " + out + " > " + log + " 2>&1")
                                 .c_str());
  EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 0) << "the page check of " << page << " failed:\n" << read(log);
  return fs::exists(out) ? load_json(out) : nlohmann::json::object();
}

}  // namespace manyeyes_test
