/* SPDX-License-Identifier: Apache-2.0 */
#include "hull_ms5611.h"
#include "te_baro.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>


struct ms5611 {
	struct i2c_bus own;
	struct i2c_bus *io; /* &own, or the caller's */
	uint8_t addr;
	uint8_t osr_index;
	unsigned conv_us;
	uint64_t period_ns;
	uint16_t prom[8];
	struct hal_clock *clock;
	pthread_t thread;
	bool thread_started;
	atomic_bool stop;
	pthread_mutex_t mu;            /* guards shared: held by the worker for a few stores */
	struct hal_hull_sample shared; /* the worker's latest; seq 0 before the first */
	struct hal_hull_sample taken;  /* the loop's copy: returned again when the lock is busy */
	atomic_uint failing;
	_Atomic uint64_t conversions, bus_errors, bad_values;
};

unsigned ms5611_conversion_us(int osr)
{
	switch (osr) {
	case 256: return 600;
	case 512: return 1170;
	case 1024: return 2280;
	case 2048: return 4540;
	case 4096: return 9040;
	default: return 0;
	}
}

uint8_t ms5611_crc4(const uint16_t prom[8])
{
	uint16_t w[8];
	memcpy(w, prom, sizeof w);
	w[7] &= 0xFF00;
	unsigned rem = 0;
	for (int byte = 0; byte < 16; byte++) {
		rem ^= byte & 1 ? (unsigned)(w[byte >> 1] & 0xFF) : (unsigned)(w[byte >> 1] >> 8);
		for (int bit = 0; bit < 8; bit++)
			rem = (rem & 0x8000) ? ((rem << 1) ^ 0x3000) & 0xFFFF : (rem << 1) & 0xFFFF;
	}
	return (uint8_t)(rem >> 12);
}

bool ms5611_compute(const uint16_t c[8], uint32_t d1, uint32_t d2, double *pressure_pa, double *temperature_c)
{
	if (!d1 || !d2 || d1 >= 1u << 24 || d2 >= 1u << 24)
		return false;
	/* int64 arithmetic right shifts floor, as the datasheet's divisions do. */
	const int64_t dt = (int64_t)d2 - ((int64_t)c[5] << 8);
	const int64_t temp = 2000 + ((dt * c[6]) >> 23);
	int64_t off = ((int64_t)c[2] << 16) + (((int64_t)c[4] * dt) >> 7);
	int64_t sens = ((int64_t)c[1] << 15) + (((int64_t)c[3] * dt) >> 8);
	int64_t t2 = 0;
	if (temp < 2000) {
		const int64_t cold = (temp - 2000) * (temp - 2000);
		t2 = (dt * dt) >> 31;
		int64_t off2 = (5 * cold) >> 1, sens2 = (5 * cold) >> 2;
		if (temp < -1500) {
			const int64_t very = (temp + 1500) * (temp + 1500);
			off2 += 7 * very;
			sens2 += (11 * very) >> 1;
		}
		off -= off2;
		sens -= sens2;
	}
	*temperature_c = (double)(temp - t2) / 100.0;
	*pressure_pa = (double)(((((int64_t)d1 * sens) >> 21) - off) >> 15); /* 0.01 mbar = 1 Pa */
	return true;
}

/* One conversion of this chip's oversampling (te_baro.h). */
static int convert(struct ms5611 *s, uint8_t base, uint32_t *out)
{
	return te_baro_convert(s->io, s->addr, (uint8_t)(base + 2 * s->osr_index), s->conv_us, out);
}

static void *ms5611_worker(void *arg)
{
	struct ms5611 *s = arg;
	uint32_t seq = 0;
	while (!atomic_load(&s->stop)) {
		struct timespec t0;
		clock_gettime(CLOCK_MONOTONIC, &t0);
		uint32_t d1 = 0, d2 = 0;
		int rc = convert(s, MS5611_CMD_D1, &d1);
		if (!rc)
			rc = convert(s, MS5611_CMD_D2, &d2);
		struct hal_hull_sample h = {0};
		if (rc) {
			atomic_fetch_add(&s->bus_errors, 1);
			atomic_fetch_add(&s->failing, 1);
		} else if (!ms5611_compute(s->prom, d1, d2, &h.pressure_pa, &h.temperature_c)) {
			atomic_fetch_add(&s->bad_values, 1);
			atomic_fetch_add(&s->failing, 1);
		} else {
			(void)hal_clock_now(s->clock, &h.timestamp_us);
			if (++seq == 0) /* 0 means "none yet" */
				seq = 1;
			h.seq = seq;
			pthread_mutex_lock(&s->mu);
			s->shared = h;
			pthread_mutex_unlock(&s->mu);
			atomic_fetch_add(&s->conversions, 1);
			atomic_store(&s->failing, 0);
		}
		/* Sleep what is left of the period (relative: a stall does not cause a burst). */
		struct timespec t1;
		clock_gettime(CLOCK_MONOTONIC, &t1);
		int64_t used = (int64_t)(t1.tv_sec - t0.tv_sec) * 1000000000 + (t1.tv_nsec - t0.tv_nsec);
		if (used < (int64_t)s->period_ns)
			te_baro_sleep_us((unsigned)(((int64_t)s->period_ns - used) / 1000));
	}
	return NULL;
}

