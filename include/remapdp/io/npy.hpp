// NumPy .npy files (format versions 1-3, C order, little-endian): the SDK's exchange format with
// Python for views, features, noise draws and actions.
#pragma once

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <numeric>
#include <string>
#include <type_traits>
#include <vector>

#include "remapdp/core/error.hpp"

namespace remapdp::io {

template <typename T>
constexpr const char* npy_descr() {
  if constexpr (std::is_same_v<T, float>) return "<f4";
  else if constexpr (std::is_same_v<T, double>) return "<f8";
  else if constexpr (std::is_same_v<T, std::uint8_t>) return "|u1";
  else if constexpr (std::is_same_v<T, std::uint16_t>) return "<u2";
  else if constexpr (std::is_same_v<T, std::int32_t>) return "<i4";
  else if constexpr (std::is_same_v<T, std::int64_t>) return "<i8";
  else static_assert(!sizeof(T), "unsupported .npy element type");
}

// A shape as numpy prints it, e.g. "(16, 14)", for error messages.
inline std::string shape_text(const std::vector<std::size_t>& shape) {
  std::string s = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + (shape.size() == 1 ? ",)" : ")");
}

struct NpyArray {
  std::string descr;               // e.g. "<f4"
  std::vector<std::size_t> shape;  // empty for a scalar
  std::vector<std::uint8_t> bytes;

  std::size_t element_count() const {
    return std::accumulate(shape.begin(), shape.end(), std::size_t{1}, std::multiplies<>());
  }
  // Typed access; throws unless the stored dtype is exactly T.
  template <typename T>
  const T* data(const std::string& what = "array") const {
    require(descr == npy_descr<T>(), what, ": expected dtype ", npy_descr<T>(), ", file has ", descr);
    return reinterpret_cast<const T*>(bytes.data());
  }
  template <typename T>
  std::vector<T> to_vector(const std::string& what = "array") const {
    const T* p = data<T>(what);
    return std::vector<T>(p, p + element_count());
  }
};

namespace detail {

inline std::size_t npy_item_size(const std::string& descr, const std::string& what) {
  static const char* const kKnown[] = {"<f4", "<f8", "|u1", "<u1", "<u2", "<i4", "<i8"};
  for (const char* known : kKnown) {
    if (descr == known) return static_cast<std::size_t>(descr[2] - '0');
  }
  throw Error(what + ": unsupported .npy dtype '" + descr + "'");
}

// Value of `key` in the header dict, e.g. 'descr': '<f4' -> <f4 (quotes stripped).
inline std::string npy_header_field(const std::string& header, const std::string& key,
                                    const std::string& what) {
  const std::size_t at = header.find("'" + key + "'");
  require(at != std::string::npos, what, ": .npy header has no '", key, "' field");
  std::size_t colon = header.find(':', at);
  require(colon != std::string::npos, what, ": malformed .npy header");
  std::size_t begin = header.find_first_not_of(' ', colon + 1);
  require(begin != std::string::npos, what, ": malformed .npy header");
  std::size_t end;
  if (header[begin] == '(') {
    end = header.find(')', begin);
    require(end != std::string::npos, what, ": malformed .npy shape");
    return header.substr(begin + 1, end - begin - 1);
  }
  if (header[begin] == '\'') {
    end = header.find('\'', begin + 1);
    require(end != std::string::npos, what, ": malformed .npy header");
    return header.substr(begin + 1, end - begin - 1);
  }
  end = header.find_first_of(",}", begin);
  require(end != std::string::npos, what, ": malformed .npy header");
  return header.substr(begin, end - begin);
}

inline std::vector<std::size_t> npy_parse_shape(const std::string& text, const std::string& what) {
  std::vector<std::size_t> shape;
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && (text[i] == ' ' || text[i] == ',')) ++i;
    if (i == text.size()) break;
    require(text[i] >= '0' && text[i] <= '9', what, ": malformed .npy shape '", text, "'");
    std::size_t value = 0;
    while (i < text.size() && text[i] >= '0' && text[i] <= '9') {
      require(value < (std::size_t{1} << 40), what, ": .npy dimension too large");
      value = value * 10 + static_cast<std::size_t>(text[i] - '0');
      ++i;
    }
    shape.push_back(value);
  }
  return shape;
}

}  // namespace detail

// Parses a whole .npy file held in memory; `what` names it in error messages.
inline NpyArray parse_npy(const std::uint8_t* data, std::size_t size, const std::string& what) {
  static const char kMagic[] = "\x93NUMPY";
  require(size >= 10 && std::memcmp(data, kMagic, 6) == 0, what, ": not a .npy file (bad magic)");
  const int major = data[6];
  require(major >= 1 && major <= 3, what, ": unsupported .npy version ", major);
  std::size_t header_len;
  std::size_t offset;
  if (major == 1) {
    header_len = data[8] | (std::size_t{data[9]} << 8);
    offset = 10;
  } else {
    require(size >= 12, what, ": truncated .npy header");
    header_len = data[8] | (std::size_t{data[9]} << 8) | (std::size_t{data[10]} << 16) |
                 (std::size_t{data[11]} << 24);
    offset = 12;
  }
  require(header_len <= size - offset, what, ": truncated .npy header");
  const std::string header(reinterpret_cast<const char*>(data + offset), header_len);
  NpyArray array;
  array.descr = detail::npy_header_field(header, "descr", what);
  require(detail::npy_header_field(header, "fortran_order", what) == "False", what,
          ": Fortran-order .npy arrays are not supported");
  array.shape = detail::npy_parse_shape(detail::npy_header_field(header, "shape", what), what);
  if (array.descr == "<u1") array.descr = "|u1";
  const std::size_t item = detail::npy_item_size(array.descr, what);
  std::size_t count = 1;
  for (std::size_t d : array.shape) {
    require(d == 0 || count <= (std::size_t{1} << 40) / d, what, ": .npy array too large");
    count *= d;
  }
  const std::size_t body = offset + header_len;
  require(size - body == count * item, what, ": .npy data holds ", size - body, " bytes, shape needs ",
          count * item);
  array.bytes.assign(data + body, data + size);
  return array;
}

inline NpyArray read_npy(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  require(in.good(), path, ": cannot open .npy file");
  std::vector<std::uint8_t> content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parse_npy(content.data(), content.size(), path);
}

template <typename T>
void write_npy(const std::string& path, const T* data, const std::vector<std::size_t>& shape) {
  std::string dims;
  for (std::size_t d : shape) dims += std::to_string(d) + ",";
  if (shape.size() > 1) dims.pop_back();
  std::string header = std::string("{'descr': '") + npy_descr<T>() + "', 'fortran_order': False, 'shape': (" +
                       dims + "), }";
  const std::size_t unpadded = 10 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header += '\n';
  std::ofstream out(path, std::ios::binary);
  require(out.good(), path, ": cannot write .npy file");
  const std::uint16_t len = static_cast<std::uint16_t>(header.size());
  out.write("\x93NUMPY\x01\x00", 8);
  const char len_bytes[2] = {static_cast<char>(len & 0xff), static_cast<char>(len >> 8)};
  out.write(len_bytes, 2);
  out << header;
  const std::size_t count = std::accumulate(shape.begin(), shape.end(), std::size_t{1}, std::multiplies<>());
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(count * sizeof(T)));
  require(out.good(), path, ": failed writing .npy file");
}

}  // namespace remapdp::io
