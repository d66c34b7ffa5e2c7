// SPDX-License-Identifier: Apache-2.0
//
// divebuddy-train: the boosted spatio-chromatic tracker's offline trainer (thesis §9.1.1;
// docs/boosted-tracker.md).  Reads videos (or folders of images) with their ground truth
// (vision/ground_truth.h: the simulator's camera truth or x,y,w,h boxes), samples labelled cells,
// runs AdaBoost (vision/boosted_train.h) and writes the model, a report of the weak tracker types
// chosen (thesis Fig. 9.5) and, for held-out --test sequences, the tracking accuracy.
//
// Exit status: 0 done; 1 a file could not be read or written (named on stderr); 2 usage.
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <dirent.h>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "../boosted.h"
#include "../eval.h"
#include "../boosted_model.h"
#include "../boosted_train.h"
#include "../ground_truth.h"

using namespace db::vision;

namespace {

const char *kUsage =
        "usage: divebuddy-train --video V --truth T [--video V2 --truth T2 ...] --out MODEL [options]\n"
        "Train the boosted spatio-chromatic tracker (thesis ch. 5, §9.1.1) on labelled sequences.\n"
        "\n"
        "  --video V            a video file, or a folder of images (sorted by name: frames 1, 2, ...)\n"
        "  --truth T            its ground truth (simulator camera_truth.txt or x,y,w,h lines)\n"
        "  --test-video V, --test-truth T   held-out sequences: tracking accuracy in the report\n"
        "  --object NAME        the labelled object to learn (default: diver, else the first one)\n"
        "  --out MODEL          the model file to write (required)\n"
        "  --rounds N           AdaBoost rounds at most (4000)\n"
        "  --min-improvement E  stop when the training error improved by less than E (0.01) ...\n"
        "  --window N           ... over the last N rounds (25)\n"
        "  --candidates N       pool of weak trackers (1000)\n"
        "  --per-round N        pool members fitted per round, 0 = all (100)\n"
        "  --seed S             random seed (1)\n"
        "  --frames N           training frames sampled at most, evenly over all sequences (240)\n"
        "  --pos N, --neg N     positive / negative cells per frame at most (64 / 64)\n"
        "  --cells-across N     cell grid width (128)\n"
        "  --margin F           the +-F box rule for labels (0.10)\n"
        "  --fps F              frame rate of image folders (informational)\n"
        "  --report FILE        write the text report there too (it always goes to stdout)\n"
        "  --report-png FILE    the type report as a bar chart (thesis Fig. 9.5)\n"
        "  -q, --quiet          no progress on stderr\n"
        "  -h, --help           this text\n";

[[noreturn]] void usage_error(const std::string &what)
{
	std::fprintf(stderr, "divebuddy-train: %s\n(divebuddy-train --help for usage)\n", what.c_str());
	std::exit(2);
}

[[noreturn]] void file_error(const std::string &what)
{
	std::fprintf(stderr, "divebuddy-train: %s\n", what.c_str());
	std::exit(1);
}

bool is_dir(const std::string &p)
{
	struct stat st;
	return stat(p.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

// Frames of a video or an image folder, one at a time, numbered from 1.
class FrameReader {
public:
	bool open(const std::string &path, std::string &err)
	{
		path_ = path;
		if (is_dir(path)) {
			// The same files in the same (natural) order as divebuddy-eval reads them, so
			// the Nth image gets the Nth truth line in both tools.
			return eval_list_images(path, files_, err) == 0;
		}
		std::ifstream probe(path);
		if (!probe) {
			err = path + ": cannot open the video";
			return false;
		}
		if (!cap_.open(path, cv::CAP_FFMPEG)) { // as divebuddy-eval: no GStreamer noise on bad files
			err = path + ": not a video OpenCV can read";
			return false;
		}
		return true;
	}
	// Advance to the next frame; decode it only when want.  false at the end.
	bool next(bool want, cv::Mat &out)
	{
		++index_;
		if (!files_.empty()) {
			if (size_t(index_) > files_.size())
				return false;
			if (want) {
				// An image that does not decode is a frame without pixels (out empty): the
				// numbering stays in step with the truth, and the caller skips it.
				try {
					out = cv::imread(files_[size_t(index_ - 1)], cv::IMREAD_COLOR);
				} catch (const cv::Exception &) {
					out.release();
				}
				if (out.empty())
					std::fprintf(stderr, "divebuddy-train: %s: cannot decode the image, frame skipped\n",
						     files_[size_t(index_ - 1)].c_str());
			}
			return true;
		}
		if (!cap_.grab())
			return false;
		if (want && !cap_.retrieve(out))
			return false;
		return true;
	}
	long index() const { return index_; }
	const std::string &path() const { return path_; }

private:
	std::string path_;
	std::vector<std::string> files_;
	cv::VideoCapture cap_;
	long index_ = 0;
};

struct Sequence {
	std::string video, truth_path;
	TruthSequence truth;
};

double now_s()
{
	return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string pick_object(const std::vector<Sequence> &seqs, const std::string &wanted)
{
	if (!wanted.empty())
		return wanted;
	const auto names = seqs.front().truth.object_names();
	for (const auto &n : names)
		if (n == "diver")
			return n;
	return names.empty() ? "target" : names.front();
}

bool object_box(const TruthFrame *f, const std::string &obj, cv::Rect2d &box)
{
	if (!f)
		return false;
	const TruthObject *o = f->find(obj);
	if (!o || !o->visible || o->box.width <= 0 || o->box.height <= 0)
		return false;
	box = o->box;
	return true;
}

long parse_long(const std::string &opt, const char *v, long lo, long hi)
{
	char *end = nullptr;
	errno = 0;
	const long x = std::strtol(v, &end, 10);
	if (errno || !*v || *end || x < lo || x > hi)
		usage_error(opt + " needs an integer in " + std::to_string(lo) + ".." + std::to_string(hi) +
		            ", got '" + v + "'");
	return x;
}

double parse_double(const std::string &opt, const char *v, double lo, double hi)
{
	char *end = nullptr;
	errno = 0;
	const double x = std::strtod(v, &end);
	if (errno || !*v || *end || !(x >= lo && x <= hi))
		usage_error(opt + " needs a number in [" + std::to_string(lo) + ", " + std::to_string(hi) +
		            "], got '" + v + "'");
	return x;
}

struct TestResult {
	long frames = 0, visible = 0, correct = 0, found_visible = 0, false_pos = 0;
	double err_sum_px = 0;
	long cell_pos = 0, cell_pos_ok = 0, cell_neg = 0, cell_neg_ok = 0;
	double track_ms_sum = 0;
};

// Track the whole sequence with the model (init on the first visible frame's truth box) and
// score each frame by the thesis's rule (§9.1.1): correct when the tracker's centre is inside
// the box grown by margin.  Also the per-cell accuracy on every 10th frame.
TestResult run_test(const Sequence &s, const BoostModel &model, const std::string &obj, double margin,
                    std::string &err, bool &ok)
{
	TestResult t;
	ok = false;
	FrameReader rd;
	if (!rd.open(s.video, err))
		return t;
	BoostedTracker tr;
	tr.set_model(model);
	bool started = false;
	cv::Mat f;
	CellImage ci;
	while (rd.next(true, f)) {
		if (f.empty())
			continue;
		const TruthFrame *tf = s.truth.at(uint64_t(rd.index()));
		cv::Rect2d box;
		const bool vis = object_box(tf, obj, box);
		if (!started) {
			if (!vis)
				continue;
			cv::Rect r = cv::Rect(box) & cv::Rect(0, 0, f.cols, f.rows);
			if (r.area() <= 0 || !tr.init(f, r, err))
				continue;
			started = true;
			continue;
		}
		++t.frames;
		const double t0 = now_s();
		const TrackResult res = tr.track(f);
		t.track_ms_sum += (now_s() - t0) * 1e3;
		if (vis) {
			++t.visible;
			if (res.found) {
				++t.found_visible;
				const cv::Rect2d g(box.x - margin * box.width, box.y - margin * box.height,
				                   box.width * (1 + 2 * margin), box.height * (1 + 2 * margin));
				if (g.contains(cv::Point2d(res.centre)))
					++t.correct;
				else
					++t.false_pos;
				t.err_sum_px += std::hypot(res.centre.x - (box.x + box.width / 2),
				                           res.centre.y - (box.y + box.height / 2));
			}
		} else if (res.found) {
			++t.false_pos;
		}
		if (rd.index() % 10 == 0) {
			boost_cell_image(f, model.cells_across, model.min_sum, ci);
			const double c = ci.cell_px;
			for (int y = 0; y < ci.rows; y += 2)
				for (int x = 0; x < ci.cols; x += 2) {
					const double cx = x * c + (c - 1) / 2, cy = y * c + (c - 1) / 2;
					const int l = vis ? boost_cell_label(cx, cy, box, margin) : -1;
					if (l == 0)
						continue;
					const bool pos = boost_margin(model, ci, x, y) > 0;
					if (l > 0) {
						++t.cell_pos;
						t.cell_pos_ok += pos;
					} else {
						++t.cell_neg;
						t.cell_neg_ok += !pos;
					}
				}
		}
	}
	ok = true;
	return t;
}

} // namespace

int main(int argc, char **argv)
{
	std::vector<std::string> videos, truths, tvideos, ttruths;
	std::string out, report_path, png_path, object;
	BoostTrainParams tp;
	tp.per_round = 100;
	long max_frames = 240, max_pos = 64, max_neg = 64;
	bool quiet = false;
	for (int i = 1; i < argc; ++i) {
		const std::string a = argv[i];
		auto val = [&]() -> const char * {
			if (i + 1 >= argc)
				usage_error(a + " needs a value");
			return argv[++i];
		};
		if (a == "-h" || a == "--help") {
			std::fputs(kUsage, stdout);
			return 0;
		} else if (a == "--video") videos.push_back(val());
		else if (a == "--truth") truths.push_back(val());
		else if (a == "--test-video") tvideos.push_back(val());
		else if (a == "--test-truth") ttruths.push_back(val());
		else if (a == "--object") object = val();
		else if (a == "--out") out = val();
		else if (a == "--report") report_path = val();
		else if (a == "--report-png") png_path = val();
		else if (a == "--rounds") tp.max_rounds = int(parse_long(a, val(), 1, 100000));
		else if (a == "--min-improvement") tp.min_improvement = parse_double(a, val(), 0, 1);
		else if (a == "--window") tp.improvement_window = int(parse_long(a, val(), 1, 100000));
		else if (a == "--candidates") tp.candidates = int(parse_long(a, val(), 1, 1000000));
		else if (a == "--per-round") tp.per_round = int(parse_long(a, val(), 0, 1000000));
		else if (a == "--seed") tp.seed = uint64_t(parse_long(a, val(), 0, 0x7fffffffL));
		else if (a == "--frames") max_frames = parse_long(a, val(), 1, 10000000);
		else if (a == "--pos") max_pos = parse_long(a, val(), 1, 100000);
		else if (a == "--neg") max_neg = parse_long(a, val(), 1, 100000);
		else if (a == "--cells-across") tp.cells_across = int(parse_long(a, val(), 4, 4096));
		else if (a == "--margin") tp.label_margin = parse_double(a, val(), 0, 0.45);
		else if (a == "--fps") (void)parse_double(a, val(), 0.001, 10000);
		else if (a == "-q" || a == "--quiet") quiet = true;
		else usage_error("unknown option '" + a + "'");
	}
	if (videos.empty())
		usage_error("give at least one --video with its --truth");
	if (videos.size() != truths.size())
		usage_error("every --video needs its --truth (" + std::to_string(videos.size()) + " videos, " +
		            std::to_string(truths.size()) + " truth files)");
	if (tvideos.size() != ttruths.size())
		usage_error("every --test-video needs its --test-truth");
	if (out.empty())
		usage_error("--out MODEL is required");

	auto load = [](const std::vector<std::string> &v, const std::vector<std::string> &t) {
		std::vector<Sequence> s;
		for (size_t i = 0; i < v.size(); ++i) {
			Sequence q;
			q.video = v[i];
			q.truth_path = t[i];
			std::string err;
			if (truth_load(t[i], q.truth, err))
				file_error(err.empty() ? t[i] + ": cannot open the truth file" : err);
			FrameReader probe;
			cv::Mat first;
			if (!probe.open(v[i], err))
				file_error(err);
			if (!probe.next(true, first) || first.empty())
				file_error(v[i] + ": no frame could be read");
			if (q.truth.width > 0 && (first.cols != q.truth.width || first.rows != q.truth.height))
				file_error(v[i] + ": frames are " + std::to_string(first.cols) + "x" +
				           std::to_string(first.rows) + " but " + t[i] + " says " +
				           std::to_string(q.truth.width) + "x" + std::to_string(q.truth.height));
			s.push_back(std::move(q));
		}
		return s;
	};
	const std::vector<Sequence> train = load(videos, truths), test = load(tvideos, ttruths);
	object = pick_object(train, object);
	tp.object = object;

	// Spread the training frames evenly over all sequences.
	size_t total = 0;
	for (const auto &s : train)
		total += s.truth.frames.size();
	const long step = std::max<long>(1, long((total + size_t(max_frames) - 1) / size_t(max_frames)));
	const bool tty = !quiet && isatty(2);
	const double t_start = now_s();
	BoostTrainer trainer(tp);
	long used = 0, with_object = 0;
	for (const auto &s : train) {
		FrameReader rd;
		std::string err;
		if (!rd.open(s.video, err))
			file_error(err);
		cv::Mat f;
		for (;;) {
			const bool want = (rd.index() + 1) % step == 0;
			if (!rd.next(want, f))
				break;
			if (!want || f.empty())
				continue;
			const TruthFrame *tf = s.truth.at(uint64_t(rd.index()));
			if (!tf)
				continue; // no label for this frame
			cv::Rect2d box;
			const bool vis = object_box(tf, object, box);
			trainer.add_frame(f, box, vis, int(max_pos), int(max_neg));
			++used;
			with_object += vis;
		}
		if (!quiet)
			std::fprintf(stderr, "%s: %ld frames read\n", s.video.c_str(), rd.index() - 1);
	}
	const double t_samples = now_s() - t_start;
	if (!quiet)
		std::fprintf(stderr, "%ld training frames (%ld with the %s), %zu samples (%zu positive) in %.1f s\n",
		             used, with_object, object.c_str(), trainer.samples(), trainer.positives(), t_samples);

	double last_print = now_s();
	BoostModel model;
	BoostTrainSummary sum;
	std::string err;
	const double t_train0 = now_s();
	const int rc = trainer.train(model, sum, err, [&](const BoostRoundInfo &r) {
		if (quiet)
			return true;
		const double el = now_s() - t_train0;
		if (tty) {
			const int width = 30;
			const int filled = int(double(width) * r.round / r.max_rounds);
			std::fprintf(stderr, "\r[%-*.*s] round %d/%d  training error %.4f  eps %.3f  %.1f s ",
			             width, filled, "##############################", r.round, r.max_rounds,
			             r.training_error, r.weighted_error, el);
		} else if (now_s() - last_print > 5 || r.round == 1) {
			std::fprintf(stderr, "round %d/%d training error %.4f eps %.3f %.1f s\n", r.round,
			             r.max_rounds, r.training_error, r.weighted_error, el);
			last_print = now_s();
		}
		return true;
	});
	if (tty)
		std::fputc('\n', stderr);
	const double t_train = now_s() - t_train0;
	if (rc)
		file_error("training failed: " + err);
	if (boost_model_save(model, out, err))
		file_error(err);

	std::ostringstream rep;
	char buf[512];
	rep << "divebuddy-train report\n";
	rep << "object: " << object << "\n";
	for (const auto &s : train)
		rep << "train: " << s.video << " + " << s.truth_path << " (" << s.truth.frames.size() << " frames)\n";
	std::snprintf(buf, sizeof buf,
	              "samples: %zu cells (%zu positive) from %ld frames (every %ld-th), %.1f s\n"
	              "pool: %d candidates, %d per round, seed %llu, cells_across %d, label margin %.2f\n"
	              "rounds: %d (max %d), stop: %s\n"
	              "training error: %.4f, training time %.1f s (%.1f ms/round)\n",
	              trainer.samples(), trainer.positives(), used, step, t_samples, tp.candidates,
	              tp.per_round, (unsigned long long)tp.seed, tp.cells_across, tp.label_margin,
	              sum.rounds, tp.max_rounds, sum.stop_reason.c_str(), sum.training_error, t_train,
	              sum.rounds ? 1e3 * t_train / sum.rounds : 0.0);
	rep << buf;
	rep << "model: " << out << " (" << model.weak.size() << " weak trackers)\n\n";
	const BoostTypeReport tr = boost_type_report(model);
	rep << boost_type_report_text(tr);
	for (const auto &s : test) {
		bool ok = false;
		const TestResult t = run_test(s, model, object, tp.label_margin, err, ok);
		if (!ok)
			file_error(err);
		std::snprintf(buf, sizeof buf,
		              "\ntest: %s (%ld frames tracked, %ld with the %s)\n"
		              "  correct (centre inside the box +-%.0f %%): %ld = %.1f %% of the visible frames\n"
		              "  found while visible: %ld, false positives: %ld, mean centre error %.1f px\n"
		              "  cells: positives %.1f %% right (%ld), negatives %.1f %% right (%ld)\n"
		              "  tracking: %.2f ms per frame\n",
		              s.video.c_str(), t.frames, t.visible, object.c_str(), 100 * tp.label_margin,
		              t.correct, t.visible ? 100.0 * t.correct / t.visible : 0.0, t.found_visible,
		              t.false_pos, t.found_visible ? t.err_sum_px / t.found_visible : 0.0,
		              t.cell_pos ? 100.0 * t.cell_pos_ok / t.cell_pos : 0.0, t.cell_pos,
		              t.cell_neg ? 100.0 * t.cell_neg_ok / t.cell_neg : 0.0, t.cell_neg,
		              t.frames ? t.track_ms_sum / t.frames : 0.0);
		rep << buf;
	}
	std::fputs(rep.str().c_str(), stdout);
	if (!report_path.empty()) {
		std::ofstream f(report_path);
		f << rep.str();
		if (!f)
			file_error(report_path + ": cannot write the report");
	}
	if (!png_path.empty() &&
	    boost_type_report_png(tr, "Weak trackers chosen for the " + object + " (" +
	                                      std::to_string(tr.total) + ", thesis Fig. 9.5)",
	                          png_path, err))
		file_error(err);
	return 0;
}