int ms5611_open(struct ms5611 **out, const struct ms5611_config *cfg, struct i2c_bus *bus,
		struct hal_clock *clock, char *err)
{
	*out = NULL;
	const int osr = cfg->osr ? cfg->osr : 4096;
	const double rate = cfg->rate_hz > 0 ? cfg->rate_hz : 10;
	const unsigned conv = ms5611_conversion_us(osr);
	if (!conv) {
		snprintf(err, 256, "MS5611: osr %d: expected 256, 512, 1024, 2048 or 4096", osr);
		return -EINVAL;
	}
	if (!(rate <= 1e6 / (2.0 * conv))) {
		snprintf(err, 256, "MS5611: rate %g Hz too high for osr %d (two conversions of %u us)", rate, osr, conv);
		return -EINVAL;
	}
	struct ms5611 *s = calloc(1, sizeof *s);
	if (!s) {
		snprintf(err, 256, "MS5611: out of memory");
		return -ENOMEM;
	}
	s->addr = cfg->addr ? cfg->addr : MS5611_ADDR;
	s->osr_index = (uint8_t)__builtin_ctz((unsigned)osr / 256u);
	s->conv_us = conv;
	s->period_ns = (uint64_t)llround(1e9 / rate);
	s->clock = clock;
	s->own.fd = -1;
	pthread_mutex_init(&s->mu, NULL);
	s->io = bus;
	if (!bus) {
		int rc = i2c_dev_open(&s->own, cfg->bus_path ? cfg->bus_path : "", err);
		if (rc) {
			ms5611_close(s);
			return rc;
		}
		s->io = &s->own;
	}
	int rc = te_baro_reset_read_prom(s->io, s->addr, s->prom, 8, "MS5611", err);
	if (rc) {
		ms5611_close(s);
		return rc;
	}
	const uint8_t stored = s->prom[7] & 0x0F, computed = ms5611_crc4(s->prom);
	if (stored != computed) {
		snprintf(err, 256, "MS5611: PROM CRC mismatch (stored 0x%x, computed 0x%x): not an MS5611, a bad "
			 "chip or a bus corrupting reads", stored, computed);
		ms5611_close(s);
		return -EIO;
	}
	if (pthread_create(&s->thread, NULL, ms5611_worker, s)) {
		snprintf(err, 256, "MS5611: cannot start its thread");
		ms5611_close(s);
		return -EAGAIN;
	}
	s->thread_started = true;
	*out = s;
	return 0;
}

void ms5611_close(struct ms5611 *s)
{
	if (!s)
		return;
	if (s->thread_started) {
		atomic_store(&s->stop, true);
		pthread_join(s->thread, NULL);
	}
	if (s->io == &s->own)
		i2c_dev_close(&s->own);
	pthread_mutex_destroy(&s->mu);
	free(s);
}

void ms5611_get_stats(struct ms5611 *s, struct ms5611_stats *out)
{
	out->conversions = atomic_load(&s->conversions);
	out->bus_errors = atomic_load(&s->bus_errors);
	out->bad_values = atomic_load(&s->bad_values);
}

static int ms5611_read(struct hal_hull *h, struct hal_hull_sample *out)
{
	struct ms5611 *s = h->priv;
	if (atomic_load_explicit(&s->failing, memory_order_relaxed) >= MS5611_ERRORS_TO_FAIL)
		return -EIO;
	if (pthread_mutex_trylock(&s->mu) == 0) {
		s->taken = s->shared;
		pthread_mutex_unlock(&s->mu);
	}
	if (!s->taken.seq)
		return -EAGAIN;
	*out = s->taken;
	return 0;
}

const struct hal_hull_ops ms5611_ops = {.read = ms5611_read};
