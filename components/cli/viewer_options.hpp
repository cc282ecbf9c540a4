#pragma once
// The options of the Foxglove channels, shared by `bridge`, `demo --bridge` and `export`.
#include <iosfwd>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "foxglove_messages.hpp"

namespace manyeyes::cli {

struct ConverterCli {
  std::string images = "jpeg";
  viewer::FoxgloveConverter::Options convert;
};

struct BridgeCli {
  int port = 8765;
  std::string address = "0.0.0.0";
  double client_queue_mb = 8;
  double duration = 0;
  ConverterCli converter;
};

void add_converter_options(CLI::App* app, ConverterCli& o);
// Checked (std::invalid_argument naming the option, value and range).
viewer::FoxgloveConverter::Options converter_options(const ConverterCli& o);
// The bridge report's clients, readably.
void print_bridge(const nlohmann::json& report, std::ostream& out);

}  // namespace manyeyes::cli
