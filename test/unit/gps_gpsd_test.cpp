// SPDX-License-Identifier: Apache-2.0
//
// The GPS path as on the robot, with the real gpsd in the middle: the emulated NMEA receiver
// (sim/nmea_gps.cpp) writes to a pty, gpsd (Debian's, started here on a private port) reads it,
// and the libgps backend (hal/linux/gps_gpsd.c) gets the fix.  Then the robot dives (no fix
// sentences), the receiver goes silent (the fix goes stale), gpsd goes away (-EIO) and comes back.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <fcntl.h>
#include <mutex>
#include <netinet/in.h>
#include <pty.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <thread>
#include <time.h>
#include <unistd.h>

#include "../../hal/linux/gps_gpsd.h"
#include "../../sim/nmea_gps.h"
#include "test_proc.h"

namespace {

int mono_now(hal_clock *, uint64_t *now_us)
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	*now_us = (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
	return 0;
}
int no_sleep(hal_clock *, uint64_t) { return -ENOTSUP; }
const hal_clock_ops kMonoOps = {mono_now, no_sleep, nullptr};

int free_port()
{
	int s = socket(AF_INET, SOCK_STREAM, 0);
	sockaddr_in a{};
	a.sin_family = AF_INET;
	a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	bind(s, (sockaddr *)&a, sizeof a);
	socklen_t n = sizeof a;
	getsockname(s, (sockaddr *)&a, &n);
	close(s);
	return ntohs(a.sin_port);
}

TEST(NmeaGps, SentenceChecksum)
{
	// The classic example from the NMEA literature.
	EXPECT_EQ(db::sim::NmeaGpsEmulator::sentence("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"),
		  "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47\r\n");
}

class GpsGpsd : public ::testing::Test {
protected:
	void SetUp() override
	{
		ASSERT_EQ(access("/usr/sbin/gpsd", X_OK), 0) << "gpsd is not installed: run make deps";
		ASSERT_EQ(openpty(&master_, &slave_, name_, nullptr, nullptr), 0);
		ASSERT_EQ(fcntl(master_, F_SETFL, fcntl(master_, F_GETFL) | O_NONBLOCK), 0);
		chmod(name_, 0666); // gpsd drops root before it reads
		emu_ = std::make_unique<db::sim::NmeaGpsEmulator>(master_, 200000); // 5 Hz: a quicker test
		port_ = std::to_string(free_port());
		start_gpsd();
		running_ = true;
		thread_ = std::thread([this] {
			while (running_) {
				{
					std::lock_guard<std::mutex> l(mu_);
					uint64_t now;
					mono_now(nullptr, &now);
					emu_->poll(now, truth_);
				}
				std::this_thread::sleep_for(std::chrono::milliseconds(5));
			}
		});
		gps_gpsd_config cfg{"127.0.0.1", port_.c_str(), 1.0};
		char err[256];
		ASSERT_EQ(gps_gpsd_open(&gps_, &cfg, &clock_, err), 0) << err;
		hal_.ops = &gps_gpsd_ops;
		hal_.priv = gps_;
	}
	void TearDown() override
	{
		gps_gpsd_close(gps_);
		running_ = false;
		if (thread_.joinable())
			thread_.join();
		stop_gpsd();
		close(master_);
		close(slave_);
	}
	void start_gpsd()
	{
		gpsd_ = dbtest::start({"/usr/sbin/gpsd", "-N", "-n", "-b", "-S", port_, "-F", dir_.file("ctl.sock"), name_},
				      dir_.file("gpsd.out"), dir_.file("gpsd.err"));
		ASSERT_GT(gpsd_, 0);
	}
	void stop_gpsd()
	{
		if (gpsd_ > 0) {
			kill(gpsd_, SIGTERM);
			dbtest::wait_exit(gpsd_);
		}
		gpsd_ = -1;
	}
	// Read like the loop until pred(rc, fix) holds or ms pass.
	template <typename P> bool wait_for(P pred, hal_gps_fix *f, int ms = 8000)
	{
		for (int i = 0; i < ms / 5; i++) {
			int rc = hal_gps_read(&hal_, f);
			if (pred(rc, *f))
				return true;
			std::this_thread::sleep_for(std::chrono::milliseconds(5));
		}
		return false;
	}
	std::string log() { return dbtest::slurp(dir_.file("gpsd.err")); }

