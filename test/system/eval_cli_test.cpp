// SPDX-License-Identifier: Apache-2.0
//
// divebuddy-eval as a user runs it: render a tiny sequence, track it with blob and kcf, score
// the CSVs, the whole `run`, usage errors (exit 2) and bad files (exit 1, the file named).
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <regex>
#include <string>
#include <sys/stat.h>

#include "test_proc.h"

using dbtest::bin;
using dbtest::run;
using dbtest::slurp;
using dbtest::TempDir;

namespace {

std::string root()
{
	const char *r = std::getenv("DIVEBUDDY_ROOT");
	return r && *r ? std::string(r) + "/" : std::string();
}

std::string ev() { return bin("divebuddy-eval"); }

bool exists(const std::string &p)
{
	struct stat st;
	return stat(p.c_str(), &st) == 0 && st.st_size > 0;
}

double field(const std::string &json, const std::string &key)
{
	std::smatch m;
	if (!std::regex_search(json, m, std::regex("\"" + key + "\":([-0-9.]+)")))
		return -999;
	return std::atof(m[1].str().c_str());
}

// 2 s of a diver crossing the pool, with a second diver and the glare on: every new feature.
std::string tiny_spec(const TempDir &d)
{
	const std::string p = d.file("tiny.ini");
	std::ofstream(p) << "[sequence]\nname = tiny\nduration_s = 2\nseed = 3\ncamera = " << root()
			 << "config/cameras/front-720x480.ini\n"
			    "[world]\ntype = pool\nshallow_depth_m = 3\ndeep_depth_m = 4\n"
			    "[diver]\nwaypoint = 0 4.0 0.8 -2.0\nwaypoint = 2 4.0 -0.4 -2.2\n"
			    "[diver2]\nwaypoint = 0 7 3 -2.5\nwaypoint = 2 7 2 -2.5\n"
			    "[light]\nkey = 0 1\nkey = 2 0.7\n"
			    "[glare]\nstrength = 0.5\n"
			    "[camera_path]\nkey = 0 0 0 -2 0 0\nkey = 2 0.2 0 -2 0 0\nfollow = diver\nfollow_gain = 0.5\n";
	return p;
}

} // namespace

class EvalCli : public ::testing::Test {
protected:
	static void SetUpTestSuite()
	{
		dir_ = new TempDir;
		spec_ = tiny_spec(*dir_);
		const dbtest::Result r = run({ev(), "render", spec_, dir_->file("seq")});
		ASSERT_EQ(r.status, 0) << r.err;
	}
	static void TearDownTestSuite()
	{
		delete dir_;
		dir_ = nullptr;
	}
	static TempDir *dir_;
	static std::string spec_;
};
TempDir *EvalCli::dir_ = nullptr;
std::string EvalCli::spec_;

TEST_F(EvalCli, RenderTrackScore)
{
	const std::string seq = dir_->file("seq");
	ASSERT_TRUE(exists(seq + "/video.avi"));
	const std::string truth = slurp(seq + "/truth.txt");
	EXPECT_NE(truth.find("frame=30 "), std::string::npos);
	EXPECT_EQ(truth.find("frame=31 "), std::string::npos);
	EXPECT_NE(truth.find("target=diver2,"), std::string::npos);
	for (const char *t : {"blob", "kcf"}) {
		const std::string csv = dir_->file(std::string(t) + ".csv");
		dbtest::Result r = run({ev(), "track", "--tracker", t, "--input", seq + "/video.avi", "--truth",
					seq + "/truth.txt", "--csv", csv});
		ASSERT_EQ(r.status, 0) << t << ": " << r.err;
		const std::string c = slurp(csv);
		EXPECT_NE(c.find("\nframe,t_s,found,cx,cy,x,y,w,h,confidence,ms\n"), std::string::npos) << c;
		r = run({ev(), "score", "--csv", csv, "--truth", seq + "/truth.txt", "--json", dir_->file("s.json")});
		ASSERT_EQ(r.status, 0) << r.err;
		EXPECT_EQ(field(r.out, "frames"), 30) << r.out;
		EXPECT_EQ(field(r.out, "visible"), 30) << r.out;
		EXPECT_GE(field(r.out, "accuracy"), 0.3) << t << ": " << r.out; // the CLI, not the trackers, is under test
		EXPECT_GT(field(r.out, "fps"), 0) << r.out;
		EXPECT_EQ(slurp(dir_->file("s.json")), r.out);
	}
	// the boosted tracker with the shipped offline model (divebuddy-train's)
	{
		const std::string csv = dir_->file("boosted.csv");
		const dbtest::Result r = run({ev(), "track", "--tracker", "boosted", "--model",
					      root() + "config/trackers/diver.boost", "--input", seq + "/video.avi",
					      "--truth", seq + "/truth.txt", "--csv", csv});
		ASSERT_EQ(r.status, 0) << r.err;
		EXPECT_NE(slurp(csv).find("tracker=boosted"), std::string::npos);
	}
	// the second diver as the object
	const dbtest::Result r = run({ev(), "score", "--csv", dir_->file("kcf.csv"), "--truth", seq + "/truth.txt",
				      "--object", "diver2"});
	ASSERT_EQ(r.status, 0) << r.err;
	EXPECT_LT(field(r.out, "accuracy"), 0.2) << r.out; // kcf followed the first diver
}

