/* SPDX-License-Identifier: Apache-2.0 */
#include "depth_ms5837.h"
#include "te_baro.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>


struct ms5837 {
	struct i2c_bus bus;
	struct i2c_bus *io;       /* &bus, or the caller's */
	uint8_t addr;
	int osr_index;
	unsigned conv_us;
	uint64_t period_ns;
	uint16_t prom[7];
	struct hal_clock *clock;
	pthread_t thread;
	bool thread_started;
	atomic_bool stop;
	/* The latest sample under a sequence count (odd while the worker writes): pressure and
	 * temperature as double bits, timestamp, seq.  Atomic words, so the reader never tears. */
	atomic_uint version;
	_Atomic uint64_t word[4];
	atomic_uint failing;      /* consecutive failed conversions */
	_Atomic uint64_t conversions, bus_errors, bad_values;
};

unsigned ms5837_conversion_us(int osr)
{
	switch (osr) {
	case 256: return 600;
	case 512: return 1170;
	case 1024: return 2280;
	case 2048: return 4540;
	case 4096: return 9040;
	case 8192: return 18080;
	default: return 0;
	}
}

uint8_t ms5837_crc4(const uint16_t prom[7])
{
	uint16_t w[8];
	memcpy(w, prom, 7 * sizeof w[0]);
	w[0] &= 0x0FFF;
	w[7] = 0;
	unsigned rem = 0;
	for (int cnt = 0; cnt < 16; cnt++) {
		rem ^= cnt & 1 ? (w[cnt >> 1] & 0x00FF) : (unsigned)(w[cnt >> 1] >> 8);
		for (int bit = 8; bit > 0; bit--)
			rem = rem & 0x8000 ? (rem << 1) ^ 0x3000 : rem << 1;
		rem &= 0xFFFF;
	}
	return (uint8_t)((rem >> 12) & 0x0F);
}

bool ms5837_compute(const uint16_t c[7], uint32_t d1, uint32_t d2, double *pressure_pa, double *temperature_c)
{
	if (d1 == 0 || d2 == 0 || d1 >= (1u << 24) || d2 >= (1u << 24))
		return false;
	/* The datasheet's divisions by powers of two floor (its worked example: TEMP 1981, not the
	 * 1982 a truncating division gives): arithmetic right shifts of int64 (GCC and Clang
	 * define them so for negative values). */
	int64_t dt = (int64_t)d2 - ((int64_t)c[5] << 8);
	int64_t temp = 2000 + ((dt * c[6]) >> 23);
	int64_t off = ((int64_t)c[2] << 16) + (((int64_t)c[4] * dt) >> 7);
	int64_t sens = ((int64_t)c[1] << 15) + (((int64_t)c[3] * dt) >> 8);
	int64_t ti, offi, sensi;
	if (temp < 2000) {
		int64_t t2 = (temp - 2000) * (temp - 2000);
		ti = (3 * dt * dt) >> 33;
		offi = (3 * t2) >> 1;
		sensi = (5 * t2) >> 3;
		if (temp < -1500) {
			int64_t t3 = (temp + 1500) * (temp + 1500);
			offi += 7 * t3;
			sensi += 4 * t3;
		}
	} else {
		ti = (2 * dt * dt) >> 37;
		offi = ((temp - 2000) * (temp - 2000)) >> 4;
		sensi = 0;
	}
	off -= offi;
	sens -= sensi;
	int64_t p = ((((int64_t)d1 * sens) >> 21) - off) >> 13; /* 0.1 mbar */
	*temperature_c = (double)(temp - ti) / 100.0;
	*pressure_pa = (double)p * 10.0;
	return true;
}

static uint64_t bits(double v)
{
	uint64_t u;
	memcpy(&u, &v, sizeof u);
	return u;
}

static double from_bits(uint64_t u)
{
	double v;
	memcpy(&v, &u, sizeof v);
	return v;
}

static void publish(struct ms5837 *s, double p, double t, uint64_t now_us)
{
	unsigned v = atomic_load_explicit(&s->version, memory_order_relaxed);
	uint64_t seq = atomic_load_explicit(&s->word[3], memory_order_relaxed) + 1;
	atomic_store_explicit(&s->version, v + 1, memory_order_relaxed);
	atomic_thread_fence(memory_order_release);
	atomic_store_explicit(&s->word[0], bits(p), memory_order_relaxed);
	atomic_store_explicit(&s->word[1], bits(t), memory_order_relaxed);
	atomic_store_explicit(&s->word[2], now_us, memory_order_relaxed);
	atomic_store_explicit(&s->word[3], seq, memory_order_relaxed);
	atomic_store_explicit(&s->version, v + 2, memory_order_release);
}

