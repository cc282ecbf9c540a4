#pragma once
// The report pages: a run's report.html beside its report.json, and the experiments' pages.
// Self-contained HTML (inline CSS and SVG, no script, nothing fetched), so a page opens from
// a run directory copied anywhere. Every figure printed from the JSON carries its JSON
// pointer and exact value (data-field, data-value), so a test can hold the page to the JSON.
// docs/run-report.md lists what each page shows.
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace manyeyes::report {

// A run's page from its report (docs/run-report.md).
std::string run_page(const nlohmann::json& report);

// A table of an experiment's page: the rows of the array at `rows` (a JSON pointer), one
// column per (heading, pointer within a row).
struct Table {
  std::string title, rows;
  std::vector<std::pair<std::string, std::string>> columns;
};
// An experiment's page: its scalar figures, its tables, and its SVG plots (name -> file,
// read and inlined; a missing file is an error naming it).
std::string experiment_page(const std::string& title, const nlohmann::json& result, const std::vector<Table>& tables,
                            const std::map<std::string, std::string>& plot_files);

// Writes a page; throws std::runtime_error naming the file when it cannot.
void write_page(const std::string& path, const std::string& html);
// <dir of report_json>/report.html
std::string page_path_for(const std::string& report_json);
// The run's page beside its report.json.
void write_run_page(const std::string& report_json, const nlohmann::json& report);
// The scalar fields of an object, and those of the objects in its arrays of objects: a
// setup report's summary (calibration_summary, collage_summary).
nlohmann::json scalar_view(const nlohmann::json& j);

}  // namespace manyeyes::report
