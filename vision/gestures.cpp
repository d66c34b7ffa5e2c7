// SPDX-License-Identifier: Apache-2.0
// RoboChat Gestures: segmentation, shape classification and parameters (vision/gestures.h,
// docs/gestures.md).
#include "gestures.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "robochat.h"

namespace db::vision {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kMaxCoordPx = 1e6; // a coordinate beyond this is garbage, not a detection
constexpr double kMinSidePx = 1;    // nor is a marker smaller than a pixel
// The rest position is the mean of every frame of the rest (a time-independent reference: a
// running average over the last N frames would follow a slow pen at a high frame rate); the
// count stops here only to stay bounded.
constexpr int kRestMeanCap = 1 << 30;

using Pts = std::vector<cv::Point2d>;

bool sane(cv::Point2f p)
{
	return std::isfinite(p.x) && std::isfinite(p.y) && std::abs(p.x) < kMaxCoordPx &&
	       std::abs(p.y) < kMaxCoordPx;
}

// $1 resampling (Wobbrock et al. 2007): n points equally spaced along the path, so the drawing
// speed no longer matters.  closed: around the loop, the first point not repeated.  OpenCV has
// no arc-length resampler.
void resample(const Pts &in, int n, bool closed, Pts &out)
{
	out.clear();
	if (in.empty()) {
		out.assign(n, cv::Point2d());
		return;
	}
	const size_t m = in.size() + (closed ? 1 : 0);
	auto at = [&](size_t i) { return in[i % in.size()]; };
	double len = 0;
	for (size_t i = 1; i < m; i++)
		len += cv::norm(at(i) - at(i - 1));
	if (!(len > 1e-12)) {
		out.assign(n, in[0]);
		return;
	}
	const double step = closed ? len / n : len / (n - 1);
	out.push_back(at(0));
	double want = step, done = 0;
	for (size_t i = 1; i < m && (int)out.size() < n; i++) {
		const cv::Point2d a = at(i - 1), b = at(i);
		const double seg = cv::norm(b - a);
		while (seg > 0 && want <= done + seg + 1e-12 && (int)out.size() < n) {
			out.push_back(a + (b - a) * std::min(1.0, (want - done) / seg));
			want += step;
		}
		done += seg;
	}
	while ((int)out.size() < n)
		out.push_back(in.back()); // rounding: the path's last point
}

// Centroid to the origin, RMS radius 1 (scale and position no longer matter).
void normalise(Pts &p)
{
	cv::Point2d c;
	for (const auto &q : p)
		c += q;
	c *= 1.0 / std::max<size_t>(1, p.size());
	double r2 = 0;
	for (auto &q : p) {
		q -= c;
		r2 += q.dot(q);
	}
	const double r = std::sqrt(r2 / std::max<size_t>(1, p.size()));
	if (r > 1e-12)
		for (auto &q : p)
			q *= 1 / r;
}

// Principal axes (cv::PCA): the major axis's direction and both axes' standard deviations.
void principal_axes(const Pts &p, cv::Point2d &major, double &sd_major, double &sd_minor)
{
	major = cv::Point2d(1, 0);
	sd_major = sd_minor = 0;
	if (p.size() < 2)
		return;
	cv::Mat data((int)p.size(), 2, CV_64F);
	for (size_t i = 0; i < p.size(); i++) {
		data.at<double>((int)i, 0) = p[i].x;
		data.at<double>((int)i, 1) = p[i].y;
	}
	cv::PCA pca(data, cv::noArray(), cv::PCA::DATA_AS_ROW);
	major = cv::Point2d(pca.eigenvectors.at<double>(0, 0), pca.eigenvectors.at<double>(0, 1));
	sd_major = std::sqrt(std::max(0.0, pca.eigenvalues.at<double>(0)));
	if (pca.eigenvalues.rows > 1)
		sd_minor = std::sqrt(std::max(0.0, pca.eigenvalues.at<double>(1)));
}

// Stretch the minor axis toward the major one, at most max_gain times, then normalise again: an
// ellipse drawn for a circle, a rectangle for a square match their template.
void whiten(Pts &p, double max_gain)
{
	cv::Point2d u;
	double a, b;
	principal_axes(p, u, a, b);
	if (!(a > 1e-12))
		return;
	const double gain = std::min(max_gain, b > 1e-12 ? a / b : max_gain);
	const cv::Point2d v(-u.y, u.x);
	for (auto &q : p) {
		const double s = q.dot(u), t = q.dot(v);
		q = u * s + v * (t * gain);
	}
	normalise(p);
}

struct ShapeClass {
	std::string name;
	bool closed = false;
	double tol_rad = kPi; // the largest tilt accepted; pi: any
	bool whiten = false;
	std::vector<Pts> variants; // resampled, normalised
};

// The template distance: the RMS distance between the drawing and a template, both resampled
// to n points and normalised, after the best rotation within +-tol (Protractor's closed form,
// Li 2010: the rotation maximising sum p . R t, clamped) and, for closed shapes, the best
// starting point.  0 = identical; two unrelated shapes are about 1 apart.  Hand-written because
// cv::matchShapes (Hu moments) is blind to exactly what gestures carry: the direction of travel,
// rotation (a stroke's direction, V against ^) and mirror images (clockwise against
// counter-clockwise), and degenerate for a straight line.
double template_distance(const Pts &p, const ShapeClass &c, double &rot_rad)
{
	const int n = (int)p.size();
	double best = 1e9;
	rot_rad = 0;
	for (const Pts &t : c.variants) {
		const int shifts = c.closed ? n : 1;
		for (int s = 0; s < shifts; s++) {
			double a = 0, b = 0;
			for (int i = 0; i < n; i++) {
				const cv::Point2d &q = t[(i + s) % n], &r = p[i];
				a += r.x * q.x + r.y * q.y;
				b += q.x * r.y - q.y * r.x;
			}
			const double th = std::clamp(std::atan2(b, a), -c.tol_rad, c.tol_rad);
			const double cosim = (a * std::cos(th) + b * std::sin(th)) / n;
			const double d = std::sqrt(std::max(0.0, 2 - 2 * cosim));
			if (d < best)
				best = d, rot_rad = th;
		}
	}
	return best;
}

// A shake is one-dimensional, where point-to-point templates are at their weakest: legs of
// unequal length shift every later point.  Its distance is instead the drawing's RMS distance
// from its principal line, in RMS radii (a template distance that ignores the order along the
// line), provided the drawing turns back along that line at least twice; else it is far.
double shake_distance(const Pts &p, double &rot_rad)
{
	cv::Point2d u;
	double a, b;
	principal_axes(p, u, a, b);
	rot_rad = std::atan2(u.y, u.x);
	double lo = 1e9, hi = -1e9;
	for (const auto &q : p)
		lo = std::min(lo, q.dot(u)), hi = std::max(hi, q.dot(u));
	const double h = 0.5 * (hi - lo); // tunable: a turn back counts once it has gone this far
	int reversals = 0, dir = 0;
	double ext = p.empty() ? 0 : p[0].dot(u);
	for (const auto &q : p) {
		const double s = q.dot(u);
		if (dir >= 0 && s > ext)
			ext = s, dir = dir == 0 && s - p[0].dot(u) > h ? 1 : dir;
		else if (dir <= 0 && s < ext)
			ext = s, dir = dir == 0 && p[0].dot(u) - s > h ? -1 : dir;
		if (dir == 1 && ext - s > h)
			reversals++, dir = -1, ext = s;
		else if (dir == -1 && s - ext > h)
			reversals++, dir = 1, ext = s;
	}
	const double r = std::sqrt(a * a + b * b);
	const double off_line = r > 1e-12 ? b / r : 1;
	return reversals >= 2 ? off_line : 1 + off_line;
}

Pts transformed(const Pts &in, int quarter_turns, bool mirror, bool reverse)
{
	Pts out = in;
	for (auto &q : out) {
		if (mirror)
			q.x = -q.x;
		for (int k = 0; k < quarter_turns; k++)
			q = cv::Point2d(-q.y, q.x);
	}
	if (reverse)
		std::reverse(out.begin(), out.end());
	return out;
}

// Every variant of the polylines under the given symmetries (turns: also the three quarter
// turns; mirror: also mirrored; reverse: also drawn backwards), resampled and normalised.
void add_variants(ShapeClass &c, const std::vector<Pts> &polys, int n, bool turns, bool mirror,
		  bool reverse)
{
	for (const Pts &poly : polys)
		for (int q = 0; q < (turns ? 4 : 1); q++)
			for (int m = 0; m < (mirror ? 2 : 1); m++)
				for (int r = 0; r < (reverse ? 2 : 1); r++) {
					Pts v;
					resample(transformed(poly, q, m, r), n, c.closed, v);
					normalise(v);
					c.variants.push_back(std::move(v));
				}
}

// The gesture set (docs/gestures.md "The gesture set"), in the diver's view: x right, y up.
std::vector<ShapeClass> make_classes(int n, double tol_rad)
{
	std::vector<ShapeClass> cs;
	auto add = [&](const char *name, bool closed, double tol, bool wh) -> ShapeClass & {
		cs.emplace_back();
		cs.back().name = name;
		cs.back().closed = closed;
		cs.back().tol_rad = tol;
		cs.back().whiten = wh;
		return cs.back();
	};
	add_variants(add("stroke", false, kPi, false), {{{0, 0}, {1, 0}}}, n, false, false, false);
	Pts ring;
	for (int k = 0; k < 72; k++)
		ring.emplace_back(std::cos(2 * kPi * k / 72), std::sin(2 * kPi * k / 72));
	add_variants(add("circle_ccw", true, kPi, true), {ring}, n, false, false, false);
	add_variants(add("circle_cw", true, kPi, true), {Pts(ring.rbegin(), ring.rend())}, n, false,
		     false, false);
	const Pts square = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
	add_variants(add("box", true, tol_rad, true), {square}, n, false, false, true);
	// Z (top left, top right, bottom left, bottom right) and a four-stroke zig-zag, any quarter
	// turn (N is a Z on its side), mirrored or backwards.
	const Pts z = {{-1, 1}, {1, 1}, {-1, -1}, {1, -1}};
	const Pts w = {{-2, 1}, {-1, -1}, {0, 1}, {1, -1}, {2, 1}};
	add_variants(add("zigzag", false, tol_rad, false), {z, w}, n, true, true, true);
	// V and a check mark (short arm down, long arm up), mirrored or backwards, not upside down.
	const Pts v = {{-1, 1}, {0, -1}, {1, 1}}, check = {{-1, 0}, {-0.4, -0.8}, {1, 1}};
	add_variants(add("check", false, tol_rad, false), {v, check}, n, false, true, true);
	// X in one motion: a diagonal, up (or down) a side, the other diagonal; from any corner.
	const Pts x = {{-1, 1}, {1, -1}, {1, 1}, {-1, -1}};
	add_variants(add("cross", false, tol_rad, false), {x}, n, true, true, true);
	// Back and forth along one line: no template (shake_distance).
	add("shake", false, kPi, false);
	return cs;
}

int bin3(double v, const std::array<double, 2> &edges, const std::array<int, 3> &digits)
{
	return v < edges[0] ? digits[0] : v < edges[1] ? digits[1] : digits[2];
}

std::string fmt(const char *f, double a, double b = 0)
{
	char buf[160];
	std::snprintf(buf, sizeof buf, f, a, b);
	return buf;
}

struct Sample {
	double t_s;
	cv::Point2d p; // the pen relative to the anchor, in anchor sides, image axes (y down)
};

} // namespace

