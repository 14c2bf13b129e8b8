// Weights: a validated, read-only, zero-copy view of a .rmap file (docs/format.md), and its writer.
//
// open() maps the file (or reads it) and checks everything that is cheap to check (header, regions, table,
// dtypes, shapes, lengths, alignment, overlaps); verify_checksums() reads every byte on request.
#pragma once

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <memory>
#include <numeric>
#include <string>
#include <tuple>
#include <unordered_map>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "remapdp/core/bf16.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/io/crc32.hpp"

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the .rmap reader assumes a little-endian host"
#endif

namespace remapdp::io {

enum class DType : std::uint32_t { kF32 = 0, kBF16 = 1, kF16 = 2 };

inline constexpr char kRmapMagic[8] = {'\x89', 'R', 'M', 'A', 'P', '\r', '\n', '\x1a'};
inline constexpr std::uint32_t kRmapVersion = 1;
inline constexpr std::size_t kRmapAlignment = 64;
inline constexpr std::size_t kRmapHeaderSize = 64;
inline constexpr std::size_t kRmapMaxDims = 8;

inline bool is_known_dtype(std::uint32_t code) { return code <= static_cast<std::uint32_t>(DType::kF16); }

inline const char* dtype_name(DType dtype) {
  switch (dtype) {
    case DType::kF32: return "f32";
    case DType::kBF16: return "bf16";
    case DType::kF16: return "f16";
  }
  return "unknown";
}

inline std::size_t dtype_size(DType dtype) { return dtype == DType::kF32 ? 4 : 2; }

inline std::string shape_string(const std::vector<std::int64_t>& shape) {
  std::string out = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) out += (i ? ", " : "") + std::to_string(shape[i]);
  return out + "]";
}

// IEEE half -> float, exact (every f16 value is a float).
inline float f16_to_float(std::uint16_t h) {
  const std::uint32_t sign = std::uint32_t{h & 0x8000u} << 16;
  std::uint32_t exponent = (h >> 10) & 0x1fu;
  std::uint32_t mantissa = h & 0x3ffu;
  std::uint32_t bits;
  if (exponent == 0x1f) {
    bits = sign | 0x7f800000u | (mantissa << 13);
  } else if (exponent != 0) {
    bits = sign | ((exponent + 112) << 23) | (mantissa << 13);
  } else if (mantissa == 0) {
    bits = sign;
  } else {  // subnormal: normalise the mantissa
    exponent = 113;
    while ((mantissa & 0x400u) == 0) {
      mantissa <<= 1;
      --exponent;
    }
    bits = sign | (exponent << 23) | ((mantissa & 0x3ffu) << 13);
  }
  float out;
  std::memcpy(&out, &bits, sizeof out);
  return out;
}

struct TensorView {  // zero-copy view into the mapped file
  std::string name;
  DType dtype = DType::kF32;
  std::vector<std::int64_t> shape;
  const std::byte* data = nullptr;
  std::uint64_t offset = 0;  // from the start of the data region; shared by identical tensors
  std::size_t bytes = 0;
  std::uint32_t checksum = 0;  // CRC-32 of the bytes

  std::size_t numel() const {
    return std::accumulate(shape.begin(), shape.end(), std::size_t{1},
                           [](std::size_t a, std::int64_t d) { return a * static_cast<std::size_t>(d); });
  }
  const float* f32() const {
    require_dtype(DType::kF32);
    return reinterpret_cast<const float*>(data);
  }
  const std::uint16_t* bf16() const {
    require_dtype(DType::kBF16);
    return reinterpret_cast<const std::uint16_t*>(data);
  }
  const std::uint16_t* f16() const {
    require_dtype(DType::kF16);
    return reinterpret_cast<const std::uint16_t*>(data);
  }
  // Any dtype, widened exactly to float32 (for load-time packing).
  std::vector<float> to_f32() const {
    std::vector<float> out(numel());
    if (dtype == DType::kF32) {
      std::memcpy(out.data(), data, out.size() * sizeof(float));
    } else {
      const auto* half = reinterpret_cast<const std::uint16_t*>(data);
      for (std::size_t i = 0; i < out.size(); ++i) {
        out[i] = dtype == DType::kBF16 ? bf16_to_float(half[i]) : f16_to_float(half[i]);
      }
    }
    return out;
  }