static void *worker(void *arg)
{
	struct ms5837 *s = arg;
	struct timespec next;
	clock_gettime(CLOCK_MONOTONIC, &next);
	while (!atomic_load(&s->stop)) {
		uint32_t d1 = 0, d2 = 0;
		int rc = te_baro_convert(s->io, s->addr, (uint8_t)(MS5837_CMD_D1 + 2 * s->osr_index), s->conv_us, &d1);
		if (!rc)
			rc = te_baro_convert(s->io, s->addr, (uint8_t)(MS5837_CMD_D2 + 2 * s->osr_index), s->conv_us, &d2);
		double p, t;
		if (rc) {
			atomic_fetch_add(&s->bus_errors, 1);
			atomic_fetch_add(&s->failing, 1);
		} else if (!ms5837_compute(s->prom, d1, d2, &p, &t)) {
			atomic_fetch_add(&s->bad_values, 1);
			atomic_fetch_add(&s->failing, 1);
		} else {
			uint64_t now_us = 0;
			(void)hal_clock_now(s->clock, &now_us);
			publish(s, p, t, now_us);
			atomic_fetch_add(&s->conversions, 1);
			atomic_store(&s->failing, 0);
		}
		/* The next conversion on the period grid; after a stall, from now (no burst). */
		uint64_t ns = (uint64_t)next.tv_nsec + s->period_ns;
		next.tv_sec += (time_t)(ns / 1000000000u);
		next.tv_nsec = (long)(ns % 1000000000u);
		struct timespec now;
		clock_gettime(CLOCK_MONOTONIC, &now);
		if (now.tv_sec > next.tv_sec || (now.tv_sec == next.tv_sec && now.tv_nsec > next.tv_nsec))
			next = now;
		while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL) == EINTR)
			;
	}
	return NULL;
}

static int osr_index_of(int osr)
{
	for (int i = 0; i < 6; i++)
		if (osr == 256 << i)
			return i;
	return -1;
}

int ms5837_open(struct ms5837 **out, const struct ms5837_config *cfg, struct i2c_bus *bus,
		struct hal_clock *clock, char *err)
{
	*out = NULL;
	int osr = cfg->osr ? cfg->osr : 4096;
	double rate = cfg->rate_hz > 0 ? cfg->rate_hz : 50;
	int k = osr_index_of(osr);
	if (k < 0) {
		snprintf(err, 256, "MS5837: osr %d: expected 256, 512, 1024, 2048, 4096 or 8192", osr);
		return -EINVAL;
	}
	unsigned conv = ms5837_conversion_us(osr);
	if (!(rate <= 1e6 / (2.0 * conv))) {
		snprintf(err, 256, "MS5837: rate %g Hz too high for osr %d (two conversions of %u us each)", rate,
			 osr, conv);
		return -EINVAL;
	}
	struct ms5837 *s = calloc(1, sizeof *s);
	if (!s) {
		snprintf(err, 256, "MS5837: out of memory");
		return -ENOMEM;
	}
	s->addr = cfg->addr ? cfg->addr : MS5837_ADDR;
	s->osr_index = k;
	s->conv_us = conv;
	s->period_ns = (uint64_t)llround(1e9 / rate);
	s->clock = clock;
	s->bus.fd = -1;
	if (bus) {
		s->io = bus;
	} else {
		int rc = i2c_dev_open(&s->bus, cfg->bus_path ? cfg->bus_path : "", err);
		if (rc) {
			free(s);
			return rc;
		}
		s->io = &s->bus;
	}
	int rc = te_baro_reset_read_prom(s->io, s->addr, s->prom, 7, "MS5837", err);
	if (rc) {
		ms5837_close(s);
		return rc;
	}
	uint8_t want = (uint8_t)(s->prom[0] >> 12), got = ms5837_crc4(s->prom);
	if (want != got) {
		snprintf(err, 256, "MS5837: PROM CRC mismatch (stored 0x%x, computed 0x%x): a bad chip or a bus "
			 "corrupting reads", want, got);
		ms5837_close(s);
		return -EIO;
	}
	if (pthread_create(&s->thread, NULL, worker, s)) {
		snprintf(err, 256, "MS5837: cannot start its thread");
		ms5837_close(s);
		return -EAGAIN;
	}
	s->thread_started = true;
	*out = s;
	return 0;
}

void ms5837_close(struct ms5837 *s)
{
	if (!s)
		return;
	if (s->thread_started) {
		atomic_store(&s->stop, true);
		pthread_join(s->thread, NULL);
	}
	if (s->io == &s->bus)
		i2c_dev_close(&s->bus);
	free(s);
}

void ms5837_get_stats(const struct ms5837 *s, struct ms5837_stats *out)
{
	struct ms5837 *m = (struct ms5837 *)s; /* atomics are read, not changed */
	out->conversions = atomic_load(&m->conversions);
	out->bus_errors = atomic_load(&m->bus_errors);
	out->bad_values = atomic_load(&m->bad_values);
}

static int ms_read(struct hal_depth *d, struct hal_depth_sample *out)
{
	struct ms5837 *s = d->priv;
	if (atomic_load_explicit(&s->failing, memory_order_relaxed) >= MS5837_ERRORS_TO_FAIL)
		return -EIO;
	for (int tries = 0; tries < 4; tries++) {
		unsigned v1 = atomic_load_explicit(&s->version, memory_order_acquire);
		if (v1 & 1)
			continue; /* being written: the worker holds it for a few stores */
		uint64_t w[4];
		for (int i = 0; i < 4; i++)
			w[i] = atomic_load_explicit(&s->word[i], memory_order_relaxed);
		atomic_thread_fence(memory_order_acquire);
		if (atomic_load_explicit(&s->version, memory_order_relaxed) != v1)
			continue;
		if (w[3] == 0)
			return -EAGAIN;
		out->pressure_pa = from_bits(w[0]);
		out->temperature_c = from_bits(w[1]);
		out->timestamp_us = w[2];
		out->seq = (uint32_t)w[3];
		return 0;
	}
	return -EAGAIN; /* never on a live sensor: four tries cover a write many times over */
}

const struct hal_depth_ops ms5837_ops = {
	.read = ms_read,
};