const char *to_string(GestureStatus s)
{
	switch (s) {
	case GestureStatus::Recognised: return "recognised";
	case GestureStatus::TooShort: return "too short";
	case GestureStatus::TooLong: return "too long";
	case GestureStatus::AnchorLost: return "anchor lost";
	case GestureStatus::Unrecognised: return "unrecognised";
	}
	return "?";
}

const std::vector<std::string> &gesture_shapes()
{
	static const std::vector<std::string> s = {"stroke", "circle_cw", "circle_ccw", "box", "zigzag",
						   "check",  "cross",     "shake",      "hold"};
	return s;
}

struct GestureRecognizer::Impl {
	GestureParams p;
	std::vector<ShapeClass> classes;
	GestureResult result;
	State state = State::Idle;

	// The markers' last accepted sightings.
	bool anchor_valid = false, pen_valid = false;
	double anchor_t = 0, pen_t = 0, last_t = 0;
	bool have_t = false;
	cv::Point2d anchor_px, pen_rel;
	double side_px = 0; // smoothed anchor side
	double angle_rad = 0;

	// Idle: where the pen rests.
	bool rest_valid = false, rest_counts = false;
	cv::Point2d rest;
	int rest_n = 0;
	double rest_since = 0, rest_last_t = 0;

	// Drawing / Cooldown.
	std::vector<Sample> track;
	double t_start = 0;
	cv::Point2d still_ref; // the mean of the pen's points since still_since (all near it)
	int still_n = 0;
	double still_since = 0;
	Sample last_seen{0, {}};  // the pen's last point, stored or not
	int stride = 1, skip = 0; // after decimation, one gated point in `stride` is stored
	double cos_sum = 0, sin_sum = 0;
	cv::Point2d rest_after; // where the pen came to rest at the end of the last motion

