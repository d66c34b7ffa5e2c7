// SPDX-License-Identifier: Apache-2.0
//
// FollowTracker: a tracker by name, TUNETRACKER, and the visual servo (vision/follow.h).
#include "follow.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <map>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "db_config.h"
#include "strfmt.h"

namespace db::vision {

// ---- trackers by name ---------------------------------------------------------------------------

namespace {

std::map<std::string, TrackerMaker> &registry()
{
	static std::map<std::string, TrackerMaker> r;
	return r;
}

} // namespace

void follow_tracker_register(const std::string &name, TrackerMaker make) { registry()[name] = std::move(make); }

std::unique_ptr<Tracker> follow_tracker_make(const std::string &name, const FollowParams &p, std::string &err)
{
	auto it = registry().find(name);
	if (it != registry().end()) {
		std::unique_ptr<Tracker> t = it->second();
		if (!t)
			err = "tracker '" + name + "' could not be made";
		return t;
	}
	if (name == "blob")
		return std::make_unique<BlobTracker>(p.blob);
	std::unique_ptr<Tracker> t = tracker_create(name, err);
	if (!t) {
		std::string names = "blob, histogram, meanshift";
		for (const auto &kv : registry())
			names += ", " + kv.first;
		err = "unknown tracker '" + name + "' (" + names + ")";
	}
	return t;
}

// ---- config/servo.ini ---------------------------------------------------------------------------

namespace {

// What db_config writes into: plain storage (a char array for the name).
struct FileCfg {
	char tracker[32];
	char size_from_box[8];
	char tune_target[8];
	char size_measure[8];
	char aim[8];
	double scale, tune_region_frac, tune_max_jump_frac, tune_min_area_frac, tune_max_bg_share;
	int tune_frames, tune_min_sat, tune_min_val, relearn_frames;
	double relearn_min_confidence, relearn_max_drift;
	BlobParams blob;
	ServoParams servo;
};

struct KeyDef {
	const char *section, *name;
	db_config_type type;
	size_t offset;
	unsigned count;
	double min, max;
	const char *help;
};

#define F(f) offsetof(FileCfg, f)
#define S(f) (offsetof(FileCfg, servo) + offsetof(ServoParams, f))
#define PID(sec, axis, unit)                                                                                  \
	{sec, "kp", DB_CONFIG_DOUBLE, S(axis) + offsetof(PidParams, kp), 0, 0, 100, "proportional gain, " unit},  \
	{sec, "ki", DB_CONFIG_DOUBLE, S(axis) + offsetof(PidParams, ki), 0, 0, 100, "integral gain, " unit " per s"}, \
	{sec, "kd", DB_CONFIG_DOUBLE, S(axis) + offsetof(PidParams, kd), 0, 0, 100, "derivative gain, " unit " x s"}, \
	{sec, "i_max", DB_CONFIG_DOUBLE, S(axis) + offsetof(PidParams, i_max), 0, 0, 10, "largest integral term (anti-windup), output units"}, \
	{sec, "out_max", DB_CONFIG_DOUBLE, S(axis) + offsetof(PidParams, out_max), 0, 0, 10, "largest output"}, \
	{sec, "dead_band", DB_CONFIG_DOUBLE, S(axis) + offsetof(PidParams, dead_band), 0, 0, 1, "errors smaller than this count as zero"}

// clang-format off
const KeyDef kKeys[] = {
    {"tracker", "name", DB_CONFIG_STRING, F(tracker), sizeof(FileCfg::tracker), 0, 0, "the tracker: blob, histogram, meanshift or a registered one"},
    {"tracker", "size_from_box", DB_CONFIG_STRING, F(size_from_box), sizeof(FileCfg::size_from_box), 0, 0, "auto (blob only), yes or no: the box's size gives the range"},
    {"tracker", "tune_target", DB_CONFIG_STRING, F(tune_target), sizeof(FileCfg::tune_target), 0, 0, "what TUNETRACKER learns: auto (body for whole-object trackers), patch or body"},
    {"tracker", "size_measure", DB_CONFIG_STRING, F(size_measure), sizeof(FileCfg::size_measure), 0, 0, "the size the servo keeps: auto (height for whole-object trackers), area or height"},
    {"tracker", "aim", DB_CONFIG_STRING, F(aim), sizeof(FileCfg::aim), 0, 0, "where the servo points: auto (body for patch trackers), target (the tracked box) or body (the diver round it)"},
    {"tracker", "scale", DB_CONFIG_DOUBLE, F(scale), 0, 0.05, 1, "frames downscaled by this before tracking, (0, 1]"},
    {"tracker", "tune_region_frac", DB_CONFIG_DOUBLE, F(tune_region_frac), 0, 0.1, 1, "TUNETRACKER's central region, fraction of the frame"},
    {"tracker", "tune_frames", DB_CONFIG_INT, F(tune_frames), 0, 1, 1000, "frames tracked in a row after learning = tuned"},
    {"tracker", "tune_max_jump_frac", DB_CONFIG_DOUBLE, F(tune_max_jump_frac), 0, 0.01, 1, "largest move between those frames, fraction of the width"},
    {"tracker", "tune_min_area_frac", DB_CONFIG_DOUBLE, F(tune_min_area_frac), 0, 0, 1, "smallest patch learned, fraction of the frame"},
    {"tracker", "tune_max_bg_share", DB_CONFIG_DOUBLE, F(tune_max_bg_share), 0, 0, 1, "largest share of the pixels outside the region in the patch's hue"},
    {"tracker", "tune_min_sat", DB_CONFIG_INT, F(tune_min_sat), 0, 0, 255, "least saturation of a colour (0..255)"},
    {"tracker", "tune_min_val", DB_CONFIG_INT, F(tune_min_val), 0, 0, 255, "least brightness of a colour (0..255)"},
    {"tracker", "relearn_frames", DB_CONFIG_INT, F(relearn_frames), 0, 0, 100000, "learn the target again every this many frames (0: never)"},
    {"tracker", "relearn_min_confidence", DB_CONFIG_DOUBLE, F(relearn_min_confidence), 0, 0, 1, "... when the tracker's confidence is at least this"},
    {"tracker", "relearn_max_drift", DB_CONFIG_DOUBLE, F(relearn_max_drift), 0, 0, 1, "the blob's colour learned again stays this near the one TUNETRACKER learned (normalised rg)"},
    {"blob", "k_sigma", DB_CONFIG_DOUBLE, F(blob) + offsetof(BlobParams, k_sigma), 0, 0.1, 20, "colour band: mean +- this x sigma"},
    {"blob", "min_halfwidth", DB_CONFIG_DOUBLE, F(blob) + offsetof(BlobParams, min_halfwidth), 0, 0, 1, "colour band at least this either side (normalised rg)"},
    {"blob", "min_confidence", DB_CONFIG_DOUBLE, F(blob) + offsetof(BlobParams, min_confidence), 0, 0, 1, "below this the target is lost"},
    {"blob", "min_area_px", DB_CONFIG_INT, F(blob) + offsetof(BlobParams, min_area_px), 0, 1, 1000000, "smaller components are noise, px (of the scaled frame)"},
    {"blob", "open_px", DB_CONFIG_INT, F(blob) + offsetof(BlobParams, open_px), 0, 0, 99, "opening (speckle) kernel, px of the scaled frame; 0: off"},
    {"blob", "close_px", DB_CONFIG_INT, F(blob) + offsetof(BlobParams, close_px), 0, 0, 99, "closing (holes) kernel, px of the scaled frame; 0: off"},
    {"blob", "area_adapt", DB_CONFIG_DOUBLE, F(blob) + offsetof(BlobParams, area_adapt), 0, 0, 1, "the confidence's reference area moves this fraction toward each found area; 0: the learned one"},
    {"blob", "join_scale", DB_CONFIG_DOUBLE, F(blob) + offsetof(BlobParams, join_scale), 0, 0, 100, "parts within this x sqrt(the largest's area) are one target (both fins); 0: the largest alone"},
    PID("yaw", yaw, "yaw rate fraction per x offset"),
    {"yaw", "tau_s", DB_CONFIG_DOUBLE, S(x_tau_s), 0, 0, 10, "low-pass of the x offset, s"},
    PID("depth", depth, "m/s per y offset"),
    {"depth", "tau_s", DB_CONFIG_DOUBLE, S(y_tau_s), 0, 0, 10, "low-pass of the y offset, s"},
    PID("range", range, "surge per relative size error"),
    {"range", "tau_s", DB_CONFIG_DOUBLE, S(size_tau_s), 0, 0, 10, "low-pass of the size, s"},
    {"range", "desired_size", DB_CONFIG_DOUBLE, S(desired_size), 0, 0.001, 2, "the size to keep: sqrt(box area) or box height ([tracker] size_measure) / image height"},
    {"range", "min_surge", DB_CONFIG_DOUBLE, S(min_surge), 0, -1, 1, "lowest surge (< 0 backs off a target too near)"},
    {"range", "cruise_surge", DB_CONFIG_DOUBLE, S(cruise_surge), 0, 0, 1, "surge when the tracker gives no size"},
    {"range", "turn_cut", DB_CONFIG_DOUBLE, S(turn_cut), 0, 0, 10, "surge x (1 - (|x offset| / this)^turn_cut_power); 0: off"},
    {"range", "turn_cut_power", DB_CONFIG_DOUBLE, S(turn_cut_power), 0, 0.1, 10, "1 linear; > 1 keeps more surge near the centre"},
    {"range", "far_surge", DB_CONFIG_DOUBLE, S(far_surge), 0, 0, 1, "surge at least this while the target is smaller than desired; 0: off"},
    {"lost", "stale_s", DB_CONFIG_DOUBLE, S(stale_s), 0, 0.05, 10, "no measurement this long = lost, s"},
    {"lost", "hold_s", DB_CONFIG_DOUBLE, S(hold_s), 0, 0, 60, "lost: hold still this long, s"},
    {"lost", "search_s", DB_CONFIG_DOUBLE, S(search_s), 0, 0, 600, "then search this long, s"},
    {"lost", "search_yaw", DB_CONFIG_DOUBLE, S(search_yaw), 0, 0, 1, "search yaw rate, fraction of yaw_rate_max_rad_s"},
    {"lost", "give_up_s", DB_CONFIG_DOUBLE, S(give_up_s), 0, 0.1, 600, "lost this long = gave up (the executive's follow_lost_s), s"},
    {"lost", "report_lost_s", DB_CONFIG_DOUBLE, S(report_lost_s), 0, 0, 60, "a loss is told once it lasts this long, s"},
};
// clang-format on
#undef PID
#undef S
#undef F
constexpr size_t kNKeys = sizeof kKeys / sizeof kKeys[0];

std::string default_text(const KeyDef &k, const FileCfg &c)
{
	const char *at = reinterpret_cast<const char *>(&c) + k.offset;
	switch (k.type) {
	case DB_CONFIG_DOUBLE: {
		double v;
		std::memcpy(&v, at, sizeof v);
		return strfmt("%.17g", v);
	}
	case DB_CONFIG_INT: {
		int v;
		std::memcpy(&v, at, sizeof v);
		return std::to_string(v);
	}
	case DB_CONFIG_STRING: return std::string(at);
	default: return "";
	}
}

bool check_params(const FollowParams &p, std::string &err)
{
	if (!(p.scale > 0 && p.scale <= 1))
		return err = "scale " + std::to_string(p.scale) + " is not in (0, 1]", false;
	if (p.tune_frames < 1)
		return err = "tune_frames must be at least 1", false;
	if (!(p.tune_region_frac > 0 && p.tune_region_frac <= 1))
		return err = "tune_region_frac is not in (0, 1]", false;
	return true;
}

} // namespace

bool follow_config_load(const std::string &path, FollowParams &p, std::string &err)
{
	FileCfg d{};
	std::snprintf(d.tracker, sizeof d.tracker, "%s", p.tracker.c_str());
	std::snprintf(d.size_from_box, sizeof d.size_from_box, "%s", "auto");
	std::snprintf(d.tune_target, sizeof d.tune_target, "%s", p.tune_target < 0 ? "auto" : p.tune_target ? "body" : "patch");
	std::snprintf(d.size_measure, sizeof d.size_measure, "%s", p.size_measure < 0 ? "auto" : p.size_measure ? "height" : "area");
	std::snprintf(d.aim, sizeof d.aim, "%s", p.aim < 0 ? "auto" : p.aim ? "body" : "target");
	d.scale = p.scale;
	d.tune_region_frac = p.tune_region_frac;
	d.tune_max_jump_frac = p.tune_max_jump_frac;
	d.tune_min_area_frac = p.tune_min_area_frac;
	d.tune_max_bg_share = p.tune_max_bg_share;
	d.tune_frames = p.tune_frames;
	d.tune_min_sat = p.tune_min_sat;
	d.tune_min_val = p.tune_min_val;
	d.relearn_frames = p.relearn_frames;
	d.relearn_min_confidence = p.relearn_min_confidence;
	d.relearn_max_drift = p.relearn_max_drift;
	d.blob = p.blob;
	d.servo = p.servo;
	std::vector<std::string> dflt(kNKeys);
	std::vector<db_config_key> keys(kNKeys);
	for (size_t i = 0; i < kNKeys; i++) {
		const KeyDef &k = kKeys[i];
		dflt[i] = default_text(k, d);
		keys[i] = db_config_key{k.section, k.name, k.type, k.offset, k.count, k.min, k.max, dflt[i].c_str(), k.help};
	}
	FileCfg c{};
	c.servo = p.servo; // the non-table members keep their values
	c.blob = p.blob;
	std::vector<int> lines(kNKeys);
	char e[DB_CONFIG_ERR_LEN];
	if (db_config_load_lines(path.c_str(), keys.data(), kNKeys, &c, nullptr, nullptr, lines.data(), e)) {
		err = e;
		return false;
	}
	FollowParams q = p;
	q.tracker = c.tracker;
	const std::string sb = c.size_from_box;
	if (sb == "auto")
		q.size_from_box = -1;
	else if (sb == "yes" || sb == "true")
		q.size_from_box = 1;
	else if (sb == "no" || sb == "false")
		q.size_from_box = 0;
	else
		return err = path + ":" + std::to_string(lines[1]) + ": [tracker] size_from_box: '" + sb + "' is not auto, yes or no", false;
	const std::string tt = c.tune_target, sm = c.size_measure;
	if (tt == "auto" || tt == "patch" || tt == "body")
		q.tune_target = tt == "auto" ? -1 : tt == "body";
	else
		return err = path + ":" + std::to_string(lines[2]) + ": [tracker] tune_target: '" + tt + "' is not auto, patch or body", false;
	if (sm == "auto" || sm == "area" || sm == "height")
		q.size_measure = sm == "auto" ? -1 : sm == "height";
	else
		return err = path + ":" + std::to_string(lines[3]) + ": [tracker] size_measure: '" + sm + "' is not auto, area or height", false;
	const std::string am = c.aim;
	if (am == "auto" || am == "target" || am == "body")
		q.aim = am == "auto" ? -1 : am == "body";
	else
		return err = path + ":" + std::to_string(lines[4]) + ": [tracker] aim: '" + am + "' is not auto, target or body", false;
	q.scale = c.scale;
	q.tune_region_frac = c.tune_region_frac;
	q.tune_max_jump_frac = c.tune_max_jump_frac;
	q.tune_min_area_frac = c.tune_min_area_frac;
	q.tune_max_bg_share = c.tune_max_bg_share;
	q.tune_frames = c.tune_frames;
	q.tune_min_sat = c.tune_min_sat;
	q.tune_min_val = c.tune_min_val;
	q.relearn_frames = c.relearn_frames;
	q.relearn_min_confidence = c.relearn_min_confidence;
	q.relearn_max_drift = c.relearn_max_drift;
	q.blob = c.blob;
	q.servo = c.servo;
	if (q.servo.hold_s + q.servo.search_s > q.servo.give_up_s)
		return err = path + ": [lost] hold_s + search_s (" + strfmt("%g", q.servo.hold_s + q.servo.search_s) +
			     " s) must not be longer than give_up_s (" + strfmt("%g", q.servo.give_up_s) + " s)", false;
	std::string why;
	if (!check_params(q, why))
		return err = path + ": [tracker] " + why, false;
	p = q;
	return true;
}

// ---- TUNETRACKER's pick -------------------------------------------------------------------------

namespace {
constexpr double kTuneContrast = 4;     // tunable: a target hue is this much commoner in the centre than outside
constexpr double kTuneMaxBoxFrac = 0.3; // tunable: a learned target whose box covers more of the frame is the background
constexpr double kRelearnMaxGrowth = 2;  // tunable: a relearned model's box at most this many times larger or smaller
constexpr double kRelearnMaxMove = 0.05; // tunable: ... and its centre this close (x width)
} // namespace

namespace {

// The rare-hue patch: its component's box (patch) and the inside to learn (region), full frame.
bool pick_patch(const cv::Mat &bgr, const FollowParams &p, cv::Rect &patch, cv::Rect &region, std::string &why)
{
	if (bgr.empty() || bgr.type() != CV_8UC3) {
		why = "no usable frame";
		return false;
	}
	const int W = bgr.cols, H = bgr.rows;
	const int cw = std::max(2, int(W * p.tune_region_frac)), ch = std::max(2, int(H * p.tune_region_frac));
	const cv::Rect centre((W - cw) / 2, (H - ch) / 2, cw, ch);
	cv::Mat hsv, coloured;
	cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
	cv::inRange(hsv, cv::Scalar(0, p.tune_min_sat, p.tune_min_val), cv::Scalar(180, 256, 256), coloured);
	// The hues of the view outside the region (the water, the pool) and inside it: 30 bins of 6.
	// A target's hue is one the centre has much more of than the rest of the view.
	constexpr int kBins = 30;
	int out_count[kBins] = {}, in_count[kBins] = {};
	int outside = 0, inside = 0;
	for (int y = 0; y < H; y++) {
		const cv::Vec3b *h = hsv.ptr<cv::Vec3b>(y);
		const uint8_t *c = coloured.ptr<uint8_t>(y);
		const bool row_in = y >= centre.y && y < centre.y + centre.height;
		for (int x = 0; x < W; x++) {
			const bool in = row_in && x >= centre.x && x < centre.x + centre.width;
			const int bin = std::min(kBins - 1, h[x][0] * kBins / 180);
			if (in) {
				inside++;
				in_count[bin] += c[x] ? 1 : 0;
			} else {
				outside++;
				out_count[bin] += c[x] ? 1 : 0;
			}
		}
	}
	bool rare[kBins];
	for (int b = 0; b < kBins; b++) {
		const double fo = outside ? double(out_count[b]) / outside : 0, fi = inside ? double(in_count[b]) / inside : 0;
		rare[b] = fo <= p.tune_max_bg_share && fi > kTuneContrast * fo;
	}
	cv::Mat salient(ch, cw, CV_8U, cv::Scalar(0));
	for (int y = 0; y < ch; y++) {
		const cv::Vec3b *h = hsv.ptr<cv::Vec3b>(centre.y + y) + centre.x;
		const uint8_t *c = coloured.ptr<uint8_t>(centre.y + y) + centre.x;
		uint8_t *s = salient.ptr<uint8_t>(y);
		for (int x = 0; x < cw; x++)
			s[x] = c[x] && rare[std::min(kBins - 1, h[x][0] * kBins / 180)] ? 255 : 0;
	}
	cv::morphologyEx(salient, salient, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_ELLIPSE, {3, 3}));
	cv::Mat labels, stats, centroids;
	const int n = cv::connectedComponentsWithStats(salient, labels, stats, centroids, 8, CV_32S);
	int best = 0, best_area = 0;
	for (int i = 1; i < n; i++)
		if (stats.at<int>(i, cv::CC_STAT_AREA) > best_area)
			best = i, best_area = stats.at<int>(i, cv::CC_STAT_AREA);
	const int min_area = std::max(4, int(std::ceil(p.tune_min_area_frac * W * H)));
	if (!best || best_area < min_area) {
		why = best ? strfmt("the colour patch in the centre is too small (%d px < %d)", best_area, min_area)
			   : std::string("nothing in the centre of the view stands out from the water");
		return false;
	}
	// The inside of the patch: half its box about its centroid (the tracker wants target pixels).
	const int bw = stats.at<int>(best, cv::CC_STAT_WIDTH), bh = stats.at<int>(best, cv::CC_STAT_HEIGHT);
	const double cx = centroids.at<double>(best, 0), cy = centroids.at<double>(best, 1);
	const int rw = std::max(2, bw / 2), rh = std::max(2, bh / 2);
	region = cv::Rect(centre.x + int(std::lround(cx - rw / 2.0)), centre.y + int(std::lround(cy - rh / 2.0)), rw, rh) &
		 cv::Rect(0, 0, W, H);
	patch = cv::Rect(centre.x + stats.at<int>(best, cv::CC_STAT_LEFT), centre.y + stats.at<int>(best, cv::CC_STAT_TOP), bw, bh);
	if (region.area() < 4) {
		why = "the colour patch is too thin to learn";
		return false;
	}
	return true;
}

} // namespace

