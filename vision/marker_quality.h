// SPDX-License-Identifier: Apache-2.0
//
// One quality rule for the square markers (ArUco and AprilTag), so that the dialog engine reads
// the same confidence from either family: each bit error costs a third, a marker under 20 px a
// side or with less than full_contrast grey levels between its black border and white margin is
// proportionally less sure.
#ifndef DB_VISION_MARKER_QUALITY_H
#define DB_VISION_MARKER_QUALITY_H

#include <algorithm>

namespace db::vision {

// tunable: the side (px) at which a square marker's quality stops growing with size.
constexpr double kMarkerFullSidePx = 20.0;

inline double square_marker_quality(int bit_errors, double side_px, double edge_contrast, double full_contrast)
{
	double q = std::max(0.0, 1.0 - bit_errors / 3.0);
	q *= std::min(1.0, side_px / kMarkerFullSidePx);
	q *= std::clamp(edge_contrast / full_contrast, 0.0, 1.0);
	return q;
}

} // namespace db::vision

#endif
