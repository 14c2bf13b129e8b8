// The camera model: intrinsics, poses and axis conventions, and the published look-at view.
#include <cmath>

#include <gtest/gtest.h>

#include "remapdp/geometry/camera.hpp"

namespace remapdp::geometry {
namespace {

const PinholeIntrinsics kIntrinsics640x480{500, 400, 319.5, 239.5, 640, 480};

TEST(PinholeIntrinsics, BackProjectionInvertsProjection) {
  const Eigen::Vector3d p = kIntrinsics640x480.back_project(100.25, 37.5, 1.7);
  EXPECT_NEAR(p.x(), (100.25 - 319.5) * 1.7 / 500, 1e-15);
  EXPECT_NEAR(p.y(), (37.5 - 239.5) * 1.7 / 400, 1e-15);
  const Eigen::Vector2d pixel = kIntrinsics640x480.project(p);
  EXPECT_NEAR(pixel.x(), 100.25, 1e-12);
  EXPECT_NEAR(pixel.y(), 37.5, 1e-12);
}

TEST(PinholeIntrinsics, RoundTripsThroughTheMatrixK) {
  const PinholeIntrinsics back = PinholeIntrinsics::from_matrix(kIntrinsics640x480.matrix(), 640, 480);
  EXPECT_EQ(back.fx, 500);
  EXPECT_EQ(back.fy, 400);
  EXPECT_EQ(back.cx, 319.5);
  EXPECT_EQ(back.cy, 239.5);
}

TEST(PinholeIntrinsics, ValidationRejectsNonPositiveFocalLength) {
  PinholeIntrinsics bad = kIntrinsics640x480;
  bad.fx = 0;
  EXPECT_THROW(bad.validate("cam"), Error);
  EXPECT_NO_THROW(kIntrinsics640x480.validate("cam"));
}

TEST(Pose, OpenGlCameraLooksDownItsNegativeZ) {
  // An OpenGL camera at (0, 0, 2) with identity rotation looks towards world -z.
  Eigen::Isometry3d gl = Eigen::Isometry3d::Identity();
  gl.translation() = Eigen::Vector3d(0, 0, 2);
  const Eigen::Isometry3d cv = world_from_camera_opencv(gl, AxisConvention::kOpenGL);
  // One metre in front of the camera (OpenCV z = 1) and 0.5 m "down" the image (OpenCV y = 0.5).
  const Eigen::Vector3d world = cv * Eigen::Vector3d(0, 0.5, 1);
  EXPECT_TRUE(world.isApprox(Eigen::Vector3d(0, -0.5, 1)));
  EXPECT_TRUE(world_from_camera_opencv(gl, AxisConvention::kOpenCV).isApprox(gl));
}

TEST(Pose, RigidInverseComposesToIdentity) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(0.3, -1.2, 2.5);
  EXPECT_TRUE((rigid_inverse(pose) * pose).matrix().isApprox(Eigen::Matrix4d::Identity(), 1e-14));
}

TEST(Pose, RequireRigidRejectsScaleNonFiniteAndBadLastRow) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  EXPECT_NO_THROW(require_rigid(m, "pose"));
  m(0, 0) = 2;
  EXPECT_THROW(require_rigid(m, "pose"), Error);
  m = Eigen::Matrix4d::Identity();
  m(1, 3) = std::nan("");
  EXPECT_THROW(require_rigid(m, "pose"), Error);
  m = Eigen::Matrix4d::Identity();
  m(3, 0) = 1;
  EXPECT_THROW(require_rigid(m, "pose"), Error);
  m = Eigen::Matrix4d::Identity();
  m(2, 2) = -1;  // a reflection
  EXPECT_THROW(require_rigid(m, "pose"), Error);
}

