// LensDistortion: the "plumb_bob" lens model of OpenCV and ROS (Brown-Conrady: radial k1, k2, k3,
// tangential p1, p2), as a RealSense colour stream reports it in CameraInfo.d.
//
// On normalised coordinates (x, y) = (X / Z, Y / Z) of a camera point, r^2 = x^2 + y^2:
//   x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)
//   y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y
// and the pixel is (fx x_d + cx, fy y_d + cy). All coefficients zero is the pinhole camera.
#pragma once

#include <array>
#include <cmath>
#include <string>

#include "remapdp/core/error.hpp"

namespace remapdp::geometry {

// The name OpenCV, ROS and the SDK's JSON files give this model.
inline constexpr const char* kPlumbBobModel = "plumb_bob";

struct LensDistortion {
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;

  // From D = [k1, k2, p1, p2, k3], the order of OpenCV's distCoeffs and ROS's CameraInfo.d.
  static LensDistortion from_coefficients(const std::array<double, 5>& d) { return {d[0], d[1], d[2], d[3], d[4]}; }
  std::array<double, 5> coefficients() const { return {k1, k2, p1, p2, k3}; }

  bool is_zero() const { return k1 == 0 && k2 == 0 && p1 == 0 && p2 == 0 && k3 == 0; }

  // Throws unless every coefficient is finite; `what` names the camera.
  void validate(const std::string& what) const {
    for (double c : coefficients()) {
      require(std::isfinite(c), what, ": lens distortion coefficients [k1, k2, p1, p2, k3] must be finite");
    }
  }

  bool operator==(const LensDistortion& other) const { return coefficients() == other.coefficients(); }
  bool operator!=(const LensDistortion& other) const { return !(*this == other); }
};

}  // namespace remapdp::geometry
