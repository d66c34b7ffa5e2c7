// SPDX-License-Identifier: Apache-2.0
//
// The air inside the sealed hull, one lumped node (config/sim-sensors.ini [hull]):
//
//   temperature: C dT/dt = P - (T - T_water) / R_water, integrated exactly for a heat P constant
//                over the step (time constant tau = R_water * C).  P is the electronics' constant
//                load, a fraction of the drives' copper loss (the motors sit inside the hull) and
//                any scripted extra heat (the hull_overheat fault).
//   pressure:    the ideal gas at constant volume, sealed at (p_seal, T_seal), plus gas released
//                inside (the hull_pressure fault, counted as pressure at T_seal in the full air
//                volume), compressed by the water that entered (the leak fault):
//                p = (p_seal + p_gas) * (T / T_seal) * V_air / (V_air - V_water), T in kelvin.
//
// The water that enters is at the air's temperature and carries no heat of its own, its weight
// is not given to the physics, and the hull never floods beyond kMaxFlooded of its air volume.
// Deterministic, no allocation.
#ifndef DB_SIM_HULL_H
#define DB_SIM_HULL_H

#include "sensor_config.h"

namespace db::sim {

class HullAir {
public:
	// Sealed at seal_pressure_pa and c.seal_temperature_c, which is where the run starts.
	HullAir(const HullConfig &c, double seal_pressure_pa);
	// Advance dt_s with heat_w into the air, the water at water_c outside, and water entering at
	// ingress_m3_s (>= 0).  Gas released inside is added with add_gas_pa.
	void step(double dt_s, double heat_w, double water_c, double ingress_m3_s);
	// Release gas: the pressure it would add at the seal temperature, no water in (>= 0).
	void add_gas_pa(double pa) { gas_pa_ += pa > 0 ? pa : 0; }

	double temperature_c() const { return temp_c_; }
	double pressure_pa() const;
	double water_m3() const { return water_m3_; }
	double seal_pressure_pa() const { return seal_pa_; }

	// The hull takes in water up to this fraction of its air volume.
	static constexpr double kMaxFlooded = 0.9;

private:
	HullConfig c_;
	double seal_pa_, temp_c_, gas_pa_ = 0, water_m3_ = 0;
};

} // namespace db::sim
#endif
