// SPDX-License-Identifier: Apache-2.0
//
// The tracker evaluation's library (vision/eval.h), the OpenCV baselines (vision/tracker_opencv.h)
// and what the renderer gained for the evaluation sequences (sim/scene.h: further divers,
// daylight keys, surface glare; sim/sequence.h).
#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../../sim/recorder.h"
#include "../../sim/render.h"
#include "../../sim/sequence.h"
#include "../../vision/eval.h"
#include "../../vision/tracker_opencv.h"
#include "test_proc.h"

using namespace db::vision;
using dbtest::TempDir;

namespace {

std::string root()
{
	const char *r = std::getenv("DIVEBUDDY_ROOT");
	return r && *r ? std::string(r) + "/" : std::string();
}

EvalRow row(uint64_t frame, bool found, double x, double y, double w, double h)
{
	EvalRow r;
	r.frame = frame;
	r.found = found;
	r.box = cv::Rect2f((float)x, (float)y, (float)w, (float)h);
	r.centre = cv::Point2f((float)(x + w / 2), (float)(y + h / 2));
	r.ms = 10;
	return r;
}

// A textured, noisy background with a bright patch at (x, y).
cv::Mat patch_frame(int x, int y, int seed)
{
	cv::Mat img(240, 320, CV_8UC3);
	cv::RNG rng(seed);
	for (int r = 0; r < img.rows; r++)
		for (int c = 0; c < img.cols; c++) {
			const int v = 60 + ((r / 16 + c / 16) % 2) * 30;
			img.at<cv::Vec3b>(r, c) = cv::Vec3b(cv::saturate_cast<uchar>(v + 50 + rng.gaussian(3)),
							    cv::saturate_cast<uchar>(v + 20 + rng.gaussian(3)),
							    cv::saturate_cast<uchar>(v + rng.gaussian(3)));
		}
	cv::rectangle(img, cv::Rect(x, y, 40, 30), cv::Scalar(20, 200, 240), cv::FILLED);
	cv::rectangle(img, cv::Rect(x + 10, y + 8, 12, 10), cv::Scalar(30, 30, 30), cv::FILLED);
	return img;
}

} // namespace

TEST(EvalNaturalSort, NumbersCompareAsNumbers)
{
	std::vector<std::string> v = {"frame10.png", "frame2.png", "frame1.png", "Frame3.png", "frame02.png",
				      "a.png", "frame100.png", "frame9b.png", "frame9a.png"};
	std::sort(v.begin(), v.end(), eval_natural_less);
	const std::vector<std::string> want = {"a.png", "frame1.png", "frame02.png", "frame2.png", "Frame3.png",
					       "frame9a.png", "frame9b.png", "frame10.png", "frame100.png"};
	EXPECT_EQ(v, want);
	EXPECT_FALSE(eval_natural_less("x", "x"));
	EXPECT_TRUE(eval_natural_less("img99999999999999999999", "img100000000000000000000")); // no overflow
}

TEST(EvalScore, AccuracyIouFalsePositivesLost)
{
	// 6 frames, 640 wide: the threshold is 64 px.  Frames 5 and 6: not in view.
	TruthSequence truth;
	std::string err;
	ASSERT_EQ(0, truth_parse("100,100,100,100\n100,100,100,100\n100,100,100,100\n100,100,100,100\n0,0,0,0\nNaN,NaN,NaN,NaN\n",
				 "t.txt", truth, err))
	    << err;
	std::vector<EvalRow> rows = {
	    row(1, true, 100, 100, 100, 100), // exact: correct, IoU 1
	    row(2, true, 150, 100, 100, 100), // 50 px off: correct, IoU 50*100/(20000-5000) = 1/3
	    row(3, true, 400, 400, 50, 50),   // far away, no overlap: wrong and a false positive
	    row(4, false, 0, 0, 0, 0),        // lost
	    row(5, true, 10, 10, 20, 20),     // nothing in view: a false positive
	    row(6, false, 0, 0, 0, 0),        // nothing in view, nothing reported: fine
	};
	EvalScore s;
	ASSERT_EQ(0, eval_score(rows, truth, "", 640, s, err)) << err;
	EXPECT_EQ(s.object, "target");
	EXPECT_EQ(s.frames, 6);
	EXPECT_EQ(s.visible, 4);
	EXPECT_EQ(s.correct, 2);
	EXPECT_EQ(s.lost, 1);
	EXPECT_EQ(s.false_positives, 2);
	EXPECT_DOUBLE_EQ(s.accuracy, 0.5);
	EXPECT_NEAR(s.mean_iou, (1 + 1.0 / 3) / 4, 1e-9);
	EXPECT_NEAR(s.false_positive_rate, 2.0 / 6, 1e-9);
	EXPECT_NEAR(s.fps, 100, 1e-9); // 10 ms a frame
	EXPECT_NEAR(s.mean_centre_error_px, (0 + 50 + std::hypot(275, 275)) / 3, 1e-3);
	// the JSON has every figure
	const std::string j = eval_score_json(s);
	for (const char *k : {"\"accuracy\":0.5000", "\"mean_iou\":0.3333", "\"false_positives\":2", "\"lost\":1"})
		EXPECT_NE(j.find(k), std::string::npos) << j;
	// unknown object, unknown width
	EXPECT_EQ(-EINVAL, eval_score(rows, truth, "diver", 640, s, err));
	EXPECT_NE(err.find("diver"), std::string::npos);
	EXPECT_EQ(-EINVAL, eval_score(rows, truth, "", 0, s, err));
}

