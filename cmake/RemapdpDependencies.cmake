# The SDK's dependencies, all Debian packages (tools/bootstrap installs them).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Threads REQUIRED)

set(REMAPDP_DEPENDENCY_TARGETS Eigen3::Eigen opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d
    nlohmann_json::nlohmann_json Threads::Threads)

# geometry/scene.hpp loads meshes with assimp; only the remapdp::scene target links it.
find_package(assimp REQUIRED)

# io/zarr.hpp decompresses blosc chunks with Debian's libblosc; only the remapdp::zarr target links it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(BLOSC REQUIRED IMPORTED_TARGET blosc)
