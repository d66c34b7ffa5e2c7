// SPDX-License-Identifier: Apache-2.0
// RoboChat Gestures (vision/gestures.h, docs/gestures.md): every gesture of the set drawn 200
// times by a seeded generator (hand wobble, jitter, tilt, aspect, size, pace, frame rate, marker
// size, dropped frames) gives its command and parameter; ambiguous drawings are less sure and
// scribbles give no command; the segmentation's rules one by one; the tokens compile; garbage
// never crashes nor grows the track; and the recogniser fed from real detections of rendered
// frames.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <cstdio>
#include <limits>
#include <map>
#include <random>

#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

#include "../../vision/gestures.h"
#include "../../vision/robochat.h"

using namespace db::vision;

namespace {

constexpr double kPi = 3.14159265358979323846;

enum class G { Stroke, CircleCw, CircleCcw, Box, Zigzag, Check, Cross, Shake, Hold };

const char *name(G g)
{
	static const char *n[] = {"stroke", "circle_cw", "circle_ccw", "box", "zigzag",
				  "check",  "cross",     "shake",      "hold"};
	return n[int(g)];
}

using Poly = std::vector<cv::Point2d>;

// The strokes of a drawing (each a polyline the pen traverses without stopping), in the diver's
// view (x right, y up), about unit size.  Human imprecision: every vertex moves by N(0, wobble).
std::vector<Poly> ideal(G g, std::mt19937 &rng, double wobble)
{
	std::uniform_real_distribution<double> u(0, 1);
	std::normal_distribution<double> n(0, wobble);
	auto w = [&](double x, double y) { return cv::Point2d(x + n(rng), y + n(rng)); };
	auto legs = [](const Poly &v) {
		std::vector<Poly> s;
		for (size_t i = 1; i < v.size(); i++)
			s.push_back({v[i - 1], v[i]});
		return s;
	};
	switch (g) {
	case G::Stroke:
		return {{w(0, 0), w(1, 0)}};
	case G::CircleCw:
	case G::CircleCcw: {
		// One to 1.1 turns from anywhere, lopsided: the radius drifts by N(0, wobble).
		const double a0 = u(rng) * 2 * kPi, turns = 1.0 + 0.1 * u(rng);
		const double sign = g == G::CircleCcw ? 1 : -1, r1 = 1 + n(rng), r2 = 1 + n(rng);
		Poly c;
		for (int k = 0; k <= 80; k++) {
			const double f = k / 80.0, a = a0 + sign * turns * 2 * kPi * f, r = r1 + (r2 - r1) * f;
			c.emplace_back(r * std::cos(a), r * std::sin(a));
		}
		return {c};
	}
	case G::Box: { // from any corner, either way round
		const Poly sq = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
		const int start = int(u(rng) * 4) % 4;
		const bool cw = u(rng) < 0.5;
		Poly v;
		for (int k = 0; k <= 4; k++) {
			const cv::Point2d q = sq[((cw ? -k : k) + start + 8) % 4];
			v.push_back(w(q.x, q.y));
		}
		return legs(v);
	}
	case G::Zigzag: {
		Poly z = {w(-1, 1), w(1, 1), w(-1, -1), w(1, -1)};
		if (u(rng) < 0.3) // N: a Z on its side
			for (auto &q : z)
				q = cv::Point2d(-q.y, q.x);
		return legs(z);
	}
	case G::Check: // a V or a check mark
		return legs(u(rng) < 0.5 ? Poly{w(-1, 1), w(0, -1), w(1, 1)}
					 : Poly{w(-1, 0), w(-0.4, -0.8), w(1, 1)});
	case G::Cross: // from the top left or the top right corner
		return legs(u(rng) < 0.5 ? Poly{w(-1, 1), w(1, -1), w(1, 1), w(-1, -1)}
					 : Poly{w(1, 1), w(-1, -1), w(-1, 1), w(1, -1)});
	case G::Shake: { // 3 to 5 legs
		const int n_legs = 3 + int(u(rng) * 3);
		Poly v;
		for (int k = 0; k <= n_legs; k++)
			v.push_back(w(k % 2 ? 1 : -1, 0.1 * (u(rng) - 0.5)));
		return legs(v);
	}
	case G::Hold:
		break;
	}
	return {};
}

// A camera's view of the two markers (image pixels).
struct Frame {
	double t_s;
	bool anchor_seen, pen_seen;
	cv::Point2f anchor_px, pen_px;
	float side_px;
};

struct DrawOpts {
	double size_sides = 5; // the smallest enclosing circle's diameter
	double tilt_deg = 0;
	double aspect = 1;     // y scaled by this before the tilt
	double pace = 1;       // time factor: 0.7 fast .. 1.6 slow
	double fps = 30;
	double side_px = 40;
	double jitter_sides = 0.05; // Gaussian, on the pen (a third of it on the anchor)
	double drop_p = 0.05;       // each frame's pen missing with this probability, the anchor half as often
	double rest_before_s = 0.4, rest_after_s = 1.0;
	cv::Point2d offset_sides{-6, 0}; // the drawing's centre from the anchor, diver's view
	bool pen_leaves = false;         // the pen leaves the view after drawing instead of resting
	cv::Point2d anchor_px{320, 240};
};

double enclosing_diameter(const std::vector<Poly> &s)
{
	std::vector<cv::Point2f> f;
	for (const Poly &p : s)
		for (const auto &q : p)
			f.emplace_back((float)q.x, (float)q.y);
	cv::Point2f c;
	float r;
	cv::minEnclosingCircle(f, c, r);
	return 2 * r;
}

// The frames of one drawing: the pen rests at the start, draws (slowing down at each stroke's
// ends, as hands do), then rests again or leaves.  Diver's view -> image: x mirrored, y down.
std::vector<Frame> render(std::vector<Poly> strokes, const DrawOpts &o, std::mt19937 &rng)
{
	const double c = std::cos(o.tilt_deg * kPi / 180), s = std::sin(o.tilt_deg * kPi / 180);
	for (Poly &p : strokes)
		for (auto &q : p)
			q = cv::Point2d(c * q.x - s * q.y * o.aspect, s * q.x + c * q.y * o.aspect);
	const double scale = o.size_sides / std::max(1e-9, enclosing_diameter(strokes));
	cv::Point2d centre;
	int n = 0;
	for (Poly &p : strokes)
		for (auto &q : p) {
			q *= scale;
			centre += q, n++;
		}
	centre *= 1.0 / n;
	std::vector<double> len, dur;
	double total = 0;
	for (Poly &p : strokes) {
		double l = 0;
		for (size_t i = 1; i < p.size(); i++)
			l += cv::norm(p[i] - p[i - 1]);
		len.push_back(l);
		// Movement time grows slowly with size (isochrony): big strokes are drawn faster.
		dur.push_back((0.3 + 0.08 * l) * o.pace);
		total += dur.back();
	}
	if (total > 6) { // nobody takes longer than this (max_duration_s is 8 s)
		for (double &d : dur)
			d *= 6 / total;
		total = 6;
	}
	auto pos = [&](double t) { // the pen during the drawing, t in [0, total]
		for (size_t k = 0; k < strokes.size(); k++) {
			if (t > dur[k] && k + 1 < strokes.size()) {
				t -= dur[k];
				continue;
			}
			const double tau = std::clamp(t / dur[k], 0.0, 1.0);
			double want = len[k] * tau * tau * (3 - 2 * tau); // smoothstep: slow at the ends
			const Poly &p = strokes[k];
			for (size_t i = 1; i < p.size(); i++) {
				const double l = cv::norm(p[i] - p[i - 1]);
				if (want <= l || i + 1 == p.size())
					return p[i - 1] + (p[i] - p[i - 1]) * (l > 0 ? std::min(1.0, want / l) : 0.0);
				want -= l;
			}
			return p.back();
		}
		return strokes.back().back();
	};
	std::normal_distribution<double> jit(0, 1);
	std::uniform_real_distribution<double> u(0, 1);
	std::vector<Frame> out;
	const double t_end = o.rest_before_s + total + (o.pen_leaves ? 0.6 : o.rest_after_s);
	for (int i = 0; i / o.fps <= t_end; i++) {
		const double t = i / o.fps, td = t - o.rest_before_s;
		const cv::Point2d d = pos(std::clamp(td, 0.0, total)) - centre + o.offset_sides;
		const double js = o.jitter_sides;
		Frame f;
		f.t_s = t;
		f.side_px = float(o.side_px * (1 + 0.01 * jit(rng)));
		f.anchor_seen = u(rng) >= o.drop_p / 2;
		f.anchor_px = cv::Point2f(float(o.anchor_px.x + o.side_px * js / 3 * jit(rng)),
					  float(o.anchor_px.y + o.side_px * js / 3 * jit(rng)));
		f.pen_seen = u(rng) >= o.drop_p && !(o.pen_leaves && td > total);
		f.pen_px = cv::Point2f(float(o.anchor_px.x - o.side_px * (d.x + js * jit(rng))),
				       float(o.anchor_px.y - o.side_px * (d.y + js * jit(rng))));
		out.push_back(f);
	}
	return out;
}

// The pen shown at `at` (diver's view, sides from the anchor) from appear_s, held still until
// leave_s, then gone.
std::vector<Frame> render_hold(cv::Point2d at, double appear_s, double leave_s, double end_s,
			       const DrawOpts &o, std::mt19937 &rng)
{
	std::normal_distribution<double> jit(0, 1);
	std::uniform_real_distribution<double> u(0, 1);
	std::vector<Frame> out;
	for (int i = 0; i / o.fps <= end_s; i++) {
		Frame f;
		f.t_s = i / o.fps;
		f.side_px = float(o.side_px);
		f.anchor_seen = u(rng) >= o.drop_p / 2;
		f.anchor_px = cv::Point2f(float(o.anchor_px.x), float(o.anchor_px.y));
		f.pen_seen = f.t_s >= appear_s && f.t_s < leave_s && u(rng) >= o.drop_p;
		f.pen_px = cv::Point2f(float(o.anchor_px.x - o.side_px * (at.x + o.jitter_sides * jit(rng))),
				       float(o.anchor_px.y - o.side_px * (at.y + o.jitter_sides * jit(rng))));
		out.push_back(f);
	}
	return out;
}

std::vector<GestureResult> run(GestureRecognizer &g, const std::vector<Frame> &frames, double t0 = 0,
			       std::vector<double> *when = nullptr)
{
	std::vector<GestureResult> rs;
	for (const Frame &f : frames)
		if (g.feed_points(t0 + f.t_s, f.anchor_seen, f.anchor_px, f.pen_seen, f.pen_px, f.side_px)) {
			rs.push_back(g.result());
			if (when)
				when->push_back(t0 + f.t_s);
		}
	return rs;
}

std::vector<GestureResult> run(const std::vector<Frame> &frames, const GestureParams &p = {})
{
	GestureRecognizer g(p);
	return run(g, frames);
}

struct Noise {
	double wobble = 0.05, jitter_sides = 0.05, drop_p = 0.05;
	double tilt_deg = 15, stroke_tilt_deg = 12, aspect = 0.15;
};

// Random drawing options: a size inside the size bin, tilt, aspect, pace, frame rate, distance.
DrawOpts random_opts(std::mt19937 &rng, int size_bin, const Noise &nz)
{
	std::uniform_real_distribution<double> u(0, 1);
	DrawOpts o;
	const double lo[] = {2.2, 4.6, 7.6}, hi[] = {3.4, 6.4, 10};
	o.size_sides = lo[size_bin] + (hi[size_bin] - lo[size_bin]) * u(rng);
	o.tilt_deg = nz.tilt_deg * (2 * u(rng) - 1);
	o.aspect = 1 + nz.aspect * (2 * u(rng) - 1);
	o.pace = 0.7 + 0.9 * u(rng);
	o.fps = u(rng) < 0.5 ? 15 : 30;
	o.side_px = 15 + 65 * u(rng);
	o.rest_before_s = 0.2 + 0.5 * u(rng);
	o.jitter_sides = nz.jitter_sides;
	o.drop_p = nz.drop_p;
	o.anchor_px = cv::Point2d(220 + 200 * u(rng), 140 + 200 * u(rng));
	return o;
}

const int kSizeDigits[] = {3, 6, 9};

struct Expect {
	std::string command;
	int parameter;
};

Expect expected(G g, int size_bin, int dir)
{
	static const char *strokes[] = {"TURN_LEFT",  "FORWARD",  "UP",   "FORWARD",
					"TURN_RIGHT", "BACKWARD", "DOWN", "BACKWARD"};
	switch (g) {
	case G::Stroke: return {strokes[dir], kSizeDigits[size_bin]};
	case G::CircleCw:
	case G::CircleCcw: return {"SWIMCIRCLE", kSizeDigits[size_bin]};
	case G::Box: return {"TAKE_PICTURE", -1};
	case G::Zigzag: return {"STOP", -1};
	case G::Check: return {"YES", -1};
	case G::Cross: return {"RESET", -1};
	case G::Shake: return {"NO", -1};
	case G::Hold: return {"EXECUTE", -1};
	}
	return {};
}

std::string describe(const std::vector<GestureResult> &rs)
{
	if (rs.empty())
		return "nothing";
	std::string s;
	for (const GestureResult &r : rs) {
		char b[200];
		std::snprintf(b, sizeof b, "%s%s %s %s %d conf %.2f", s.empty() ? "" : " then ", r.shape.c_str(),
			      to_string(r.status), r.command.c_str(), r.parameter, r.confidence);
		s += b;
	}
	return s;
}

struct Rate {
	int ok = 0, n = 0;
	double conf = 0; // mean over the right ones
	std::map<std::string, int> wrong;
	std::string summary() const
	{
		std::string w;
		for (auto &kv : wrong)
			w += "; " + kv.first + " x" + std::to_string(kv.second);
		return w;
	}
};

// `draws` noisy drawings of one gesture (one stroke direction): how many give exactly one
// result, recognised, with the expected shape, command and parameter.
Rate rate(G g, int dir, const Noise &nz, int draws, std::mt19937 &rng)
{
	std::uniform_real_distribution<double> u(0, 1);
	Rate r;
	for (int i = 0; i < draws; i++) {
		const int bin = i % 3;
		DrawOpts o = random_opts(rng, bin, nz);
		std::vector<Frame> frames;
		if (g == G::Hold) {
			const double a = 2 * kPi * u(rng), d = 1.5 + 1.2 * u(rng);
			frames = render_hold({d * std::cos(a), d * std::sin(a)}, 0.3, 0.3 + 1.7 + 1.5 * u(rng), 5, o, rng);
		} else {
			if (g == G::Stroke)
				o.tilt_deg = dir * 45 + nz.stroke_tilt_deg * (2 * u(rng) - 1);
			frames = render(ideal(g, rng, nz.wobble), o, rng);
		}
		const auto rs = run(frames);
		const Expect e = expected(g, bin, dir);
		r.n++;
		if (rs.size() == 1 && rs[0].recognised() && rs[0].command == e.command && rs[0].parameter == e.parameter &&
		    rs[0].shape == name(g)) {
			r.ok++;
			r.conf += rs[0].confidence;
		} else {
			r.wrong[describe(rs)]++;
		}
	}
	if (r.ok)
		r.conf /= r.ok;
	return r;
}

// The tokens of a result, then EXECUTE, through the RoboChat compiler and interpreter.
std::vector<Command> compile(const std::vector<std::string> &tokens)
{
	RoboChatCompiler c;
	RoboChatInterpreter in;
	for (const std::string &t : tokens) {
		FeedResult r = c.feed(t);
		EXPECT_EQ(r.kind, FeedResult::Accepted) << t << ": " << r.error.message;
	}
	FeedResult r = c.feed("EXECUTE");
	EXPECT_EQ(r.kind, FeedResult::Executed) << r.error.message;
	CommandRecorder rec;
	RoboChatError err;
	EXPECT_TRUE(in.run(r.program, rec, err)) << err.message;
	return rec.commands;
}

// One clean drawing (no noise), a size in the middle bin.
std::vector<Frame> clean(G g, double size_sides = 5.5, double tilt_deg = 0, double fps = 30)
{
	std::mt19937 rng(1);
	DrawOpts o;
	o.size_sides = size_sides;
	o.tilt_deg = tilt_deg;
	o.jitter_sides = 0.02;
	o.drop_p = 0;
	o.fps = fps;
	return render(ideal(g, rng, 0.0001), o, rng);
}

// A polyline in the diver's view as classify() takes it.
std::vector<cv::Point2f> densify(const Poly &v, int per_leg = 20)
{
	std::vector<cv::Point2f> out;
	for (size_t i = 1; i < v.size(); i++)
		for (int k = 0; k < per_leg; k++) {
			const cv::Point2d q = v[i - 1] + (v[i] - v[i - 1]) * (k / double(per_leg));
			out.emplace_back((float)q.x, (float)q.y);
		}
	out.emplace_back((float)v.back().x, (float)v.back().y);
	return out;
}

const G kAllShapes[] = {G::Stroke, G::CircleCw, G::CircleCcw, G::Box, G::Zigzag, G::Check, G::Cross, G::Shake, G::Hold};

} // namespace