TEST(EvalScore, IouOfBoxes)
{
	EXPECT_DOUBLE_EQ(eval_iou({0, 0, 10, 10}, {0, 0, 10, 10}), 1);
	EXPECT_DOUBLE_EQ(eval_iou({0, 0, 10, 10}, {10, 0, 10, 10}), 0);
	EXPECT_DOUBLE_EQ(eval_iou({0, 0, 10, 10}, {5, 0, 10, 10}), 50.0 / 150);
	EXPECT_DOUBLE_EQ(eval_iou({0, 0, 0, 10}, {0, 0, 10, 10}), 0);
}

TEST(EvalCsv, RoundTripAndBadLines)
{
	TempDir d;
	std::vector<EvalRow> rows = {row(1, true, 1.5, 2.5, 30, 40), row(2, false, 0, 0, 0, 0)};
	std::string err;
	ASSERT_EQ(0, eval_write_csv(d.file("a.csv"), rows, "kcf", "in.avi", 15, cv::Size(720, 480), err)) << err;
	const std::string text = dbtest::slurp(d.file("a.csv"));
	EXPECT_NE(text.find(std::string("\n") + kEvalCsvHeader + "\n"), std::string::npos) << text;
	std::vector<EvalRow> back;
	std::string tracker;
	double fps;
	cv::Size size;
	ASSERT_EQ(0, eval_read_csv(d.file("a.csv"), back, tracker, fps, size, err)) << err;
	ASSERT_EQ(back.size(), 2u);
	EXPECT_EQ(tracker, "kcf");
	EXPECT_EQ(fps, 15);
	EXPECT_EQ(size, cv::Size(720, 480));
	EXPECT_TRUE(back[0].found);
	EXPECT_FLOAT_EQ(back[0].box.x, 1.5f);
	EXPECT_FLOAT_EQ(back[0].centre.y, 22.5f);
	std::ofstream(d.file("b.csv")) << kEvalCsvHeader << "\n1,0,1,2,3,4,5,6,7,8,9\n2,0,1,2,3\n";
	EXPECT_EQ(-EINVAL, eval_read_csv(d.file("b.csv"), back, tracker, fps, size, err));
	EXPECT_NE(err.find("b.csv:3:"), std::string::npos) << err;
	EXPECT_EQ(-ENOENT, eval_read_csv(d.file("none.csv"), back, tracker, fps, size, err));
	std::ofstream(d.file("c.csv")) << "\x89PNG\x01\x02 garbage\n";
	EXPECT_EQ(-EINVAL, eval_read_csv(d.file("c.csv"), back, tracker, fps, size, err));
}

