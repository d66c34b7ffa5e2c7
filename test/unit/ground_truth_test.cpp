// SPDX-License-Identifier: Apache-2.0
// The ground-truth reader (vision/ground_truth.h) against the simulator's own writer and the
// hand-labelling format.
#include <gtest/gtest.h>

#include "../../sim/recorder.h"
#include "../../vision/ground_truth.h"

using namespace db::vision;

TEST(GroundTruth, ReadsTheSimulatorsLinesBack)
{
	db::sim::FrameTruth t;
	t.frame = 7;
	t.t_us = 233333;
	t.diver.visible = true;
	t.diver.x_px = 10.5, t.diver.y_px = 20.25, t.diver.w_px = 100, t.diver.h_px = 50;
	t.diver.distance_m = 3.5;
	t.diver_kick_hz = 1.5;
	db::sim::BoxTruth b;
	b.name = "diver 2";
	b.visible = false;
	t.targets.push_back(b);
	b.name = "red ball";
	b.visible = true;
	b.x_px = 1, b.y_px = 2, b.w_px = 3, b.h_px = 4;
	t.targets.push_back(b);
	db::sim::MarkerTruth m;
	m.dictionary = "DICT_4X4_50";
	t.markers.push_back(m);
	const std::string text = "# divebuddy camera ground truth, format 1\n"
				 "# camera name=x width=720 height=480 fx=1 fy=1 cx=1 cy=1 fps=15\n" +
				 db::sim::FrameRecorder::truth_line(t) + "\n";
	TruthSequence s;
	std::string err;
	ASSERT_EQ(truth_parse(text, "t", s, err), 0) << err;
	EXPECT_EQ(s.format, "divebuddy");
	EXPECT_EQ(s.width, 720);
	EXPECT_EQ(s.height, 480);
	EXPECT_DOUBLE_EQ(s.fps, 15);
	ASSERT_EQ(s.frames.size(), 1u);
	const TruthFrame *f = s.at(7);
	ASSERT_NE(f, nullptr);
	EXPECT_EQ(f->t_us, 233333u);
	const TruthObject *d = f->find("diver");
	ASSERT_NE(d, nullptr);
	EXPECT_TRUE(d->visible);
	EXPECT_NEAR(d->box.x, 10.5, 1e-3);
	EXPECT_NEAR(d->box.y, 20.25, 1e-3);
	EXPECT_NEAR(d->box.width, 100, 1e-3);
	EXPECT_NEAR(d->distance_m, 3.5, 1e-3);
	EXPECT_NEAR(d->kick_hz, 1.5, 1e-3);
	ASSERT_NE(f->find("diver_2"), nullptr); // names are cleaned by the writer
	EXPECT_FALSE(f->find("diver_2")->visible);
	ASSERT_NE(f->find("red_ball"), nullptr);
	EXPECT_NEAR(f->find("red_ball")->box.height, 4, 1e-3);
	EXPECT_EQ(s.object_names(), (std::vector<std::string>{"diver", "diver_2", "red_ball"}));
}

TEST(GroundTruth, ReadsHandLabelledBoxesWithAndWithoutFrameNumbers)
{
	TruthSequence s;
	std::string err;
	ASSERT_EQ(truth_parse("# x,y,w,h\n10,20,30,40\n0,0,0,0\n\n5 6 7 8\nNaN,NaN,NaN,NaN\n", "a", s, err), 0)
		<< err;
	EXPECT_EQ(s.format, "boxes");
	ASSERT_EQ(s.frames.size(), 4u);
	EXPECT_EQ(s.frames[2].frame, 3u);
	EXPECT_TRUE(s.at(1)->find("target")->visible);
	EXPECT_FALSE(s.at(2)->find("target")->visible);
	EXPECT_NEAR(s.at(3)->find("target")->box.width, 7, 1e-9);
	EXPECT_FALSE(s.at(4)->find("target")->visible);

	ASSERT_EQ(truth_parse("3\t1\t2\t3\t4\n9,1,2,3,4\n", "b", s, err), 0) << err;
	EXPECT_EQ(s.frames[0].frame, 3u);
	EXPECT_NE(s.at(9), nullptr);
	EXPECT_EQ(s.at(4), nullptr);
}

TEST(GroundTruth, BadLinesAreRefusedWithFileAndLine)
{
	TruthSequence s;
	s.format = "kept";
	std::string err;
	EXPECT_EQ(truth_parse("1,2,3\n", "a.txt", s, err), -EINVAL);
	EXPECT_NE(err.find("a.txt:1:"), std::string::npos) << err;
	EXPECT_EQ(truth_parse("1,2,3,4\n1,2,x,4\n", "a.txt", s, err), -EINVAL);
	EXPECT_NE(err.find("a.txt:2:"), std::string::npos) << err;
	EXPECT_EQ(truth_parse("1,2,-3,4\n", "a.txt", s, err), -EINVAL);
	EXPECT_EQ(truth_parse("frame=1 diver=1,2,3\n", "g.txt", s, err), -EINVAL);
	EXPECT_NE(err.find("g.txt:1: diver="), std::string::npos) << err;
	EXPECT_EQ(truth_parse("frame=0 diver=0,0,0,0,0,0,0,0,0,0,0,0,0\n", "g.txt", s, err), -EINVAL);
	EXPECT_EQ(truth_parse("# only comments\n", "e.txt", s, err), -EINVAL);
	// not finite: an infinite box is refused, every spelling of NaN is "absent"
	EXPECT_EQ(truth_parse("inf,40,20,20\n", "i.txt", s, err), -EINVAL);
	EXPECT_EQ(truth_parse("frame=1 diver=1,nan,0,5,5,0,0,0,0,0,0,0,0\n", "g.txt", s, err), -EINVAL);
	EXPECT_EQ(truth_parse("frame=1 diver=1,0,0,inf,5,0,0,0,0,0,0,0,0\n", "g.txt", s, err), -EINVAL);
	// frame numbers do not wrap to 0
	EXPECT_EQ(truth_parse("18446744073709551615,40,40,20,20\n40,40,20,20\n", "w.txt", s, err), -EINVAL);
	EXPECT_NE(err.find("w.txt:2:"), std::string::npos) << err;
	EXPECT_EQ(s.format, "kept"); // nothing returned on error
	TruthSequence n;
	ASSERT_EQ(truth_parse("-nan,1,2,3\nnan(1),1,2,3\nNan,1,2,3\n", "n.txt", n, err), 0) << err;
	for (const TruthFrame &f : n.frames)
		EXPECT_FALSE(f.find("target")->visible);
	// a camera line with nonsense leaves the size unknown rather than undefined
	ASSERT_EQ(truth_parse("# camera name=x width=nan height=1e30 fps=-3\nframe=1 diver=0,0,0,0,0,0,0,0,0,0,0,0,0\n",
			      "c.txt", n, err), 0) << err;
	EXPECT_EQ(n.width, 0);
	EXPECT_EQ(n.height, 0);
	EXPECT_EQ(n.fps, 0);
	EXPECT_EQ(truth_load("/nonexistent/truth.txt", s, err), -ENOENT);
	EXPECT_NE(err.find("/nonexistent/truth.txt"), std::string::npos);
}