	// Classification buffers, reused.
	mutable Pts work, gated, cand, cand_w;

	void clear_motion()
	{
		track.clear();
		cos_sum = sin_sum = 0;
		stride = 1;
		skip = 0;
	}
	void start_rest(cv::Point2d at, double t, bool counts)
	{
		rest_valid = true;
		rest_counts = counts;
		rest = at;
		rest_n = 1;
		rest_since = rest_last_t = t;
	}
	// The pen's new point: true while it stays still (within still_radius of the still run's
	// mean, which follows the pen as it settles), false when it moved and a new run starts.
	bool still_update(double t)
	{
		if (cv::norm(pen_rel - still_ref) > p.still_radius_sides) {
			still_ref = pen_rel;
			still_n = 1;
			still_since = t;
			return false;
		}
		still_n = std::min(still_n + 1, kRestMeanCap);
		still_ref += (pen_rel - still_ref) * (1.0 / still_n);
		return true;
	}
	// Store a point of the motion.  Only points min_step_sides from the last stored one count
	// (a resting or slowly moving pen adds none, whatever the frame rate); at the cap, every
	// other point is dropped and from then on every other point is stored, so the track stays
	// evenly thinned and never grows beyond max_points.
	void record(double t, cv::Point2d q)
	{
		last_seen = Sample{t, q};
		if (!track.empty() && cv::norm(q - track.back().p) < p.min_step_sides)
			return;
		if (++skip < stride)
			return;
		skip = 0;
		if (track.size() >= p.max_points) {
			size_t k = 0;
			for (size_t i = 0; i < track.size(); i += 2)
				track[k++] = track[i];
			track.resize(k);
			stride = std::min(stride * 2, 1 << 20);
		}
		track.push_back(last_seen);
	}
	// The track in the diver's view (x right, y up), in anchor sides.
	void diver_view(size_t n, Pts &out) const
	{
		const double a = p.use_anchor_rotation ? std::atan2(sin_sum, cos_sum) : 0;
		const double c = std::cos(a), s = std::sin(a);
		out.clear();
		for (size_t i = 0; i < n && i < track.size(); i++) {
			const cv::Point2d q = track[i].p;
			const double xa = c * q.x + s * q.y, ya = -s * q.x + c * q.y;
			out.emplace_back(p.mirror ? -xa : xa, -ya);
		}
	}
	GestureResult rejected(GestureStatus st, std::string why, double t0, double t1) const
	{
		GestureResult r;
		r.status = st;
		r.reason = std::move(why);
		r.t_start_s = t0;
		r.t_end_s = t1;
		r.duration_s = t1 - t0;
		return r;
	}
	GestureResult classify(const Pts &pts, double t0, double t1) const;
	void finish(bool ended_still);
	bool frame(double t, bool a_ok, cv::Point2d a, bool b_ok, cv::Point2d b, double side, double ang);
};