TEST(LookAtPose, TargetProjectsToThePrincipalPointWithWorldUpUpTheImage) {
  const Eigen::Isometry3d pose = look_at_pose({1, -1, 2}, {0, 0, 0.5}, {0, 0, 1});
  const Eigen::Isometry3d camera_from_world = rigid_inverse(pose);
  const Eigen::Vector2d centre = kIntrinsics640x480.project(camera_from_world * Eigen::Vector3d(0, 0, 0.5));
  EXPECT_NEAR(centre.x(), kIntrinsics640x480.cx, 1e-9);
  EXPECT_NEAR(centre.y(), kIntrinsics640x480.cy, 1e-9);
  const Eigen::Vector2d above = kIntrinsics640x480.project(camera_from_world * Eigen::Vector3d(0, 0, 0.6));
  EXPECT_LT(above.y(), kIntrinsics640x480.cy);  // higher in the world is higher in the image (smaller row)
}

TEST(VirtualCamera, BuildsAnOrthonormalFrameFromLookAt) {
  const VirtualCamera c =
      VirtualCamera::look_at({-0.032, -0.6, 1.55}, {-0.032, 0.15, 0.55}, {0, 0.8, 0.6}, 37, 224, 224);
  EXPECT_NEAR(c.forward.dot(c.right), 0, 1e-15);
  EXPECT_NEAR(c.forward.dot(c.up), 0, 1e-15);
  EXPECT_NEAR(c.right.norm(), 1, 1e-15);
  EXPECT_TRUE(c.forward.isApprox(Eigen::Vector3d(0, 0.6, -0.8), 1e-15));
  EXPECT_TRUE(c.right.isApprox(Eigen::Vector3d(1, 0, 0), 1e-15));
  EXPECT_TRUE(c.up.isApprox(Eigen::Vector3d(0, 0.8, 0.6), 1e-15));
}

TEST(VirtualCamera, ImagePlaneSpansTheVerticalFieldOfViewAndTheAspectRatio) {
  const VirtualCamera c = VirtualCamera::look_at({0, 0, 0}, {0, 0, 1}, {0, -1, 0}, 90, 200, 100);
  EXPECT_NEAR(c.vmax, 1.0, 1e-15);
  EXPECT_EQ(c.vmin, -c.vmax);
  EXPECT_NEAR(c.umax, 2.0, 1e-15);
  EXPECT_EQ(c.umin, -c.umax);
}

TEST(VirtualCamera, LookAtPointMapsToTheImageCentreAndTheFovEdgeToTheBorder) {
  const VirtualCamera c = VirtualCamera::look_at({0, 0, 0}, {0, 0, 1}, {0, -1, 0}, 90, 201, 101);
  const Eigen::Vector2d centre = c.pixel(c.to_camera({0, 0, 1}));
  EXPECT_NEAR(centre.x(), 100, 1e-12);
  EXPECT_NEAR(centre.y(), 50, 1e-12);
  // up' = -world y here: a point 45 degrees up the view lands on row 0; one at u = umax on the last column.
  EXPECT_NEAR(c.pixel(c.to_camera({0, -1, 1})).y(), 0, 1e-12);
  EXPECT_NEAR(c.pixel(c.to_camera({c.umax, 0, 1})).x(), 200, 1e-12);
}

TEST(VirtualCamera, FallsBackToUpYWhenUpIsParallelToTheViewingDirection) {
  const VirtualCamera c = VirtualCamera::look_at({0, 0, 2}, {0, 0, 0}, {0, 0, 1}, 37, 64, 64);
  // forward (0, 0, -1) x (0, 1, 0) = (1, 0, 0)
  EXPECT_TRUE(c.right.isApprox(Eigen::Vector3d(1, 0, 0), 1e-15));
  EXPECT_TRUE(c.up.isApprox(Eigen::Vector3d(0, 1, 0), 1e-15));
}

TEST(VirtualCamera, RejectsDegenerateInput) {
  EXPECT_THROW(VirtualCamera::look_at({0, 0, 0}, {0, 0, 0}, {0, 0, 1}, 37, 64, 64), Error);
  EXPECT_THROW(VirtualCamera::look_at({0, 0, 0}, {0, 0, 1}, {0, 1, 0}, 0, 64, 64), Error);
  EXPECT_THROW(VirtualCamera::look_at({0, 0, 0}, {0, 0, 1}, {0, 1, 0}, 37, 1, 64), Error);
}

}  // namespace
}  // namespace remapdp::geometry
