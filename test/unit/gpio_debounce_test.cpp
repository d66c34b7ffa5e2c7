// SPDX-License-Identifier: Apache-2.0
//
// The GPIO inputs' software debouncer (hal/linux/gpio_gpiod.c): a change is reported only after
// the new raw value has held for the debounce time; bounces restart the wait; zero debounce passes
// every change at once.  (The libgpiod side needs a GPIO chip: the HIL VM's gpio-sim.)
#include <gtest/gtest.h>

#include "../../hal/linux/gpio_gpiod.h"

namespace {

TEST(GpioDebounce, ChangeReportedOnlyAfterItHolds)
{
	gpio_debounce d;
	gpio_debounce_init(&d, 5000); // 5 ms
	EXPECT_EQ(gpio_debounce_step(&d, 0, 0), 0) << "the first sample is the state";
	EXPECT_EQ(gpio_debounce_step(&d, 1, 1000), 0);
	EXPECT_EQ(gpio_debounce_step(&d, 1, 5999), 0) << "held 4.999 ms";
	EXPECT_EQ(gpio_debounce_step(&d, 1, 6000), 1) << "held 5 ms";
	EXPECT_EQ(gpio_debounce_step(&d, 1, 7000), 1);
}

TEST(GpioDebounce, BouncesRestartTheWait)
{
	gpio_debounce d;
	gpio_debounce_init(&d, 5000);
	gpio_debounce_step(&d, 0, 0);
	uint64_t t = 1000;
	for (int i = 0; i < 21; i++, t += 1000) // a wet contact chattering every millisecond, ending low
		EXPECT_EQ(gpio_debounce_step(&d, i & 1, t), 0) << "at " << t;
	EXPECT_EQ(gpio_debounce_step(&d, 1, t), 0);
	EXPECT_EQ(gpio_debounce_step(&d, 1, t + 4999), 0);
	EXPECT_EQ(gpio_debounce_step(&d, 1, t + 5000), 1);
	EXPECT_EQ(gpio_debounce_step(&d, 0, t + 6000), 1) << "and back down debounced too";
	EXPECT_EQ(gpio_debounce_step(&d, 0, t + 11000), 0);
}

TEST(GpioDebounce, ZeroDebouncePassesAtOnceAndAnyNonZeroIsOne)
{
	gpio_debounce d;
	gpio_debounce_init(&d, 0);
	EXPECT_EQ(gpio_debounce_step(&d, 0, 0), 0);
	EXPECT_EQ(gpio_debounce_step(&d, 7, 1), 1);
	EXPECT_EQ(gpio_debounce_step(&d, 0, 2), 0);
}

} // namespace