 private:
  void require_dtype(DType wanted) const {
    require(dtype == wanted, "tensor '", name, "' is stored as ", dtype_name(dtype), ", expected ",
            dtype_name(wanted));
  }
};

namespace detail {

// The bytes of a file, read-only: the file mapped, or its contents read into anonymous memory.
class FileBytes {
 public:
  FileBytes(const std::string& path, bool try_map) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    require(fd >= 0, path, ": cannot open .rmap file: ", std::strerror(errno));
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd);
      throw Error(path + ": not a regular file");
    }
    size_ = static_cast<std::size_t>(st.st_size);
    if (try_map && size_ > 0) {
      void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
      if (p != MAP_FAILED) {
        memory_ = p;
        file_mapped_ = true;
      }
    }
    try {
      if (memory_ == nullptr && size_ > 0) read_all(fd, path);
    } catch (...) {
      ::close(fd);
      throw;
    }
    ::close(fd);
  }
  FileBytes(const FileBytes&) = delete;
  FileBytes& operator=(const FileBytes&) = delete;
  ~FileBytes() {
    if (memory_ != nullptr) ::munmap(memory_, size_);
  }

  const std::byte* data() const { return static_cast<const std::byte*>(memory_); }
  std::size_t size() const { return size_; }
  bool mapped() const { return file_mapped_; }

  // Gives the resident pages wholly inside [bytes, bytes + n) back to the kernel. The bytes stay
  // readable: a mapped file's pages are read again from the file when touched. Read-in contents
  // have no such source and are kept.
  void release(const std::byte* bytes, std::size_t n) const {
    if (!file_mapped_ || n == 0) return;
    const auto page = static_cast<std::uintptr_t>(::sysconf(_SC_PAGESIZE));
    const auto begin = (reinterpret_cast<std::uintptr_t>(bytes) + page - 1) / page * page;
    const auto end = (reinterpret_cast<std::uintptr_t>(bytes) + n) / page * page;
    if (end > begin) ::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_DONTNEED);
  }

 private:
  // Page-aligned anonymous memory; huge pages where the kernel offers them cut first-touch faults 512x.
  void read_all(int fd, const std::string& path) {
    void* p = ::mmap(nullptr, size_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    require(p != MAP_FAILED, path, ": cannot allocate ", size_, " bytes to read the file into");
    memory_ = p;
#ifdef MADV_HUGEPAGE
    ::madvise(p, size_, MADV_HUGEPAGE);
#endif
    auto* out = static_cast<char*>(p);
    std::size_t done = 0;
    while (done < size_) {
      const ::ssize_t n = ::pread(fd, out + done, size_ - done, static_cast<off_t>(done));
      require(n > 0, path, ": read failed after ", done, " of ", size_, " bytes");
      done += static_cast<std::size_t>(n);
    }
    ::mprotect(p, size_, PROT_READ);
  }

  void* memory_ = nullptr;
  std::size_t size_ = 0;
  bool file_mapped_ = false;
};

// Bounds-checked little-endian reads from one region of the file.
class Cursor {
 public:
  Cursor(const std::byte* begin, std::size_t size, std::string what)
      : p_(begin), left_(size), what_(std::move(what)) {}
  template <typename T>
  T read() {
    T value;
    take(&value, sizeof value);
    return value;
  }
  std::string read_string(std::size_t length) {
    std::string s(length, '\0');
    take(s.data(), length);
    return s;
  }
  std::size_t left() const { return left_; }

 private:
  void take(void* out, std::size_t n) {
    require(n <= left_, what_, " ends inside an entry");
    std::memcpy(out, p_, n);
    p_ += n;
    left_ -= n;
  }
  const std::byte* p_;
  std::size_t left_;
  std::string what_;
};

