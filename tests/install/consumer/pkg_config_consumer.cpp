// A host project built with `pkg-config --cflags --libs remapdp` instead of CMake: the version
// header, and a virtual camera that sees the point it looks at in its image centre.
#include <cmath>
#include <cstdio>

#include <remapdp/geometry/camera.hpp>
#include <remapdp/version.hpp>

int main() {
  static_assert(REMAPDP_VERSION >= REMAPDP_MAKE_VERSION(0, 1, 0), "remapdp/version.hpp names the version");
  const Eigen::Vector3d eye(0, -0.6, 1.5), target(0, 0.1, 0.5);
  const auto camera = remapdp::geometry::VirtualCamera::look_at(eye, target, {0, 0, 1}, 45, 65, 49);
  const Eigen::Vector2d centre = camera.pixel(camera.to_camera(target));
  const bool ok = std::abs(centre.x() - 32) < 1e-9 && std::abs(centre.y() - 24) < 1e-9;
  std::printf("remapdp %s: target seen at (%g, %g)%s\n", remapdp::kVersion, centre.x(), centre.y(),
              ok ? "" : ", not at the image centre (32, 24)");
  return ok ? 0 : 1;
}
