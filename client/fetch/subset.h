// Cutting downloaded GRIB messages to a bounding box with ecCodes (regular lat/lon grids), for
// sources without a server-side subset (ECMWF open data; NOAA files fetched by byte range).
#pragma once

#include <string>

#include "core/common/status.h"

namespace wxroute::fetch {

// Degrees; longitudes -180..360 (east may be below west across the antimeridian, e.g. 170,-170).
struct BoundingBox {
  double south = 0, west = 0, north = 0, east = 0;
};

// Each message of `bytes` (whole GRIB messages back to back) cut to the grid points inside
// `box`, re-encoded with the message's own packing. Refuses grids other than regular_ll, and a
// box that holds no grid point, naming the message (`what` names the download).
StatusOr<std::string> SubsetGribMessages(const std::string& bytes, const BoundingBox& box,
                                         const std::string& what);

}  // namespace wxroute::fetch