struct RmapHeader {
  char magic[8];
  std::uint32_t version;
  std::uint32_t tensor_count;
  std::uint64_t metadata_offset, metadata_size;
  std::uint64_t table_offset, table_size;
  std::uint64_t data_offset, data_size;
};
static_assert(sizeof(RmapHeader) == kRmapHeaderSize, "the .rmap header is 64 bytes");

}  // namespace detail

class Weights {
 public:
  enum class Load { kMap, kRead };  // kRead: copy the file into memory instead of mapping it

  // Maps `path` read-only (falls back to reading it) and validates everything but the checksums.
  static Weights open(const std::string& path, Load load = Load::kMap) {
    Weights w;
    w.path_ = path;
    w.file_ = std::make_shared<const detail::FileBytes>(path, load == Load::kMap);
    const detail::RmapHeader header = w.parse_header();
    w.parse_metadata(header);
    w.parse_table(header);
    w.check_overlaps();
    return w;
  }

  const std::string& path() const { return path_; }
  bool mapped() const { return file_->mapped(); }
  std::size_t file_size() const { return file_->size(); }
  const nlohmann::json& metadata() const { return metadata_; }
  // metadata()["model"], docs/model-config.md.
  const nlohmann::json& model_config() const {
    const auto it = metadata_.find("model");
    require(it != metadata_.end() && it->is_object(), path_, ": metadata has no \"model\" object");
    return *it;
  }

  bool contains(const std::string& name) const { return index_.count(name) != 0; }
  const TensorView& tensor(const std::string& name) const {
    const auto it = index_.find(name);
    require(it != index_.end(), path_, ": no tensor named '", name, "'");
    return tensors_[it->second];
  }
  const TensorView& tensor(const std::string& name, const std::vector<std::int64_t>& shape) const {
    const TensorView& t = tensor(name);
    require(t.shape == shape, path_, ": tensor '", name, "' has shape ", shape_string(t.shape), ", expected ",
            shape_string(shape));
    return t;
  }
  const std::vector<TensorView>& tensors() const { return tensors_; }

  // Once a tensor is packed elsewhere its file pages need not stay resident (see FileBytes::release);
  // the view stays valid.
  void release(const TensorView& t) const { file_->release(t.data, t.bytes); }

  // Whether the tensors named `a`.* and `b`.* are the same stored tensors, suffix for suffix (the
  // frozen copies of one network that the writer stored once).
  bool same_storage(const std::string& a, const std::string& b) const {
    const auto storage = [&](const std::string& prefix) {
      std::vector<std::tuple<std::string, std::uint64_t, DType, std::vector<std::int64_t>>> suffixes;
      for (const TensorView& t : tensors_) {
        if (t.name.compare(0, prefix.size() + 1, prefix + ".") == 0)
          suffixes.emplace_back(t.name.substr(prefix.size()), t.offset, t.dtype, t.shape);
      }
      std::sort(suffixes.begin(), suffixes.end());
      return suffixes;
    };
    const auto first = storage(a);
    return !first.empty() && first == storage(b);
  }

  // Reads every stored byte once (shared tensors once); throws naming the first bad tensor.
  void verify_checksums() const {
    const TensorView* previous = nullptr;
    for (std::size_t i : by_offset_) {
      const TensorView& t = tensors_[i];
      if (previous != nullptr && previous->offset == t.offset) continue;
      const std::uint32_t actual = crc32(t.data, t.bytes);
      require(actual == t.checksum, path_, ": tensor '", t.name, "' fails its checksum (stored ", hex(t.checksum),
              ", computed ", hex(actual), "): the file is corrupt");
      previous = &t;
    }
  }

  // Bytes of tensor data actually stored (identical tensors counted once).
  std::size_t stored_bytes() const {
    std::size_t total = 0;
    const TensorView* previous = nullptr;
    for (std::size_t i : by_offset_) {
      if (previous == nullptr || previous->offset != tensors_[i].offset) total += tensors_[i].bytes;
      previous = &tensors_[i];
    }
    return total;
  }