bool follow_pick_target(const cv::Mat &bgr, const FollowParams &p, cv::Rect &region, std::string &why)
{
	cv::Rect patch;
	return pick_patch(bgr, p, patch, region, why);
}

bool follow_tracker_whole(const std::string &name)
{
	static const char *const kWhole[] = {"boosted", "fourier", "fourier-colour", "csrt", "kcf"};
	for (const char *n : kWhole)
		if (name == n)
			return true;
	return false;
}

namespace {
constexpr double kAimOffsetGain = 0.3; // tunable: the body's offset from the fins moves this fraction toward each frame's
constexpr double kBodyK = 3.5;        // tunable: a body pixel differs from its row's water by this x the water's s.d. ...
constexpr double kBodyMinDiff = 18;   // tunable: ... and by at least this (0..255, any channel)
constexpr double kBodyJoinFrac = 0.02; // tunable: closing that joins suit, fins and skin, x frame width
constexpr double kBodyWindow = 1.5;     // tunable: the body is looked for within this x the patch's larger side of it
constexpr double kBodyMaxWinFrac = 0.8; // tunable: a body filling more of that window is the water, not told apart
} // namespace

bool follow_body_round(const cv::Mat &bgr, const cv::Rect &patch, cv::Rect &body, std::string &why)
{
	const int W = bgr.cols, H = bgr.rows;
	// A window about the patch (the diver round the fins), its water modelled row by row from the
	// window's left and right edges: local, because the water and the pool floor change colour
	// across the view with range (a frame-wide model took the near floor for the diver).
	const int g = int(std::lround(kBodyWindow * std::max(patch.width, patch.height)));
	const cv::Rect win = cv::Rect(patch.x - g, patch.y - g, patch.width + 2 * g, patch.height + 2 * g) & cv::Rect(0, 0, W, H);
	if (patch.area() <= 0 || win.width < 8 || win.height < 2) {
		why = "the patch is outside the frame or too small to look round";
		return false;
	}
	// The mask covers the window and a closing's width round it (nothing outside is foreground, so
	// the closing and the components come out as over the whole frame), in its own coordinates.
	const int k = std::max(3, int(std::lround(kBodyJoinFrac * W)) | 1);
	const cv::Rect pad = cv::Rect(win.x - k, win.y - k, win.width + 2 * k, win.height + 2 * k) & cv::Rect(0, 0, W, H);
	const int side = std::max(2, win.width / 10);
	cv::Mat fg(pad.size(), CV_8U, cv::Scalar(0));
	for (int y = win.y; y < win.y + win.height; y++) {
		const cv::Vec3b *row = bgr.ptr<cv::Vec3b>(y);
		double sum[3] = {}, sq[3] = {};
		int n = 0;
		for (int x = win.x; x < win.x + win.width; x++) {
			if (x >= win.x + side && x < win.x + win.width - side)
				continue;
			for (int c = 0; c < 3; c++)
				sum[c] += row[x][c], sq[c] += double(row[x][c]) * row[x][c];
			n++;
		}
		double mean[3], lim[3];
		for (int c = 0; c < 3; c++) {
			mean[c] = sum[c] / n;
			const double sd = std::sqrt(std::max(0.0, sq[c] / n - mean[c] * mean[c]));
			lim[c] = std::max(kBodyMinDiff, kBodyK * sd);
		}
		uint8_t *f = fg.ptr<uint8_t>(y - pad.y) - pad.x;
		for (int x = win.x + side; x < win.x + win.width - side; x++)
			for (int c = 0; c < 3; c++)
				if (std::fabs(row[x][c] - mean[c]) > lim[c]) {
					f[x] = 255;
					break;
				}
	}
	fg((patch & pad) - pad.tl()).setTo(255); // the patch is the diver's, whatever its contrast
	cv::morphologyEx(fg, fg, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE, {k, k}));
	cv::Mat labels, stats, centroids;
	cv::connectedComponentsWithStats(fg, labels, stats, centroids, 8, CV_32S);
	const cv::Point pc(patch.x + patch.width / 2 - pad.x, patch.y + patch.height / 2 - pad.y);
	const int id = labels.at<int>(std::clamp(pc.y, 0, pad.height - 1), std::clamp(pc.x, 0, pad.width - 1));
	if (id <= 0) {
		why = "the diver's body could not be told from the water";
		return false;
	}
	const cv::Rect b(pad.x + stats.at<int>(id, cv::CC_STAT_LEFT), pad.y + stats.at<int>(id, cv::CC_STAT_TOP),
			 stats.at<int>(id, cv::CC_STAT_WIDTH), stats.at<int>(id, cv::CC_STAT_HEIGHT));
	if (b.area() > kTuneMaxBoxFrac * W * H || b.area() > kBodyMaxWinFrac * win.area()) {
		why = strfmt("what stands out round the colour patch is the background (%dx%d at %d,%d)", b.width, b.height, b.x, b.y);
		return false;
	}
	body = b;
	return true;
}

