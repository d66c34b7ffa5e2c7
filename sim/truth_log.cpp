// SPDX-License-Identifier: Apache-2.0
#include "truth_log.h"

namespace db::sim {

void truth_log_header(FILE *f)
{
	std::fprintf(f, "t_s,x_m,y_m,z_m,qw,qx,qy,qz,vx_m_s,vy_m_s,vz_m_s");
	for (unsigned i = 0; i < DB_LEGS; i++)
		std::fprintf(f, ",leg_%s_rad", db_leg_name(i));
	for (unsigned i = 0; i < DB_LEGS; i++)
		std::fprintf(f, ",current_%s_a,temp_%s_c", db_leg_name(i), db_leg_name(i));
	std::fprintf(f, ",battery_v,submerged,hull_pressure_pa,hull_temp_c\n");
}

void truth_log_row(FILE *f, uint64_t t_us, const Physics &phys, const Sensors &sensors)
{
	BodyState b = phys.body();
	std::fprintf(f, "%.3f,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", t_us * 1e-6, b.pos_m[0],
		     b.pos_m[1], b.pos_m[2], b.quat_wxyz[0], b.quat_wxyz[1], b.quat_wxyz[2], b.quat_wxyz[3], b.vel_m_s[0],
		     b.vel_m_s[1], b.vel_m_s[2]);
	for (unsigned i = 0; i < DB_LEGS; i++)
		std::fprintf(f, ",%.17g", phys.leg(i).angle_rad);
	for (unsigned i = 0; i < DB_LEGS; i++) {
		LegState l = phys.leg(i);
		std::fprintf(f, ",%.17g,%.17g", l.current_a, l.temperature_c);
	}
	std::fprintf(f, ",%.17g,%.17g,%.17g,%.17g\n", sensors.battery_voltage(), phys.forces().submerged_fraction,
		     sensors.hull_air().pressure_pa(), sensors.hull_air().temperature_c());
}

} // namespace db::sim