 private:
  Weights() = default;

  static std::string hex(std::uint32_t v) {
    static const char kDigits[] = "0123456789abcdef";
    std::string s = "0x00000000";
    for (int i = 9; i >= 2; --i, v >>= 4) s[static_cast<std::size_t>(i)] = kDigits[v & 0xfu];
    return s;
  }

  detail::RmapHeader parse_header() const {
    const std::size_t size = file_->size();
    require(size >= kRmapHeaderSize, path_, ": truncated .rmap file: ", size, " bytes, the header alone needs ",
            kRmapHeaderSize);
    detail::RmapHeader h;
    std::memcpy(&h, file_->data(), sizeof h);
    require(std::memcmp(h.magic, kRmapMagic, sizeof h.magic) == 0, path_, ": not a .rmap file (bad magic)");
    require(h.version == kRmapVersion, path_, ": unsupported .rmap version ", h.version, " (this reader reads version ",
            kRmapVersion, ")");
    for (const std::uint64_t field : {h.metadata_offset, h.metadata_size, h.table_offset, h.table_size,
                                      h.data_offset, h.data_size}) {
      require(field <= size, path_, ": truncated .rmap file: ", size, " bytes, the header points at byte ", field);
    }
    const std::uint64_t end = h.data_offset + h.data_size;
    require(end <= size, path_, ": truncated .rmap file: ", size, " bytes, the header promises ", end);
    require(end == size, path_, ": ", size - end, " bytes of unexpected data after the tensor data");
    require(h.metadata_offset >= kRmapHeaderSize && h.metadata_offset + h.metadata_size <= h.table_offset &&
                h.table_offset + h.table_size <= h.data_offset,
            path_, ": .rmap regions out of order (metadata at ", h.metadata_offset, "+", h.metadata_size,
            ", table at ", h.table_offset, "+", h.table_size, ", data at ", h.data_offset, ")");
    require(h.data_offset % kRmapAlignment == 0, path_, ": data region at ", h.data_offset, " is not ",
            kRmapAlignment, "-byte aligned");
    return h;
  }

  void parse_metadata(const detail::RmapHeader& h) {
    const char* text = reinterpret_cast<const char*>(file_->data() + h.metadata_offset);
    try {
      metadata_ = nlohmann::json::parse(text, text + h.metadata_size);
    } catch (const nlohmann::json::exception& e) {
      throw Error(path_ + ": metadata block is not valid JSON: " + e.what());
    }
    require(metadata_.is_object(), path_, ": metadata block is not a JSON object");
  }

