// How a Reprojector renders: splat size, channel order, and what becomes of points out of view.
#pragma once

#include "remapdp/geometry/rgbd_frame.hpp"

namespace remapdp::geometry {

// What happens to points whose rounded pixel falls outside the image.
enum class OutOfView {
  kClampToBorder,  // published (QUIRK): moved to the nearest border pixel
  kDiscard,        // dropped
};

struct ReprojectionOptions {
  int point_size = 2;  // splat half-width r = point_size / 2
  ChannelOrder channel_order = ChannelOrder::kRgb;
  OutOfView out_of_view = OutOfView::kClampToBorder;
};

}  // namespace remapdp::geometry