bool follow_pick_body(const cv::Mat &bgr, const FollowParams &p, cv::Rect &region, std::string &why, cv::Rect *body)
{
	cv::Rect patch, inner, b;
	if (!pick_patch(bgr, p, patch, inner, why) || !follow_body_round(bgr, patch, b, why))
		return false;
	region = cv::Rect(b.x + b.width / 4, b.y + b.height / 4, std::max(2, b.width / 2), std::max(2, b.height / 2)) &
		 cv::Rect(0, 0, bgr.cols, bgr.rows);
	if (body)
		*body = b;
	if (region.area() < 4) {
		why = "the diver's body is too small to learn";
		return false;
	}
	return true;
}

// ---- FollowTracker ------------------------------------------------------------------------------

struct FollowTracker::Impl {
	FollowParams p;
	std::unique_ptr<Tracker> tr;
	TrackerMaker maker; // another of the same kind (relearning); empty for a caller's tracker
	int relearned = 0;
	Servo servo;
	bool tuning = false, is_tuned = false, learned = false, following = false, visible = false;
	int stable = 0, since_learn = 0;
	cv::Point2f tune_last;
	std::string tune_why;
	TrackResult last;
	bool aimed = false; // the body round the target was found on the last frame (aim), box in full-frame px
	cv::Rect2f aim;
	bool have_off = false; // aim_off: the body's centre less the target's, low-passed (full-frame px)
	cv::Point2f aim_off;
	double last_frame_t = -1;
	cv::Mat small;
	std::vector<std::string> reports;