// Every gesture, 200 noisy draws each (the 8 stroke directions 200 each): vertices wobble by
// 5 % of the size, 0.05-side jitter, tilt +-15 deg (strokes +-12 deg about their direction),
// aspect 0.85-1.15, sizes across the three bins, 15-80 px markers, 15 or 30 fps, 5 % of the
// pen's frames dropped.  At least 95 % give exactly one result, recognised, with the expected
// shape, command and parameter.  Twice the noise (and a third more tilt, 10 % dropped) is
// reported, and must still give 65 %.
TEST(Gestures, EveryGestureFromNoisyDraws)
{
	std::mt19937 rng(20240611);
	const int kDraws = 200;
	Noise hard;
	hard.wobble = 0.1;
	hard.jitter_sides = 0.1;
	hard.tilt_deg = 20;
	hard.aspect = 0.25;
	hard.drop_p = 0.1;
	for (G g : kAllShapes)
		for (int dir = 0; dir < (g == G::Stroke ? kGestureDirections : 1); dir++) {
			const Rate r = rate(g, dir, Noise{}, kDraws, rng);
			const Rate h = rate(g, dir, hard, kDraws, rng);
			std::printf("%-10s %-11s %3d/%d right, mean confidence %.2f | twice the noise: %3d/%d, %.2f\n", name(g),
				    expected(g, 1, dir).command.c_str(), r.ok, r.n, r.conf, h.ok, h.n, h.conf);
			EXPECT_GE(r.ok, kDraws * 95 / 100) << name(g) << " " << dir << r.summary();
			// Measured 72 % (cross) to 98 % (shake): sloppy drawings start to fall under "none".
			EXPECT_GE(h.ok, kDraws * 65 / 100) << name(g) << " " << dir << " (twice the noise)" << h.summary();
		}
}

