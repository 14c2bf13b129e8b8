// What a command tells whoever ran it: lines for people on stdout, or with --json one JSON object
// on stdout and nothing else, for scripts (docs/command-line.md).
#pragma once

#include <cstdarg>
#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

namespace remapdp::cli {

class Report {
 public:
  bool json = false;
  nlohmann::json object = nlohmann::json::object();  // the facts, filled whether or not --json asks for them

  // A line for people; without --json only.
  __attribute__((format(printf, 2, 3))) void text(const char* format, ...) const {
    if (json) return;
    va_list args;
    va_start(args, format);
    std::vprintf(format, args);
    va_end(args);
    std::fflush(stdout);  // a line per finished stage, as it finishes
  }
  // The object, once the command has succeeded; with --json only.
  void finish() const {
    if (json) std::cout << object.dump(2) << std::endl;
  }
};

inline void add_json_flag(CLI::App* cmd, Report& report) {
  cmd->add_flag("--json", report.json, "print one JSON object on stdout instead of the text (for scripts)");
}

}  // namespace remapdp::cli
