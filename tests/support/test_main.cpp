// The test programs' main. GoogleTest's own exits 0 when tests were skipped; this one exits
// REMAPDP_TEST_SKIP_EXIT_CODE when at least one selected test skipped and none failed, so that
// CTest (SKIP_RETURN_CODE, cmake/RemapdpTesting.cmake) reports the test as skipped, not passed.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

int main(int argc, char** argv) {
  ::testing::InitGoogleMock(&argc, argv);
  const int status = RUN_ALL_TESTS();
  if (status == 0 && ::testing::UnitTest::GetInstance()->skipped_test_count() > 0) return REMAPDP_TEST_SKIP_EXIT_CODE;
  return status;
}