GestureRecognizer::GestureRecognizer(const GestureParams &params) : impl_(new Impl)
{
	GestureParams &p = impl_->p = params;
	if (p.anchor_id == p.pen_id)
		throw std::invalid_argument("gestures: the anchor and the pen need different ids");
	std::vector<std::string> cmds(p.stroke_commands.begin(), p.stroke_commands.end());
	for (const std::string *c : {&p.circle_command, &p.box_command, &p.zigzag_command,
				     &p.check_command, &p.cross_command, &p.shake_command, &p.hold_command})
		cmds.push_back(*c);
	for (const std::string &c : cmds) {
		Token t;
		if (!robochat_lex(c, t) || t.kind == TokenKind::Digit)
			throw std::invalid_argument("gestures: '" + c + "' is not a RoboChat command");
	}
	p.resample_points = std::clamp(p.resample_points, 16, 256);
	p.max_points = std::max<size_t>(p.max_points, 32);
	p.n_best = std::min<size_t>(p.n_best, 16);
	impl_->classes = make_classes(p.resample_points, p.rotation_tolerance_deg * kPi / 180);
	impl_->track.reserve(p.max_points + 1);
}

GestureRecognizer::~GestureRecognizer() = default;

const GestureResult &GestureRecognizer::result() const { return impl_->result; }
GestureRecognizer::State GestureRecognizer::state() const { return impl_->state; }
size_t GestureRecognizer::track_points() const { return impl_->track.size(); }
const GestureParams &GestureRecognizer::params() const { return impl_->p; }

