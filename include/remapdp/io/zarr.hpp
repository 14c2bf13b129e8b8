// zarr v2 arrays in a directory store, as zarr-python 2.x writes them (diffusion_policy's
// ReplayBuffer datasets): little-endian |u1 <f4 <f8 <i4 <i8, C order, no filters, chunks stored raw
// or blosc-compressed, missing chunks read as fill_value.
//
// Needs libblosc (Debian libblosc-dev): link the CMake target remapdp::zarr, not only remapdp::remapdp.
//
//   const io::ZarrArray states = io::ZarrArray::open("train.zarr/data/state");
//   std::vector<float> rows = states.read_rows<float>(10, 12);   // rows 10 and 11, C order
#pragma once

#include <blosc.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "remapdp/core/error.hpp"
#include "remapdp/io/npy.hpp"

namespace remapdp::io {

namespace detail {

inline nlohmann::json read_zarr_json(const std::string& path, const std::string& expectation) {
  std::ifstream in(path);
  require(in.good(), path, ": missing (", expectation, ")");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error(path + ": not valid JSON: " + e.what());
  }
}

// A .zarray's fill_value as one element's little-endian bytes; empty when it is null.
inline std::vector<std::uint8_t> zarr_fill_bytes(const nlohmann::json& fill, const std::string& dtype,
                                                 const std::string& what) {
  if (fill.is_null()) return {};
  double value = 0;
  if (fill.is_string()) {
    const std::string text = fill.get<std::string>();
    require(text == "NaN" || text == "Infinity" || text == "-Infinity", what, ": fill_value '", text,
            "' is not a number");
    value = text == "NaN" ? std::numeric_limits<double>::quiet_NaN()
                          : (text[0] == '-' ? -1.0 : 1.0) * std::numeric_limits<double>::infinity();
  } else {
    require(fill.is_number() || fill.is_boolean(), what, ": fill_value must be a number or null");
    value = fill.get<double>();
  }
  require(dtype[1] == 'f' || std::isfinite(value), what, ": fill_value of an integer array must be finite");
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(dtype[2] - '0'));
  const auto store = [&](auto typed) { std::memcpy(bytes.data(), &typed, sizeof typed); };
  if (dtype == "<f4") store(static_cast<float>(value));
  else if (dtype == "<f8") store(value);
  else if (dtype == "|u1") store(static_cast<std::uint8_t>(value));
  else if (dtype == "<i4") store(static_cast<std::int32_t>(value));
  else store(fill.is_number_integer() ? fill.get<std::int64_t>() : static_cast<std::int64_t>(value));
  return bytes;
}

}  // namespace detail

// Throws unless `directory` is a zarr v2 group (holds a .zgroup with zarr_format 2).
inline void require_zarr_group(const std::string& directory) {
  const std::string path = directory + "/.zgroup";
  const nlohmann::json group = detail::read_zarr_json(path, "a zarr v2 group has a .zgroup");
  require(group.value("zarr_format", 0) == 2, path, ": expected zarr_format 2");
}

class ZarrArray {
 public:
  // Reads and checks DIRECTORY/.zarray; chunks are read only when rows are.
  static ZarrArray open(const std::string& directory) {
    ZarrArray a;
    a.directory_ = directory;
    const std::string what = directory + "/.zarray";
    const nlohmann::json meta = detail::read_zarr_json(what, "a zarr v2 array has a .zarray");
    try {
      require(meta.at("zarr_format").get<int>() == 2, what, ": expected zarr_format 2");
      a.dtype_ = meta.at("dtype").is_string() ? meta.at("dtype").get<std::string>() : "a structured dtype";
      static const char* const kSupported[] = {"|u1", "<f4", "<f8", "<i4", "<i8"};
      require(std::find(std::begin(kSupported), std::end(kSupported), a.dtype_) != std::end(kSupported), what,
              ": unsupported dtype '", a.dtype_, "' (expected |u1, <f4, <f8, <i4 or <i8)");
      a.item_size_ = static_cast<std::size_t>(a.dtype_[2] - '0');
      const std::string order = meta.at("order").get<std::string>();
      require(order == "C", what, ": unsupported order '", order, "' (expected C)");
      require(meta.at("filters").is_null(), what, ": unsupported filters ", meta.at("filters").dump(),
              " (expected null)");
      const nlohmann::json& compressor = meta.at("compressor");
      require(compressor.is_null() || compressor.value("id", "") == "blosc", what, ": unsupported compressor ",
              compressor.dump(), " (expected null or blosc)");
      a.blosc_ = !compressor.is_null();
      a.shape_ = meta.at("shape").get<std::vector<std::size_t>>();
      a.chunks_ = meta.at("chunks").get<std::vector<std::size_t>>();
      const std::string separator = meta.value("dimension_separator", ".");
      require(separator == "." || separator == "/", what, ": dimension_separator must be '.' or '/', got '",
              separator, "'");
      a.separator_ = separator[0];
      a.fill_ = detail::zarr_fill_bytes(meta.at("fill_value"), a.dtype_, what);
    } catch (const nlohmann::json::exception& e) {
      throw Error(what + ": " + e.what());
    }
    require(!a.shape_.empty(), what, ": a 0-d array has no rows");
    require(a.chunks_.size() == a.shape_.size(), what, ": chunks ", shape_text(a.chunks_),
            " do not match shape ", shape_text(a.shape_));
    a.chunk_bytes_ = a.item_size_;
    for (std::size_t c : a.chunks_) {
      require(c > 0 && c <= (std::size_t{1} << 31) / a.chunk_bytes_, what, ": chunks ",
              shape_text(a.chunks_), " must be positive and under 2 GiB");
      a.chunk_bytes_ *= c;
    }
    a.row_size_ = 1;
    for (std::size_t d = 1; d < a.shape_.size(); ++d) a.row_size_ *= a.shape_[d];
    return a;
  }