TEST_F(EvalCli, HandLabelsAndAnEmptyFolder)
{
	// labels as plain x,y,w,h (no frame size in them: the CSV gives it)
	TempDir d;
	const std::string seq = dir_->file("seq");
	// the hand-label file: the first 10 truth boxes of the diver
	std::ifstream in(seq + "/truth.txt");
	std::ofstream labels(d.file("gt.txt"));
	std::string line;
	int n = 0;
	std::smatch m;
	while (std::getline(in, line) && n < 10)
		if (std::regex_search(line, m, std::regex(" diver=1,([-0-9.]+),([-0-9.]+),([-0-9.]+),([-0-9.]+),"))) {
			labels << m[1] << "," << m[2] << "," << m[3] << "," << m[4] << "\n";
			n++;
		}
	labels.close();
	ASSERT_EQ(n, 10);
	dbtest::Result r = run({ev(), "track", "--tracker", "kcf", "--input", seq + "/video.avi", "--max-frames", "10",
				"--truth", d.file("gt.txt"), "--csv", d.file("k.csv")});
	ASSERT_EQ(r.status, 0) << r.err;
	r = run({ev(), "score", "--csv", d.file("k.csv"), "--truth", d.file("gt.txt")});
	ASSERT_EQ(r.status, 0) << r.err;
	EXPECT_EQ(field(r.out, "frames"), 10);
	EXPECT_GE(field(r.out, "accuracy"), 0.6) << r.out;
	EXPECT_EQ(field(r.out, "width"), 720) << r.out; // from the CSV: the labels do not say
	// an empty folder, and one with frames but no --fps (a warning, still works)
	mkdir(d.file("empty").c_str(), 0755);
	r = run({ev(), "track", "--tracker", "blob", "--input", d.file("empty"), "--init", "1,1,20,20", "--csv",
		 d.file("e.csv")});
	EXPECT_EQ(r.status, 1);
	EXPECT_NE(r.err.find(d.file("empty")), std::string::npos) << r.err;
}

TEST_F(EvalCli, RunWritesTheReport)
{
	TempDir out;
	dbtest::Result r = run({ev(), "run", "--out", out.path, "--trackers", "blob,kcf", "--jobs", "2", spec_});
	ASSERT_EQ(r.status, 0) << r.err;
	const std::string jl = slurp(out.file("results.jsonl"));
	for (const char *k : {"tracker.accuracy.blob.tiny", "tracker.iou.kcf.tiny", "tracker.false_positive_rate.kcf.tiny",
			      "tracker.fps.blob.tiny"})
		EXPECT_NE(jl.find(std::string("\"name\":\"") + k + "\""), std::string::npos) << jl;
	for (const char *f : {"summary.md", "summary.csv", "accuracy.png", "false_positives.png", "error_tiny.png"})
		EXPECT_TRUE(exists(out.file(f))) << f;
	// a second run takes the cached render
	r = run({ev(), "run", "--out", out.path, "--trackers", "blob", spec_});
	ASSERT_EQ(r.status, 0) << r.err;
	EXPECT_NE(r.err.find("up to date"), std::string::npos) << r.err;
}

