// `remapdp inspect MODEL.rmap [--verify]`: the model configuration and the tensor table of a .rmap
// file, then the load-time model check a Policy runs; --verify also checks every checksum.
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "remapdp/io/model_spec.hpp"
#include "remapdp/io/weights.hpp"

namespace remapdp::cli {
namespace {

struct InspectOptions {
  std::string model;
  bool verify = false;
};

std::string megabytes(std::size_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f MB", static_cast<double>(bytes) / 1e6);
  return text;
}

void print_table(const io::Weights& weights) {
  std::size_t width = 4;
  for (const io::TensorView& t : weights.tensors()) width = std::max(width, t.name.size());
  std::printf("%-*s  %-5s  %-22s  %12s\n", static_cast<int>(width), "name", "dtype", "shape", "bytes");
  std::size_t params = 0;
  for (const io::TensorView& t : weights.tensors()) {
    std::printf("%-*s  %-5s  %-22s  %12zu\n", static_cast<int>(width), t.name.c_str(), io::dtype_name(t.dtype),
                io::shape_string(t.shape).c_str(), t.bytes);
    params += t.numel();
  }
  std::printf("%zu tensors, %zu parameters, %s stored (identical tensors once), file %s\n", weights.tensors().size(),
              params, megabytes(weights.stored_bytes()).c_str(), megabytes(weights.file_size()).c_str());
}

void inspect(const InspectOptions& options) {
  const io::Weights weights = io::Weights::open(options.model);
  std::cout << weights.metadata().dump(2) << "\n";
  print_table(weights);
  std::fflush(stdout);
  io::check_model_tensors(weights);
  std::cout << "model check: every tensor the configuration implies is present, with its shape\n";
  if (options.verify) {
    weights.verify_checksums();
    std::cout << "checksums: all " << weights.tensors().size() << " tensors verified\n";
  }
}

}  // namespace

void add_inspect_command(CLI::App& app) {
  auto options = std::make_shared<InspectOptions>();
  CLI::App* command = app.add_subcommand("inspect", "Print a .rmap model's configuration and tensor table");
  command->add_option("model", options->model, "Model file (.rmap)")->required();
  command->add_flag("--verify", options->verify, "Also verify every tensor's checksum (reads the whole file)");
  command->callback([options] { inspect(*options); });
}

}  // namespace remapdp::cli
