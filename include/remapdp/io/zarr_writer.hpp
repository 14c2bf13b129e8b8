// Writing zarr v2 arrays in a directory store, as zarr-python 2.x lays them out with
// compressor=None: raw little-endian chunks in C order, chunked along the first axis only, so that
// io/zarr.hpp, zarr-python and diffusion_policy's ReplayBuffer read them. Needs no libblosc.
//
//   io::write_zarr_group("train.zarr");
//   io::ZarrArrayWriter<float> states("train.zarr/state", {4}, 64);   // rows of 4 floats, 64 a chunk
//   states.append(row.data(), 1);                                      // as many rows as come
//   states.close();                                                    // last chunk and .zarray
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "remapdp/core/error.hpp"
#include "remapdp/io/npy.hpp"

namespace remapdp::io {

namespace detail {

inline void write_zarr_json(const std::string& path, const nlohmann::json& json) {
  std::ofstream out(path);
  out << json.dump(4) << "\n";
  require(out.good(), path, ": cannot write");
}

}  // namespace detail

// Makes `directory` (and its parents) a zarr v2 group: a .zgroup with zarr_format 2.
inline void write_zarr_group(const std::string& directory) {
  std::filesystem::create_directories(directory);
  detail::write_zarr_json(directory + "/.zgroup", {{"zarr_format", 2}});
}

// One array of T (uint8_t, int32_t, int64_t, float or double) whose rows arrive one batch at a
// time; its length is known at close(). Rows are C-order blocks of row_shape; a chunk holds
// chunk_rows rows, the last one padded with zeros as zarr stores edge chunks.
template <typename T>
class ZarrArrayWriter {
 public:
  ZarrArrayWriter(std::string directory, std::vector<std::size_t> row_shape, std::size_t chunk_rows)
      : directory_(std::move(directory)), row_shape_(std::move(row_shape)), chunk_rows_(chunk_rows) {
    require(chunk_rows_ > 0, directory_, ": chunk_rows must be positive");
    row_size_ = 1;
    for (std::size_t extent : row_shape_) {
      require(extent > 0, directory_, ": row shape ", shape_text(row_shape_), " has an empty axis");
      row_size_ *= extent;
    }
    require(row_size_ * chunk_rows_ <= (std::size_t{1} << 31) / sizeof(T), directory_, ": a chunk of ", chunk_rows_,
            " rows of shape ", shape_text(row_shape_), " is 2 GiB or more");
    std::filesystem::create_directories(directory_);
    pending_.reserve(row_size_ * chunk_rows_);
  }

  // Appends `count` rows, C order, from rows[count * row_size()].
  void append(const T* rows, std::size_t count) {
    require(!closed_, directory_, ": append after close");
    for (std::size_t r = 0; r < count; ++r) {
      pending_.insert(pending_.end(), rows + r * row_size_, rows + (r + 1) * row_size_);
      if (pending_.size() == row_size_ * chunk_rows_) flush_chunk();
    }
    rows_ += count;
  }
  void append(const std::vector<T>& rows) {
    require(rows.size() % row_size_ == 0, directory_, ": ", rows.size(), " values are not whole rows of ", row_size_);
    append(rows.data(), rows.size() / row_size_);
  }

  // Writes the last, partial chunk and the .zarray; the array is then complete.
  void close() {
    require(!closed_, directory_, ": closed twice");
    if (!pending_.empty()) {
      pending_.resize(row_size_ * chunk_rows_, T{0});
      flush_chunk();
    }
    std::vector<std::size_t> shape{rows_}, chunks{chunk_rows_};
    shape.insert(shape.end(), row_shape_.begin(), row_shape_.end());
    chunks.insert(chunks.end(), row_shape_.begin(), row_shape_.end());
    const nlohmann::json fill = std::is_floating_point<T>::value ? nlohmann::json(0.0) : nlohmann::json(0);
    detail::write_zarr_json(directory_ + "/.zarray", {{"chunks", chunks},
                                                      {"compressor", nullptr},
                                                      {"dimension_separator", "."},
                                                      {"dtype", npy_descr<T>()},
                                                      {"fill_value", fill},
                                                      {"filters", nullptr},
                                                      {"order", "C"},
                                                      {"shape", shape},
                                                      {"zarr_format", 2}});
    closed_ = true;
  }

  std::size_t rows() const { return rows_; }
  std::size_t row_size() const { return row_size_; }

 private:
  // Chunk k of an array chunked along axis 0 only is key "k.0.0..." (one 0 per further axis).
  void flush_chunk() {
    std::string key = std::to_string(chunks_written_++);
    for (std::size_t d = 0; d < row_shape_.size(); ++d) key += ".0";
    const std::string path = directory_ + "/" + key;
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(pending_.data()), std::streamsize(pending_.size() * sizeof(T)));
    require(out.good(), path, ": cannot write chunk");
    pending_.clear();
  }

  std::string directory_;
  std::vector<std::size_t> row_shape_;
  std::size_t chunk_rows_ = 0, row_size_ = 0, rows_ = 0, chunks_written_ = 0;
  std::vector<T> pending_;  // rows of the chunk being filled
  bool closed_ = false;
};

}  // namespace remapdp::io