void GestureRecognizer::reset()
{
	Impl &m = *impl_;
	m.state = State::Idle;
	m.anchor_valid = m.pen_valid = m.rest_valid = false;
	m.clear_motion();
}

GestureResult GestureRecognizer::classify(const std::vector<cv::Point2f> &pts, double t0,
					  double t1) const
{
	Pts d;
	for (const auto &q : pts)
		if (sane(q))
			d.emplace_back(q.x, q.y);
	return impl_->classify(d, t0, t1);
}

GestureResult GestureRecognizer::Impl::classify(const Pts &pts, double t0, double t1) const
{
	GestureResult r;
	r.t_start_s = t0;
	r.t_end_s = t1;
	r.duration_s = t1 - t0;
	if (pts.size() >= 2) {
		std::vector<cv::Point2f> f(pts.begin(), pts.end());
		cv::Point2f c;
		float rad = 0;
		cv::minEnclosingCircle(f, c, rad);
		r.size_sides = 2.0 * rad;
	}
	r.speed = bin3(r.duration_s, p.duration_edges_s, p.speed_digits);
	if (pts.size() < 2 || r.size_sides < p.min_size_sides) {
		r.status = GestureStatus::TooShort;
		r.reason = fmt("the drawing is %.1f sides across; at least %.1f are needed", r.size_sides,
			       p.min_size_sides);
		return r;
	}
	if (r.duration_s < p.min_duration_s) {
		r.status = GestureStatus::TooShort;
		r.reason = fmt("the motion took %.2f s; at least %.2f s are needed", r.duration_s,
			       p.min_duration_s);
		return r;
	}

	// Jitter gate: a point counts once it is min_step_sides from the last one kept, so a pen
	// that slows down (at a corner, at the end) does not pile up noise.
	gated.clear();
	gated.push_back(pts.front());
	for (size_t i = 1; i < pts.size(); i++)
		if (cv::norm(pts[i] - gated.back()) >= p.min_step_sides)
			gated.push_back(pts[i]);
	if (gated.size() > 1 && cv::norm(pts.back() - gated.back()) > 0)
		gated.back() = pts.back();
	else if (gated.size() == 1)
		gated.push_back(pts.back());

	resample(gated, p.resample_points, false, cand);
	normalise(cand);
	// Closed shapes are matched up to where the drawing first comes back to its start, so a
	// circle drawn one and a bit times round is a circle.
	const int n = p.resample_points;
	int close_at = n - 1;
	double close_d = 1e9;
	for (int i = (3 * n) / 4; i < n; i++)
		if (cv::norm(cand[i] - cand[0]) < close_d)
			close_d = cv::norm(cand[i] - cand[0]), close_at = i;
	if (close_at < n - 1 && close_d < 0.3) { // tunable: "back at the start", in RMS radii
		work.assign(cand.begin(), cand.begin() + close_at + 1);
		resample(work, n, false, cand_w);
		normalise(cand_w);
	} else {
		cand_w = cand;
	}
	whiten(cand_w, 2.5); // tunable: an ellipse up to 2.5 : 1 is a circle, a rectangle a box

	// Distances -> probabilities, with "none of these" as one more class at reject_distance.
	struct Score {
		int cls;
		double d, rot, logit, prob;
	};
	std::vector<Score> sc;
	for (size_t k = 0; k < classes.size(); k++) {
		Score s{(int)k, 0, 0, 0, 0};
		s.d = classes[k].variants.empty()
			      ? shake_distance(cand, s.rot)
			      : template_distance(classes[k].whiten ? cand_w : cand, classes[k], s.rot);
		sc.push_back(s);
	}
	sc.push_back(Score{-1, p.reject_distance, 0, 0, 0});
	const double sig = std::max(1e-6, p.match_sigma);
	double top = -1e300, sum = 0;
	for (auto &s : sc)
		top = std::max(top, s.logit = -(s.d / sig) * (s.d / sig));
	for (auto &s : sc)
		sum += s.prob = std::exp(s.logit - top);
	for (auto &s : sc)
		s.prob /= sum;
	std::sort(sc.begin(), sc.end(), [](const Score &a, const Score &b) {
		return a.prob != b.prob ? a.prob > b.prob : a.cls < b.cls;
	});
	for (const Score &s : sc)
		if (s.cls >= 0 && r.alternatives.size() < p.n_best)
			r.alternatives.emplace_back(classes[s.cls].name, s.prob);
	const Score &best = sc[0];
	r.confidence = best.prob - sc[1].prob;
	r.distance = best.cls >= 0 ? best.d : sc[1].d;
	if (best.cls < 0) {
		r.status = GestureStatus::Unrecognised;
		r.shape = r.alternatives.empty() ? "" : r.alternatives[0].first;
		r.reason = fmt("no shape is close enough (best %.2f from its template, at most %.2f)",
			       sc[1].d, p.reject_distance);
		r.confidence = 0;
		return r;
	}
	r.shape = classes[best.cls].name;
	r.orientation_deg = best.rot * 180 / kPi;

	std::string cmd;
	if (r.shape == "stroke") {
		cv::Point2d u;
		double a, b;
		principal_axes(gated, u, a, b);
		if (u.dot(pts.back() - pts.front()) < 0)
			u = -u;
		double deg = std::atan2(u.y, u.x) * 180 / kPi;
		if (deg < 0)
			deg += 360;
		r.orientation_deg = deg;
		r.direction = (int)std::floor((deg + 22.5) / 45) % kGestureDirections;
		const double off = std::abs(deg - r.direction * 45.0);
		const double margin = 22.5 - std::min(off, 360 - off);
		if (p.orientation_margin_deg > 0)
			r.confidence *= std::clamp(margin / p.orientation_margin_deg, 0.0, 1.0);
		cmd = p.stroke_commands[r.direction];
	} else if (r.shape == "circle_cw" || r.shape == "circle_ccw") {
		cmd = p.circle_command;
		r.orientation_deg = 0; // a circle has none: its tilt is its starting point
	} else if (r.shape == "box") {
		cmd = p.box_command;
	} else if (r.shape == "zigzag") {
		cmd = p.zigzag_command;
		r.out_of_band = true;
	} else if (r.shape == "check") {
		cmd = p.check_command;
	} else if (r.shape == "cross") {
		cmd = p.cross_command;
	} else {
		cmd = p.shake_command;
	}
	if (r.confidence < p.min_confidence) {
		r.status = GestureStatus::Unrecognised;
		r.out_of_band = false;
		r.reason = "best shape " + r.shape + fmt(" at confidence %.2f, under %.2f", r.confidence,
							   p.min_confidence);
		return r;
	}
	r.status = GestureStatus::Recognised;
	r.command = cmd;
	Token tok;
	robochat_lex(cmd, tok); // checked by the constructor
	const bool action = tok.kind == TokenKind::Action;
	const bool takes_number = action && param_kind(tok.action) != ParamKind::None;
	if (p.emit_speed && !r.out_of_band && action &&
	    param_kind(tok.action) == ParamKind::Duration) {
		r.tokens.push_back("SPEED");
		r.tokens.push_back(std::to_string(r.speed));
	}
	r.tokens.push_back(cmd);
	if (takes_number) {
		r.parameter = bin3(r.size_sides, p.size_edges_sides, p.size_digits);
		r.tokens.push_back(std::to_string(r.parameter));
	}
	return r;
}

