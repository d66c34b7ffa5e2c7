// SPDX-License-Identifier: Apache-2.0
//
// The Unscented Kalman Filter (vision/ukf.h): the sigma points carry the mean and covariance,
// the filter equals the Kalman filter on a linear model, the unscented transform beats
// linearisation on a non-linear one, a start 60 px off converges in the thesis's 5-7 iterations
// (§4.2.3), and a bad covariance is refused.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "../../vision/ukf.h"

using namespace db::vision;

using Ukf2 = Ukf<2, 2>;

TEST(Ukf, FiveSigmaPointsReproduceMeanAndCovariance)
{
	Ukf2 f;
	Ukf2::StateCov P;
	P << 25, 6, 6, 9;
	f.init(Ukf2::State(100, 50), P);
	Ukf2::Sigmas s;
	ASSERT_EQ(f.sigma_points(s), 0);
	ASSERT_EQ(Ukf2::kSigma, 5); // 2N + 1 for the thesis's 2-D position
	double wsum = 0;
	Ukf2::State m = Ukf2::State::Zero();
	for (int i = 0; i < Ukf2::kSigma; ++i) {
		wsum += f.weight(i);
		m += f.weight(i) * s[i];
	}
	Ukf2::StateCov C = Ukf2::StateCov::Zero();
	for (int i = 0; i < Ukf2::kSigma; ++i)
		C += f.weight(i) * (s[i] - m) * (s[i] - m).transpose();
	EXPECT_NEAR(wsum, 1.0, 1e-12);
	EXPECT_NEAR((m - Ukf2::State(100, 50)).norm(), 0, 1e-9);
	EXPECT_NEAR((C - P).norm(), 0, 1e-9) << C;
}

// On a linear model the UKF is exactly the Kalman filter.
TEST(Ukf, EqualsKalmanFilterOnLinearModel)
{
	Ukf2 f;
	Eigen::Matrix2d A, Q, R, P;
	A << 1.0, 0.1, -0.05, 0.95;
	Q << 2, 0.3, 0.3, 1;
	R << 16, 0, 0, 9;
	P << 100, 0, 0, 100;
	Eigen::Vector2d x(5, -3);
	f.init(x, P);
	std::mt19937 rng(3);
	std::normal_distribution<double> n(0, 4);
	for (int k = 0; k < 20; ++k) {
		ASSERT_EQ(f.predict([&](const Ukf2::State &s) -> Ukf2::State { return A * s; }, Q), 0);
		x = A * x;
		P = A * P * A.transpose() + Q;
		const Eigen::Vector2d z(10 + n(rng), 20 + n(rng));
		ASSERT_EQ(f.update([](const Ukf2::State &s) { return s; }, z, R), 0);
		const Eigen::Matrix2d K = P * (P + R).inverse();
		x = x + K * (z - x);
		P = (Eigen::Matrix2d::Identity() - K) * P;
		EXPECT_NEAR((f.mean() - x).norm(), 0, 1e-8) << "step " << k;
		EXPECT_NEAR((f.cov() - P).norm(), 0, 1e-8) << "step " << k;
	}
	EXPECT_EQ(f.iterations(), 40);
}

// (r, θ) -> (x, y): the unscented mean is far closer to the Monte Carlo mean than f(mean).
TEST(Ukf, UnscentedTransformBeatsLinearisation)
{
	Ukf2 f;
	Ukf2::StateCov P = Ukf2::StateCov::Zero();
	P(0, 0) = 0.02 * 0.02;
	P(1, 1) = 0.6 * 0.6; // a wide bearing: the classic banana
	f.init(Ukf2::State(1.0, M_PI / 2), P);
	auto polar = [](const Ukf2::State &s) {
		return Ukf2::State(s(0) * std::cos(s(1)), s(0) * std::sin(s(1)));
	};
	ASSERT_EQ(f.predict(polar, Ukf2::StateCov::Zero()), 0);
	std::mt19937 rng(7);
	std::normal_distribution<double> nr(1.0, 0.02), nt(M_PI / 2, 0.6);
	Eigen::Vector2d mc(0, 0);
	const int N = 200000;
	for (int i = 0; i < N; ++i)
		mc += polar(Ukf2::State(nr(rng), nt(rng)));
	mc /= N;
	const double ukf_err = (f.mean() - mc).norm();
	const double lin_err = (polar(Ukf2::State(1.0, M_PI / 2)) - mc).norm();
	// E[sin θ] = exp(-σ²/2) = 0.835: linearisation says 1.0.
	EXPECT_NEAR(mc(1), std::exp(-0.18), 0.01);
	EXPECT_LT(ukf_err, 0.035) << "ukf " << f.mean().transpose() << " mc " << mc.transpose();
	EXPECT_LT(ukf_err, 0.25 * lin_err) << "ukf " << ukf_err << " linearised " << lin_err;
}