	Impl(const FollowParams &fp, std::unique_ptr<Tracker> t) : p(fp), tr(std::move(t)), servo(fp.servo) {}

	bool whole() const { return tr && follow_tracker_whole(tr->name()); }
	bool whole_target() const { return p.tune_target < 0 ? whole() : p.tune_target > 0; }
	bool aim_body() const { return p.aim < 0 ? !whole() : p.aim > 0; }

	// The tracker's result in full-frame pixels.
	TrackResult full(const TrackResult &r) const
	{
		TrackResult o = r;
		const float k = float(1.0 / p.scale);
		o.centre *= k;
		o.box = cv::Rect2f(r.box.x * k, r.box.y * k, r.box.width * k, r.box.height * k);
		return o;
	}

	// Learn the target again.  The blob learns from its own pixels on this frame (the largest
	// part of a joined target, not the wetsuit between the fins), near the colour TUNETRACKER
	// learned.  Another tracker learns on the inside of the tracked box, in a second tracker,
	// taken only when it finds the same target on the same frame (about the same place and
	// size): a model that crept onto the background would otherwise be kept.
	void relearn(const cv::Mat &img, const TrackResult &r)
	{
		std::string err;
		if (auto *blob = dynamic_cast<BlobTracker *>(tr.get())) {
			if (blob->relearn(p.relearn_max_drift, err))
				relearned++;
			return;
		}
		const cv::Rect2f on = r.box;
		const cv::Point2f oc(on.x + on.width / 2, on.y + on.height / 2);
		const cv::Rect inner = cv::Rect(int(std::lround(oc.x - on.width / 4)), int(std::lround(oc.y - on.height / 4)),
						std::max(2, int(on.width / 2)), std::max(2, int(on.height / 2))) &
				       cv::Rect(0, 0, img.cols, img.rows);
		std::unique_ptr<Tracker> fresh = maker ? maker() : nullptr;
		if (!fresh || inner.area() < 4 || !fresh->init(img, inner, err))
			return;
		const TrackResult c = fresh->track(img);
		const double a0 = std::max(1.0f, r.box.area()), a1 = c.box.area();
		if (c.found && a1 <= kRelearnMaxGrowth * a0 && a1 >= a0 / kRelearnMaxGrowth &&
		    cv::norm(c.centre - r.centre) <= kRelearnMaxMove * img.cols) {
			tr = std::move(fresh);
			relearned++;
		}
	}