TEST(EvalSource, FolderInNaturalOrderWithBadFrames)
{
	TempDir d;
	// frame N is filled with grey level 10 * N; one is not an image, one is grey, one 16-bit
	for (int n : {1, 2, 10}) {
		cv::Mat m(20, 30, CV_8UC3, cv::Scalar::all(10 * n));
		ASSERT_TRUE(cv::imwrite(d.file("frame" + std::to_string(n) + ".png"), m));
	}
	ASSERT_TRUE(cv::imwrite(d.file("frame3.png"), cv::Mat(20, 30, CV_8UC1, cv::Scalar(30))));
	ASSERT_TRUE(cv::imwrite(d.file("frame4.png"), cv::Mat(20, 30, CV_16UC1, cv::Scalar(40 * 257))));
	std::ofstream(d.file("frame5.png")) << "not a png";
	std::ofstream(d.file("notes.txt")) << "ignored";
	// a header claiming 20000 x 20000: refused before decoding
	{
		const unsigned char png[] = {0x89, 'P', 'N', 'G', 13, 10, 26, 10, 0, 0, 0, 13, 'I', 'H', 'D', 'R',
					     0, 0, 0x4e, 0x20, 0, 0, 0x4e, 0x20, 8, 2, 0, 0, 0};
		std::ofstream(d.file("frame11.png"), std::ios::binary).write((const char *)png, sizeof png);
	}
	EvalSource src;
	std::string err, warn;
	ASSERT_EQ(0, src.open(d.path, err)) << err;
	EXPECT_TRUE(src.is_folder());
	EXPECT_EQ(src.frames_hint(), 7);
	std::vector<int> levels;
	cv::Mat f;
	while (src.next(f, warn)) {
		if (f.empty()) {
			EXPECT_TRUE(warn.find("frame5.png") != std::string::npos ||
				    warn.find("frame11.png: 20000x20000 is larger") != std::string::npos)
			    << warn;
			levels.push_back(-1);
			continue;
		}
		ASSERT_EQ(f.type(), CV_8UC3);
		levels.push_back(f.at<cv::Vec3b>(0, 0)[0]);
	}
	EXPECT_EQ(levels, (std::vector<int>{10, 20, 30, 40, -1, 100, -1}));
	// errors name the path
	EXPECT_EQ(-ENOENT, src.open(d.file("missing.avi"), err));
	EXPECT_NE(err.find("missing.avi"), std::string::npos);
	std::ofstream(d.file("bad.avi")) << std::string(5000, 'x');
	EXPECT_EQ(-EINVAL, src.open(d.file("bad.avi"), err));
	EXPECT_NE(err.find("bad.avi"), std::string::npos);
	TempDir empty;
	EXPECT_EQ(-EINVAL, src.open(empty.path, err));
}

// Both baselines follow a patch moving 4 px a frame over textured noise.
TEST(OpenCvTrackers, FollowAMovingPatch)
{
	for (const char *name : {"csrt", "kcf"}) {
		std::string err;
		std::unique_ptr<Tracker> t = tracker_create(name, err);
		ASSERT_TRUE(t) << err;
		EXPECT_STREQ(t->name(), name);
		ASSERT_TRUE(t->init(patch_frame(40, 60, 1), cv::Rect(40, 60, 40, 30), err)) << name << ": " << err;
		int good = 0;
		for (int i = 1; i <= 30; i++) {
			const int x = 40 + 4 * i, y = 60 + 2 * i;
			const TrackResult r = t->track(patch_frame(x, y, i + 1));
			const double e = std::hypot(r.centre.x - (x + 20), r.centre.y - (y + 15));
			good += r.found && e < 6;
			if (r.found) {
				EXPECT_EQ(r.confidence, 1);
			}
		}
		EXPECT_GE(good, 28) << name;
		// bad input: no throw, found false
		EXPECT_FALSE(t->track(cv::Mat()).found);
		EXPECT_FALSE(t->track(cv::Mat(240, 320, CV_8UC1, cv::Scalar(0))).found);
		EXPECT_FALSE(t->track(cv::Mat(100, 100, CV_8UC3, cv::Scalar(0))).found);
		EXPECT_FALSE(t->init(patch_frame(0, 0, 1), cv::Rect(300, 200, 50, 50), err));
		EXPECT_FALSE(t->init(patch_frame(0, 0, 1), cv::Rect(10, 10, 3, 3), err));
	}
	const std::vector<std::string> names = tracker_names();
	EXPECT_NE(std::find(names.begin(), names.end(), "csrt"), names.end());
	EXPECT_NE(std::find(names.begin(), names.end(), "kcf"), names.end());
}

