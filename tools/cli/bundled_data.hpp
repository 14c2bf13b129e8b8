// The data that ships with the tool: the source tree's examples/data when run from a build,
// else the copy installed beside the executable (share/remapdp), so a package unpacked anywhere
// finds its own.
#pragma once

#include <filesystem>
#include <string>

#include "remapdp/core/error.hpp"

namespace remapdp::cli {

// The first of the two folders that holds `marker`; the error names `command` and ends with `hint`.
inline std::string bundled_data_dir(const std::string& marker, const std::string& command,
                                    const std::string& hint) {
  const std::filesystem::path installed =
      std::filesystem::read_symlink("/proc/self/exe").parent_path() / REMAPDP_INSTALLED_DATA_FROM_BINDIR;
  for (const std::filesystem::path& dir : {std::filesystem::path(REMAPDP_SOURCE_DATA_DIR), installed}) {
    if (std::filesystem::exists(dir / marker)) return dir.lexically_normal().string();
  }
  throw Error(command + ": bundled data (" + marker + ") not found in " REMAPDP_SOURCE_DATA_DIR " or " +
              installed.lexically_normal().string() + hint);
}

}  // namespace remapdp::cli
