// `manyeyes bench security`: the cell of processes unsecured, then under DDS Security, in
// one run: every hop's latency and every component's CPU, secured against unsecured.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>

#include "common.hpp"
#include "manyeyes/errors.hpp"
#include "manyeyes/json_out.hpp"

namespace fs = std::filesystem;

namespace manyeyes::cli {

namespace {

nlohmann::json read_json(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error("bench security: " + path + " was not written (see the demo's output above)");
  return nlohmann::json::parse(f);
}

// One demo of processes; its report and each component's CPU seconds per second of its run.
nlohmann::json run_cell(const Common& c, const std::string& dir, const std::string& secure, double seconds) {
  fs::remove_all(dir);
  std::string cmd = "'" + self_path() + "' demo --processes --config '" + c.config + "' --qos '" + c.qos +
                    "' --domain " + std::to_string(c.domain) + " --calibration '" + c.calibration + "' --collage '" +
                    c.collage + "' --duration " + std::to_string(seconds) + " --out '" + dir + "' --json '" + dir +
                    "/bench.json'" + (secure.empty() ? "" : " --secure '" + secure + "'") + " > '" + dir + ".log' 2>&1";
  fs::create_directories(fs::path(dir).parent_path());
  const int status = std::system(cmd.c_str());
  nlohmann::json r = read_json(dir + "/bench.json");
  r["exit_status"] = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  // CPU per component process from the belt's t = 0 or the first track, whichever is later, to the end of the run (the
  // demo reads it)
  const nlohmann::json cpu = r.value("process_cpu_per_s", nlohmann::json::object());
  r["cpu_s"] = cpu;
  return r;
}

}  // namespace

int bench_security_verb(const Common& c, double seconds) {
  const std::string out = c.out.empty() ? "runs/bench-security" : c.out;
  fs::create_directories(out);
  const std::string dir = out + "/security";
  fs::remove_all(dir);
  std::cout << "bench security: making the cell's identities (manyeyes security init)\n" << std::flush;
  if (std::system(
          ("'" + self_path() + "' security init '" + dir + "' > '" + out + "/security_init.log' 2>&1").c_str()) != 0)
    throw std::runtime_error("bench security: `manyeyes security init " + dir + "` failed (" + out +
                             "/security_init.log)");
  std::cout << "bench security: the cell of processes unsecured for " << seconds << " s\n" << std::flush;
  const nlohmann::json plain = run_cell(c, out + "/unsecured", "", seconds);
  std::cout << "bench security: the same cell secured (" << dir << "), " << seconds
            << " s after its start-up allowance\n"
            << std::flush;
  const nlohmann::json sec = run_cell(c, out + "/secured", dir, seconds);
  nlohmann::json j;
  j["seconds"] = seconds;
  j["platform"] = plain.value("platform", nlohmann::json::object());
  j["caught"] = {{"unsecured", plain.value("caught", false)}, {"secured", sec.value("caught", false)}};
  j["secure_startup_s"] = sec.value("secure_startup_s", 0.0);
  std::cout << "\nhop latency, median (ms): unsecured / secured / ratio\n";
  for (const auto& [key, h] : plain["hops"].items()) {
    if (h["latency_median_ms"].is_null() || !sec["hops"].contains(key) ||
        sec["hops"][key]["latency_median_ms"].is_null())
      continue;
    const double a = h["latency_median_ms"].get<double>(), b = sec["hops"][key]["latency_median_ms"].get<double>();
    j["hops"][key] = {{"unsecured_median_ms", a},
                      {"secured_median_ms", b},
                      {"unsecured_p95_ms", h["latency_p95_ms"]},
                      {"secured_p95_ms", sec["hops"][key]["latency_p95_ms"]},
                      {"ratio", a > 0 ? b / a : 0.0}};
    std::cout << "  " << std::left << std::setw(30) << key << std::right << std::fixed << std::setprecision(2)
              << std::setw(8) << a << std::setw(9) << b << std::setw(8) << (a > 0 ? b / a : 0.0) << "\n";
  }
  std::cout << "CPU per component (the camera processes summed), s per s from t = 0 and the first track: unsecured / "
               "secured / "
               "ratio\n";
  double total_a = 0, total_b = 0;
  for (const auto& [comp, v] : plain["cpu_s"].items()) {
    if (!sec["cpu_s"].contains(comp)) continue;
    const double a = v.get<double>(), b = sec["cpu_s"][comp].get<double>();
    total_a += a;
    total_b += b;
    j["cpu"][comp] = {{"unsecured_cpu_per_s", a}, {"secured_cpu_per_s", b}, {"ratio", a > 0 ? b / a : 0.0}};
    std::cout << "  " << std::left << std::setw(30) << comp << std::right << std::setw(8) << a << std::setw(9) << b
              << std::setw(8) << (a > 0 ? b / a : 0.0) << "\n";
  }
  j["cpu_total"] = {{"unsecured_cpu_per_s", total_a},
                    {"secured_cpu_per_s", total_b},
                    {"ratio", total_a > 0 ? total_b / total_a : 0.0}};
  std::cout << "  " << std::left << std::setw(30) << "all" << std::right << std::setw(8) << total_a << std::setw(9)
            << total_b << std::setw(8) << (total_a > 0 ? total_b / total_a : 0.0) << "\n";
  std::cout << "caught: unsecured " << (j["caught"]["unsecured"].get<bool>() ? "yes" : "NO") << ", secured "
            << (j["caught"]["secured"].get<bool>() ? "yes" : "NO") << "\n";
  // the figures compare like with like only when both cells did the same work: the catch
  const bool comparable = j["caught"]["unsecured"].get<bool>() && j["caught"]["secured"].get<bool>();
  j["comparable"] = comparable;
  if (!comparable)
    std::cout << "NOT comparable: a cell that did not catch did less work (no track, no lunge), so its CPU and "
                 "latencies are not the same cell's; run it again (docs/performance.md)\n";
  write_json(c.json, j);
  return comparable ? 0 : 1;
}

}  // namespace manyeyes::cli