// Thesis §4.2.3: "a small number of iterations (approximately between 5 and 7) of the UKF is
// sufficient to assure convergence".  The tracker's set-up: the filter starts at a detection
// with the detection's own uncertainty (P0 = R, σ = 0.35 box = 14 px of a 40 px box), here one
// and a half boxes (60 px) from the diver, who then holds still; detections scatter by σ, the
// process noise is the tracker's (3 px lateral, 4 px vertical per frame).  Averaged over 400
// seeds, the start's offset (the error along the initial offset direction) must fall below 10 %
// (6 px) by iteration 5-7 - not after 1-4 (it is a filter, not a jump to the measurement) - and
// the RMS error must be within 25 % of its steady state by iteration 7 (measured: bias 5.5 px
// at 6, RMS 8.6 px at 7 against 7.0 px).
TEST(Ukf, ConvergesInFiveToSevenIterationsFromAnOffsetStart)
{
	const double sigma = 14, offset = 60;
	const Eigen::Vector2d truth(400, 240);
	Ukf2::MeasCov R = Ukf2::MeasCov::Identity() * sigma * sigma;
	Ukf2::StateCov Q = Ukf2::StateCov::Zero();
	Q(0, 0) = 3 * 3;
	Q(1, 1) = 4 * 4;
	constexpr int kIter = 30, kSeeds = 400;
	double bias[kIter + 1] = {}, mse[kIter + 1] = {};
	for (unsigned seed = 1; seed <= kSeeds; ++seed) {
		std::mt19937 rng(seed);
		std::normal_distribution<double> n(0, sigma);
		std::uniform_real_distribution<double> u(0, 2 * M_PI);
		const double a = u(rng);
		const Eigen::Vector2d dir(std::cos(a), std::sin(a));
		Ukf2 f;
		f.init(truth + offset * dir, R);
		for (int k = 1; k <= kIter; ++k) {
			ASSERT_EQ(f.predict([](const Ukf2::State &s) { return s; }, Q), 0);
			const Eigen::Vector2d z = truth + Eigen::Vector2d(n(rng), n(rng));
			ASSERT_EQ(f.update([](const Ukf2::State &s) { return s; }, z, R), 0);
			bias[k] += (f.mean() - truth).dot(dir) / kSeeds;
			mse[k] += (f.mean() - truth).squaredNorm() / kSeeds;
		}
	}
	int converged = -1;
	for (int k = 1; k <= kIter && converged < 0; ++k)
		if (std::abs(bias[k]) < 0.1 * offset)
			converged = k;
	const double steady = std::sqrt(mse[kIter]);
	std::string trace;
	for (int k = 1; k <= 10; ++k)
		trace += std::to_string(k) + ": " + std::to_string(bias[k]).substr(0, 5) + " / " +
		         std::to_string(std::sqrt(mse[k])).substr(0, 5) + "  ";
	EXPECT_GE(converged, 5) << trace;
	EXPECT_LE(converged, 7) << trace;
	EXPECT_LT(std::sqrt(mse[7]), 1.25 * steady) << trace << " steady " << steady;
	EXPECT_GT(std::sqrt(mse[1]), 1.5 * steady) << trace << " steady " << steady;
}

TEST(Ukf, RefusesANonPositiveCovariance)
{
	Ukf2 f;
	Ukf2::StateCov P;
	P << 1, 2, 2, 1; // indefinite
	f.init(Ukf2::State(1, 2), P);
	EXPECT_EQ(f.predict([](const Ukf2::State &s) { return s; }, Ukf2::StateCov::Identity()), -EDOM);
	EXPECT_EQ(f.mean(), Ukf2::State(1, 2));
	f.init(Ukf2::State(1, 2), Ukf2::StateCov::Identity());
	EXPECT_EQ(f.predict([](const Ukf2::State &) { return Ukf2::State(NAN, 0); }, Ukf2::StateCov::Identity()),
	          -EDOM);
	EXPECT_EQ(f.mean(), Ukf2::State(1, 2));
	EXPECT_EQ(f.update([](const Ukf2::State &s) { return s; }, Ukf2::Meas(INFINITY, 0),
	                   Ukf2::MeasCov::Identity()),
	          -EDOM);
	EXPECT_EQ(f.iterations(), 0);
}

// A 4-state (position, velocity) instance works too: a constant-velocity target is followed.
TEST(Ukf, FourStateConstantVelocity)
{
	using Ukf4 = Ukf<4, 2>;
	EXPECT_EQ(Ukf4::kSigma, 9);
	Ukf4 f;
	f.init(Ukf4::State(0, 0, 0, 0), Ukf4::StateCov::Identity() * 100);
	const double dt = 1;
	auto cv = [&](const Ukf4::State &s) {
		return Ukf4::State(s(0) + dt * s(2), s(1) + dt * s(3), s(2), s(3));
	};
	auto pos = [](const Ukf4::State &s) { return Ukf4::Meas(s(0), s(1)); };
	for (int k = 1; k <= 30; ++k) {
		ASSERT_EQ(f.predict(cv, Ukf4::StateCov::Identity() * 0.01), 0);
		ASSERT_EQ(f.update(pos, Ukf4::Meas(3.0 * k, -2.0 * k), Ukf4::MeasCov::Identity()), 0);
	}
	EXPECT_NEAR(f.mean()(2), 3.0, 0.05);
	EXPECT_NEAR(f.mean()(3), -2.0, 0.05);
}