	void tune_frame(const cv::Mat &img)
	{
		if (!learned) {
			cv::Rect region;
			std::string why;
			const bool picked = whole_target() ? follow_pick_body(img, p, region, why) : follow_pick_target(img, p, region, why);
			if (!picked || !tr->init(img, region, why)) {
				tune_why = why;
				return;
			}
			learned = true;
			stable = 0;
			tune_last = cv::Point2f(region.x + region.width / 2.0f, region.y + region.height / 2.0f);
			last = full(TrackResult{true, tune_last, cv::Rect2f(region), 1.0});
			return;
		}
		const TrackResult r = tr->track(img);
		last = full(r);
		const bool huge = r.box.area() > kTuneMaxBoxFrac * img.cols * img.rows;
		if (!r.found || huge || cv::norm(r.centre - tune_last) > p.tune_max_jump_frac * img.cols) {
			learned = false; // learn again from the next frame
			tune_why = !r.found ? "the target was lost while learning"
				   : huge   ? "what was learned is the background"
					    : "the target jumped while learning";
			return;
		}
		tune_last = r.centre;
		if (++stable >= p.tune_frames) {
			tuning = false;
			is_tuned = true;
			visible = true;
			reports.push_back(strfmt("TUNETRACKER: tuned (%s)", tr->name()));
		}
	}
};