// The same drawing from 12 px and from 120 px markers (a diver five times as far, or a
// different camera) reads the same: size is measured in anchor sides.
TEST(Gestures, DistanceIndependent)
{
	for (G g : {G::Stroke, G::CircleCw, G::Box, G::Zigzag}) {
		std::vector<GestureResult> at;
		for (double side : {12.0, 120.0}) {
			std::mt19937 rng(7); // the same hand, the same noise in sides
			DrawOpts o;
			o.size_sides = 5.5;
			o.side_px = side;
			o.jitter_sides = 0.05;
			o.drop_p = 0;
			o.anchor_px = side < 50 ? cv::Point2d(500, 100) : cv::Point2d(1200, 800);
			o.offset_sides = side < 50 ? cv::Point2d(-8, -4) : cv::Point2d(-5, 0);
			auto rs = run(render(ideal(g, rng, 0.03), o, rng));
			ASSERT_EQ(rs.size(), 1u) << name(g) << " at " << side << " px: " << describe(rs);
			at.push_back(rs[0]);
		}
		EXPECT_TRUE(at[0].recognised() && at[1].recognised()) << name(g) << ": " << describe(at);
		EXPECT_EQ(at[0].command, at[1].command) << name(g);
		EXPECT_EQ(at[0].parameter, at[1].parameter) << name(g);
		EXPECT_EQ(at[0].shape, name(g));
		EXPECT_NEAR(at[0].size_sides, 5.5, 0.4) << name(g);
		EXPECT_NEAR(at[0].size_sides, at[1].size_sides, 0.3) << name(g);
		EXPECT_NEAR(at[0].confidence, at[1].confidence, 0.1) << name(g);
	}
}

