// SPDX-License-Identifier: Apache-2.0
//
// The Unscented Kalman Filter of ukf.h: sigma points, weighted means and covariances, the update.
#include "ukf.h"

#include <cmath>

namespace db::vision {

namespace {

template <class Mat>
bool finite(const Mat &m)
{
	return m.allFinite();
}

} // namespace

template <int N, int M>
Ukf<N, M>::Ukf(double kappa)
    : kappa_(N + kappa > 0 ? kappa : 3.0 - N), w0_(kappa_ / (N + kappa_)),
      wi_(1.0 / (2.0 * (N + kappa_)))
{
}

template <int N, int M>
void Ukf<N, M>::init(const State &x0, const StateCov &P0)
{
	x_ = x0;
	P_ = 0.5 * (P0 + P0.transpose());
	iterations_ = 0;
}

template <int N, int M>
int Ukf<N, M>::sigma_points(Sigmas &out) const
{
	const Eigen::LLT<StateCov> llt((N + kappa_) * P_);
	if (llt.info() != Eigen::Success)
		return -EDOM;
	const StateCov L = llt.matrixL();
	out[0] = x_;
	for (int i = 0; i < N; ++i) {
		out[1 + i] = x_ + L.col(i);
		out[1 + N + i] = x_ - L.col(i);
	}
	return 0;
}

template <int N, int M>
int Ukf<N, M>::predict_from(const Sigmas &chi, const StateCov &Q)
{
	State x = State::Zero();
	for (int i = 0; i < kSigma; ++i)
		x += weight(i) * chi[i];
	StateCov P = Q;
	for (int i = 0; i < kSigma; ++i) {
		const State d = chi[i] - x;
		P += weight(i) * d * d.transpose();
	}
	P = 0.5 * (P + P.transpose());
	if (!finite(x) || !finite(P))
		return -EDOM;
	x_ = x;
	P_ = P;
	++iterations_;
	return 0;
}

template <int N, int M>
int Ukf<N, M>::measurement_from(const Sigmas &chi, const MeasSigmas &zs, const MeasCov &R,
                                Meas &zhat, MeasCov &S, Cross &Pxz) const
{
	zhat = Meas::Zero();
	for (int i = 0; i < kSigma; ++i)
		zhat += weight(i) * zs[i];
	S = R;
	Pxz = Cross::Zero();
	for (int i = 0; i < kSigma; ++i) {
		const Meas dz = zs[i] - zhat;
		S += weight(i) * dz * dz.transpose();
		Pxz += weight(i) * (chi[i] - x_) * dz.transpose();
	}
	if (!finite(zhat) || !finite(S) || !finite(Pxz))
		return -EDOM;
	return 0;
}

template <int N, int M>
int Ukf<N, M>::update_from(const Meas &z, const Meas &zhat, const MeasCov &S, const Cross &Pxz,
                           double *mahalanobis2)
{
	const Eigen::LLT<MeasCov> llt(S);
	if (llt.info() != Eigen::Success || !finite(z))
		return -EDOM;
	const Meas nu = z - zhat;
	if (mahalanobis2)
		*mahalanobis2 = nu.dot(llt.solve(nu));
	// K = Pxz S⁻¹, computed as (S⁻¹ Pxzᵀ)ᵀ since S is symmetric.
	const Eigen::Matrix<double, N, M> K = llt.solve(Pxz.transpose()).transpose();
	State x = x_ + K * nu;
	StateCov P = P_ - K * S * K.transpose();
	P = 0.5 * (P + P.transpose());
	if (!finite(x) || !finite(P))
		return -EDOM;
	x_ = x;
	P_ = P;
	++iterations_;
	return 0;
}

template class Ukf<2, 2>;
template class Ukf<4, 2>;

} // namespace db::vision
