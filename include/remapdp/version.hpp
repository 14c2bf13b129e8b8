// The SDK's version. CMake's project() reads it from here, so it is written in one place.
#pragma once

#define REMAPDP_VERSION_MAJOR 0
#define REMAPDP_VERSION_MINOR 1
#define REMAPDP_VERSION_PATCH 0
#define REMAPDP_VERSION_STRING "0.1.0"

// For `#if REMAPDP_VERSION >= REMAPDP_MAKE_VERSION(0, 2, 0)` in a host stack.
#define REMAPDP_MAKE_VERSION(major, minor, patch) ((major) * 10000 + (minor) * 100 + (patch))
#define REMAPDP_VERSION REMAPDP_MAKE_VERSION(REMAPDP_VERSION_MAJOR, REMAPDP_VERSION_MINOR, REMAPDP_VERSION_PATCH)

namespace remapdp {

inline constexpr const char* kVersion = REMAPDP_VERSION_STRING;

}  // namespace remapdp
