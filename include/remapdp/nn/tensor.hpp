// Tensors of the network: a non-owning row-major matrix view (the currency of every kernel) and an
// owning, 64-byte aligned tensor whose storage is reused across calls.
//
// Activations are matrices of tokens x channels; images are (C, H, W) planes. Views wrap caller
// memory, Eigen matrices and cv::Mat without copying.
#pragma once

#include <cstddef>
#include <functional>
#include <initializer_list>
#include <numeric>
#include <type_traits>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "remapdp/core/aligned_buffer.hpp"
#include "remapdp/core/error.hpp"

namespace remapdp::nn {

// rows x cols, element (r, c) at data[r * stride + c]; T may be const.
template <typename T>
struct MatrixView {
  T* data = nullptr;
  std::size_t rows = 0;
  std::size_t cols = 0;
  std::size_t stride = 0;

  MatrixView() = default;
  MatrixView(T* d, std::size_t r, std::size_t c) : data(d), rows(r), cols(c), stride(c) {}
  MatrixView(T* d, std::size_t r, std::size_t c, std::size_t s) : data(d), rows(r), cols(c), stride(s) {}
  // A mutable view converts to a const one.
  template <typename U, typename = std::enable_if_t<std::is_same_v<const U, T> && !std::is_same_v<U, T>>>
  MatrixView(const MatrixView<U>& other) : data(other.data), rows(other.rows), cols(other.cols), stride(other.stride) {}

  T* row(std::size_t r) const { return data + r * stride; }
  T& operator()(std::size_t r, std::size_t c) const { return data[r * stride + c]; }
  // Rows [first, first + count) and columns [col, col + width): a view into the same memory.
  MatrixView block(std::size_t first, std::size_t count, std::size_t col, std::size_t width) const {
    return MatrixView(data + first * stride + col, count, width, stride);
  }
  MatrixView middle_rows(std::size_t first, std::size_t count) const { return block(first, count, 0, cols); }
  MatrixView middle_cols(std::size_t col, std::size_t width) const { return block(0, rows, col, width); }
};

using MatrixRef = MatrixView<float>;
using ConstMatrixRef = MatrixView<const float>;

using RowMajorMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using EigenMatrixMap = Eigen::Map<RowMajorMatrixXf, Eigen::Unaligned, Eigen::OuterStride<>>;
using ConstEigenMatrixMap = Eigen::Map<const RowMajorMatrixXf, Eigen::Unaligned, Eigen::OuterStride<>>;

inline MatrixRef view(RowMajorMatrixXf& m) {
  return MatrixRef(m.data(), static_cast<std::size_t>(m.rows()), static_cast<std::size_t>(m.cols()));
}
inline ConstMatrixRef view(const RowMajorMatrixXf& m) {
  return ConstMatrixRef(m.data(), static_cast<std::size_t>(m.rows()), static_cast<std::size_t>(m.cols()));
}
inline EigenMatrixMap as_eigen(MatrixRef m) {
  return EigenMatrixMap(m.data, static_cast<Eigen::Index>(m.rows), static_cast<Eigen::Index>(m.cols),
                        Eigen::OuterStride<>(static_cast<Eigen::Index>(m.stride)));
}
inline ConstEigenMatrixMap as_eigen(ConstMatrixRef m) {
  return ConstEigenMatrixMap(m.data, static_cast<Eigen::Index>(m.rows), static_cast<Eigen::Index>(m.cols),
                             Eigen::OuterStride<>(static_cast<Eigen::Index>(m.stride)));
}

// A single-channel CV_32F cv::Mat as a matrix view (rows x cols, its own row step).
inline MatrixRef view(cv::Mat& mat) {
  require(mat.type() == CV_32FC1, "cv::Mat: expected type CV_32FC1, got type ", mat.type());
  require(mat.step1() * sizeof(float) == mat.step[0], "cv::Mat: row step must be a whole number of floats");
  return MatrixRef(mat.ptr<float>(), static_cast<std::size_t>(mat.rows), static_cast<std::size_t>(mat.cols),
                   mat.step1());
}

// Owning tensor with a shape; the last axis is contiguous. Reshaping to a size that fits the
// current capacity never touches the heap, so a tensor sized at load time serves every call.
class Tensor {
 public:
  Tensor() = default;
  explicit Tensor(std::vector<std::size_t> shape) { reshape(std::move(shape)); }
  Tensor(std::initializer_list<std::size_t> shape) { reshape(std::vector<std::size_t>(shape)); }

  void reshape(std::vector<std::size_t> shape) {
    require(!shape.empty(), "Tensor: shape must have at least one axis");
    shape_ = std::move(shape);
    storage_.resize(numel());
  }
  const std::vector<std::size_t>& shape() const { return shape_; }
  std::size_t dim(std::size_t axis) const { return shape_.at(axis); }
  std::size_t numel() const {
    return std::accumulate(shape_.begin(), shape_.end(), std::size_t{1}, std::multiplies<>());
  }
  float* data() { return storage_.data(); }
  const float* data() const { return storage_.data(); }
  void zero() { storage_.zero(); }

  // All leading axes flattened into rows, the last axis as columns.
  MatrixRef matrix() { return MatrixRef(data(), numel() / shape_.back(), shape_.back()); }
  ConstMatrixRef matrix() const { return ConstMatrixRef(data(), numel() / shape_.back(), shape_.back()); }

 private:
  std::vector<std::size_t> shape_;
  AlignedBuffer<float> storage_;
};

}  // namespace remapdp::nn