// A drawing between two shapes is less sure than either: a superellipse |x|^n + |y|^n = 1 from
// a circle (n = 2) to a square (n = 20) changes from circle to box, and its confidence dips in
// between.  A stroke at a direction boundary (22.5 deg between TURN_LEFT and FORWARD) is no
// command, one 3.5 deg inside is less sure than one on its direction.
TEST(Gestures, AmbiguousDrawingsAreLessSure)
{
	GestureRecognizer g;
	double conf_circle = 0, conf_box = 0, conf_min = 1;
	std::string first, last;
	for (double n = 2; n <= 20.01; n += 0.5) {
		std::vector<cv::Point2f> pts;
		for (int k = 0; k <= 100; k++) {
			const double a = 2 * kPi * k / 100, c = std::cos(a), s = std::sin(a);
			const double x = std::copysign(std::pow(std::abs(c), 2 / n), c);
			const double y = std::copysign(std::pow(std::abs(s), 2 / n), s);
			pts.emplace_back(float(3 * x), float(3 * y));
		}
		const GestureResult r = g.classify(pts, 0, 2);
		ASSERT_FALSE(r.alternatives.empty());
		if (n == 2)
			conf_circle = r.confidence, first = r.shape;
		last = r.shape;
		conf_box = r.confidence;
		conf_min = std::min(conf_min, r.confidence);
		if (r.confidence < 0.3) {
			EXPECT_FALSE(r.recognised()) << n;
		}
	}
	std::printf("circle %.2f, box %.2f, least sure in between %.2f\n", conf_circle, conf_box, conf_min);
	EXPECT_EQ(first, "circle_ccw");
	EXPECT_EQ(last, "box");
	EXPECT_GT(conf_circle, 0.8);
	EXPECT_GT(conf_box, 0.7);
	EXPECT_LT(conf_min, 0.2);

	auto stroke = [&](double deg) {
		const double a = deg * kPi / 180;
		return g.classify(densify({{0, 0}, {5 * std::cos(a), 5 * std::sin(a)}}), 0, 1);
	};
	const GestureResult on = stroke(45), near = stroke(26), edge = stroke(22.5);
	EXPECT_TRUE(on.recognised());
	EXPECT_EQ(on.command, "FORWARD");
	EXPECT_GT(on.confidence, 0.95);
	EXPECT_TRUE(near.recognised());
	EXPECT_EQ(near.command, "FORWARD");
	EXPECT_LT(near.confidence, on.confidence);
	EXPECT_FALSE(edge.recognised());
	EXPECT_EQ(edge.status, GestureStatus::Unrecognised);
	EXPECT_EQ(edge.shape, "stroke") << "the shape is sure, the direction is not";
	EXPECT_NE(edge.reason.find("confidence"), std::string::npos) << edge.reason;
}

// Random scribbles (seven random corners, jittered) are not gestures: at most 5 % give a command.
TEST(Gestures, ScribblesGiveNoCommand)
{
	std::mt19937 rng(99);
	std::uniform_real_distribution<double> u(0, 1);
	std::normal_distribution<double> jit(0, 0.05);
	GestureRecognizer g;
	int commands = 0, n = 0;
	double sum_conf = 0;
	for (int i = 0; i < 400; i++) {
		Poly v;
		const double size = 2 + 8 * u(rng);
		for (int k = 0; k < 7; k++)
			v.emplace_back(size * (u(rng) - 0.5), size * (u(rng) - 0.5));
		auto pts = densify(v, 12);
		for (auto &p : pts)
			p += cv::Point2f(float(jit(rng)), float(jit(rng)));
		const GestureResult r = g.classify(pts, 0, 3);
		if (r.status == GestureStatus::TooShort)
			continue;
		n++;
		if (r.recognised()) {
			commands++, sum_conf += r.confidence;
			std::printf("  scribble read as %s (confidence %.2f, distance %.2f)\n", r.shape.c_str(),
				    r.confidence, r.distance);
		}
		EXPECT_GE(r.confidence, 0.0);
		EXPECT_LE(r.confidence, 1.0);
	}
	std::printf("scribbles: %d of %d give a command (mean confidence %.2f)\n", commands, n,
		    commands ? sum_conf / commands : 0);
	EXPECT_GT(n, 350);
	EXPECT_LE(commands, n * 5 / 100);
}

namespace {

// A scripted scene: the pen's position (diver's view, anchor sides) or absence at each time, the
// anchor's presence; 30 fps, 40 px markers, 0.02-side jitter.
struct Script {
	std::function<bool(double, cv::Point2d &)> pen;
	std::function<bool(double)> anchor = [](double) { return true; };
	double fps = 30, side_px = 40;
	cv::Point2d anchor_px{320, 240};
};

std::vector<Frame> play(const Script &s, double t0, double t1, unsigned seed = 3)
{
	std::mt19937 rng(seed);
	std::normal_distribution<double> jit(0, 0.02);
	std::vector<Frame> out;
	for (int i = 0; t0 + i / s.fps <= t1 + 1e-9; i++) {
		const double t = t0 + i / s.fps;
		cv::Point2d d;
		Frame f;
		f.t_s = t;
		f.side_px = float(s.side_px);
		f.anchor_seen = s.anchor(t);
		f.anchor_px = cv::Point2f(float(s.anchor_px.x), float(s.anchor_px.y));
		f.pen_seen = s.pen(t, d);
		f.pen_px = cv::Point2f(float(s.anchor_px.x - s.side_px * (d.x + jit(rng))),
				       float(s.anchor_px.y - s.side_px * (d.y + jit(rng))));
		out.push_back(f);
	}
	return out;
}

double ease(double t0, double t1, double t) // 0 before t0, 1 after t1, smoothstep between
{
	const double u = std::clamp((t - t0) / (t1 - t0), 0.0, 1.0);
	return u * u * (3 - 2 * u);
}

// Rest at a, move to b during [t0, t1], rest at b.
cv::Point2d stroke_at(cv::Point2d a, cv::Point2d b, double t0, double t1, double t)
{
	return a + (b - a) * ease(t0, t1, t);
}

// One turn counter-clockwise (diver's view) around c from its bottom, radius r, during [t0, t1].
cv::Point2d circle_at(cv::Point2d c, double r, double t0, double t1, double t)
{
	const double a = -kPi / 2 + 2 * kPi * ease(t0, t1, t);
	return c + cv::Point2d(r * std::cos(a), r * std::sin(a));
}

struct Outcome {
	std::vector<GestureResult> rs;
	std::vector<double> when; // the frame time each result came
};

Outcome play_run(GestureRecognizer &g, const std::vector<Frame> &frames)
{
	Outcome r;
	r.rs = run(g, frames, 0, &r.when);
	return r;
}

} // namespace