// The motion in the track has ended: classify it into result.  ended_still: the pen has rested
// since still_since, and the rest is one point, where it rested; else it ends where it was last
// seen.  (The track has room for this one point beyond max_points.)
void GestureRecognizer::Impl::finish(bool ended_still)
{
	Pts pts;
	double t_end;
	if (ended_still) {
		while (track.size() > 1 && track.back().t_s >= still_since)
			track.pop_back();
		rest_after = still_ref;
		track.push_back(Sample{still_since, still_ref});
		t_end = still_since;
	} else {
		if (track.empty() || last_seen.t_s > track.back().t_s)
			track.push_back(last_seen);
		t_end = last_seen.t_s;
	}
	diver_view(track.size(), pts);
	result = classify(pts, t_start, t_end);
	clear_motion();
}

bool GestureRecognizer::feed(double t_s, const std::vector<Marker> &markers)
{
	const GestureParams &p = impl_->p;
	const Marker *a = nullptr, *b = nullptr;
	for (const Marker &m : markers) {
		if (m.family != p.family || !m.complete)
			continue;
		if (m.id == p.anchor_id && (!a || m.quality > a->quality))
			a = &m;
		if (m.id == p.pen_id && (!b || m.quality > b->quality))
			b = &m;
	}
	float ang = 0;
	if (a) {
		const cv::Point2f e = a->corners[1] - a->corners[0];
		ang = std::atan2(e.y, e.x);
	}
	return feed_points(t_s, a != nullptr, a ? a->centre : cv::Point2f(), b != nullptr,
			   b ? b->centre : cv::Point2f(), a ? (float)a->side_px : 0.f, ang);
}

