// `remapdp inspect --model MODEL.rmap [--verify] [--json]`: the model configuration and the tensor
// table of a .rmap file, then the load-time model check a Policy runs; --verify also checks every
// checksum.
#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "remapdp/io/model_spec.hpp"
#include "remapdp/io/weights.hpp"
#include "report.hpp"

namespace remapdp::cli {
namespace {

struct InspectOptions {
  std::string model;
  bool verify = false;
  Report report;
};

std::string megabytes(std::size_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f MB", static_cast<double>(bytes) / 1e6);
  return text;
}

void report_table(const io::Weights& weights, Report& report) {
  std::size_t width = 4;
  for (const io::TensorView& t : weights.tensors()) width = std::max(width, t.name.size());
  report.text("%-*s  %-5s  %-22s  %12s\n", static_cast<int>(width), "name", "dtype", "shape", "bytes");
  std::size_t params = 0;
  nlohmann::json table = nlohmann::json::array();
  for (const io::TensorView& t : weights.tensors()) {
    report.text("%-*s  %-5s  %-22s  %12zu\n", static_cast<int>(width), t.name.c_str(), io::dtype_name(t.dtype),
                io::shape_string(t.shape).c_str(), t.bytes);
    table.push_back({{"name", t.name}, {"dtype", io::dtype_name(t.dtype)}, {"shape", t.shape}, {"bytes", t.bytes}});
    params += t.numel();
  }
  report.text("%zu tensors, %zu parameters, %s stored (identical tensors once), file %s\n", weights.tensors().size(),
              params, megabytes(weights.stored_bytes()).c_str(), megabytes(weights.file_size()).c_str());
  report.object["tensors"] = {{"count", weights.tensors().size()}, {"parameters", params},
                              {"stored_bytes", weights.stored_bytes()}, {"file_bytes", weights.file_size()},
                              {"table", table}};
}

void inspect(InspectOptions& options) {
  Report& report = options.report;
  const io::Weights weights = io::Weights::open(options.model);
  report.object["model"] = options.model;
  report.object["metadata"] = weights.metadata();
  report.text("%s\n", weights.metadata().dump(2).c_str());
  report_table(weights, report);
  io::check_model_tensors(weights);
  report.text("model check: every tensor the configuration implies is present, with its shape\n");
  report.object["model_check"] = "passed";
  report.object["checksums"] = "not checked (no --verify)";
  if (options.verify) {
    weights.verify_checksums();
    report.text("checksums: all %zu tensors verified\n", weights.tensors().size());
    report.object["checksums"] = "verified";
  }
  report.finish();
}

}  // namespace

void add_inspect_command(CLI::App& app) {
  auto options = std::make_shared<InspectOptions>();
  CLI::App* command = app.add_subcommand("inspect", "Print a .rmap model's configuration and tensor table");
  command->add_option("--model", options->model, "the policy (.rmap file)")->required();
  command->add_flag("--verify", options->verify, "also verify every tensor's checksum (reads the whole file)");
  add_json_flag(command, options->report);
  command->callback([options] { inspect(*options); });
}

}  // namespace remapdp::cli
