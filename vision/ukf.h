// SPDX-License-Identifier: Apache-2.0
//
// A small Unscented Kalman Filter (Julier & Uhlmann; thesis §4.2.3, "Position Tracking Using an
// Unscented Kalman Filter") over fixed-size Eigen matrices: no allocation after construction.
//
// The state x (N values, mean x̂ and covariance P) is carried by 2N + 1 sigma points
//
//     χ0 = x̂,   χi = x̂ + (√((N + κ) P))_i,   χ(i+N) = x̂ − (√((N + κ) P))_i,   i = 1..N
//
// (√ the lower Cholesky factor, (·)_i its i-th column) with weights W0 = κ / (N + κ) and
// Wi = 1 / (2 (N + κ)), the same for the mean and the covariance (Julier's original form; the
// thesis's spread constant "λ" is this κ).  κ = 3 − N matches the fourth moment of a Gaussian;
// for the thesis's 2-D image position that is κ = 1, five sigma points.  predict() pushes the
// points through a non-linear process model f and adds the process noise Q; update() pushes
// them through a measurement model h and fuses z with noise R.  Noise is additive in both.
//
// Errors are ints: 0, or -EDOM when a covariance is not positive definite (Cholesky fails; the
// filter then keeps its previous mean and covariance) or a model returned a non-finite value.
// Not thread-safe; copyable.
#ifndef DB_VISION_UKF_H
#define DB_VISION_UKF_H

#include <array>
#include <cerrno>

#include <Eigen/Dense>

namespace db::vision {

template <int N, int M>
class Ukf {
public:
	static constexpr int kSigma = 2 * N + 1;
	using State = Eigen::Matrix<double, N, 1>;
	using StateCov = Eigen::Matrix<double, N, N>;
	using Meas = Eigen::Matrix<double, M, 1>;
	using MeasCov = Eigen::Matrix<double, M, M>;
	using Cross = Eigen::Matrix<double, N, M>;
	using Sigmas = std::array<State, kSigma>;
	using MeasSigmas = std::array<Meas, kSigma>;

	// kappa: the spread (N + kappa > 0).  The default, 3 − N, is Julier's choice for Gaussians.
	explicit Ukf(double kappa = 3.0 - N);

	// Start at mean x0 with covariance P0 (symmetric positive definite).
	void init(const State &x0, const StateCov &P0);

	// x̂, P <- the sigma points of (x̂, P) through f (State f(const State &)), plus Q.
	template <class F>
	int predict(F &&f, const StateCov &Q)
	{
		Sigmas chi;
		if (int rc = sigma_points(chi); rc < 0)
			return rc;
		for (State &s : chi)
			s = f(static_cast<const State &>(s));
		return predict_from(chi, Q);
	}

	// The predicted measurement ẑ and its covariance S (with R) of h (Meas h(const State &)),
	// and the cross covariance Pxz; nothing changes.  For gating: d² = (z − ẑ)ᵀ S⁻¹ (z − ẑ).
	template <class H>
	int predict_measurement(H &&h, const MeasCov &R, Meas &zhat, MeasCov &S, Cross &Pxz) const
	{
		Sigmas chi;
		if (int rc = sigma_points(chi); rc < 0)
			return rc;
		MeasSigmas zs;
		for (int i = 0; i < kSigma; ++i)
			zs[i] = h(static_cast<const State &>(chi[i]));
		return measurement_from(chi, zs, R, zhat, S, Pxz);
	}

	// Fuse z.  mahalanobis2, when given, receives (z − ẑ)ᵀ S⁻¹ (z − ẑ) before the update.
	template <class H>
	int update(H &&h, const Meas &z, const MeasCov &R, double *mahalanobis2 = nullptr)
	{
		Meas zhat;
		MeasCov S;
		Cross Pxz;
		if (int rc = predict_measurement(h, R, zhat, S, Pxz); rc < 0)
			return rc;
		return update_from(z, zhat, S, Pxz, mahalanobis2);
	}

	// The 2N + 1 sigma points of the current (x̂, P), in the order of the header comment.
	int sigma_points(Sigmas &out) const;
	double weight(int i) const { return i == 0 ? w0_ : wi_; }

	const State &mean() const { return x_; }
	const StateCov &cov() const { return P_; }
	// Completed predict()/update() calls since init() (the thesis counts convergence in these).
	int iterations() const { return iterations_; }

	// The non-template steps (vision/ukf.cpp), public for tests and for callers that transform
	// the points themselves.
	int predict_from(const Sigmas &transformed, const StateCov &Q);
	int measurement_from(const Sigmas &chi, const MeasSigmas &zs, const MeasCov &R, Meas &zhat,
	                     MeasCov &S, Cross &Pxz) const;
	int update_from(const Meas &z, const Meas &zhat, const MeasCov &S, const Cross &Pxz,
	                double *mahalanobis2);

private:
	double kappa_, w0_, wi_;
	State x_ = State::Zero();
	StateCov P_ = StateCov::Identity();
	int iterations_ = 0;
};

// The instances the vision stack uses are compiled once, in ukf.cpp.
extern template class Ukf<2, 2>;
extern template class Ukf<4, 2>;

} // namespace db::vision

#endif // DB_VISION_UKF_H
