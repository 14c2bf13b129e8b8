// The rig of the tabletop task's policies: three 84x84 views named as the published ones (xy from
// above, xz from the front, yz from the side) over a workspace holding the table's top and what
// moves above it. examples/data/sim/tabletop_rig.json is the same rig as a file.
#pragma once

#include "remapdp/geometry/rig.hpp"

namespace remapdp::sim {

inline geometry::Rig tabletop_rig() {
  geometry::Rig rig;
  rig.views = {{"xy", {0.0, -0.45, 1.5}, {0.0, -0.02, 0.74}, {0, 1, 0}},
               {"xz", {0.0, -1.0, 0.92}, {0.0, 0.0, 0.8}, {0, 0, 1}},
               {"yz", {1.0, -0.02, 0.92}, {0.0, -0.02, 0.8}, {0, 0, 1}}};
  rig.workspace = {{-0.45, -0.35, 0.73}, {0.45, 0.3, 1.1}};
  rig.voxel_size = 0.005;
  rig.fov_deg = 37;
  rig.width = rig.height = 84;
  rig.point_size = 1;
  rig.channel_order = geometry::ChannelOrder::kRgb;
  return rig;
}

}  // namespace remapdp::sim
