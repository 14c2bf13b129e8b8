// Opening a published-size .rmap (about 320 M stored parameters, the three DINOv2 copies merged) into
// a checked set of views, and what reading its bytes costs. The file is generated once in /tmp.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <cstring>
#include <functional>
#include <filesystem>
#include <string>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>

#include "remapdp/io/model_spec.hpp"
#include "remapdp/io/weights.hpp"
#include "bench_support.hpp"

namespace {

using remapdp::io::DType;
using remapdp::io::Weights;

const char* const kPath = "/tmp/remapdp_bench_published_f32.rmap";

// Distinct values per tensor, except that the three DINOv2 copies are equal (and so stored once).
void write_published_file() {
  const nlohmann::json model = remapdp::bench::published_model_config();
  remapdp::io::WeightsWriter writer;
  writer.set_metadata({{"format", "remapdp.rmap"}, {"model", model}});
  std::vector<float> values;
  std::unordered_map<std::string, std::size_t> ids;
  for (const auto& spec : remapdp::io::model_tensor_specs(model)) {
    std::size_t n = 1;
    for (std::int64_t d : spec.shape) n *= static_cast<std::size_t>(d);
    values.resize(n);
    std::string source = spec.name;  // the xz and yz DINOv2 copies take the xy copy's values
    for (const char* copy : {"map.xz_plane.", "map.yz_plane."}) {
      const std::size_t at = source.find(copy);
      if (at != std::string::npos) source.replace(at, std::strlen(copy), "map.xy_plane.");
    }
    const std::size_t seed = std::hash<std::string>{}(source);
    for (std::size_t i = 0; i < n; ++i) values[i] = static_cast<float>((seed + i) % 1000) * 1e-3f;
    values[0] = static_cast<float>(ids.emplace(source, ids.size()).first->second);  // no accidental twins
    writer.add(spec.name, DType::kF32, spec.shape, values.data());
  }
  writer.write(kPath);
}

const Weights& published_file() {
  static const Weights weights = [] {
    if (!std::filesystem::exists(kPath)) write_published_file();
    Weights w = Weights::open(kPath);
    remapdp::io::check_model_tensors(w);
    return w;
  }();
  return weights;
}

void report(benchmark::State& state, const Weights& w) {
  std::size_t params = 0;
  for (const auto& t : w.tensors()) params += t.numel();
  state.counters["tensors"] = static_cast<double>(w.tensors().size());
  state.counters["stored_MB"] = static_cast<double>(w.stored_bytes()) / 1e6;
  state.counters["params_M"] = static_cast<double>(params) / 1e6;
}

// The load path of a Policy: map, validate the file, check every tensor against the configuration.
void BM_WeightsOpenChecked(benchmark::State& state) {
  report(state, published_file());
  for (auto _ : state) {
    Weights w = Weights::open(kPath);
    remapdp::io::check_model_tensors(w);
    benchmark::DoNotOptimize(w.tensors().data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * published_file().tensors().size()));
}
BENCHMARK(BM_WeightsOpenChecked)->Unit(benchmark::kMillisecond);

// Mapping, then touching every page once, as load-time weight packing does (page cache warm).
void BM_WeightsOpenAndFaultIn(benchmark::State& state) {
  const std::size_t bytes = published_file().stored_bytes();
  for (auto _ : state) {
    Weights w = Weights::open(kPath);
    std::uint64_t sum = 0;
    for (const auto& t : w.tensors()) {
      for (std::size_t at = 0; at < t.bytes; at += 4096) sum += static_cast<std::uint8_t>(t.data[at]);
    }
    benchmark::DoNotOptimize(sum);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes));
}
BENCHMARK(BM_WeightsOpenAndFaultIn)->Unit(benchmark::kMillisecond);

// The plain-read fallback: the whole file copied into aligned memory (page cache warm).
void BM_WeightsOpenByReading(benchmark::State& state) {
  const std::size_t bytes = published_file().file_size();
  for (auto _ : state) {
    Weights w = Weights::open(kPath, Weights::Load::kRead);
    benchmark::DoNotOptimize(w.tensors().data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes));
}
BENCHMARK(BM_WeightsOpenByReading)->Unit(benchmark::kMillisecond);

// --verify: CRC-32 over every stored byte once.
void BM_WeightsVerifyChecksums(benchmark::State& state) {
  const Weights& w = published_file();
  for (auto _ : state) w.verify_checksums();
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * w.stored_bytes()));
}
BENCHMARK(BM_WeightsVerifyChecksums)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