// A motion ends when the pen has rested end_still_s (0.6 s), or when it has been out of view
// longer than dropout_bridge_s (0.25 s); it starts when the pen leaves its rest.
TEST(GestureSegmentation, EndsWhenThePenRestsOrLeaves)
{
	const cv::Point2d a(-6, -2), b(-6, 3.5); // up, 5.5 sides
	Script rest;
	rest.pen = [&](double t, cv::Point2d &p) { p = stroke_at(a, b, 0.5, 1.2, t); return true; };
	GestureRecognizer g;
	Outcome r = play_run(g, play(rest, 0, 3));
	ASSERT_EQ(r.rs.size(), 1u) << describe(r.rs);
	EXPECT_TRUE(r.rs[0].recognised());
	EXPECT_EQ(r.rs[0].tokens, (std::vector<std::string>{"UP", "6"}));
	EXPECT_GE(r.when[0], 1.2 + 0.6 - 0.25) << "not before the pen has rested 0.6 s";
	EXPECT_LE(r.when[0], 1.2 + 0.6 + 0.05);
	EXPECT_GE(r.rs[0].t_start_s, 0.5) << "the last frame the pen was at rest";
	EXPECT_LE(r.rs[0].t_start_s, 0.65);
	EXPECT_NEAR(r.rs[0].t_end_s, 1.2, 0.2);
	EXPECT_NEAR(r.rs[0].duration_s, r.rs[0].t_end_s - r.rs[0].t_start_s, 1e-9);
	EXPECT_EQ(g.state(), GestureRecognizer::State::Idle);

	Script leave;
	leave.pen = [&](double t, cv::Point2d &p) { p = stroke_at(a, b, 0.5, 1.2, t); return t < 1.25; };
	GestureRecognizer g2;
	r = play_run(g2, play(leave, 0, 3));
	ASSERT_EQ(r.rs.size(), 1u) << describe(r.rs);
	EXPECT_EQ(r.rs[0].tokens, (std::vector<std::string>{"UP", "6"}));
	EXPECT_GT(r.when[0], 1.25 + 0.25 - 0.04) << "a dropout up to 0.25 s could still be bridged";
	EXPECT_LE(r.when[0], 1.25 + 0.25 + 0.04);
	EXPECT_EQ(g2.track_points(), 0u);
}

// The pen missing 0.2 s in the middle of a circle is bridged; missing 0.5 s ends the motion.
TEST(GestureSegmentation, ShortDropoutsAreBridged)
{
	for (double gap : {0.2, 0.5}) {
		Script s;
		s.pen = [&](double t, cv::Point2d &p) {
			p = circle_at({-6, 0}, 2.75, 0.5, 2.5, t);
			return !(t >= 1.3 && t < 1.3 + gap);
		};
		GestureRecognizer g;
		Outcome r = play_run(g, play(s, 0, 4));
		ASSERT_FALSE(r.rs.empty()) << gap;
		if (gap < 0.25) {
			ASSERT_EQ(r.rs.size(), 1u) << describe(r.rs);
			EXPECT_EQ(r.rs[0].shape, "circle_ccw");
			EXPECT_EQ(r.rs[0].tokens, (std::vector<std::string>{"SWIMCIRCLE", "6"}));
		} else {
			EXPECT_LE(r.rs[0].t_end_s, 1.3 + 1e-6) << "the motion ends at the pen's last sighting";
			EXPECT_NEAR(r.when[0], 1.3 + 0.25, 0.05);
			for (const GestureResult &x : r.rs) {
				EXPECT_NE(x.command, "SWIMCIRCLE") << describe(r.rs);
			}
		}
	}
}

// The anchor gone longer than the bridge while drawing rejects the motion (AnchorLost); a brief
// anchor dropout does not; the recogniser carries on afterwards.
TEST(GestureSegmentation, AnchorLostRejectsTheMotion)
{
	const cv::Point2d a(-6, -2), b(-6, 3.5);
	for (double gap : {0.15, 0.5}) {
		Script s;
		s.pen = [&](double t, cv::Point2d &p) {
			p = t < 3 ? stroke_at(a, b, 0.5, 1.5, t) : stroke_at(b, a, 3.2, 3.9, t);
			return true;
		};
		s.anchor = [&](double t) { return !(t >= 0.8 && t < 0.8 + gap); };
		GestureRecognizer g;
		Outcome r = play_run(g, play(s, 0, 5));
		ASSERT_EQ(r.rs.size(), 2u) << gap << ": " << describe(r.rs);
		if (gap < 0.25) {
			EXPECT_EQ(r.rs[0].tokens, (std::vector<std::string>{"UP", "6"}));
		} else {
			EXPECT_EQ(r.rs[0].status, GestureStatus::AnchorLost);
			EXPECT_TRUE(r.rs[0].command.empty() && r.rs[0].tokens.empty());
			EXPECT_NE(r.rs[0].reason.find("anchor"), std::string::npos) << r.rs[0].reason;
			EXPECT_NEAR(r.when[0], 0.8 + 0.25, 0.05);
		}
		EXPECT_EQ(r.rs[1].tokens, (std::vector<std::string>{"DOWN", "6"})) << "the next motion is read";
	}
}

// A motion longer than max_duration_s (8 s) is rejected once, when the limit passes; nothing
// more comes until the pen rests; then gestures are read again.
TEST(GestureSegmentation, TooLongIsRejectedOnce)
{
	Script s;
	s.pen = [&](double t, cv::Point2d &p) {
		if (t < 12.5) {
			const double a = t < 0.5 ? 0 : 2 * kPi * (t - 0.5) / 2; // a turn every 2 s
			p = cv::Point2d(-6 + 2 * std::cos(a), 2 * std::sin(a));
		} else {
			p = stroke_at({-4, 0}, {-4, 5.5}, 14, 14.7, t);
		}
		return true;
	};
	GestureRecognizer g;
	std::vector<Frame> frames = play(s, 0, 16);
	Outcome r;
	for (const Frame &f : frames) {
		if (g.feed_points(f.t_s, f.anchor_seen, f.anchor_px, f.pen_seen, f.pen_px, f.side_px))
			r.rs.push_back(g.result()), r.when.push_back(f.t_s);
		if (f.t_s > 9 && f.t_s < 12.4) {
			EXPECT_EQ(g.state(), GestureRecognizer::State::Cooldown) << f.t_s;
		}
	}
	ASSERT_EQ(r.rs.size(), 2u) << describe(r.rs);
	EXPECT_EQ(r.rs[0].status, GestureStatus::TooLong);
	EXPECT_NEAR(r.when[0], 0.5 + 8, 0.1);
	EXPECT_NE(r.rs[0].reason.find("8.0 s"), std::string::npos) << r.rs[0].reason;
	EXPECT_EQ(r.rs[1].tokens, (std::vector<std::string>{"UP", "6"}));
}

// Too small or too quick: reported as TooShort, with why.
TEST(GestureSegmentation, TooShortIsReported)
{
	struct Case {
		cv::Point2d to;
		double t1;
		const char *why;
	};
	for (const Case &c : {Case{{-6, 1.0}, 1.0, "sides across"}, Case{{-6, 2.5}, 0.6, "took"}}) {
		Script s;
		s.pen = [&](double t, cv::Point2d &p) { p = stroke_at({-6, 0}, c.to, 0.5, c.t1, t); return true; };
		Outcome r = [&] { GestureRecognizer g; return play_run(g, play(s, 0, 2.5)); }();
		ASSERT_EQ(r.rs.size(), 1u) << describe(r.rs);
		EXPECT_EQ(r.rs[0].status, GestureStatus::TooShort);
		EXPECT_TRUE(r.rs[0].tokens.empty());
		EXPECT_NE(r.rs[0].reason.find(c.why), std::string::npos) << r.rs[0].reason;
	}
}