std::unique_ptr<FollowTracker> FollowTracker::create(const FollowParams &p, std::string &err)
{
	std::string why;
	if (!check_params(p, why)) {
		err = "follow: " + why;
		return nullptr;
	}
	std::unique_ptr<Tracker> t = follow_tracker_make(p.tracker, p, err);
	if (!t)
		return nullptr;
	auto f = std::make_unique<FollowTracker>(p, std::move(t));
	f->impl_->maker = [p] {
		std::string e;
		return follow_tracker_make(p.tracker, p, e);
	};
	return f;
}

FollowTracker::FollowTracker(const FollowParams &p, std::unique_ptr<Tracker> tracker)
	: impl_(std::make_unique<Impl>(p, std::move(tracker)))
{
}

FollowTracker::~FollowTracker() = default;

void FollowTracker::on_frame(const cv::Mat &bgr, double t_s)
{
	Impl &m = *impl_;
	if (!m.tr || (!m.tuning && !m.is_tuned))
		return;
	if (bgr.empty() || bgr.type() != CV_8UC3) {
		m.visible = false;
		return;
	}
	const cv::Mat *img = &bgr;
	if (m.p.scale < 1) {
		cv::resize(bgr, m.small, cv::Size(), m.p.scale, m.p.scale, cv::INTER_AREA);
		img = &m.small;
	}
	m.last_frame_t = t_s;
	if (m.tuning) {
		m.tune_frame(*img);
		return;
	}
	const TrackResult r = m.tr->track(*img);
	m.last = m.full(r);
	m.visible = r.found;
	if (m.p.relearn_frames > 0 && !m.whole() && r.found && r.confidence >= m.p.relearn_min_confidence &&
	    ++m.since_learn >= m.p.relearn_frames) {
		m.since_learn = 0;
		m.relearn(*img, r);
	}
	if (m.following) {
		ServoMeasurement sm;
		sm.found = r.found;
		sm.x_px = m.last.centre.x;
		sm.y_px = m.last.centre.y;
		// A patch tracker follows the fins, which trail a diver seen side on by most of her
		// length: the servo points at the body round them (its size still the fins').
		// The body is not told from the water on every frame (a fin over a lane line joins the
		// floor): the servo points at the fins plus the body's offset from them, low-passed
		// over the frames that found it.
		m.aimed = false;
		cv::Rect body;
		std::string why;
		if (!r.found)
			m.have_off = false; // found again, she may have turned: the offset is learned afresh
		if (r.found && m.aim_body()) {
			if (follow_body_round(*img, cv::Rect(r.box) & cv::Rect(0, 0, img->cols, img->rows), body, why)) {
				const float k = float(1.0 / m.p.scale);
				m.aim = cv::Rect2f(body.x * k, body.y * k, body.width * k, body.height * k);
				m.aimed = true;
				const cv::Point2f off = cv::Point2f(m.aim.x + m.aim.width / 2, m.aim.y + m.aim.height / 2) - m.last.centre;
				m.aim_off = m.have_off ? m.aim_off + float(kAimOffsetGain) * (off - m.aim_off) : off;
				m.have_off = true;
			}
			if (m.have_off) {
				sm.x_px = std::clamp(m.last.centre.x + m.aim_off.x, 0.0f, float(bgr.cols - 1));
				sm.y_px = std::clamp(m.last.centre.y + m.aim_off.y, 0.0f, float(bgr.rows - 1));
			}
		}
		const char *nm = m.tr->name();
		const bool sized = m.p.size_from_box < 0 ? !std::strcmp(nm, "blob") || !std::strcmp(nm, "boosted") ||
								   !std::strcmp(nm, "fourier-colour")
							 : m.p.size_from_box > 0;
		const bool by_height = m.p.size_measure < 0 ? m.whole() : m.p.size_measure > 0;
		sm.size_px = !sized ? 0 : by_height ? double(m.last.box.height) : std::sqrt(double(m.last.box.width) * m.last.box.height);
		sm.width = bgr.cols;
		sm.height = bgr.rows;
		m.servo.measure(sm, t_s);
	}
}