  void parse_table(const detail::RmapHeader& h) {
    detail::Cursor cursor(file_->data() + h.table_offset, h.table_size, path_ + ": tensor table");
    const std::byte* data = file_->data() + h.data_offset;
    require(h.tensor_count <= h.table_size / 32, path_, ": header claims ", h.tensor_count,
            " tensors, more than a table of ", h.table_size, " bytes can hold");
    tensors_.reserve(h.tensor_count);
    for (std::uint32_t i = 0; i < h.tensor_count; ++i) {
      TensorView t;
      const std::string entry = path_ + ": tensor table entry " + std::to_string(i);
      const auto name_length = cursor.read<std::uint32_t>();
      require(name_length > 0 && name_length <= cursor.left(), entry, " has a name of ", name_length,
              " bytes, more than the table holds (or empty)");
      t.name = cursor.read_string(name_length);
      const std::string what = path_ + ": tensor '" + t.name + "'";
      const auto dtype = cursor.read<std::uint32_t>();
      require(is_known_dtype(dtype), what, " has unknown dtype code ", dtype, " (0 f32, 1 bf16, 2 f16)");
      t.dtype = static_cast<DType>(dtype);
      const auto ndim = cursor.read<std::uint32_t>();
      require(ndim <= kRmapMaxDims, what, " has ", ndim, " dimensions, at most ", kRmapMaxDims, " are allowed");
      std::uint64_t numel = 1;
      for (std::uint32_t d = 0; d < ndim; ++d) {
        const auto dim = cursor.read<std::int64_t>();
        require(dim >= 1 && dim <= (std::int64_t{1} << 40) && numel <= (std::uint64_t{1} << 40) / dim, what,
                " has an invalid or too large shape (dimension ", d, " is ", dim, ")");
        numel *= static_cast<std::uint64_t>(dim);
        t.shape.push_back(dim);
      }
      t.offset = cursor.read<std::uint64_t>();
      const auto bytes = cursor.read<std::uint64_t>();
      t.checksum = cursor.read<std::uint32_t>();
      const auto reserved = cursor.read<std::uint32_t>();
      require(reserved == 0, what, " has a non-zero reserved field");
      require(bytes == numel * dtype_size(t.dtype), what, " holds ", bytes, " bytes, but dtype ",
              dtype_name(t.dtype), " and shape ", shape_string(t.shape), " need ", numel * dtype_size(t.dtype));
      require(t.offset % kRmapAlignment == 0, what, " at data offset ", t.offset, " is not ", kRmapAlignment,
              "-byte aligned");
      require(t.offset <= h.data_size && bytes <= h.data_size - t.offset, what, " (data bytes ", t.offset, "..",
              t.offset + bytes, ") runs past the end of the data region (", h.data_size, " bytes)");
      t.bytes = static_cast<std::size_t>(bytes);
      t.data = data + t.offset;
      require(index_.emplace(t.name, tensors_.size()).second, what, " appears twice in the tensor table");
      tensors_.push_back(std::move(t));
    }
    require(cursor.left() == 0, path_, ": tensor table has ", cursor.left(), " bytes left after its ",
            h.tensor_count, " entries");
  }

  // Tensors may share bytes only when they are the same stored tensor (same offset and length).
  void check_overlaps() {
    by_offset_.resize(tensors_.size());
    std::iota(by_offset_.begin(), by_offset_.end(), std::size_t{0});
    std::sort(by_offset_.begin(), by_offset_.end(), [&](std::size_t a, std::size_t b) {
      const TensorView& x = tensors_[a];
      const TensorView& y = tensors_[b];
      return std::make_pair(x.offset, x.bytes) < std::make_pair(y.offset, y.bytes);
    });
    for (std::size_t k = 1; k < by_offset_.size(); ++k) {
      const TensorView& a = tensors_[by_offset_[k - 1]];
      const TensorView& b = tensors_[by_offset_[k]];
      if (a.offset == b.offset && a.bytes == b.bytes) {
        require(a.checksum == b.checksum, path_, ": tensors '", a.name, "' and '", b.name,
                "' share their bytes but not their checksum");
        continue;
      }
      require(b.offset >= a.offset + a.bytes, path_, ": tensors '", a.name, "' (data bytes ", a.offset, "..",
              a.offset + a.bytes, ") and '", b.name, "' (", b.offset, "..", b.offset + b.bytes,
              ") overlap; only identical tensors may share bytes");
    }
  }

  std::string path_;
  std::shared_ptr<const detail::FileBytes> file_;  // shared: views stay valid in copies of Weights
  nlohmann::json metadata_;
  std::vector<TensorView> tensors_;  // in table order
  std::unordered_map<std::string, std::size_t> index_;
  std::vector<std::size_t> by_offset_;
};

// Builds a .rmap file in memory and writes it; identical tensors (dtype and bytes) are stored once.
class WeightsWriter {
 public:
  void set_metadata(nlohmann::json metadata) { metadata_ = std::move(metadata); }

