// SPDX-License-Identifier: Apache-2.0
#include "world.h"

#include <cmath>
#include <cstring>

namespace db::sim {

double World::ground_z(double x_m, double y_m) const
{
	(void)y_m;
	switch (kind) {
	case WorldKind::Pool: {
		double u = (x_m - pool_start_x_m) / pool_length_m;
		u = u < 0 ? 0 : u > 1 ? 1 : u;
		return -(shallow_depth_m + u * (deep_depth_m - shallow_depth_m));
	}
	case WorldKind::OpenWater:
		return -depth_m;
	case WorldKind::Beach: {
		double z = beach_slope * (x_m - shoreline_x_m);
		return z < -depth_m ? -depth_m : z;
	}
	}
	return -depth_m;
}

bool World::inside(double x_m, double y_m) const
{
	if (kind != WorldKind::Pool)
		return true;
	return x_m >= pool_start_x_m && x_m <= pool_start_x_m + pool_length_m &&
	       std::fabs(y_m) <= 0.5 * pool_width_m;
}

void World::flow(double t_s, const double p[3], double out[3]) const
{
	if (p[2] > 0) {
		out[0] = out[1] = out[2] = 0;
		return;
	}
	double s = 0;
	if (water.surge_amplitude_m_s > 0 && water.surge_period_s > 0) {
		const double k = 2 * M_PI / water.surge_wavelength_m;
		s = water.surge_amplitude_m_s * std::exp(k * p[2]) *
		    std::sin(2 * M_PI * t_s / water.surge_period_s);
	}
	for (int i = 0; i < 3; i++)
		out[i] = water.current_m_s[i] + s * water.surge_dir[i];
}

const char *world_kind_name(WorldKind k)
{
	switch (k) {
	case WorldKind::Pool: return "pool";
	case WorldKind::OpenWater: return "open_water";
	case WorldKind::Beach: return "beach";
	}
	return "?";
}

bool world_kind_parse(const char *text, WorldKind &out)
{
	static const WorldKind all[] = {WorldKind::Pool, WorldKind::OpenWater, WorldKind::Beach};
	for (WorldKind k : all)
		if (!std::strcmp(text, world_kind_name(k))) {
			out = k;
			return true;
		}
	return false;
}

} // namespace db::sim