TEST(EvalTrack, FolderWithInitBox)
{
	TempDir d;
	for (int i = 0; i < 12; i++)
		ASSERT_TRUE(cv::imwrite(d.file("f" + std::to_string(i + 1) + ".png"), patch_frame(40 + 5 * i, 60, i)));
	EvalTrackParams p;
	p.tracker = "kcf";
	p.input = d.path;
	p.fps = 10;
	p.have_init = true;
	p.init_box = cv::Rect(40, 60, 40, 30);
	std::vector<EvalRow> rows;
	std::vector<std::string> warnings;
	std::string err;
	double fps;
	cv::Size size;
	ASSERT_EQ(0, eval_track(p, rows, fps, size, warnings, err)) << err;
	ASSERT_EQ(rows.size(), 12u);
	EXPECT_EQ(size, cv::Size(320, 240));
	EXPECT_DOUBLE_EQ(rows[11].t_s, 1.1);
	EXPECT_NEAR(rows[11].centre.x, 40 + 55 + 20, 5);
	// a box outside the frame, an unknown tracker
	p.init_box = cv::Rect(300, 200, 50, 50);
	EXPECT_EQ(-EINVAL, eval_track(p, rows, fps, size, warnings, err));
	EXPECT_NE(err.find("not inside"), std::string::npos) << err;
	p.tracker = "nope";
	EXPECT_EQ(-EINVAL, eval_track(p, rows, fps, size, warnings, err));
	EXPECT_NE(err.find("csrt"), std::string::npos) << err; // the list of names
}

// ---- the renderer's additions -------------------------------------------------------------

namespace {

db::sim::CameraPose ahead(double z)
{
	db::sim::CameraPose p{};
	p.pos_m[2] = z;
	// looking along +x: image right = -y, down = -z
	const double R[9] = {0, 0, 1, -1, 0, 0, 0, -1, 0};
	std::copy(R, R + 9, p.R_cam_to_world);
	return p;
}

db::sim::DiverSpec diver_at(double x, double y, double z, const char *name)
{
	db::sim::DiverSpec d;
	d.present = true;
	d.name = name;
	db::sim::DiverWaypoint w;
	w.pos_m[0] = x, w.pos_m[1] = y, w.pos_m[2] = z;
	d.path.push_back(w);
	return d;
}

} // namespace

TEST(RenderEval, SecondDiverIsATargetAndDefaultsUnchanged)
{
	db::sim::CameraModel cam;
	cam.width = 320, cam.height = 240, cam.fx = cam.fy = 200, cam.cx = 159.5, cam.cy = 119.5;
	db::sim::World w;
	db::sim::Scene plain;
	plain.diver = diver_at(4, 1, -2, "diver");
	db::sim::Scene two = plain;
	two.divers.push_back(diver_at(5, -1.2, -2.2, "diver2"));
	db::sim::RenderOptions o;
	o.noise = o.motion_blur = false;
	db::sim::Renderer r1(cam, w, plain, 1, o), r2(cam, w, two, 1, o);
	cv::Mat a, b;
	db::sim::FrameTruth ta, tb;
	r1.render(1, ahead(-2), a, ta);
	r2.render(1, ahead(-2), b, tb);
	EXPECT_TRUE(ta.targets.empty());
	ASSERT_EQ(tb.targets.size(), 1u);
	EXPECT_EQ(tb.targets[0].name, "diver2");
	EXPECT_TRUE(tb.targets[0].visible);
	// diver2 is at y = -1.2 (to the right): its box is right of the first diver's
	EXPECT_GT(tb.targets[0].x_px, ta.diver.x_px + ta.diver.w_px / 2);
	EXPECT_EQ(ta.diver.x_px, tb.diver.x_px);
	// the truth line carries it the way vision/ground_truth.cpp reads it
	const std::string line = db::sim::FrameRecorder::truth_line(tb);
	TruthSequence ts;
	std::string err;
	ASSERT_EQ(0, truth_parse("# divebuddy camera ground truth\n" + line + "\n", "x", ts, err)) << err;
	ASSERT_NE(ts.frames[0].find("diver2"), nullptr);
	EXPECT_TRUE(ts.frames[0].find("diver2")->visible);
	// the pixels differ only where diver2 is drawn
	cv::Mat diff;
	cv::absdiff(a, b, diff);
	cv::Mat g;
	cv::cvtColor(diff, g, cv::COLOR_BGR2GRAY);
	const cv::Rect box((int)tb.targets[0].x_px - 3, (int)tb.targets[0].y_px - 3, (int)tb.targets[0].w_px + 7,
			   (int)tb.targets[0].h_px + 7);
	g(box & cv::Rect(0, 0, 320, 240)).setTo(0);
	EXPECT_EQ(cv::countNonZero(g), 0);
}

