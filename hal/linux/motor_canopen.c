/* SPDX-License-Identifier: Apache-2.0 */
/* hal_motor over the CANopen master (see motor_canopen.h). */
#include "motor_canopen.h"

#include <errno.h>
#include <math.h>

static int cm_enable(struct hal_motor *mo, unsigned leg)
{
	struct canopen_master *m = mo->priv;
	if (leg >= HAL_MOTOR_LEGS || leg >= m->cfg.n_nodes)
		return -EINVAL;
	return canopen_master_enable(m, leg);
}

static int cm_disable(struct hal_motor *mo, unsigned leg)
{
	struct canopen_master *m = mo->priv;
	if (leg >= HAL_MOTOR_LEGS || leg >= m->cfg.n_nodes)
		return -EINVAL;
	return canopen_master_disable(m, leg);
}

static int cm_command(struct hal_motor *mo, unsigned leg, const struct hal_motor_cmd *cmd)
{
	struct canopen_master *m = mo->priv;
	if (leg >= HAL_MOTOR_LEGS || leg >= m->cfg.n_nodes || !isfinite(cmd->angle_rad) ||
	    !isfinite(cmd->velocity_ff_rad_s) || !(cmd->torque_limit_n_m >= 0))
		return -EINVAL;
	return canopen_master_set_target(m, leg, cmd->angle_rad, cmd->velocity_ff_rad_s, cmd->torque_limit_n_m);
}

static int cm_read(struct hal_motor *mo, unsigned leg, struct hal_motor_state *st)
{
	struct canopen_master *m = mo->priv;
	if (leg >= HAL_MOTOR_LEGS || leg >= m->cfg.n_nodes)
		return -EINVAL;
	struct canopen_drive_state d;
	int rc = canopen_master_get(m, leg, &d);
	if (rc)
		return rc;
	st->angle_rad = d.angle_rad;
	st->velocity_rad_s = d.velocity_rad_s;
	st->current_a = d.current_a;
	st->temperature_c = d.temperature_c;
	st->timestamp_us = d.timestamp_us;
	if (d.fault)
		st->status = HAL_MOTOR_FAULT;
	else if (d.state == CIA402_OPERATION_ENABLED) /* what the drive says, not what we asked */
		st->status = HAL_MOTOR_ENABLED;
	else
		st->status = HAL_MOTOR_DISABLED;
	return 0;
}

const struct hal_motor_ops canopen_motor_ops = {
	.enable = cm_enable,
	.disable = cm_disable,
	.command = cm_command,
	.read = cm_read,
};

void motor_canopen_open(struct hal_motor *out, struct canopen_master *master)
{
	out->ops = &canopen_motor_ops;
	out->priv = master;
}
