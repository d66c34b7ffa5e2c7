// SPDX-License-Identifier: Apache-2.0
//
// The diver's path and the card schedule (sim/scene.h).  Heading rule: during the leg from
// waypoint i to i + 1 the diver faces waypoint i's yaw_deg if it is given, else the direction of
// horizontal travel; a leg without horizontal travel keeps the heading of the one before.  Before
// the first waypoint the diver holds the first waypoint's pose, after the last the last one's.
#include "scene.h"

#include <cmath>

namespace db::sim {

namespace {

// Heading of leg i (from path[i] to path[i + 1]), or of the latest leg before it with
// horizontal travel; 0 when there is none.
double leg_heading(const std::vector<DiverWaypoint> &p, size_t i)
{
	for (size_t k = i + 1; k-- > 0;) {
		if (!std::isnan(p[k].yaw_deg))
			return p[k].yaw_deg * M_PI / 180;
		if (k + 1 < p.size()) {
			const double dx = p[k + 1].pos_m[0] - p[k].pos_m[0];
			const double dy = p[k + 1].pos_m[1] - p[k].pos_m[1];
			if (dx * dx + dy * dy > 1e-12)
				return std::atan2(dy, dx);
		}
	}
	// Nothing behind: the first leg with travel ahead.
	for (size_t k = i + 1; k + 1 < p.size(); k++) {
		const double dx = p[k + 1].pos_m[0] - p[k].pos_m[0];
		const double dy = p[k + 1].pos_m[1] - p[k].pos_m[1];
		if (dx * dx + dy * dy > 1e-12)
			return std::atan2(dy, dx);
	}
	return 0;
}

} // namespace

DiverPose diver_pose(const DiverSpec &d, double t_s)
{
	DiverPose out{};
	out.kick_phase_rad = 2 * M_PI * d.kick_hz * t_s;
	const std::vector<DiverWaypoint> &p = d.path;
	if (p.empty())
		return out;
	if (p.size() == 1 || t_s <= p.front().t_s) {
		for (int i = 0; i < 3; i++)
			out.pos_m[i] = p.front().pos_m[i];
		out.yaw_rad = leg_heading(p, 0);
		return out;
	}
	if (t_s >= p.back().t_s) {
		for (int i = 0; i < 3; i++)
			out.pos_m[i] = p.back().pos_m[i];
		out.yaw_rad = leg_heading(p, p.size() - 1);
		return out;
	}
	size_t i = 0;
	while (i + 2 < p.size() && t_s >= p[i + 1].t_s)
		i++;
	const double dt = p[i + 1].t_s - p[i].t_s;
	const double u = dt > 0 ? (t_s - p[i].t_s) / dt : 1;
	double len2 = 0;
	for (int k = 0; k < 3; k++) {
		const double step = p[i + 1].pos_m[k] - p[i].pos_m[k];
		out.pos_m[k] = p[i].pos_m[k] + u * step;
		len2 += step * step;
	}
	out.speed_m_s = dt > 0 ? std::sqrt(len2) / dt : 0;
	out.yaw_rad = leg_heading(p, i);
	return out;
}

const CardShow *card_at(const Scene &s, double t_s)
{
	for (const CardShow &c : s.cards)
		if (t_s >= c.t_s && t_s < c.t_s + c.duration_s)
			return &c;
	return nullptr;
}

} // namespace db::sim
