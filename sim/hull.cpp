// SPDX-License-Identifier: Apache-2.0
#include "hull.h"

#include <cmath>

namespace db::sim {

namespace {
constexpr double kZeroCelsiusK = 273.15;
}

HullAir::HullAir(const HullConfig &c, double seal_pressure_pa)
	: c_(c), seal_pa_(seal_pressure_pa), temp_c_(c.seal_temperature_c)
{
}

void HullAir::step(double dt_s, double heat_w, double water_c, double ingress_m3_s)
{
	if (!(dt_s > 0))
		return;
	const double steady_c = water_c + heat_w * c_.water_k_w;
	temp_c_ += (steady_c - temp_c_) * (1 - std::exp(-dt_s / (c_.water_k_w * c_.heat_capacity_j_k)));
	const double max_m3 = kMaxFlooded * c_.air_volume_l * 1e-3;
	water_m3_ += (ingress_m3_s > 0 ? ingress_m3_s : 0) * dt_s;
	if (water_m3_ > max_m3)
		water_m3_ = max_m3;
}

double HullAir::pressure_pa() const
{
	const double air_m3 = c_.air_volume_l * 1e-3;
	return (seal_pa_ + gas_pa_) * (temp_c_ + kZeroCelsiusK) / (c_.seal_temperature_c + kZeroCelsiusK) * air_m3 /
	       (air_m3 - water_m3_);
}

} // namespace db::sim