// The pen held still next to the anchor for hold_s (1.5 s) is EXECUTE, once however long it is
// held; far from the anchor it is nothing; the rest that ends a gesture is no hold, until the
// pen has left the view and come back.
TEST(GestureSegmentation, HoldIsExecuteOnce)
{
	Script near;
	near.pen = [](double t, cv::Point2d &p) { p = {1.5, 0.5}; return t >= 0.5; };
	GestureRecognizer g;
	Outcome r = play_run(g, play(near, 0, 8));
	ASSERT_EQ(r.rs.size(), 1u) << describe(r.rs);
	EXPECT_EQ(r.rs[0].tokens, std::vector<std::string>{"EXECUTE"});
	EXPECT_EQ(r.rs[0].shape, "hold");
	EXPECT_DOUBLE_EQ(r.rs[0].confidence, 1);
	EXPECT_NEAR(r.when[0], 0.5 + 1.5, 0.04);
	EXPECT_NEAR(r.rs[0].t_start_s, 0.5, 0.04);

	Script far;
	far.pen = [](double t, cv::Point2d &p) { p = {-6, 0}; return t >= 0.5; };
	GestureRecognizer g2;
	EXPECT_TRUE(play_run(g2, play(far, 0, 5)).rs.empty());

	Script after; // a stroke that ends next to the anchor, held there; then hidden and shown
	after.pen = [](double t, cv::Point2d &p) {
		p = stroke_at({-6, 0}, {-1.8, 0}, 0.5, 1.2, t);
		return !(t >= 5 && t < 5.5);
	};
	GestureRecognizer g3;
	r = play_run(g3, play(after, 0, 8));
	ASSERT_EQ(r.rs.size(), 2u) << describe(r.rs);
	EXPECT_EQ(r.rs[0].command, "TURN_LEFT"); // toward the diver's right is the robot's left
	EXPECT_EQ(r.rs[1].command, "EXECUTE");
	EXPECT_NEAR(r.when[1], 5.5 + 1.5, 0.05);
}

// Gestures one after the other, each from where the last one rested.
TEST(GestureSegmentation, GesturesInARow)
{
	Script s;
	s.pen = [](double t, cv::Point2d &p) {
		p = t < 2 ? stroke_at({-6, -2.75}, {-6, 2.75}, 0.5, 1.2, t) : circle_at({-6, 0}, -2.75, 2.0, 4.0, t);
		return true;
	};
	GestureRecognizer g;
	Outcome r = play_run(g, play(s, 0, 5.5));
	ASSERT_EQ(r.rs.size(), 2u) << describe(r.rs);
	EXPECT_EQ(r.rs[0].tokens, (std::vector<std::string>{"UP", "6"}));
	EXPECT_EQ(r.rs[1].tokens, (std::vector<std::string>{"SWIMCIRCLE", "6"}));
	EXPECT_EQ(r.rs[1].shape, "circle_ccw");
	EXPECT_GE(r.rs[1].t_start_s, r.rs[0].t_end_s);
}

// One marker is not enough: the pen without the anchor, or the anchor alone, gives nothing.
TEST(GestureSegmentation, OneMarkerIsNotEnough)
{
	Script pen_only;
	pen_only.pen = [](double t, cv::Point2d &p) { p = stroke_at({-6, -2}, {-6, 3.5}, 0.5, 1.2, t); return true; };
	pen_only.anchor = [](double) { return false; };
	Script anchor_only;
	anchor_only.pen = [](double, cv::Point2d &p) { p = {}; return false; };
	for (const Script *s : {&pen_only, &anchor_only}) {
		GestureRecognizer g;
		for (const Frame &f : play(*s, 0, 3)) {
			EXPECT_FALSE(g.feed_points(f.t_s, f.anchor_seen, f.anchor_px, f.pen_seen, f.pen_px, f.side_px));
			EXPECT_EQ(g.track_points(), 0u);
			EXPECT_EQ(g.state(), GestureRecognizer::State::Idle);
		}
	}
}

// What each gesture's tokens mean to RoboChat: they lex, and compile (with EXECUTE) to the
// command with the size as its duration (6 x 3 s); YES, NO, RESET and EXECUTE are what the
// compiler takes them for; the zig-zag's STOP is out of band.  With emit_speed, the drawing's
// speed comes first as SPEED <digit>.
TEST(GestureTokens, EveryGestureIsRoboChat)
{
	struct Case {
		G g;
		double tilt_deg;
		Action action;
		FeedResult::Kind kind; // for the dialog's tokens
		double duration_s;
	};
	const Case cases[] = {
		{G::Stroke, 90, Action::Up, FeedResult::Accepted, 18},
		{G::Stroke, 0, Action::TurnLeft, FeedResult::Accepted, 18},
		{G::Stroke, 180, Action::TurnRight, FeedResult::Accepted, 18},
		{G::Stroke, 45, Action::Forward, FeedResult::Accepted, 18},
		{G::Stroke, 225, Action::Backward, FeedResult::Accepted, 18},
		{G::CircleCw, 0, Action::SwimCircle, FeedResult::Accepted, 18},
		{G::Box, 0, Action::TakePicture, FeedResult::Accepted, 0},
		{G::Zigzag, 0, Action::Stop, FeedResult::Accepted, 0},
		{G::Check, 0, Action::Stop, FeedResult::Answer, 0},
		{G::Shake, 0, Action::Stop, FeedResult::Answer, 0},
		{G::Cross, 0, Action::Stop, FeedResult::Reset, 0},
	};
	for (const Case &c : cases) {
		auto rs = run(clean(c.g, 5.5, c.tilt_deg));
		ASSERT_EQ(rs.size(), 1u) << name(c.g) << " " << c.tilt_deg << ": " << describe(rs);
		const GestureResult &r = rs[0];
		ASSERT_TRUE(r.recognised()) << name(c.g) << ": " << r.reason;
		ASSERT_FALSE(r.tokens.empty());
		EXPECT_EQ(r.tokens[0], r.command);
		for (const std::string &t : r.tokens) {
			Token tok;
			EXPECT_TRUE(robochat_lex(t, tok)) << t;
		}
		EXPECT_EQ(r.out_of_band, c.g == G::Zigzag) << name(c.g);
		if (c.kind != FeedResult::Accepted) {
			ASSERT_EQ(r.tokens.size(), 1u) << name(c.g);
			RoboChatCompiler comp;
			const FeedResult f = comp.feed(r.tokens[0]);
			EXPECT_EQ(f.kind, c.kind) << r.tokens[0];
			if (c.kind == FeedResult::Answer) {
				EXPECT_EQ(f.answer, c.g == G::Check) << "YES for the check, NO for the shake";
			}
			continue;
		}
		const std::vector<Command> cmds = compile(r.tokens);
		ASSERT_EQ(cmds.size(), 1u) << name(c.g);
		EXPECT_EQ(cmds[0].action, c.action) << name(c.g) << " " << c.tilt_deg;
		EXPECT_DOUBLE_EQ(cmds[0].duration_s, c.duration_s) << name(c.g);
		EXPECT_EQ(r.parameter, c.duration_s > 0 ? 6 : -1);
	}
	// The hold.
	Script hold;
	hold.pen = [](double t, cv::Point2d &p) { p = {2, 0}; return t > 0.2; };
	GestureRecognizer g;
	const Outcome h = play_run(g, play(hold, 0, 3));
	ASSERT_EQ(h.rs.size(), 1u);
	RoboChatCompiler comp;
	EXPECT_EQ(comp.feed(h.rs[0].tokens.at(0)).kind, FeedResult::Executed);

	// Speed from the duration: a stroke drawn in under 1.5 s is SPEED 3.
	GestureParams p;
	p.emit_speed = true;
	auto rs = run(clean(G::Stroke, 5.5, 90), p);
	ASSERT_EQ(rs.size(), 1u);
	EXPECT_LT(rs[0].duration_s, 1.5);
	EXPECT_EQ(rs[0].speed, 3);
	EXPECT_EQ(rs[0].tokens, (std::vector<std::string>{"SPEED", "3", "UP", "6"}));
	const std::vector<Command> cmds = compile(rs[0].tokens);
	ASSERT_EQ(cmds.size(), 1u);
	EXPECT_EQ(cmds[0].action, Action::Up);
	EXPECT_EQ(cmds[0].speed, 3);
	EXPECT_DOUBLE_EQ(cmds[0].duration_s, 18);
}