  const std::string& path() const { return directory_; }
  const std::string& dtype() const { return dtype_; }  // as .npy names it: "|u1", "<f4", ...
  const std::vector<std::size_t>& shape() const { return shape_; }
  const std::vector<std::size_t>& chunks() const { return chunks_; }
  std::size_t rows() const { return shape_[0]; }
  std::size_t row_size() const { return row_size_; }  // elements per row: shape[1] * ... * shape[n-1]

  // Rows [begin, end) along axis 0 into out[(end - begin) * row_size()], C order; T must be the dtype.
  template <typename T>
  void read_rows(std::size_t begin, std::size_t end, T* out) const {
    require(dtype_ == npy_descr<T>(), directory_, ": holds ", dtype_, ", read as ", npy_descr<T>());
    read_bytes(begin, end, reinterpret_cast<std::uint8_t*>(out));
  }
  template <typename T>
  std::vector<T> read_rows(std::size_t begin, std::size_t end) const {
    require(begin <= end, directory_, ": rows [", begin, ", ", end, ") are reversed");
    std::vector<T> out((end - begin) * row_size_);
    read_rows(begin, end, out.data());
    return out;
  }
  // Row `row` as numpy's array[row] holds it: shape[1:], this array's dtype.
  NpyArray read_row(std::size_t row) const {
    NpyArray a;
    a.descr = dtype_;
    a.shape.assign(shape_.begin() + 1, shape_.end());
    a.bytes.resize(row_size_ * item_size_);
    read_bytes(row, row + 1, a.bytes.data());
    return a;
  }

 private:
  void read_bytes(std::size_t begin, std::size_t end, std::uint8_t* out) const {
    require(begin <= end && end <= rows(), directory_, ": rows [", begin, ", ", end, ") are outside its ", rows(),
            " rows");
    if (begin == end) return;
    std::vector<std::size_t> chunk(shape_.size(), 0);  // the chunk grid index being copied
    for (chunk[0] = begin / chunks_[0]; chunk[0] * chunks_[0] < end; ++chunk[0]) {
      for (;;) {
        copy_chunk(chunk, begin, end, out);
        std::size_t d = shape_.size() - 1;  // next chunk along axes 1..n-1, last axis fastest
        while (d > 0 && ++chunk[d] * chunks_[d] >= shape_[d]) chunk[d--] = 0;
        if (d == 0) break;
      }
    }
  }

  std::string chunk_path(const std::vector<std::size_t>& chunk) const {
    std::string path = directory_ + "/";
    for (std::size_t d = 0; d < chunk.size(); ++d) {
      path += (d ? std::string(1, separator_) : "") + std::to_string(chunk[d]);
    }
    return path;
  }

