// SPDX-License-Identifier: Apache-2.0
//
// FollowTracker (vision/follow.h) on frames rendered by the simulator's camera (sim/render.h):
// TUNETRACKER learns the diver's fins shown in the middle of the view, tracking them afterwards,
// the servo's setpoint turning toward a diver off to the side, the refusals (not tuned, nothing to
// learn), trackers by name, and config/servo.ini's loader.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "../../sim/camera.h"
#include "../../sim/render.h"
#include "../../sim/scene.h"
#include "../../sim/world.h"
#include "../../vision/follow.h"

using namespace db::sim;
using namespace db::vision;

namespace {

// The robot's camera at 2 m depth, level, looking along +x from the origin.
CameraPose robot_pose(const CameraModel &cam)
{
	BodyState b{};
	b.pos_m[2] = -2.0;
	b.quat_wxyz[0] = 1;
	return camera_pose(cam, b);
}

// A diver facing away (the fins toward the camera), chest at (x, y, z), hovering.
Scene diver_away(double x, double y, double z)
{
	Scene s;
	s.diver.present = true;
	DiverWaypoint w;
	w.pos_m[0] = x;
	w.pos_m[1] = y;
	w.pos_m[2] = z;
	w.yaw_deg = 0;
	s.diver.path.push_back(w);
	return s;
}

struct Rig {
	CameraModel cam;
	World world;
	std::unique_ptr<Renderer> r;
	cv::Mat img;
	FrameTruth truth;
	explicit Rig(const Scene &s)
	{
		std::string err;
		EXPECT_TRUE(camera_load("config/cameras/front-720x480.ini", cam, err)) << err;
		r = std::make_unique<Renderer>(cam, world, s, 1);
	}
	const cv::Mat &frame(double t)
	{
		r->render(t, robot_pose(cam), img, truth);
		return img;
	}
};

// A FollowTracker made with p and tuned on rig's frames from t (within 3 s; t is left at the
// frame after it tuned); nullptr, with the failure recorded, when it did not tune.
std::unique_ptr<FollowTracker> tuned_tracker(Rig &rig, const FollowParams &p, double &t)
{
	std::string err, why;
	auto f = FollowTracker::create(p, err);
	if (!f) {
		ADD_FAILURE() << err;
		return nullptr;
	}
	if (!f->tune(t, why)) {
		ADD_FAILURE() << why;
		return nullptr;
	}
	for (const double end = t + 3; t < end && !f->tuned(); t += 1.0 / 15)
		f->on_frame(rig.frame(t), t);
	if (!f->tuned()) {
		cv::Rect patch;
		ADD_FAILURE() << "not tuned in 3 s: " << (follow_pick_target(rig.frame(t), p, patch, why) ? "picked, then lost" : why);
		return nullptr;
	}
	return f;
}

std::string write(const std::string &name, const std::string &text)
{
	const std::string path = "/tmp/divebuddy-follow-test-" + name;
	std::ofstream(path) << text;
	return path;
}

} // namespace

TEST(FollowTracker, TunesOnTheFinsInTheCentreAndTracksThem)
{
	Rig rig(diver_away(4.0, 0, -2.0));
	std::string err;
	auto f = FollowTracker::create(FollowParams{}, err);
	ASSERT_NE(f, nullptr) << err;
	EXPECT_STREQ(f->tracker_name(), "blob");
	EXPECT_FALSE(f->tuned());
	std::string why;
	EXPECT_FALSE(f->follow(true, 0, why)) << "not tuned yet";
	EXPECT_NE(why.find("not tuned"), std::string::npos) << why;
	ASSERT_TRUE(f->tune(0, why)) << why;
	int frames = 0;
	for (; frames < 30 && !f->tuned(); frames++)
		f->on_frame(rig.frame(frames / 15.0), frames / 15.0);
	ASSERT_TRUE(f->tuned()) << "not tuned in 2 s of frames";
	EXPECT_LE(frames, FollowParams{}.tune_frames + 3) << "a clear view tunes at once";
	std::string line;
	ASSERT_TRUE(f->take_report(line));
	EXPECT_EQ(line, "TUNETRACKER: tuned (blob)");
	// Tracked for 3 s of kicking: inside the diver's box every frame.
	int inside = 0, n = 0;
	for (double t = 2; t < 5; t += 1.0 / 15, n++) {
		f->on_frame(rig.frame(t), t);
		const TrackResult &r = f->last();
		const BoxTruth &d = rig.truth.diver;
		inside += r.found && r.centre.x >= d.x_px && r.centre.x <= d.x_px + d.w_px && r.centre.y >= d.y_px &&
			  r.centre.y <= d.y_px + d.h_px;
	}
	EXPECT_GE(inside, n - 1) << inside << " of " << n << " frames on the diver";
	EXPECT_TRUE(f->target_visible());
}