// The size bins: 3 under 4 sides, 6 under 7, 9 beyond, whatever the marker's size in pixels.
TEST(GestureTokens, SizeBins)
{
	for (double size : {2.5, 3.8, 4.3, 6.7, 7.3, 11.0}) {
		auto rs = run(clean(G::Stroke, size, 90));
		ASSERT_EQ(rs.size(), 1u) << size;
		EXPECT_NEAR(rs[0].size_sides, size, 0.15);
		EXPECT_EQ(rs[0].parameter, size < 4 ? 3 : size < 7 ? 6 : 9) << size;
	}
}

TEST(GestureTokens, BadParametersThrow)
{
	GestureParams same;
	same.pen_id = same.anchor_id;
	EXPECT_THROW(GestureRecognizer{same}, std::invalid_argument);
	GestureParams unknown;
	unknown.box_command = "FLY";
	EXPECT_THROW(GestureRecognizer{unknown}, std::invalid_argument);
	GestureParams digit;
	digit.stroke_commands[2] = "5";
	EXPECT_THROW(GestureRecognizer{digit}, std::invalid_argument);
	GestureParams alias; // the thesis's names are fine
	alias.stroke_commands[4] = "RIGHT";
	alias.box_command = "PICTURE";
	EXPECT_NO_THROW(GestureRecognizer{alias});
}

// No input crashes or grows the track: NaN, infinite and huge coordinates, bad sides and times,
// 100 000 frames of markers jumping about with garbage in between, a 2 kHz camera; and the
// recogniser still reads a clean gesture afterwards.
TEST(GestureRobustness, GarbageNeverCrashesAndStaysBounded)
{
	GestureParams p;
	p.max_points = 64; // small, so that the 2 kHz circle below fills it
	GestureRecognizer g(p);
	const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
	const cv::Point2f ok(300, 200), far(700, 200); // the pen 10 sides from the anchor: no hold
	const cv::Point2f bad[] = {{nan, 1}, {1, nan}, {inf, 0}, {-inf, 5}, {1e30f, 1e30f}, {-3e7f, 2}};
	double t = 0;
	for (const cv::Point2f &b : bad)
		for (int i = 0; i < 50; i++) {
			t += 0.033;
			EXPECT_FALSE(g.feed_points(t, true, b, true, far, 40));
			EXPECT_FALSE(g.feed_points(t, true, ok, true, b, 40));
		}
	for (float side : {0.f, -5.f, nan, inf, 1e9f})
		EXPECT_FALSE(g.feed_points(t += 0.033, true, ok, true, far, side));
	EXPECT_FALSE(g.feed_points(std::numeric_limits<double>::quiet_NaN(), true, ok, true, ok, 40));
	EXPECT_FALSE(g.feed_points(t - 1, true, ok, true, ok, 40)) << "time going backwards";
	EXPECT_FALSE(g.feed_points(t, true, ok, true, ok, 40, nan));
	EXPECT_EQ(g.track_points(), 0u);

	std::mt19937 rng(123);
	std::uniform_real_distribution<double> u(0, 1);
	int results = 0;
	double t_hi = t; // the latest time fed
	cv::Point2f pen(100, 100);
	for (int i = 0; i < 100000; i++) {
		const double r = u(rng);
		t += r < 0.01 ? -0.5 : r < 0.05 ? 0 : 0.001 + 0.05 * u(rng);
		t_hi = std::max(t_hi, t);
		cv::Point2f a(float(300 + 5 * u(rng)), 200), b;
		if (u(rng) < 0.3)
			b = cv::Point2f(float(2000 * u(rng) - 500), float(2000 * u(rng) - 500)); // teleport
		else
			b = pen += cv::Point2f(float(30 * (u(rng) - 0.5)), float(30 * (u(rng) - 0.5)));
		if (u(rng) < 0.05)
			b = bad[i % 6];
		const float side = u(rng) < 0.02 ? float(-u(rng)) : float(10 + 60 * u(rng));
		if (g.feed_points(t, u(rng) < 0.9, a, u(rng) < 0.8, b, side, float(u(rng) - 0.5))) {
			results++;
			const GestureResult &x = g.result();
			ASSERT_GE(x.confidence, 0.0);
			ASSERT_LE(x.confidence, 1.0);
			ASSERT_LE(x.alternatives.size(), p.n_best);
			ASSERT_TRUE(std::isfinite(x.size_sides) && std::isfinite(x.duration_s));
			ASSERT_EQ(x.recognised(), !x.command.empty());
		}
		ASSERT_LE(g.track_points(), p.max_points);
		if (std::abs(pen.x) > 1e4 || std::abs(pen.y) > 1e4)
			pen = cv::Point2f(100, 100);
	}
	std::printf("100000 garbage frames: %d motions ended\n", results);
	EXPECT_GT(results, 0) << "the random walk does draw motions now and then";

	// A circle at 2000 frames a second: 4000 frames, 115 points 0.15 sides apart, thinned to 64.
	g.reset();
	t = t_hi + 10;
	Script fast;
	fast.fps = 2000;
	fast.pen = [](double tt, cv::Point2d &q) { q = circle_at({-6, 0}, 2.75, 0.5, 2.5, tt); return true; };
	size_t most = 0;
	std::vector<GestureResult> rs;
	for (const Frame &f : play(fast, 0, 3.5)) {
		if (g.feed_points(t + f.t_s, f.anchor_seen, f.anchor_px, f.pen_seen, f.pen_px, f.side_px))
			rs.push_back(g.result());
		most = std::max(most, g.track_points());
	}
	EXPECT_LE(most, p.max_points);
	EXPECT_GT(most, p.max_points / 2) << "the cap was reached";
	ASSERT_EQ(rs.size(), 1u) << describe(rs);
	EXPECT_EQ(rs[0].tokens, (std::vector<std::string>{"SWIMCIRCLE", "6"}));

	// feed() with no markers, other families' and incomplete markers of the same ids.
	Marker other;
	other.family = MarkerFamily::AprilTag;
	other.id = p.pen_id;
	Marker partial;
	partial.family = p.family;
	partial.id = p.anchor_id;
	partial.complete = false;
	for (int i = 0; i < 100; i++) {
		EXPECT_FALSE(g.feed(t + 20 + i * 0.03, {}));
		EXPECT_FALSE(g.feed(t + 20 + i * 0.03, {other, partial}));
	}
	EXPECT_EQ(g.track_points(), 0u);
}