  // The decoded chunk, chunk_bytes_ long (edge chunks are stored whole, padded).
  const std::vector<std::uint8_t>& load_chunk(const std::vector<std::size_t>& chunk) const {
    if (cached_ == chunk) return decoded_;
    cached_.clear();
    const std::string path = chunk_path(chunk);
    decoded_.resize(chunk_bytes_);
    std::ifstream in(path, std::ios::binary);
    if (!in.good()) {
      require(!std::filesystem::exists(path), path, ": cannot read chunk");
      require(!fill_.empty(), path, ": chunk is missing and the array's fill_value is null");
      for (std::size_t i = 0; i < chunk_bytes_; i += item_size_) std::memcpy(&decoded_[i], fill_.data(), item_size_);
    } else {
      const std::vector<std::uint8_t> stored((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      if (blosc_) {
        decompress(stored, path);
      } else {
        require(stored.size() == chunk_bytes_, path, ": chunk holds ", stored.size(), " bytes, a chunk of shape ",
                shape_text(chunks_), " ", dtype_, " needs ", chunk_bytes_);
        decoded_ = stored;
      }
    }
    cached_ = chunk;
    return decoded_;
  }

  void decompress(const std::vector<std::uint8_t>& stored, const std::string& path) const {
    require(stored.size() >= BLOSC_MIN_HEADER_LENGTH, path, ": blosc chunk of ", stored.size(),
            " bytes is shorter than blosc's ", BLOSC_MIN_HEADER_LENGTH, "-byte header");
    std::size_t nbytes = 0, cbytes = 0, blocksize = 0;
    blosc_cbuffer_sizes(stored.data(), &nbytes, &cbytes, &blocksize);
    require(cbytes == stored.size(), path, ": blosc header says ", cbytes, " compressed bytes, the file holds ",
            stored.size(), " (truncated or corrupt)");
    require(nbytes == chunk_bytes_, path, ": blosc chunk decompresses to ", nbytes, " bytes, a chunk of shape ",
            shape_text(chunks_), " ", dtype_, " needs ", chunk_bytes_);
    std::size_t validated = 0;
    require(blosc_cbuffer_validate(stored.data(), stored.size(), &validated) == 0 && validated == chunk_bytes_, path,
            ": corrupt blosc data (header fails validation)");
    const int written = blosc_decompress_ctx(stored.data(), decoded_.data(), decoded_.size(), 1);
    require(written >= 0 && static_cast<std::size_t>(written) == chunk_bytes_, path,
            ": corrupt blosc data (decompression returned ", written, ")");
  }

  // Copies the part of chunk `chunk` inside rows [begin, end) into out (rows from `begin`, C order).
  void copy_chunk(const std::vector<std::size_t>& chunk, std::size_t begin, std::size_t end, std::uint8_t* out) const {
    const std::size_t n = shape_.size();
    std::vector<std::size_t> lo(n), hi(n), chunk_stride(n), out_stride(n);
    for (std::size_t d = 0; d < n; ++d) {
      lo[d] = chunk[d] * chunks_[d];
      hi[d] = std::min(lo[d] + chunks_[d], shape_[d]);
    }
    lo[0] = std::max(lo[0], begin);
    hi[0] = std::min(hi[0], end);
    chunk_stride[n - 1] = out_stride[n - 1] = item_size_;
    for (std::size_t d = n - 1; d > 0; --d) {
      chunk_stride[d - 1] = chunk_stride[d] * chunks_[d];
      out_stride[d - 1] = out_stride[d] * shape_[d];
    }
    const std::vector<std::uint8_t>& data = load_chunk(chunk);
    const std::size_t run = (hi[n - 1] - lo[n - 1]) * item_size_;  // contiguous along the last axis
    std::vector<std::size_t> at = lo;
    for (;;) {
      std::size_t from = 0, to = 0;
      for (std::size_t d = 0; d < n; ++d) {
        from += (at[d] - chunk[d] * chunks_[d]) * chunk_stride[d];
        to += (at[d] - (d == 0 ? begin : 0)) * out_stride[d];
      }
      std::memcpy(out + to, data.data() + from, run);
      std::size_t d = n - 1;  // next run: advance axes n-2 .. 0
      while (d > 0 && ++at[d - 1] >= hi[d - 1]) {
        at[d - 1] = lo[d - 1];
        --d;
      }
      if (d == 0) break;
    }
  }

  std::string directory_, dtype_;
  std::vector<std::size_t> shape_, chunks_;
  std::vector<std::uint8_t> fill_;
  std::size_t item_size_ = 0, chunk_bytes_ = 0, row_size_ = 0;
  char separator_ = '.';
  bool blosc_ = false;
  mutable std::vector<std::size_t> cached_;  // the chunk decoded_ holds; empty when none
  mutable std::vector<std::uint8_t> decoded_;
};

}  // namespace remapdp::io