TEST(FollowTracker, AWholeDiverTrackerLearnsTheBodyAndCentresIt)
{
	EXPECT_TRUE(follow_tracker_whole("fourier-colour"));
	EXPECT_TRUE(follow_tracker_whole("boosted"));
	EXPECT_FALSE(follow_tracker_whole("blob"));
	EXPECT_FALSE(follow_tracker_whole("meanshift"));
	Rig rig(diver_away(4.0, 0, -2.0));
	FollowParams p;
	// The body pick on a frame: the region lies on the diver and is not the fin patch alone.
	const cv::Mat &img = rig.frame(0.5);
	cv::Rect region, body, fins;
	std::string why;
	ASSERT_TRUE(follow_pick_body(img, p, region, why, &body)) << why;
	ASSERT_TRUE(follow_pick_target(img, p, fins, why)) << why;
	const BoxTruth &d = rig.truth.diver;
	const cv::Rect truth(int(d.x_px), int(d.y_px), int(d.w_px), int(d.h_px));
	std::printf("  body pick: truth %dx%d at %d,%d; body %dx%d at %d,%d; region %dx%d; fin patch region %dx%d\n", truth.width,
		    truth.height, truth.x, truth.y, body.width, body.height, body.x, body.y, region.width, region.height, fins.width,
		    fins.height);
	EXPECT_GE((region & truth).area(), 0.8 * region.area()) << "the region learned lies on the diver";
	EXPECT_GT(region.area(), 2 * fins.area()) << "more of the diver than the fin patch";
	EXPECT_GE((body & truth).area(), 0.5 * truth.area()) << "the body box covers most of the diver";

	p.tracker = "fourier-colour";
	p.size_from_box = 1;
	std::string err;
	auto f = FollowTracker::create(p, err);
	ASSERT_NE(f, nullptr) << err;
	ASSERT_TRUE(f->tune(0, why)) << why;
	int frames = 0;
	for (; frames < 30 && !f->tuned(); frames++)
		f->on_frame(rig.frame(frames / 15.0), frames / 15.0);
	ASSERT_TRUE(f->tuned()) << "not tuned in 2 s of frames";
	int inside = 0, n = 0;
	for (double t = 2; t < 5; t += 1.0 / 15, n++) {
		f->on_frame(rig.frame(t), t);
		const TrackResult &r = f->last();
		inside += r.found && r.centre.x >= d.x_px && r.centre.x <= d.x_px + d.w_px && r.centre.y >= d.y_px &&
			  r.centre.y <= d.y_px + d.h_px;
	}
	// Measured 36 of 45 (the colour box's centroid sits toward the suit, below the box's middle).
	EXPECT_GE(inside, 0.7 * n) << inside << " of " << n << " frames on the diver";
}

TEST(FollowTracker, FollowingADiverToTheRightTurnsRight)
{
	Rig rig(diver_away(4.5, -1.0, -2.0)); // y is left: -1 m is to the right
	FollowParams p;
	p.tune_region_frac = 0.9; // the diver is off centre: look wider
	std::string why;
	double t = 0;
	auto f = tuned_tracker(rig, p, t);
	ASSERT_NE(f, nullptr);
	TrackerSetpoint sp;
	EXPECT_FALSE(f->setpoint(t, sp)) << "no setpoint before follow(true)";
	ASSERT_TRUE(f->follow(true, t, why)) << why;
	for (double end = t + 1; t < end; t += 1.0 / 15)
		f->on_frame(rig.frame(t), t);
	ASSERT_TRUE(f->setpoint(t, sp));
	EXPECT_GT(sp.yaw_rate, 0.1) << "the diver right of centre: yaw right";
	EXPECT_GE(sp.surge, 0);
	EXPECT_EQ(f->servo().state(), ServoState::Tracking);
	ASSERT_TRUE(f->follow(false, t, why));
	EXPECT_FALSE(f->setpoint(t, sp));
}

