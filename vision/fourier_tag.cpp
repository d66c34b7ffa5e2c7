// SPDX-License-Identifier: Apache-2.0
//
// Fourier tags: render and detect/decode.  See fourier_tag.h and docs/vision.md.
#include "fourier_tag.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <utility>

#include <opencv2/imgproc.hpp>

namespace db::vision {

namespace {

constexpr int N = kFourierTagSignalLen;
// The render's table: the same spectrum through a zero-padded inverse DFT, 8 points per sample,
// so that linear interpolation by radius does not attenuate the top band.
constexpr int kTableLen = N * 8;
constexpr int kMaxRays = 128;
constexpr double kPi = 3.14159265358979323846;

// Band of bit k (k = 0 the MSB): k + 1 cycles across the data radius.
int band_of(int bit)
{
	return bit + 1;
}

// Newman phases: with all eight bands in phase the peak would be 8 amplitudes; spreading the
// phases lowers the worst-case peak (computed below), so each bit gets more contrast within
// [margin, 255 - margin].  The decoder uses magnitudes only, so the phases cost nothing there.
double phase_of(int bit)
{
	return kPi * bit * bit / kFourierTagBits;
}

// Worst |sum of the set bits' cosines| over every payload, at unit amplitude.
double worst_peak()
{
	double worst = 0;
	for (int payload = 0; payload < 256; payload++) {
		for (int i = 0; i < kTableLen; i++) {
			double t = double(i) / kTableLen, s = 0;
			for (int k = 0; k < kFourierTagBits; k++)
				if (payload & (0x80 >> k))
					s += std::cos(2 * kPi * band_of(k) * t + phase_of(k));
			worst = std::max(worst, std::fabs(s));
		}
	}
	return worst;
}

// The radial signal for payload, kTableLen samples of one period, in grey levels: the inverse
// DFT of its spectrum (DC, and bit k's amplitude at band k+1 and its mirror about Nyquist).
void signal_table(uint8_t payload, cv::Mat &table)
{
	const double a = fourier_tag_bit_amplitude();
	cv::Mat spec(1, kTableLen, CV_64FC2, cv::Scalar(0, 0));
	auto *x = spec.ptr<cv::Vec2d>(0);
	x[0] = cv::Vec2d(kFourierTagDc * kTableLen, 0);
	for (int k = 0; k < kFourierTagBits; k++) {
		if (!(payload & (0x80 >> k)))
			continue;
		const int f = band_of(k);
		const double m = a * kTableLen / 2, ph = phase_of(k);
		x[f] = cv::Vec2d(m * std::cos(ph), m * std::sin(ph));
		x[kTableLen - f] =
		    cv::Vec2d(m * std::cos(ph), -m * std::sin(ph)); // symmetric about Nyquist
	}
	cv::dft(spec, table, cv::DFT_INVERSE | cv::DFT_SCALE | cv::DFT_REAL_OUTPUT);
}

// Bilinear sample of an 8-bit image; (x, y) must be inside [0, cols-1] x [0, rows-1].
inline double sample(const cv::Mat &g, double x, double y)
{
	const int x0 = std::min(int(x), g.cols - 2), y0 = std::min(int(y), g.rows - 2);
	const double fx = x - x0, fy = y - y0;
	const uint8_t *r0 = g.ptr<uint8_t>(y0), *r1 = g.ptr<uint8_t>(y0 + 1);
	const double top = r0[x0] + fx * (r0[x0 + 1] - r0[x0]);
	const double bot = r1[x0] + fx * (r1[x0 + 1] - r1[x0]);
	return top + fy * (bot - top);
}

struct Scratch {
	cv::Mat gray, bin, profile, spectrum;
	cv::Mat ray_profiles, ray_spectra; // rays x N: each ray's own profile, for the agreement test
	std::vector<std::vector<cv::Point>> contours;
	std::vector<std::pair<int, int>> order; // (bounding box area, contour)
	std::vector<cv::Point> inliers;
};

// One candidate ellipse (semi-axes already corrected to the border's edge) in image coordinates.
struct Ellipse {
	double cx, cy, ux, uy, vx, vy; // centre, unit axes
	double a, b;		       // semi-axes along u, v (px)
};

struct Rays {
	int n;
	double c[kMaxRays], s[kMaxRays];
};

// Mean over the rays of the image at normalised radius rho (1 = the border's outer edge).
double ring_mean(const cv::Mat &g, const Ellipse &e, const Rays &r, double rho)
{
	double sum = 0;
	for (int j = 0; j < r.n; j++) {
		const double p = rho * e.a * r.c[j], q = rho * e.b * r.s[j];
		sum += sample(g, e.cx + p * e.ux + q * e.vx, e.cy + p * e.uy + q * e.vy);
	}
	return sum / r.n;
}

bool inside(const cv::Mat &g, const Ellipse &e, double rho)
{
	// Extent of the ellipse scaled by rho along x and y.
	const double ex = rho * std::hypot(e.a * e.ux, e.b * e.vx);
	const double ey = rho * std::hypot(e.a * e.uy, e.b * e.vy);
	return e.cx - ex >= 0 && e.cy - ey >= 0 && e.cx + ex <= g.cols - 1 &&
	       e.cy + ey <= g.rows - 1;
}

// Normalised radius of point (x, y) in the ellipse r (1 on it).
double ellipse_rho(const cv::RotatedRect &r, double x, double y)
{
	const double ang = r.angle * kPi / 180.0, ca = std::cos(ang), sa = std::sin(ang);
	const double dx = x - r.center.x, dy = y - r.center.y;
	const double du = (dx * ca + dy * sa) / (r.size.width / 2.0);
	const double dv = (-dx * sa + dy * ca) / (r.size.height / 2.0);
	return std::sqrt(du * du + dv * dv);
}

// The ellipse through a candidate border contour, robust to the spurs that noise pixels touching
// the border add: fit, keep the points near the fit, fit those again.  False if the contour is not
// an ellipse (too few points near the fit, or too elongated).
bool fit_border(const std::vector<cv::Point> &c, const FourierTagDetectParams &p,
		std::vector<cv::Point> &inliers, cv::RotatedRect &r)
{
	r = cv::fitEllipse(c);
	for (int pass = 0; pass < 2; pass++) {
		const double a = r.size.width / 2.0, b = r.size.height / 2.0;
		if (!(a > 1 && b > 1) || std::max(a, b) / std::min(a, b) > p.max_axis_ratio)
			return false;
		// Contour points are whole pixels: allow 0.75 px on small borders.
		const double tol = std::max(p.max_fit_error, 0.75 / std::min(a, b));
		inliers.clear();
		for (const cv::Point &q : c)
			if (std::fabs(ellipse_rho(r, q.x, q.y) - 1.0) <= tol)
				inliers.push_back(q);
		if (inliers.size() < std::max<size_t>(6, size_t(p.min_inlier_fraction * c.size())))
			return false;
		if (pass == 0 && inliers.size() < c.size())
			r = cv::fitEllipse(inliers);
		else
			break;
	}
	return true;
}

Rays make_rays(int n)
{
	Rays r;
	r.n = std::clamp(n, 4, kMaxRays);
	for (int j = 0; j < r.n; j++) {
		const double th = 2 * kPi * (j + 0.5) / r.n;
		r.c[j] = std::cos(th);
		r.s[j] = std::sin(th);
	}
	return r;
}

const Rays rays16 = make_rays(16);

// Decode one candidate; false if the border check fails.
bool decode(const cv::Mat &g, const Ellipse &e, const Rays &rays, const FourierTagDetectParams &p,
	    Scratch &s, FourierTagDetection &d)
{
	const FourierTagStyle &st = p.style;
	const double rho_ring = 0.5 * (st.ring_in_frac + st.ring_out_frac) / st.ring_out_frac;
	const double rho_margin = 0.5 * (st.ring_out_frac + 1.0) / st.ring_out_frac;
	const double rho_data = st.data_frac / st.ring_out_frac;
	const double ring_w = (st.ring_out_frac - st.ring_in_frac) / st.ring_out_frac;
	const double margin_w = (1.0 - st.ring_out_frac) / st.ring_out_frac;
	if (!inside(g, e, 1.0 + 0.75 * margin_w))
		return false;
	// The border: dark on every ray, against a margin bright on every ray (a partly covered or
	// cut tag, or a dark blob beside the contour, fails here).
	double black = 0, white = 0, worst = 255;
	for (int j = 0; j < rays.n; j++) {
		const double pr = rho_ring * e.a * rays.c[j], qr = rho_ring * e.b * rays.s[j];
		const double pm = rho_margin * e.a * rays.c[j], qm = rho_margin * e.b * rays.s[j];
		const double vr =
		    sample(g, e.cx + pr * e.ux + qr * e.vx, e.cy + pr * e.uy + qr * e.vy);
		const double vm =
		    sample(g, e.cx + pm * e.ux + qm * e.vx, e.cy + pm * e.uy + qm * e.vy);
		black += vr;
		white += vm;
		worst = std::min(worst, vm - vr);
	}
	black /= rays.n;
	white /= rays.n;
	const double contrast = white - black;
	if (contrast < p.min_border_contrast || worst < 0.5 * contrast)
		return false;
	// ... and flat across its width: dark a quarter and three quarters of the way across the
	// ring, bright likewise across the margin (a thin dark circle, or a ring of the signal
	// itself, is not).
	const double tol = p.max_border_ripple * contrast;
	for (double q : {0.25, 0.75}) {
		if (ring_mean(g, e, rays, st.ring_in_frac / st.ring_out_frac + q * ring_w) >
		    black + tol)
			return false;
		if (ring_mean(g, e, rays, 1.0 + q * margin_w) < white - tol)
			return false;
	}
	const double gain = 255.0 / contrast;
	// The blur: the mean profile across the border's outer edge, from mid-ring to mid-margin,
	// and the distance over which it rises from 25 % to 75 % of the contrast.
	double blur_sigma_px = 0;
	{
		constexpr int kE = 24;
		double rho25 = -1, rho75 = -1, prev_v = 0, prev_rho = 0;
		for (int i = 0; i <= kE; i++) {
			const double rho = rho_ring + (rho_margin - rho_ring) * i / kE;
			const double v = (ring_mean(g, e, rays, rho) - black) / contrast;
			if (i) {
				if (rho25 < 0 && v >= 0.25 && prev_v < 0.25)
					rho25 = prev_rho + (rho - prev_rho) * (0.25 - prev_v) / (v - prev_v);
				if (rho75 < 0 && v >= 0.75 && prev_v < 0.75)
					rho75 = prev_rho + (rho - prev_rho) * (0.75 - prev_v) / (v - prev_v);
			}
			prev_v = v;
			prev_rho = rho;
		}
		// No clean rise inside the window: as blurred as the window is wide.
		const double width = rho25 >= 0 && rho75 > rho25 ? rho75 - rho25 : rho_margin - rho_ring;
		blur_sigma_px = width * std::min(e.a, e.b) / 1.349;
	}
	d.blur_sigma_px = blur_sigma_px;
	d.border_contrast = contrast;

	// Perspective: the image of a circle of radius rho is an ellipse whose centre moves away
	// from the outer border's by about (1 - rho^2) * delta, delta the shift of the tag's true
	// centre. The signal is the same on every ray only about the right centre, so delta is
	// where the profiles across rays differ least (coarse to fine, within 8% of the radius).
	double dx = 0, dy = 0;
	const double rho_top = st.ring_in_frac / st.ring_out_frac;
	// Ray directions of the search (16 rays), as image offsets per unit rho.
	constexpr int kR = 16, kS = 20;
	double rx[kR], ry[kR];
	for (int j = 0; j < kR; j++) {
		const double c = rays16.c[j], sn = rays16.s[j];
		rx[j] = e.a * c * e.ux + e.b * sn * e.vx;
		ry[j] = e.a * c * e.uy + e.b * sn * e.vy;
	}
	auto spread = [&](double ox, double oy) {
		double v = 0;
		for (int i = 1; i <= kS; i++) {
			const double rho = rho_top * i / (kS + 1), w = 1.0 - rho * rho;
			const double cx = e.cx + w * ox, cy = e.cy + w * oy;
			double sum = 0, sum2 = 0;
			for (int j = 0; j < kR; j++) {
				const double val = sample(g, cx + rho * rx[j], cy + rho * ry[j]);
				sum += val;
				sum2 += val * val;
			}
			v += sum2 - sum * sum / kR;
		}
		return v;
	};
	double step = 0.04 * std::min(e.a, e.b), best = spread(0, 0);
	for (int level = 0; level < 4 && step > 0.05; level++, step /= 2) {
		double bx = dx, by = dy;
		for (int iy = -1; iy <= 1; iy++)
			for (int ix = -1; ix <= 1; ix++) {
				if (!ix && !iy)
					continue;
				const double v = spread(dx + ix * step, dy + iy * step);
				if (v < best) {
					best = v;
					bx = dx + ix * step;
					by = dy + iy * step;
				}
			}
		dx = bx;
		dy = by;
	}
	double *prof = s.profile.ptr<double>(0);
	s.ray_profiles.create(rays.n, N, CV_64F);
	for (int i = 0; i < N; i++) {
		const double rho = rho_data * i / N, w = 1.0 - rho * rho;
		const double cx = e.cx + w * dx, cy = e.cy + w * dy;
		double sum = 0;
		for (int j = 0; j < rays.n; j++) {
			const double pa = rho * e.a * rays.c[j], qb = rho * e.b * rays.s[j];
			const double v = (sample(g, cx + pa * e.ux + qb * e.vx, cy + pa * e.uy + qb * e.vy) - black) * gain;
			s.ray_profiles.at<double>(j, i) = v;
			sum += v;
		}
		prof[i] = sum / rays.n;
	}
	// Each ray's own spectrum: where the rays disagree (strong perspective close up, the tag
	// not flat), averaging them cancels a 1 bit's band, which would then read as a confident 0;
	// the rays' own amplitudes still show it.
	cv::dft(s.ray_profiles, s.ray_spectra, cv::DFT_ROWS);
	d.centre = cv::Point2f(float(e.cx + dx), float(e.cy + dy));
	cv::dft(s.profile, s.spectrum); // CCS packed: Re0, Re1, Im1, ..., Re(N/2)
	const double *X = s.spectrum.ptr<double>(0);
	// The signal's mean is kFourierTagDc whatever the payload: a dark or bright blob inside a
	// ring is not a tag.
	const double mean = X[0] / N;
	if (std::fabs(mean - kFourierTagDc) > p.max_dc_error * 255.0)
		return false;

	const double a1 = fourier_tag_bit_amplitude();
	const double data_radius_px = rho_data * std::min(e.a, e.b);
	const double ring_px =
	    (st.ring_out_frac - st.ring_in_frac) / st.ring_out_frac * std::min(e.a, e.b);
	d.data_radius_px = data_radius_px;
	d.known_bits = 0;
	d.payload = 0;
	d.quality = 0;
	bool run = true;
	for (int k = 0; k < kFourierTagBits; k++) {
		const int f = band_of(k);
		const double amp = 2.0 * std::hypot(X[2 * f - 1], X[2 * f]) / N;
		FourierTagBit &b = d.bits[k];
		const double nu = f / data_radius_px; // cycles per px along the minor axis
		const double band_gain = std::exp(-2.0 * kPi * kPi * blur_sigma_px * blur_sigma_px * nu * nu);
		b.amplitude = amp / a1 / std::max(band_gain, 1e-3);
		b.value = b.amplitude > 0.5;
		double inc = 0; // the rays' mean amplitude of the band, likewise scaled
		for (int j = 0; j < rays.n; j++) {
			const double *R = s.ray_spectra.ptr<double>(j);
			inc += 2.0 * std::hypot(R[2 * f - 1], R[2 * f]) / N;
		}
		b.ray_amplitude = inc / rays.n / a1 / std::max(band_gain, 1e-3);
		// A 0 is known only if the rays agree: each finds the band (nearly) empty, or their
		// mean keeps most of what each finds (a small tag's bands leak into each other, but
		// alike on every ray).
		const bool rays_agree = b.value || b.ray_amplitude < p.max_ray_amplitude_zero ||
					b.amplitude >= p.min_ray_coherence * b.ray_amplitude;
		const bool resolvable = ring_px >= p.min_ring_px && data_radius_px / f >= p.min_period_px &&
					band_gain >= p.min_band_gain && rays_agree;
		b.confidence = resolvable ? std::min(1.0, std::fabs(b.amplitude - 0.5) / 0.5) : 0.0;
		b.known = resolvable && b.confidence >= p.min_confidence;
		if (run && b.known) {
			d.known_bits++;
			if (b.value)
				d.payload |= uint8_t(0x80 >> k);
		} else {
			run = false;
		}
		d.quality += b.known ? b.confidence : 0.0;
	}
	d.quality /= kFourierTagBits;
	return true;
}

} // namespace

double fourier_tag_bit_amplitude()
{
	static const double a = (kFourierTagDc - kFourierTagMarginGrey) / worst_peak();
	return a;
}

cv::Mat fourier_tag_render(uint8_t payload, int size_px, const FourierTagStyle &style)
{
	if (size_px < 8)
		return cv::Mat();
	cv::Mat table;
	signal_table(payload, table);
	const double *t = table.ptr<double>(0);
	cv::Mat img(size_px, size_px, CV_8UC1);
	const double h = size_px / 2.0;
	// 2 x 2 supersampling smooths the border's edges.
	constexpr int kSub = 2;
	for (int y = 0; y < size_px; y++) {
		uint8_t *row = img.ptr<uint8_t>(y);
		for (int x = 0; x < size_px; x++) {
			double acc = 0;
			for (int sy = 0; sy < kSub; sy++) {
				for (int sx = 0; sx < kSub; sx++) {
					const double dx = x + (sx + 0.5) / kSub - h;
					const double dy = y + (sy + 0.5) / kSub - h;
					const double r = std::sqrt(dx * dx + dy * dy) / h;
					double v;
					if (r < style.ring_in_frac) {
						// The signal runs on periodically through the gap
						// (a guard band), so blur at the read window's edge
						// brings in more of the signal, not a step.
						const double u =
						    std::fmod(r / style.data_frac, 1.0) * kTableLen;
						const int i0 = std::min(int(u), kTableLen - 1);
						const double fr = u - i0;
						v = t[i0] + fr * (t[(i0 + 1) % kTableLen] - t[i0]);
					} else if (r < style.ring_out_frac) {
						v = 0;
					} else {
						v = 255;
					}
					acc += v;
				}
			}
			row[x] = cv::saturate_cast<uint8_t>(acc / (kSub * kSub));
		}
	}
	return img;
}

std::vector<FourierTagDetection> fourier_tag_detect(const cv::Mat &input,
						    const FourierTagDetectParams &p)
{
	std::vector<FourierTagDetection> out;
	if (input.empty() || input.depth() != CV_8U || input.rows < 8 || input.cols < 8)
		return out;
	thread_local Scratch s;
	const cv::Mat *g = &input;
	if (input.channels() == 3 || input.channels() == 4) {
		cv::cvtColor(input, s.gray,
			     input.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
		g = &s.gray;
	} else if (input.channels() != 1) {
		return out;
	}
	if (s.profile.empty()) {
		s.profile.create(1, N, CV_64F);
		s.spectrum.create(1, N, CV_64F);
	}

	int block = p.threshold_block_px;
	if (block <= 0)
		block = std::max(11, std::min(g->cols, g->rows) / 4);
	block |= 1;
	cv::adaptiveThreshold(*g, s.bin, 255, cv::ADAPTIVE_THRESH_MEAN_C, cv::THRESH_BINARY_INV,
			      block, p.threshold_offset);
	cv::findContours(s.bin, s.contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);

	// Largest contours (by bounding box: noise makes a small contour long) first, so that a
	// tag's own inner contours fall inside it and are skipped.
	s.order.clear();
	for (size_t i = 0; i < s.contours.size(); i++) {
		if (int(s.contours[i].size()) < p.min_contour_points)
			continue;
		const cv::Rect bb = cv::boundingRect(s.contours[i]);
		if (std::max(bb.width, bb.height) < 2 * p.min_border_radius_px)
			continue;
		// Cheap shape tests before the ellipse fit: an ellipse fills 0.6 (elongated, at 45
		// degrees) to 1 of the ellipse inscribed in its bounding box, and its contour is
		// about as long as that ellipse's perimeter.  Noise blobs and clutter fail most of
		// them.
		const double w = bb.width, h = bb.height;
		const double fill = std::fabs(cv::contourArea(s.contours[i])) / (kPi * w * h / 4);
		const double length = double(s.contours[i].size()) / (kPi * (w + h) / 2);
		if (fill < 0.5 || fill > 1.2 || length < 0.5 || length > 1.6)
			continue;
		s.order.push_back({bb.area(), int(i)});
	}
	std::sort(s.order.begin(), s.order.end(), std::greater<>());

	thread_local Rays rays = make_rays(p.n_rays);
	if (rays.n != std::clamp(p.n_rays, 4, kMaxRays))
		rays = make_rays(p.n_rays);

	for (const std::pair<int, int> &o : s.order) {
		if (int(out.size()) >= p.max_detections)
			break;
		const std::vector<cv::Point> &c = s.contours[o.second];
		const cv::Rect bb = cv::boundingRect(c);
		const cv::Point2f bc(bb.x + bb.width / 2.0f, bb.y + bb.height / 2.0f);
		bool nested = false;
		for (const FourierTagDetection &d : out)
			if (std::hypot(bc.x - d.centre.x, bc.y - d.centre.y) < d.radius_px)
				nested = true;
		if (nested)
			continue;

		cv::RotatedRect r;
		if (!fit_border(c, p, s.inliers, r))
			continue;
		const double a = r.size.width / 2.0, b = r.size.height / 2.0;
		Ellipse e;
		const double ang = r.angle * kPi / 180.0;
		e.cx = r.center.x;
		e.cy = r.center.y;
		e.ux = std::cos(ang);
		e.uy = std::sin(ang);
		e.vx = -e.uy;
		e.vy = e.ux;
		// The contour runs through the centres of the outermost dark pixels, half a pixel
		// inside the edge.
		e.a = a + 0.5;
		e.b = b + 0.5;
		if ((e.a + e.b) / 2 < p.min_border_radius_px)
			continue;

		FourierTagDetection d;
		if (!decode(*g, e, rays, p, s, d))
			continue;
		d.ellipse =
		    cv::RotatedRect(r.center, cv::Size2f(float(2 * e.a), float(2 * e.b)), r.angle);
		d.radius_px = (e.a + e.b) / 2;
		out.push_back(d);
	}
	return out;
}

} // namespace db::vision