TEST(EvalCliErrors, UsageExitsTwo)
{
	for (const std::vector<std::string> &args : std::vector<std::vector<std::string>>{
		 {},
		 {"fly"},
		 {"track", "--input", "x.avi", "--init", "1,2,3,4", "--csv", "o.csv"},
		 {"track", "--tracker", "nope", "--input", "x.avi", "--init", "1,2,3,4", "--csv", "o.csv"},
		 {"track", "--tracker", "kcf", "--input", "x.avi", "--init", "1,2,3", "--csv", "o.csv"},
		 {"track", "--tracker", "kcf", "--input", "x.avi", "--csv", "o.csv"},
		 {"track", "--tracker", "kcf", "--input", "x.avi", "--init", "1,2,3,4", "--truth", "t", "--csv", "o"},
		 {"track", "--tracker", "kcf", "--input", "x.avi", "--init", "1,2,3,4", "--fps", "-3", "--csv", "o"},
		 {"track", "--tracker", "kcf", "--bogus", "1"},
		 {"track", "--tracker", "kcf", "--input", "x.avi", "--init", "1,2,3,4", "--model", "m", "--csv", "o"},
		 {"score", "--csv", "a.csv"},
		 {"render", "only-one"},
		 {"run"},
	     }) {
		std::vector<std::string> argv = {ev()};
		argv.insert(argv.end(), args.begin(), args.end());
		const dbtest::Result r = run(argv);
		EXPECT_EQ(r.status, 2) << (args.empty() ? "" : args[0]) << ": " << r.err;
		EXPECT_NE(r.err.find("usage:"), std::string::npos) << r.err;
	}
	const dbtest::Result r = run({ev(), "track", "--tracker", "nope", "--input", "x", "--init", "1,1,9,9", "--csv", "o"});
	EXPECT_NE(r.err.find("kcf"), std::string::npos) << r.err; // lists the names
}

TEST(EvalCliErrors, BadFilesExitOneNamingThem)
{
	TempDir d;
	const std::string corrupt = d.file("corrupt.avi");
	{
		std::ofstream f(corrupt, std::ios::binary);
		f << "RIFF\x10\x00\x00\x00" "AVI LIST";
		for (int i = 0; i < 20000; i++)
			f << (char)(i * 7919);
	}
	std::ofstream(d.file("gt.txt")) << "10,10,50,50\n";
	std::ofstream(d.file("bad.boost")) << "not a model\n";
	struct Case {
		std::vector<std::string> args;
		std::string named;
	};
	const std::vector<Case> cases = {
	    {{"track", "--tracker", "kcf", "--input", corrupt, "--init", "10,10,50,50", "--csv", d.file("o.csv")}, corrupt},
	    {{"track", "--tracker", "blob", "--input", d.file("missing.mp4"), "--init", "1,1,9,9", "--csv", d.file("o.csv")},
	     d.file("missing.mp4")},
	    {{"track", "--tracker", "kcf", "--input", corrupt, "--truth", d.file("none.txt"), "--csv", d.file("o.csv")},
	     d.file("none.txt")},
	    {{"score", "--csv", d.file("none.csv"), "--truth", d.file("gt.txt")}, d.file("none.csv")},
	    {{"score", "--csv", d.file("gt.txt"), "--truth", d.file("gt.txt")}, d.file("gt.txt")},
	    {{"render", d.file("none.ini"), d.file("out")}, d.file("none.ini")},
	    {{"track", "--tracker", "boosted", "--model", d.file("bad.boost"), "--input", corrupt, "--init",
	      "10,10,50,50", "--csv", d.file("o.csv")},
	     d.file("bad.boost") + ":1"},
	    {{"run", "--out", d.file("o"), d.file("no-such.ini")}, d.file("no-such.ini")},
	};
	for (const Case &c : cases) {
		std::vector<std::string> argv = {ev()};
		argv.insert(argv.end(), c.args.begin(), c.args.end());
		const dbtest::Result r = run(argv);
		EXPECT_EQ(r.status, 1) << c.args[0] << " " << c.named << ": " << r.err;
		EXPECT_NE(r.err.find(c.named), std::string::npos) << r.err;
	}
}