// Seen from the side, the fins trail the diver by most of her length: the servo points at her body
// round them (aim = auto for the blob), not at the fins.  (Fully side on, 90°, the row model does
// not tell her legs from the wall behind them: the body found is the fins' box, 91 px off against
// 110: see docs/servo.md.)
TEST(FollowTracker, AnObliqueDiverIsAimedAtByHerBodyNotHerFins)
{
	// Facing away while TUNETRACKER learns her fins, then turned to swim to the right across the
	// view at 60° (from 2.5 s to 3.5 s), her fins to the left of her body.
	Scene s = diver_away(4.0, 0, -2.0);
	DiverWaypoint w = s.diver.path[0];
	w.t_s = 2.5;
	s.diver.path.push_back(w);
	w.t_s = 3.5;
	w.pos_m[1] = -0.6; // her chest to the right, the fins about the middle
	w.yaw_deg = -60;
	s.diver.path.push_back(w);
	Rig rig(s);
	FollowParams p;
	p.tune_region_frac = 0.9;
	std::string why;
	double t = 0;
	auto f = tuned_tracker(rig, p, t);
	ASSERT_NE(f, nullptr);
	ASSERT_TRUE(f->follow(true, t, why)) << why;
	for (; t < 4; t += 1.0 / 15) // she turns
		f->on_frame(rig.frame(t), t);
	int n = 0, found = 0, aimed = 0;
	double fins_err = 0, aim_err = 0;
	for (double end = t + 2; t < end; t += 1.0 / 15, n++) {
		f->on_frame(rig.frame(t), t);
		const BoxTruth &d = rig.truth.diver;
		const cv::Point2f c(float(d.x_px + d.w_px / 2), float(d.y_px + d.h_px / 2));
		if (!f->last().found)
			continue; // a fin edge-on
		found++;
		fins_err += std::fabs(f->last().centre.x - c.x);
		cv::Rect2f body;
		if (f->last_aim(body)) {
			aimed++;
			aim_err += std::fabs(body.x + body.width / 2 - c.x);
		}
	}
	ASSERT_GE(found, 0.8 * n) << "the fins tracked";
	fins_err /= found;
	aim_err /= std::max(aimed, 1);
	std::printf("  oblique: fins found on %d of %d frames, the body on %d; mean x error: fins %.0f px, body %.0f px\n",
		    found, n, aimed, fins_err, aim_err);
	EXPECT_GT(fins_err, 40) << "the fins are well behind her centre side on";
	EXPECT_GE(aimed, n / 3) << "the body is told from the water on many frames";
	EXPECT_LT(aim_err, 0.6 * fins_err) << "the body's centre is hers (measured 49 px against 98)";
	// The servo's x offset follows the body: she is at the image's centre, so it is small,
	// while the fins alone are far to the left.
	TrackerSetpoint sp;
	ASSERT_TRUE(f->setpoint(t, sp));
	p.aim = 0;
	double u = 0;
	auto g = tuned_tracker(rig, p, u);
	ASSERT_NE(g, nullptr);
	ASSERT_TRUE(g->follow(true, u, why)) << why;
	for (; u < 6; u += 1.0 / 15)
		g->on_frame(rig.frame(u), u);
	TrackerSetpoint fins_sp;
	ASSERT_TRUE(g->setpoint(u, fins_sp));
	cv::Rect2f none;
	EXPECT_FALSE(g->last_aim(none)) << "aim = target: the tracked box";
	EXPECT_GT(sp.yaw_rate, fins_sp.yaw_rate + 0.05) << "aiming at the fins turns her body away to the right";
}

TEST(FollowTracker, LosesTheDiverWhoLeavesAndSaysSo)
{
	Scene s = diver_away(4.0, 0, -2.0);
	DiverWaypoint b = s.diver.path[0];
	b.t_s = 3;
	DiverWaypoint c = b;
	c.t_s = 5;
	c.pos_m[1] = 8; // swims off to the left, out of view
	s.diver.path = {s.diver.path[0], b, c};
	Rig rig(s);
	std::string err, why;
	auto f = FollowTracker::create(FollowParams{}, err);
	ASSERT_NE(f, nullptr) << err;
	ASSERT_TRUE(f->tune(0, why));
	double t = 0;
	for (; t < 2 && !f->tuned(); t += 1.0 / 15)
		f->on_frame(rig.frame(t), t);
	ASSERT_TRUE(f->tuned());
	ASSERT_TRUE(f->follow(true, t, why));
	std::string line, all;
	TrackerSetpoint sp;
	for (; t < 9; t += 1.0 / 15) {
		f->on_frame(rig.frame(t), t);
		f->setpoint(t, sp);
		while (f->take_report(line))
			all += line + "\n";
	}
	EXPECT_FALSE(f->target_visible());
	EXPECT_NE(all.find("FOLLOW: diver lost, holding"), std::string::npos) << all;
	EXPECT_NE(all.find("FOLLOW: searching left"), std::string::npos) << "last seen going left:\n" << all;
}