  // Copies numel(shape) elements of `dtype` from `data`.
  void add(const std::string& name, DType dtype, std::vector<std::int64_t> shape, const void* data) {
    require(!name.empty(), "WeightsWriter: tensor names must not be empty");
    require(shape.size() <= kRmapMaxDims, "WeightsWriter: tensor '", name, "' has too many dimensions");
    for (const Entry& e : entries_) require(e.name != name, "WeightsWriter: tensor '", name, "' added twice");
    std::size_t numel = 1;
    for (std::int64_t d : shape) {
      require(d >= 1, "WeightsWriter: tensor '", name, "' has dimension ", d, ", expected >= 1");
      numel *= static_cast<std::size_t>(d);
    }
    const std::size_t bytes = numel * dtype_size(dtype);
    const auto* begin = static_cast<const std::byte*>(data);
    const std::uint32_t checksum = crc32(begin, bytes);
    std::size_t blob = 0;
    while (blob < blobs_.size() && !(blobs_[blob].dtype == dtype && blobs_[blob].checksum == checksum &&
                                     blobs_[blob].bytes.size() == bytes &&
                                     std::memcmp(blobs_[blob].bytes.data(), begin, bytes) == 0)) {
      ++blob;
    }
    if (blob == blobs_.size()) blobs_.push_back({dtype, checksum, std::vector<std::byte>(begin, begin + bytes)});
    entries_.push_back({name, dtype, std::move(shape), blob});
  }

  void write(const std::string& path) const {
    const std::string meta = metadata_.dump();
    std::vector<std::uint64_t> blob_offsets;
    std::uint64_t data_size = 0;
    for (const Blob& b : blobs_) {
      blob_offsets.push_back(data_size);
      data_size += padded(b.bytes.size());
    }
    std::string table;
    for (const Entry& e : entries_) {
      const Blob& b = blobs_[e.blob];
      put(table, static_cast<std::uint32_t>(e.name.size()));
      table += e.name;
      put(table, static_cast<std::uint32_t>(e.dtype));
      put(table, static_cast<std::uint32_t>(e.shape.size()));
      for (std::int64_t d : e.shape) put(table, d);
      put(table, blob_offsets[e.blob]);
      put(table, static_cast<std::uint64_t>(b.bytes.size()));
      put(table, b.checksum);
      put(table, std::uint32_t{0});
    }
    detail::RmapHeader h{};
    std::memcpy(h.magic, kRmapMagic, sizeof h.magic);
    h.version = kRmapVersion;
    h.tensor_count = static_cast<std::uint32_t>(entries_.size());
    h.metadata_offset = kRmapHeaderSize;
    h.metadata_size = meta.size();
    h.table_offset = h.metadata_offset + h.metadata_size;
    h.table_size = table.size();
    h.data_offset = padded(h.table_offset + h.table_size);
    h.data_size = data_size;

    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    require(out.good(), path, ": cannot write .rmap file");
    out.write(reinterpret_cast<const char*>(&h), sizeof h);
    out << meta << table;
    const std::string zeros(kRmapAlignment, '\0');
    out.write(zeros.data(), static_cast<std::streamsize>(h.data_offset - (h.table_offset + h.table_size)));
    for (const Blob& b : blobs_) {
      out.write(reinterpret_cast<const char*>(b.bytes.data()), static_cast<std::streamsize>(b.bytes.size()));
      out.write(zeros.data(), static_cast<std::streamsize>(padded(b.bytes.size()) - b.bytes.size()));
    }
    out.close();
    require(!out.fail(), path, ": failed writing .rmap file");
  }

 private:
  struct Blob {
    DType dtype;
    std::uint32_t checksum;
    std::vector<std::byte> bytes;
  };
  struct Entry {
    std::string name;
    DType dtype;
    std::vector<std::int64_t> shape;
    std::size_t blob;
  };

  static std::uint64_t padded(std::uint64_t n) { return (n + kRmapAlignment - 1) / kRmapAlignment * kRmapAlignment; }
  template <typename T>
  static void put(std::string& out, T value) {
    out.append(reinterpret_cast<const char*>(&value), sizeof value);
  }

  nlohmann::json metadata_ = nlohmann::json::object();
  std::vector<Blob> blobs_;
  std::vector<Entry> entries_;
};

}  // namespace remapdp::io