bool GestureRecognizer::feed_points(double t_s, bool anchor_seen, cv::Point2f anchor_px,
				    bool pen_seen, cv::Point2f pen_px, float anchor_side_px,
				    float anchor_angle_rad)
{
	Impl &m = *impl_;
	if (!std::isfinite(t_s) || (m.have_t && t_s < m.last_t))
		return false;
	m.have_t = true;
	m.last_t = t_s;
	const bool a_ok = anchor_seen && sane(anchor_px) && std::isfinite(anchor_side_px) &&
			  anchor_side_px >= kMinSidePx && anchor_side_px < kMaxCoordPx &&
			  std::isfinite(anchor_angle_rad);
	const bool b_ok = pen_seen && sane(pen_px);
	return m.frame(t_s, a_ok, cv::Point2d(anchor_px.x, anchor_px.y), b_ok,
		       cv::Point2d(pen_px.x, pen_px.y), anchor_side_px, anchor_angle_rad);
}

bool GestureRecognizer::Impl::frame(double t, bool a_ok, cv::Point2d a, bool b_ok, cv::Point2d b,
				    double side, double ang)
{
	const double bridge = p.dropout_bridge_s;
	// The anchor: a jump faster than max_speed is a misdetection, not the anchor.
	if (anchor_valid && t - anchor_t > bridge)
		anchor_valid = false;
	if (a_ok && anchor_valid) {
		const double jump = cv::norm(a - anchor_px) / side_px;
		if (jump > p.max_speed_sides_s * (t - anchor_t) + p.still_radius_sides ||
		    std::abs(side - side_px) > 0.5 * side_px)
			a_ok = false;
	}
	if (a_ok) {
		// tunable: the side is smoothed (its detection jitters by a percent or two)
		side_px = anchor_valid ? 0.8 * side_px + 0.2 * side : side;
		anchor_px = a;
		angle_rad = ang;
		anchor_t = t;
		anchor_valid = true;
	}
	// The pen, relative to the anchor (its last sighting, within the bridge).
	if (pen_valid && t - pen_t > bridge)
		pen_valid = false;
	bool have_pt = false;
	if (b_ok && anchor_valid) {
		const cv::Point2d rel = (b - anchor_px) * (1 / side_px);
		if (!pen_valid ||
		    cv::norm(rel - pen_rel) <= p.max_speed_sides_s * (t - pen_t) + p.still_radius_sides) {
			have_pt = true;
			pen_rel = rel;
			pen_t = t;
			pen_valid = true;
		}
	}

	switch (state) {
	case State::Idle:
		if (!anchor_valid || !pen_valid) {
			rest_valid = false;
			return false;
		}
		if (!have_pt)
			return false;
		if (!rest_valid) {
			start_rest(pen_rel, t, true);
			return false;
		}
		if (cv::norm(pen_rel - rest) <= p.still_radius_sides) {
			rest_n = std::min(rest_n + 1, kRestMeanCap);
			rest += (pen_rel - rest) * (1.0 / rest_n);
			rest_last_t = t;
			const bool near = cv::norm(rest) <= p.hold_near_sides;
			if (rest_counts && near && t - rest_since >= p.hold_s) {
				rest_counts = false;
				GestureResult r;
				r.status = GestureStatus::Recognised;
				r.command = p.hold_command;
				r.tokens = {p.hold_command};
				r.confidence = 1;
				r.shape = "hold";
				r.t_start_s = rest_since;
				r.t_end_s = t;
				r.duration_s = t - rest_since;
				r.alternatives = {{"hold", 1.0}};
				result = r;
				return true;
			}
			return false;
		}
		// The pen left its rest: a motion starts there.
		clear_motion();
		track.push_back(Sample{rest_last_t, rest});
		record(t, pen_rel);
		cos_sum = std::cos(angle_rad);
		sin_sum = std::sin(angle_rad);
		t_start = rest_last_t;
		still_ref = pen_rel;
		still_n = 1;
		still_since = t;
		rest_valid = false;
		state = State::Drawing;
		return false;

	case State::Drawing:
		if (!anchor_valid) {
			result = rejected(GestureStatus::AnchorLost,
					  fmt("the anchor was out of view for more than %.2f s", bridge),
					  t_start, t);
			clear_motion();
			state = State::Idle;
			rest_valid = false;
			return true;
		}
		if (!pen_valid) {
			finish(false);
			state = State::Idle;
			rest_valid = false;
			return true;
		}
		if (have_pt) {
			record(t, pen_rel);
			cos_sum += std::cos(angle_rad);
			sin_sum += std::sin(angle_rad);
			if (still_update(t) && t - still_since >= p.end_still_s) {
				const double since = still_since;
				finish(true);
				state = State::Idle;
				// A tiny motion does not spoil a hold; the rest after a gesture is no hold.
				start_rest(rest_after, since, result.status == GestureStatus::TooShort);
				return true;
			}
		}
		if (t - t_start > p.max_duration_s) {
			result = rejected(GestureStatus::TooLong,
					  fmt("the motion lasted more than %.1f s", p.max_duration_s),
					  t_start, t);
			clear_motion();
			state = State::Cooldown;
			return true;
		}
		return false;

	case State::Cooldown:
		if (!anchor_valid || !pen_valid) {
			state = State::Idle;
			rest_valid = false;
			return false;
		}
		if (have_pt) {
			if (still_update(t) && t - still_since >= p.end_still_s) {
				state = State::Idle;
				start_rest(still_ref, still_since, false);
			}
		}
		return false;
	}
	return false;
}

} // namespace db::vision
