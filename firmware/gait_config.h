/* SPDX-License-Identifier: Apache-2.0 */
/* Gait and leg-control configuration (config/gait.ini), loaded with db_config (libinih). */
#ifndef FW_GAIT_CONFIG_H
#define FW_GAIT_CONFIG_H

#include "gait.h"
#include "leg.h"

#ifdef __cplusplus
extern "C" {
#endif

struct gait_settings {
	struct gait_config gait;
	struct leg_config leg;
};

#define GAIT_CONFIG_ERR_LEN 512

/*
 * Load and validate (each key's range, then gait_config_check and leg_config_check).
 * @retval 0
 * @retval -ENOENT cannot open path
 * @retval -EINVAL invalid; err (GAIT_CONFIG_ERR_LEN bytes) says file, line, key, what is expected
 */
int gait_config_load(const char *path, struct gait_settings *out, char *err);

#ifdef __cplusplus
}
#endif
#endif