	dbtest::TempDir dir_;
	int master_ = -1, slave_ = -1;
	char name_[128] = "";
	std::string port_;
	pid_t gpsd_ = -1;
	std::unique_ptr<db::sim::NmeaGpsEmulator> emu_;
	db::sim::NmeaGpsTruth truth_;
	std::mutex mu_;
	std::atomic<bool> running_{false};
	std::thread thread_;
	hal_clock clock_{&kMonoOps, nullptr};
	gps_gpsd *gps_ = nullptr;
	hal_gps hal_{};
};

TEST_F(GpsGpsd, FixThroughGpsdThenLostUnderWaterAndWhenSilent)
{
	hal_gps_fix f{};
	ASSERT_TRUE(wait_for([](int rc, const hal_gps_fix &x) { return rc == 0 && x.fix == HAL_GPS_FIX_3D && std::isfinite(x.hdop); }, &f))
		<< "no 3D fix with its DOP through gpsd; its log:\n" << log();
	EXPECT_NEAR(f.lat_deg, truth_.lat_deg, 2e-6) << "NMEA carries 1e-5 minutes";
	EXPECT_NEAR(f.lon_deg, truth_.lon_deg, 2e-6);
	EXPECT_NEAR(f.alt_m, truth_.alt_m, 0.11);
	EXPECT_NEAR(f.hdop, truth_.hdop, 0.11);

	{
		std::lock_guard<std::mutex> l(mu_);
		truth_.sky = false; // dived: the receiver says no fix
	}
	ASSERT_TRUE(wait_for([](int rc, const hal_gps_fix &x) { return rc == 0 && x.fix == HAL_GPS_NO_FIX; }, &f));
	{
		std::lock_guard<std::mutex> l(mu_);
		truth_.sky = true;
	}
	ASSERT_TRUE(wait_for([](int rc, const hal_gps_fix &x) { return rc == 0 && x.fix == HAL_GPS_FIX_3D; }, &f));
	{
		std::lock_guard<std::mutex> l(mu_);
		emu_->set_silent(true); // the receiver stops: the last fix goes stale after 1 s
	}
	ASSERT_TRUE(wait_for([](int rc, const hal_gps_fix &x) { return rc == 0 && x.fix == HAL_GPS_NO_FIX; }, &f));
	gps_gpsd_stats st;
	gps_gpsd_get_stats(gps_, &st);
	EXPECT_GE(st.reports, 2u);
	EXPECT_GE(st.no_fix, 1u);
}

TEST_F(GpsGpsd, GpsdGoneIsAnErrorAndTheClientReconnects)
{
	hal_gps_fix f{};
	ASSERT_TRUE(wait_for([](int rc, const hal_gps_fix &x) { return rc == 0 && x.fix == HAL_GPS_FIX_3D; }, &f))
		<< log();
	stop_gpsd();
	ASSERT_TRUE(wait_for([](int rc, const hal_gps_fix &) { return rc == -EIO; }, &f)) << "gpsd gone: -EIO";
	start_gpsd();
	ASSERT_TRUE(wait_for([](int rc, const hal_gps_fix &x) { return rc == 0 && x.fix == HAL_GPS_FIX_3D; }, &f))
		<< "reconnected; gpsd log:\n" << log();
	gps_gpsd_stats st;
	gps_gpsd_get_stats(gps_, &st);
	EXPECT_GE(st.connects, 2u);
	EXPECT_GE(st.disconnects, 1u);
}

} // namespace