TEST(RenderEval, DaylightKeysAndGlare)
{
	db::sim::CameraModel cam;
	cam.width = 320, cam.height = 240, cam.fx = cam.fy = 200, cam.cx = 159.5, cam.cy = 119.5;
	db::sim::World w;
	db::sim::Scene s;
	s.light = {{0, 1.0}, {2, 0.4}};
	EXPECT_DOUBLE_EQ(db::sim::light_factor(s, -1), 1.0);
	EXPECT_DOUBLE_EQ(db::sim::light_factor(s, 1), 0.7);
	EXPECT_DOUBLE_EQ(db::sim::light_factor(s, 5), 0.4);
	db::sim::RenderOptions o;
	o.noise = o.motion_blur = false;
	db::sim::Renderer r(cam, w, s, 1, o);
	cv::Mat a, b;
	db::sim::FrameTruth t;
	r.render(0, ahead(-2), a, t);
	const double m0 = cv::mean(a)[1];
	r.render(3, ahead(-2), b, t);
	const double m1 = cv::mean(b)[1];
	EXPECT_NEAR(m1 / m0, 0.4, 0.05) << m0 << " -> " << m1;
	r.render(0, ahead(-2), b, t); // and back: the tables follow the light
	EXPECT_NEAR(cv::mean(b)[1], m0, 0.5);

	db::sim::Scene g;
	g.glare.strength = 1;
	db::sim::Renderer rg(cam, w, g, 1, o), rn(cam, w, db::sim::Scene(), 1, o);
	db::sim::CameraPose up = ahead(-1.0);
	// pitch up 20 deg: camera z axis (0.94, 0, 0.34), y axis (down) (0.34, 0, -0.94)
	const double c = std::cos(0.35), sn = std::sin(0.35);
	const double R[9] = {0, sn, c, -1, 0, 0, 0, -c, sn};
	std::copy(R, R + 9, up.R_cam_to_world);
	cv::Mat ig, in;
	rg.render(1, up, ig, t);
	rn.render(1, up, in, t);
	cv::Mat top_g = ig(cv::Rect(0, 0, 320, 80)), top_n = in(cv::Rect(0, 0, 320, 80));
	EXPECT_GT(cv::mean(top_g)[1], cv::mean(top_n)[1] + 5);
	cv::Mat diff;
	cv::absdiff(top_g, top_n, diff);
	double mx;
	cv::minMaxLoc(diff.reshape(1), nullptr, &mx);
	EXPECT_GT(mx, 60); // bright glints, not just a veil
}

TEST(Sequence, LoadsTheSpecsAndRejectsBadOnes)
{
	db::sim::SequenceSpec s;
	std::string err;
	ASSERT_TRUE(db::sim::sequence_load(root() + "config/eval/two-divers.ini", s, err)) << err;
	EXPECT_EQ(s.name, "two-divers");
	ASSERT_EQ(s.scene.divers.size(), 1u);
	EXPECT_EQ(s.scene.divers[0].name, "diver2");
	EXPECT_EQ(db::sim::sequence_frames(s), 180);
	// the camera path is smooth and follows the keys
	const db::sim::CameraPose p0 = db::sim::sequence_camera_pose(s, 0);
	EXPECT_NEAR(p0.pos_m[2], -2.1, 1e-9);
	TempDir d;
	auto bad = [&](const std::string &text, const std::string &want) {
		std::ofstream(d.file("s.ini")) << text;
		EXPECT_FALSE(db::sim::sequence_load(d.file("s.ini"), s, err)) << text;
		EXPECT_NE(err.find(want), std::string::npos) << err;
	};
	const std::string cam = "[sequence]\ncamera = " + root() + "config/cameras/front-720x480.ini\n";
	bad(cam + "[diver]\nwaypoint = 0 3 0 -2\n", "[camera_path] key");
	bad(cam + "[diver]\nwaypoint = 0 3 0 -2\n[camera_path]\nkey = 0 0 0 1 0 0\n", "not under water");
	bad(cam + "[diver]\nwaypoint = 0 3 0\n", "s.ini:4:");
	bad(cam + "[camera_path]\nkey = 0 0 0 -2 0 0\n", "object");
	bad(cam + "[diver]\nwaypoint = 0 3 0 -2\n[camera_path]\nkey = 0 0 0 -2 0 0\nfollow = nobody\n", "nobody");
	bad(cam + "[light]\nkey = 1 0.5\nkey = 0.5 1\n", "increase");
}
