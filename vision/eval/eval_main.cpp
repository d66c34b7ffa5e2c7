// SPDX-License-Identifier: Apache-2.0
//
// divebuddy-eval: evaluate the diver trackers (docs/evaluation.md).
//
//   divebuddy-eval track --tracker NAME --input VIDEO|DIR [--fps N]
//                        (--init x,y,w,h [--init-frame N] | --truth FILE [--object NAME])
//                        [--init-scale S] [--max-frames N] [--model FILE] --csv OUT.csv
//   divebuddy-eval score --csv OUT.csv --truth FILE [--object NAME] [--width PX] [--json OUT.json]
//   divebuddy-eval render SPEC.ini OUTDIR
//   divebuddy-eval run [--out DIR] [--cache DIR] [--trackers a,b] [--jobs N] SPEC.ini|SEQDIR...
//   divebuddy-eval trackers
//
// Exit status: 0 done, 1 a file could not be read or written (named), 2 usage.
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <mutex>
#include <sstream>
#include <string>
#include <sys/stat.h>
#include <thread>
#include <unistd.h>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "../../sim/sequence.h"
#include "../eval.h"
#include "../ground_truth.h"
#include "../tracker.h"

using namespace db::vision;

namespace {

const char kUsage[] =
	"usage: divebuddy-eval COMMAND ...\n"
	"  track  --tracker NAME --input VIDEO|DIR [--fps N]\n"
	"         (--init x,y,w,h [--init-frame N] | --truth FILE [--object NAME])\n"
	"         [--init-scale S] [--max-frames N] [--model FILE (boosted)] --csv OUT.csv\n"
	"         run a tracker over a video or a folder of images (natural order); one CSV row a frame\n"
	"  score  --csv OUT.csv --truth FILE [--object NAME] [--width PX] [--json OUT.json]\n"
	"         accuracy, mean IoU, false positives, lost frames, fps, as JSON on stdout\n"
	"  render SPEC.ini OUTDIR\n"
	"         render an evaluation sequence (config/eval/*.ini): OUTDIR/video.avi, OUTDIR/truth.txt\n"
	"  run    [--out DIR] [--cache DIR] [--trackers a,b,...] [--jobs N] SPEC.ini|SEQDIR...\n"
	"         render (when out of date), track with every tracker, score, write the report\n"
	"         (SEQDIR: a folder with truth.txt and video.avi or frames/)\n"
	"  trackers\n"
	"         list the tracker names\n"
	"Ground truth: the simulator's truth files or one 'x,y,w,h' / 'frame,x,y,w,h' line a frame\n"
	"(vision/ground_truth.h).  Exit status: 0 done, 1 a file problem, 2 usage.\n";

int usage(const std::string &why)
{
	std::fprintf(stderr, "divebuddy-eval: %s\n%s", why.c_str(), kUsage);
	return 2;
}

int fail(const std::string &why)
{
	std::fprintf(stderr, "divebuddy-eval: %s\n", why.c_str());
	return 1;
}

bool parse_num(const std::string &s, double &v)
{
	char *end;
	errno = 0;
	v = std::strtod(s.c_str(), &end);
	return !s.empty() && !*end && std::isfinite(v) && errno != ERANGE;
}

bool parse_box(const std::string &s, cv::Rect &r)
{
	std::string t = s;
	for (char &c : t)
		if (c == ',')
			c = ' ';
	std::istringstream in(t);
	double v[4];
	for (double &x : v)
		if (!(in >> x) || !std::isfinite(x) || std::fabs(x) > 1e6)
			return false;
	std::string rest;
	if (in >> rest)
		return false;
	r = cv::Rect((int)std::lround(v[0]), (int)std::lround(v[1]), (int)std::lround(v[2]),
		     (int)std::lround(v[3]));
	return r.width > 0 && r.height > 0;
}

// --key value options after the command; positional arguments kept in order.
struct Args {
	std::vector<std::pair<std::string, std::string>> opts;
	std::vector<std::string> pos;
	std::string bad;
	bool has(const std::string &k) const
	{
		for (const auto &o : opts)
			if (o.first == k)
				return true;
		return false;
	}
	std::string get(const std::string &k, const std::string &d = "") const
	{
		for (const auto &o : opts)
			if (o.first == k)
				return o.second;
		return d;
	}
};

Args parse(int argc, char **argv, int first, const std::vector<std::string> &known)
{
	Args a;
	for (int i = first; i < argc; i++) {
		const std::string s = argv[i];
		if (s.rfind("--", 0) == 0 && s.size() > 2) {
			std::string k = s.substr(2), v;
			const size_t eq = k.find('=');
			if (eq != std::string::npos) {
				v = k.substr(eq + 1);
				k = k.substr(0, eq);
			} else if (i + 1 < argc) {
				v = argv[++i];
			} else {
				a.bad = "option --" + k + " needs a value";
				return a;
			}
			if (std::find(known.begin(), known.end(), k) == known.end()) {
				a.bad = "unknown option --" + k;
				return a;
			}
			if (a.has(k)) {
				a.bad = "option --" + k + " given twice";
				return a;
			}
			a.opts.push_back({k, v});
		} else {
			a.pos.push_back(s);
		}
	}
	return a;
}

bool known_tracker(const std::string &n)
{
	const std::vector<std::string> all = tracker_names();
	return std::find(all.begin(), all.end(), n) != all.end();
}

std::string tracker_list()
{
	std::string s;
	for (const std::string &n : tracker_names())
		s += (s.empty() ? "" : ", ") + n;
	return s;
}

bool file_exists(const std::string &p)
{
	struct stat st;
	return stat(p.c_str(), &st) == 0;
}

// ---- track ----------------------------------------------------------------------------------

int cmd_track(int argc, char **argv)
{
	const Args a = parse(argc, argv, 2, {"tracker", "input", "fps", "init", "init-frame", "truth", "object",
					     "init-scale", "max-frames", "model", "csv"});
	if (!a.bad.empty())
		return usage(a.bad);
	if (!a.pos.empty())
		return usage("unexpected argument '" + a.pos[0] + "'");
	for (const char *k : {"tracker", "input", "csv"})
		if (!a.has(k))
			return usage(std::string("track needs --") + k);
	EvalTrackParams p;
	p.tracker = a.get("tracker");
	if (!known_tracker(p.tracker))
		return usage("unknown tracker '" + p.tracker + "' (" + tracker_list() + ")");
	p.input = a.get("input");
	if (a.has("init") == a.has("truth"))
		return usage("give either --init x,y,w,h or --truth FILE (the first visible box)");
	double v;
	if (a.has("fps")) {
		if (!parse_num(a.get("fps"), v) || v <= 0 || v > 1000)
			return usage("--fps '" + a.get("fps") + "': expected a rate in (0, 1000]");
		p.fps = v;
	}
	if (a.has("init-scale")) {
		if (!parse_num(a.get("init-scale"), v) || v <= 0.05 || v > 4)
			return usage("--init-scale '" + a.get("init-scale") + "': expected a factor in (0.05, 4]");
		p.init_scale = v;
	}
	if (a.has("max-frames")) {
		if (!parse_num(a.get("max-frames"), v) || v < 1 || v != std::floor(v) || v > 1e9)
			return usage("--max-frames '" + a.get("max-frames") + "': expected a whole number >= 1");
		p.max_frames = (long)v;
	}
	if (a.has("init")) {
		if (!parse_box(a.get("init"), p.init_box))
			return usage("--init '" + a.get("init") + "': expected x,y,w,h in pixels (w, h > 0)");
		p.have_init = true;
		if (a.has("init-frame")) {
			if (!parse_num(a.get("init-frame"), v) || v < 1 || v != std::floor(v) || v > 1e9)
				return usage("--init-frame '" + a.get("init-frame") + "': expected a frame number from 1");
			p.init_frame = (uint64_t)v;
		}
		if (a.has("object"))
			return usage("--object goes with --truth");
	} else if (a.has("init-frame")) {
		return usage("--init-frame goes with --init");
	}
	if (a.has("model")) {
		if (p.tracker != "boosted")
			return usage("tracker '" + p.tracker + "' takes no --model (only boosted does)");
		if (!file_exists(a.get("model")))
			return fail(a.get("model") + ": no such model file");
		p.model = a.get("model");
	}
	TruthSequence truth;
	if (a.has("truth")) {
		std::string err;
		if (truth_load(a.get("truth"), truth, err))
			return fail(err);
		p.truth = &truth;
		p.object = a.get("object");
		if (!p.object.empty()) {
			const std::vector<std::string> names = truth.object_names();
			if (std::find(names.begin(), names.end(), p.object) == names.end())
				return fail(a.get("truth") + ": no object '" + p.object + "' in it");
		}
	}
	std::vector<EvalRow> rows;
	std::vector<std::string> warnings;
	std::string err;
	double fps = 0;
	cv::Size size;
	const int rc = eval_track(p, rows, fps, size, warnings, err);
	for (const std::string &w : warnings)
		std::fprintf(stderr, "divebuddy-eval: warning: %s\n", w.c_str());
	if (rc)
		return fail(err);
	if (fps <= 0)
		std::fprintf(stderr, "divebuddy-eval: warning: %s has no frame rate: t_s is 0 (give --fps)\n", p.input.c_str());
	if (eval_write_csv(a.get("csv"), rows, p.tracker, p.input, fps, size, err))
		return fail(err);
	long found = 0;
	for (const EvalRow &r : rows)
		found += r.found;
	std::fprintf(stderr, "divebuddy-eval: %s: %zu frames, found in %ld -> %s\n", p.tracker.c_str(), rows.size(),
		     found, a.get("csv").c_str());
	return 0;
}

// ---- score ----------------------------------------------------------------------------------

int cmd_score(int argc, char **argv)
{
	const Args a = parse(argc, argv, 2, {"csv", "truth", "object", "width", "json", "sequence"});
	if (!a.bad.empty())
		return usage(a.bad);
	if (!a.pos.empty())
		return usage("unexpected argument '" + a.pos[0] + "'");
	if (!a.has("csv") || !a.has("truth"))
		return usage("score needs --csv and --truth");
	int width = 0;
	if (a.has("width")) {
		double v;
		if (!parse_num(a.get("width"), v) || v < 1 || v > 100000 || v != std::floor(v))
			return usage("--width '" + a.get("width") + "': expected pixels");
		width = (int)v;
	}
	std::vector<EvalRow> rows;
	std::string tracker, err;
	double fps;
	cv::Size size;
	if (eval_read_csv(a.get("csv"), rows, tracker, fps, size, err))
		return fail(err);
	TruthSequence truth;
	if (truth_load(a.get("truth"), truth, err))
		return fail(err);
	if (width == 0)
		width = truth.width > 0 ? truth.width : size.width;
	EvalScore s;
	if (eval_score(rows, truth, a.get("object"), width, s, err))
		return fail(a.get("truth") + ": " + err);
	s.tracker = tracker;
	s.sequence = a.get("sequence");
	const std::string j = eval_score_json(s);
	std::printf("%s\n", j.c_str());
	if (a.has("json")) {
		std::FILE *f = std::fopen(a.get("json").c_str(), "w");
		if (!f || std::fprintf(f, "%s\n", j.c_str()) < 0 || std::fclose(f) != 0)
			return fail(a.get("json") + ": cannot write");
	}
	return 0;
}

// ---- render ---------------------------------------------------------------------------------

void progress(int done, int total)
{
	if (done == total || done % 30 == 0)
		std::fprintf(stderr, "\r  %d/%d frames", done, total);
	if (done == total)
		std::fprintf(stderr, "\n");
}

int render_spec(const db::sim::SequenceSpec &s, const std::string &dir, bool verbose, std::string &err)
{
	if (mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST) {
		err = dir + ": cannot create the folder (" + std::strerror(errno) + ")";
		return -EIO;
	}
	// the stamp goes last: a half-written render is never taken for a finished one
	std::remove((dir + "/spec.ini").c_str());
	if (db::sim::sequence_render(s, dir, err, verbose ? progress : nullptr))
		return -EIO;
	std::ifstream in(s.path, std::ios::binary);
	std::ofstream out(dir + "/spec.ini", std::ios::binary);
	out << in.rdbuf();
	if (!out) {
		err = dir + "/spec.ini: cannot write";
		return -EIO;
	}
	return 0;
}

int cmd_render(int argc, char **argv)
{
	const Args a = parse(argc, argv, 2, {});
	if (!a.bad.empty())
		return usage(a.bad);
	if (a.pos.size() != 2)
		return usage("render needs SPEC.ini and OUTDIR");
	db::sim::SequenceSpec s;
	std::string err;
	if (!db::sim::sequence_load(a.pos[0], s, err))
		return fail(err);
	std::fprintf(stderr, "divebuddy-eval: rendering %s: %d frames of %dx%d\n", s.name.c_str(),
		     db::sim::sequence_frames(s), s.camera.width, s.camera.height);
	if (render_spec(s, a.pos[1], true, err))
		return fail(err);
	return 0;
}

// ---- run ------------------------------------------------------------------------------------

std::string slurp(const std::string &p)
{
	std::ifstream in(p, std::ios::binary);
	std::ostringstream ss;
	ss << in.rdbuf();
	return ss.str();
}

double mtime(const std::string &p)
{
	struct stat st;
	return stat(p.c_str(), &st) == 0 ? (double)st.st_mtime : -1;
}

// A render in dir is current when its stamp holds the spec's text, it is newer than this
// program and the camera file, and the truth has every frame.
bool render_current(const db::sim::SequenceSpec &s, const std::string &dir)
{
	const std::string stamp = dir + "/spec.ini";
	if (!file_exists(stamp) || slurp(stamp) != slurp(s.path))
		return false;
	const double t = mtime(stamp);
	char self[4096];
	const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
	if (n > 0) {
		self[n] = 0;
		if (mtime(self) > t)
			return false;
	}
	if (mtime(s.camera_file) > t || !file_exists(dir + "/video.avi"))
		return false;
	TruthSequence truth;
	std::string err;
	return truth_load(dir + "/truth.txt", truth, err) == 0 &&
	       (int)truth.frames.size() == db::sim::sequence_frames(s);
}

struct Seq {
	std::string name, dir, input, truth, object, description;
	bool spec = false;
	db::sim::SequenceSpec s;
};

int cmd_run(int argc, char **argv)
{
	const Args a = parse(argc, argv, 2, {"out", "cache", "trackers", "jobs"});
	if (!a.bad.empty())
		return usage(a.bad);
	if (a.pos.empty())
		return usage("run needs sequence specs (config/eval/*.ini) or sequence folders");
	const std::string out = a.get("out", "build/eval");
	const std::string cache = a.get("cache", out + "/sequences");
	std::vector<std::string> trackers;
	if (a.has("trackers")) {
		std::string t = a.get("trackers");
		for (char &c : t)
			if (c == ',')
				c = ' ';
		std::istringstream in(t);
		for (std::string n; in >> n;) {
			if (!known_tracker(n))
				return usage("unknown tracker '" + n + "' (" + tracker_list() + ")");
			trackers.push_back(n);
		}
		if (trackers.empty())
			return usage("--trackers is empty");
	} else {
		trackers = tracker_names();
	}
	int jobs = 1;
	if (a.has("jobs")) {
		double v;
		if (!parse_num(a.get("jobs"), v) || v < 1 || v > 64 || v != std::floor(v))
			return usage("--jobs '" + a.get("jobs") + "': expected 1..64");
		jobs = (int)v;
	}
	for (const std::string &d : {out, cache, out + "/runs"})
		if (mkdir(d.c_str(), 0755) != 0 && errno != EEXIST)
			return fail(d + ": cannot create the folder (" + std::strerror(errno) + ")");
	std::vector<Seq> seqs;
	for (const std::string &p : a.pos) {
		Seq q;
		std::string err;
		struct stat st;
		if (stat(p.c_str(), &st) != 0)
			return fail(p + ": no such file or folder");
		if (S_ISDIR(st.st_mode)) {
			q.dir = p;
			q.name = p.substr(p.find_last_of('/', p.size() - 2) + 1);
			if (!q.name.empty() && q.name.back() == '/')
				q.name.pop_back();
			q.truth = p + "/truth.txt";
			q.input = file_exists(p + "/video.avi") ? p + "/video.avi" : p + "/frames";
			if (!file_exists(q.truth) || !file_exists(q.input))
				return fail(p + ": a sequence folder needs truth.txt and video.avi or frames/");
			q.object = "";
		} else {
			if (!db::sim::sequence_load(p, q.s, err))
				return fail(err);
			q.spec = true;
			q.name = q.s.name;
			q.dir = cache + "/" + q.name;
			q.input = q.dir + "/video.avi";
			q.truth = q.dir + "/truth.txt";
			q.object = q.s.object;
			q.description = q.s.description;
		}
		seqs.push_back(std::move(q));
	}
	cv::setNumThreads(1); // one core per job: the fps figures stay comparable
	std::mutex mu;
	std::vector<std::string> errors;
	auto pool = [&](size_t n, const std::function<void(size_t)> &fn) {
		std::atomic<size_t> next{0};
		std::vector<std::thread> th;
		for (int j = 0; j < std::min<int>(jobs, (int)n); j++)
			th.emplace_back([&] {
				for (size_t i; (i = next++) < n;)
					fn(i);
			});
		for (std::thread &t : th)
			t.join();
	};
	// render what is missing or out of date
	pool(seqs.size(), [&](size_t i) {
		Seq &q = seqs[i];
		if (!q.spec)
			return;
		if (render_current(q.s, q.dir)) {
			std::lock_guard<std::mutex> l(mu);
			std::fprintf(stderr, "divebuddy-eval: %s: up to date\n", q.name.c_str());
			return;
		}
		{
			std::lock_guard<std::mutex> l(mu);
			std::fprintf(stderr, "divebuddy-eval: rendering %s (%d frames)\n", q.name.c_str(),
				     db::sim::sequence_frames(q.s));
		}
		std::string err;
		if (render_spec(q.s, q.dir, false, err)) {
			std::lock_guard<std::mutex> l(mu);
			errors.push_back(err);
		}
	});
	if (!errors.empty())
		return fail(errors[0]);
	std::vector<TruthSequence> truths(seqs.size());
	for (size_t i = 0; i < seqs.size(); i++) {
		std::string err;
		if (truth_load(seqs[i].truth, truths[i], err))
			return fail(err);
	}
	// track and score every pair, the slow trackers first so the pool ends evenly
	struct Job {
		size_t seq;
		std::string tracker;
	};
	std::vector<Job> todo;
	for (const std::string &t : trackers)
		for (size_t i = 0; i < seqs.size(); i++)
			todo.push_back({i, t});
	std::stable_sort(todo.begin(), todo.end(), [](const Job &x, const Job &y) {
		return (x.tracker == "csrt") > (y.tracker == "csrt");
	});
	std::vector<EvalScore> scores(todo.size());
	std::vector<bool> ok(todo.size(), false);
	pool(todo.size(), [&](size_t k) {
		const Job &jb = todo[k];
		const Seq &q = seqs[jb.seq];
		EvalTrackParams p;
		p.tracker = jb.tracker;
		p.input = q.input;
		p.truth = &truths[jb.seq];
		p.object = q.object;
		std::vector<EvalRow> rows;
		std::vector<std::string> warnings;
		std::string err;
		double fps;
		cv::Size size;
		const std::string base = out + "/runs/" + jb.tracker + "." + q.name;
		int rc = eval_track(p, rows, fps, size, warnings, err);
		if (!rc)
			rc = eval_write_csv(base + ".csv", rows, jb.tracker, q.input, fps, size, err);
		EvalScore s;
		if (!rc)
			rc = eval_score(rows, truths[jb.seq], q.object, truths[jb.seq].width > 0 ? 0 : size.width, s, err);
		std::lock_guard<std::mutex> l(mu);
		for (const std::string &w : warnings)
			std::fprintf(stderr, "divebuddy-eval: warning: %s: %s\n", q.name.c_str(), w.c_str());
		if (rc) {
			errors.push_back(q.name + ": " + jb.tracker + ": " + err);
			return;
		}
		s.tracker = jb.tracker;
		s.sequence = q.name;
		scores[k] = s;
		ok[k] = true;
		std::ofstream(base + ".json") << eval_score_json(s) << "\n";
		std::fprintf(stderr, "divebuddy-eval: %-10s %-16s accuracy %.2f  IoU %.2f  FP %.2f  %.0f fps\n",
			     jb.tracker.c_str(), q.name.c_str(), s.accuracy, s.mean_iou, s.false_positive_rate, s.fps);
	});
	for (const std::string &e : errors)
		std::fprintf(stderr, "divebuddy-eval: %s\n", e.c_str());
	// the report in a fixed order: sequences as given, trackers as listed
	std::vector<EvalScore> sorted;
	for (size_t i = 0; i < seqs.size(); i++)
		for (const std::string &t : trackers)
			for (size_t k = 0; k < todo.size(); k++)
				if (ok[k] && todo[k].seq == i && todo[k].tracker == t)
					sorted.push_back(scores[k]);
	std::vector<std::pair<std::string, std::string>> desc;
	for (const Seq &q : seqs)
		if (!q.description.empty())
			desc.push_back({q.name, q.description});
	std::string err;
	if (eval_report(sorted, desc, out, err))
		return fail(err);
	std::fprintf(stderr, "divebuddy-eval: report in %s (results.jsonl, summary.md, summary.csv, *.png)\n", out.c_str());
	return errors.empty() ? 0 : 1;
}

} // namespace

int main(int argc, char **argv)
{
	if (argc < 2)
		return usage("no command");
	const std::string c = argv[1];
	try {
		if (c == "track")
			return cmd_track(argc, argv);
		if (c == "score")
			return cmd_score(argc, argv);
		if (c == "render")
			return cmd_render(argc, argv);
		if (c == "run")
			return cmd_run(argc, argv);
		if (c == "trackers") {
			for (const std::string &n : tracker_names())
				std::printf("%s\n", n.c_str());
			return 0;
		}
		if (c == "-h" || c == "--help" || c == "help") {
			std::fputs(kUsage, stdout);
			return 0;
		}
	} catch (const std::exception &e) {
		return fail(std::string("unexpected error: ") + e.what());
	}
	return usage("unknown command '" + c + "'");
}