bool FollowTracker::tune(double t_s, std::string &why)
{
	(void)t_s;
	Impl &m = *impl_;
	if (!m.tr) {
		why = "no tracker";
		return false;
	}
	m.tuning = true;
	m.is_tuned = m.learned = m.visible = m.have_off = false;

	m.stable = 0;
	m.tune_why = "no frame yet";
	if (m.following) {
		m.following = false;
		m.servo.stop();
	}
	return true;
}

bool FollowTracker::tuned() const { return impl_->is_tuned; }

bool FollowTracker::follow(bool on, double t_s, std::string &why)
{
	Impl &m = *impl_;
	if (!on) {
		m.following = false;
		m.servo.stop();
		return true;
	}
	if (!m.is_tuned) {
		why = m.tuning ? "tracker not tuned yet: " + m.tune_why : "tracker not tuned: TUNETRACKER first";
		return false;
	}
	m.following = true;
	m.have_off = false;
	m.servo.start(t_s);
	return true;
}

bool FollowTracker::target_visible() const { return impl_->visible; }

bool FollowTracker::setpoint(double t_s, TrackerSetpoint &out)
{
	Impl &m = *impl_;
	if (!m.following)
		return false;
	if (m.last_frame_t >= 0 && t_s - m.last_frame_t > m.p.servo.stale_s)
		m.visible = false; // the camera went quiet
	const ServoOutput o = m.servo.step(t_s);
	if (o.state == ServoState::GaveUp || o.state == ServoState::Idle)
		return false;
	out.surge = o.surge;
	out.yaw_rate = o.yaw_rate;
	out.depth_rate_m_s = o.depth_rate_m_s;
	return true;
}

bool FollowTracker::take_report(std::string &line)
{
	Impl &m = *impl_;
	if (!m.reports.empty()) {
		line = m.reports.front();
		m.reports.erase(m.reports.begin());
		return true;
	}
	return m.servo.take_report(line);
}

bool FollowTracker::tuning() const { return impl_->tuning; }
bool FollowTracker::following() const { return impl_->following; }
const char *FollowTracker::tracker_name() const { return impl_->tr ? impl_->tr->name() : "none"; }
const TrackResult &FollowTracker::last() const { return impl_->last; }
bool FollowTracker::last_aim(cv::Rect2f &body) const
{
	if (impl_->aimed)
		body = impl_->aim;
	return impl_->aimed;
}
const Servo &FollowTracker::servo() const { return impl_->servo; }

} // namespace db::vision