// Of several markers with the pen's id, the one of highest quality counts: a second, poorer
// "pen" jumping about (a misread card elsewhere) does not disturb a stroke fed through feed().
TEST(GestureRobustness, TheBestOfSeveralMarkersCounts)
{
	std::mt19937 rng(4);
	std::uniform_real_distribution<double> u(0, 1);
	GestureParams p;
	GestureRecognizer g(p);
	std::vector<GestureResult> rs;
	for (const Frame &f : clean(G::Stroke, 5.5, 90)) {
		Marker a, b, ghost;
		a.family = b.family = ghost.family = p.family;
		a.id = p.anchor_id;
		b.id = ghost.id = p.pen_id;
		a.centre = f.anchor_px;
		a.side_px = f.side_px;
		a.corners = {f.anchor_px + cv::Point2f(-20, -20), f.anchor_px + cv::Point2f(20, -20),
			     f.anchor_px + cv::Point2f(20, 20), f.anchor_px + cv::Point2f(-20, 20)};
		b.centre = f.pen_px;
		a.quality = b.quality = 0.9;
		ghost.centre = cv::Point2f(float(640 * u(rng)), float(480 * u(rng)));
		ghost.quality = 0.3;
		if (g.feed(f.t_s, {ghost, a, b}))
			rs.push_back(g.result());
	}
	ASSERT_EQ(rs.size(), 1u) << describe(rs);
	EXPECT_EQ(rs[0].tokens, (std::vector<std::string>{"UP", "6"}));
}

// The same frames give the same results, to the last bit.
TEST(GestureRobustness, Deterministic)
{
	std::mt19937 rng(11);
	std::vector<Frame> frames;
	double t0 = 0;
	for (G g : {G::Stroke, G::CircleCw, G::Box, G::Zigzag, G::Check, G::Cross, G::Shake}) {
		DrawOpts o = random_opts(rng, 1, Noise{});
		for (Frame f : render(ideal(g, rng, 0.05), o, rng)) {
			f.t_s += t0;
			frames.push_back(f);
		}
		t0 = frames.back().t_s + 0.1;
	}
	GestureRecognizer a, b;
	const auto ra = run(a, frames), rb = run(b, frames);
	ASSERT_EQ(ra.size(), rb.size());
	EXPECT_GE(ra.size(), 7u);
	for (size_t i = 0; i < ra.size(); i++) {
		EXPECT_EQ(ra[i].tokens, rb[i].tokens);
		EXPECT_EQ(ra[i].confidence, rb[i].confidence);
		EXPECT_EQ(ra[i].orientation_deg, rb[i].orientation_deg);
		EXPECT_EQ(ra[i].alternatives, rb[i].alternatives);
	}
}

// The recogniser fed from real detections: the two ArUco markers (DICT_4X4_50 28, the anchor,
// and 34, the pen; 48 px) pasted on a grey, blurred, noisy 640 x 480 frame at the pen's
// positions, 15 frames a second, read by Fiducials.  The pen draws up, a circle, a stroke to
// the image's right (the diver's left), then hides and is held next to the anchor.
TEST(GestureDetections, FromRenderedFrames)
{
	FiducialConfig fc;
	fc.use_apriltag = fc.use_fourier = false;
	Fiducials fid(fc);
	const GestureParams gp;
	auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
	auto tile = [&](int id) { // OpenCV 4.6: drawMarker (generateImageMarker from 4.7 on)
		cv::Mat m, t(64, 64, CV_8UC1, cv::Scalar(255));
		cv::aruco::drawMarker(dict, id, 48, m, 1);
		m.copyTo(t(cv::Rect(8, 8, 48, 48)));
		return t;
	};
	const cv::Mat anchor_tile = tile(gp.anchor_id), pen_tile = tile(gp.pen_id);
	const cv::Point2d anchor(500, 240);
	// The pen in image pixels, or hidden.
	auto pen_at = [](double t, cv::Point2d &p) {
		const cv::Point2d bottom(250, 400), top(250, 120), right(420, 120);
		if (t < 2.4) {
			p = bottom + (top - bottom) * ease(0.6, 1.4, t); // up, 280 px = 5.8 sides
		} else if (t < 5.4) { // from the top, clockwise in the image: counter-clockwise for the diver
			const double a = -kPi / 2 + 2 * kPi * ease(2.4, 4.4, t);
			p = cv::Point2d(250 + 120 * std::cos(a), 240 + 120 * std::sin(a));
		} else if (t < 7.1) {
			p = top + (right - top) * ease(5.4, 6.1, t); // 170 px = 3.5 sides to the image's right
		} else {
			p = cv::Point2d(400, 240); // 2 sides from the anchor
			return t >= 7.6;
		}
		return true;
	};
	cv::RNG rng(8);
	GestureRecognizer g(gp);
	std::vector<GestureResult> rs;
	int frames = 0, anchor_found = 0, pen_shown = 0, pen_found = 0;
	for (int i = 0; i <= 150; i++, frames++) {
		const double t = i / 15.0;
		cv::Mat img(480, 640, CV_8UC1, cv::Scalar(128));
		anchor_tile.copyTo(img(cv::Rect(int(anchor.x) - 32, int(anchor.y) - 32, 64, 64)));
		cv::Point2d p;
		const bool shown = pen_at(t, p);
		if (shown)
			pen_tile.copyTo(img(cv::Rect(int(std::lround(p.x)) - 32, int(std::lround(p.y)) - 32, 64, 64)));
		cv::GaussianBlur(img, img, cv::Size(0, 0), 0.7);
		cv::Mat noise(img.size(), CV_16S), wide;
		rng.fill(noise, cv::RNG::NORMAL, 0, 3);
		img.convertTo(wide, CV_16S);
		wide += noise;
		wide.convertTo(img, CV_8U);
		const std::vector<Marker> ms = fid.detect(img);
		for (const Marker &m : ms) {
			anchor_found += m.id == gp.anchor_id;
			pen_found += m.id == gp.pen_id;
		}
		pen_shown += shown;
		if (g.feed(t, ms))
			rs.push_back(g.result());
	}
	std::printf("anchor found in %d of %d frames, pen in %d of %d; %s\n", anchor_found, frames, pen_found, pen_shown,
		    describe(rs).c_str());
	EXPECT_GE(anchor_found, frames * 95 / 100);
	EXPECT_GE(pen_found, pen_shown * 90 / 100);
	ASSERT_EQ(rs.size(), 4u) << describe(rs);
	EXPECT_EQ(rs[0].tokens, (std::vector<std::string>{"UP", "6"}));
	EXPECT_EQ(rs[1].tokens, (std::vector<std::string>{"SWIMCIRCLE", "6"}));
	EXPECT_EQ(rs[1].shape, "circle_ccw");
	EXPECT_EQ(rs[2].tokens, (std::vector<std::string>{"TURN_RIGHT", "3"}));
	EXPECT_EQ(rs[3].tokens, std::vector<std::string>{"EXECUTE"});
	for (const GestureResult &r : rs)
		EXPECT_GT(r.confidence, 0.6) << r.shape;
}
