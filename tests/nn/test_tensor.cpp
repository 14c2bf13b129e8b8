// Tensor views wrap caller memory, Eigen matrices and cv::Mat without copying.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "remapdp/nn/tensor.hpp"

namespace remapdp::nn {
namespace {

TEST(Tensor, BlocksAndRowsAddressTheSameMemory) {
  std::vector<float> v(6 * 5);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = float(i);
  const MatrixRef m(v.data(), 6, 4, 5);  // row stride 5: one padding column
  const MatrixRef b = m.block(2, 3, 1, 2);
  EXPECT_EQ(b(0, 0), 11.0f);
  EXPECT_EQ(b(2, 1), 22.0f);
  EXPECT_EQ(m.middle_rows(5, 1).row(0), v.data() + 25);
  EXPECT_EQ(m.middle_cols(3, 1)(4, 0), 23.0f);
}

TEST(Tensor, WrapsCvMatWithItsRowStepAndRefusesOtherTypes) {
  cv::Mat big(4, 8, CV_32FC1, cv::Scalar(0));
  cv::Mat roi = big(cv::Rect(2, 1, 3, 2));
  const MatrixRef m = view(roi);
  EXPECT_EQ(m.rows, 2u);
  EXPECT_EQ(m.cols, 3u);
  EXPECT_EQ(m.stride, 8u);
  m(1, 2) = 7.0f;
  EXPECT_EQ(big.at<float>(2, 4), 7.0f);
  cv::Mat bytes(2, 2, CV_8UC1);
  EXPECT_THROW(view(bytes), Error);
}

TEST(Tensor, EigenMapsShareStorageBothWays) {
  RowMajorMatrixXf e = RowMajorMatrixXf::Zero(3, 4);
  view(e)(2, 1) = 5.0f;
  EXPECT_EQ(e(2, 1), 5.0f);
  Tensor t{3, 4};
  t.zero();
  as_eigen(t.matrix()).row(1).setConstant(2.0f);
  EXPECT_EQ(t.data()[4], 2.0f);
  EXPECT_EQ(t.data()[8], 0.0f);
}

TEST(Tensor, ReshapingWithinCapacityKeepsTheStorage) {
  Tensor t{257, 1152};
  const float* storage = t.data();
  t.reshape({16, 16});
  EXPECT_EQ(t.data(), storage);
  EXPECT_EQ(t.matrix().rows, 16u);
  EXPECT_EQ(t.numel(), 256u);
}

}  // namespace
}  // namespace remapdp::nn