TEST(FollowTracker, NothingToLearnInEmptyWater)
{
	Scene s; // no diver
	Rig rig(s);
	std::string err, why;
	auto f = FollowTracker::create(FollowParams{}, err);
	ASSERT_NE(f, nullptr) << err;
	ASSERT_TRUE(f->tune(0, why));
	for (double t = 0; t < 2; t += 1.0 / 15)
		f->on_frame(rig.frame(t), t);
	EXPECT_FALSE(f->tuned());
	EXPECT_TRUE(f->tuning());
	EXPECT_FALSE(f->follow(true, 2, why));
	EXPECT_NE(why.find("stands out"), std::string::npos) << why;
	cv::Rect region;
	EXPECT_FALSE(follow_pick_target(cv::Mat(), FollowParams{}, region, why));
}

TEST(FollowTracker, TrackersByNameAndRegistered)
{
	std::string err;
	FollowParams p;
	for (const char *n : {"blob", "histogram", "meanshift"}) {
		p.tracker = n;
		auto f = FollowTracker::create(p, err);
		ASSERT_NE(f, nullptr) << n << ": " << err;
		EXPECT_STREQ(f->tracker_name(), n);
	}
	p.tracker = "kalman-magic";
	EXPECT_EQ(FollowTracker::create(p, err), nullptr);
	EXPECT_NE(err.find("unknown tracker 'kalman-magic' (blob, histogram, meanshift"), std::string::npos) << err;
	follow_tracker_register("test-blob", [] { return std::make_unique<BlobTracker>(); });
	p.tracker = "test-blob";
	auto f = FollowTracker::create(p, err);
	ASSERT_NE(f, nullptr) << err;
	EXPECT_STREQ(f->tracker_name(), "blob");
	p.tracker = "nope";
	FollowTracker::create(p, err);
	EXPECT_NE(err.find("test-blob"), std::string::npos) << "registered names are listed: " << err;
	p.tracker = "blob";
	p.scale = 0;
	EXPECT_EQ(FollowTracker::create(p, err), nullptr);
	EXPECT_NE(err.find("scale"), std::string::npos) << err;
}

TEST(FollowConfig, TheShippedFileLoadsAsTheDefaults)
{
	FollowParams p, d;
	std::string err;
	ASSERT_TRUE(follow_config_load("config/servo.ini", p, err)) << err;
	EXPECT_EQ(p.tracker, d.tracker);
	EXPECT_EQ(p.size_from_box, -1);
	EXPECT_EQ(p.tune_target, d.tune_target);
	EXPECT_EQ(p.size_measure, d.size_measure);
	EXPECT_DOUBLE_EQ(p.scale, d.scale);
	EXPECT_EQ(p.tune_frames, d.tune_frames);
	EXPECT_EQ(p.relearn_frames, d.relearn_frames);
	EXPECT_DOUBLE_EQ(p.relearn_max_drift, d.relearn_max_drift);
	EXPECT_EQ(p.aim, d.aim);
	EXPECT_EQ(p.blob.min_area_px, d.blob.min_area_px);
	EXPECT_DOUBLE_EQ(p.blob.k_sigma, d.blob.k_sigma);
	EXPECT_DOUBLE_EQ(p.blob.min_confidence, d.blob.min_confidence);
	for (auto ax : {&ServoParams::yaw, &ServoParams::depth, &ServoParams::range}) {
		EXPECT_DOUBLE_EQ((p.servo.*ax).kp, (d.servo.*ax).kp);
		EXPECT_DOUBLE_EQ((p.servo.*ax).ki, (d.servo.*ax).ki);
		EXPECT_DOUBLE_EQ((p.servo.*ax).kd, (d.servo.*ax).kd);
		EXPECT_DOUBLE_EQ((p.servo.*ax).i_max, (d.servo.*ax).i_max);
		EXPECT_DOUBLE_EQ((p.servo.*ax).out_max, (d.servo.*ax).out_max);
		EXPECT_DOUBLE_EQ((p.servo.*ax).dead_band, (d.servo.*ax).dead_band);
	}
	EXPECT_DOUBLE_EQ(p.servo.desired_size, d.servo.desired_size);
	EXPECT_DOUBLE_EQ(p.servo.x_tau_s, d.servo.x_tau_s);
	EXPECT_DOUBLE_EQ(p.servo.y_tau_s, d.servo.y_tau_s);
	EXPECT_DOUBLE_EQ(p.servo.size_tau_s, d.servo.size_tau_s);
	EXPECT_DOUBLE_EQ(p.servo.hold_s, d.servo.hold_s);
	EXPECT_DOUBLE_EQ(p.servo.search_s, d.servo.search_s);
	EXPECT_DOUBLE_EQ(p.servo.report_lost_s, d.servo.report_lost_s);
}

TEST(FollowConfig, KeysAreTakenAndBadFilesNamedWithTheirLine)
{
	FollowParams p;
	std::string err;
	ASSERT_TRUE(follow_config_load(write("ok.ini", "[tracker]\nname = meanshift\n[yaw]\nkp = 2.5\n[lost]\nhold_s = 0.5\n"), p, err))
		<< err;
	EXPECT_EQ(p.tracker, "meanshift");
	EXPECT_DOUBLE_EQ(p.servo.yaw.kp, 2.5);
	EXPECT_DOUBLE_EQ(p.servo.hold_s, 0.5);
	EXPECT_DOUBLE_EQ(p.servo.depth.kp, FollowParams{}.servo.depth.kp) << "absent keys keep their defaults";

	FollowParams q;
	const std::string bad = write("bad.ini", "[yaw]\nkp = 1\nkq = 2\n");
	EXPECT_FALSE(follow_config_load(bad, q, err));
	EXPECT_NE(err.find(bad + ":3"), std::string::npos) << err;
	EXPECT_NE(err.find("kq"), std::string::npos) << err;
	EXPECT_FALSE(follow_config_load(write("range.ini", "[range]\nout_max = 50\n"), q, err));
	EXPECT_NE(err.find(":2"), std::string::npos) << err;
	EXPECT_FALSE(follow_config_load(write("tt.ini", "[tracker]\ntune_target = fins\n"), q, err));
	EXPECT_NE(err.find(":2: [tracker] tune_target"), std::string::npos) << err;
	EXPECT_FALSE(follow_config_load(write("sm.ini", "[tracker]\nsize_measure = width\n"), q, err));
	EXPECT_NE(err.find(":2: [tracker] size_measure"), std::string::npos) << err;
	ASSERT_TRUE(follow_config_load(write("tt2.ini", "[tracker]\ntune_target = body\nsize_measure = height\n"), p, err)) << err;
	EXPECT_EQ(p.tune_target, 1);
	EXPECT_EQ(p.size_measure, 1);
	EXPECT_FALSE(follow_config_load(write("aim.ini", "[tracker]\naim = fins\n"), q, err));
	EXPECT_NE(err.find(":2: [tracker] aim"), std::string::npos) << err;
	ASSERT_TRUE(follow_config_load(write("aim2.ini", "[tracker]\naim = target\nrelearn_max_drift = 0.02\n"), p, err)) << err;
	EXPECT_EQ(p.aim, 0);
	EXPECT_DOUBLE_EQ(p.relearn_max_drift, 0.02);
	EXPECT_FALSE(follow_config_load(write("sfb.ini", "[tracker]\nsize_from_box = maybe\n"), q, err));
	EXPECT_NE(err.find(":2: [tracker] size_from_box"), std::string::npos) << err;
	EXPECT_FALSE(follow_config_load(write("lost.ini", "[lost]\nhold_s = 4\nsearch_s = 4\ngive_up_s = 5\n"), q, err));
	EXPECT_NE(err.find("give_up_s"), std::string::npos) << err;
	EXPECT_FALSE(follow_config_load("/nonexistent/servo.ini", q, err));
	EXPECT_NE(err.find("/nonexistent/servo.ini"), std::string::npos) << err;
	EXPECT_EQ(q.tracker, "blob") << "a failed load leaves the parameters alone";
}

