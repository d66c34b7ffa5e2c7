// SPDX-License-Identifier: Apache-2.0
//
// The three colour trackers of tracker.h.
#include "tracker.h"
#include "boosted.h"
#include "fourier_tracker.h"
#include "fused_tracker.h"
#include "strfmt.h"
#include "tracker_opencv.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace db::vision {

bool tracker_frame_ok(const cv::Mat &bgr, std::string &err)
{
	if (bgr.empty()) {
		err = "empty frame";
		return false;
	}
	if (bgr.type() != CV_8UC3) {
		err = "frame must be 8-bit BGR (CV_8UC3), got type " + std::to_string(bgr.type());
		return false;
	}
	return true;
}

bool tracker_region_ok(const cv::Mat &bgr, const cv::Rect &region, std::string &err)
{
	if (region.width <= 0 || region.height <= 0) {
		err = "zero-size region";
		return false;
	}
	const cv::Rect frame(0, 0, bgr.cols, bgr.rows);
	if ((region & frame) != region) {
		err = "region " + std::to_string(region.x) + "," + std::to_string(region.y) + " " +
		      std::to_string(region.width) + "x" + std::to_string(region.height) +
		      " is not inside the " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) + " frame";
		return false;
	}
	return true;
}

namespace {

cv::Point2f rect_centre(const cv::Rect2f &r) { return {r.x + r.width / 2, r.y + r.height / 2}; }

// A window of size sz centred on c (not clipped).
cv::Rect window_at(cv::Point2f c, cv::Size sz)
{
	return {cvRound(c.x - sz.width / 2.0f), cvRound(c.y - sz.height / 2.0f), sz.width, sz.height};
}

// ---- hue-saturation histogram (histogram and mean-shift trackers) ----

void hsv_and_mask(const cv::Mat &bgr, const HsHistParams &p, cv::Mat &hsv, cv::Mat &mask)
{
	cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
	cv::inRange(hsv, cv::Scalar(0, p.min_sat, p.min_val), cv::Scalar(180, 256, 256), mask);
}

void hs_hist(const cv::Mat &hsv, const cv::Mat &mask, const HsHistParams &p, cv::Mat &hist)
{
	const int channels[] = {0, 1};
	const int sizes[] = {p.hue_bins, p.sat_bins};
	const float hr[] = {0, 180}, sr[] = {0, 256};
	const float *ranges[] = {hr, sr};
	cv::calcHist(&hsv, 1, channels, mask, hist, 2, sizes, ranges);
}

bool learn_hs(const cv::Mat &bgr, const cv::Rect &region, const HsHistParams &p, cv::Mat &hist,
              std::string &err)
{
	if (!tracker_frame_ok(bgr, err) || !tracker_region_ok(bgr, region, err))
		return false;
	cv::Mat hsv, mask;
	hsv_and_mask(bgr(region), p, hsv, mask);
	const int n = cv::countNonZero(mask);
	if (n < p.min_pixels) {
		err = "region has " + std::to_string(n) + " coloured pixels, fewer than " +
		      std::to_string(p.min_pixels) + " (too grey or too dark)";
		return false;
	}
	hs_hist(hsv, mask, p, hist);
	cv::normalize(hist, hist, 1.0, 0.0, cv::NORM_L1);
	return true;
}

} // namespace

// ==== BlobTracker ===============================================================================

struct BlobTracker::Impl {
	BlobParams p;
	bool ready = false;
	cv::Scalar lo, hi;       // thresholds on (r, g)
	cv::Vec2d mean_rg;       // the learned colour
	cv::Vec2d init_rg;       // the colour init() learned (relearn() stays near it)
	int last_id = 0;         // the target's largest part in labels, when the last frame found it
	double halfwidth = 0;    // |hi - mean| in (r, g), the colour-distance scale
	double learned_area = 0; // pixels of the target's blob at init
	cv::Point2f last;
	cv::Rect2f last_box, last_part;
	bool lost = true;

	cv::Mat rg, bright, seg, labels, stats, centroids; // reused between frames

	// The colour band: mean +- max(k_sigma x sd, min_halfwidth) in r and g.
	void set_colour(const cv::Scalar &mean, const cv::Scalar &sd)
	{
		const double k = p.k_sigma, w = p.min_halfwidth;
		const double hr = std::max(k * sd[0], w), hg = std::max(k * sd[1], w);
		lo = cv::Scalar(mean[0] - hr, mean[1] - hg);
		hi = cv::Scalar(mean[0] + hr, mean[1] + hg);
		mean_rg = cv::Vec2d(mean[0], mean[1]);
		halfwidth = std::hypot(hr, hg);
	}

	// Normalised (r, g) as CV_32FC2, and the mask of pixels bright enough to have a colour.
	void normalise(const cv::Mat &bgr)
	{
		cv::Mat f;
		bgr.convertTo(f, CV_32FC3);
		std::vector<cv::Mat> ch;
		cv::split(f, ch);
		cv::Mat sum = ch[0] + ch[1] + ch[2];
		bright = sum >= p.min_sum;
		sum = cv::max(sum, 1.0f);
		cv::Mat r, g;
		cv::divide(ch[2], sum, r);
		cv::divide(ch[1], sum, g);
		cv::merge(std::vector<cv::Mat>{r, g}, rg);
	}

	void segment()
	{
		cv::inRange(rg, lo, hi, seg);
		seg &= bright;
		if (p.open_px > 0)
			cv::morphologyEx(seg, seg, cv::MORPH_OPEN,
			                 cv::getStructuringElement(cv::MORPH_ELLIPSE, {p.open_px, p.open_px}));
		if (p.close_px > 0)
			cv::morphologyEx(seg, seg, cv::MORPH_CLOSE,
			                 cv::getStructuringElement(cv::MORPH_ELLIPSE, {p.close_px, p.close_px}));
	}

	// The largest component within radius of near (any distance when radius < 0); 0 if none.
	int pick(cv::Point2f near, double radius)
	{
		const int n = cv::connectedComponentsWithStats(seg, labels, stats, centroids, 8, CV_32S);
		int best = 0, best_area = 0;
		for (int i = 1; i < n; ++i) {
			const int area = stats.at<int>(i, cv::CC_STAT_AREA);
			if (area < p.min_area_px || area <= best_area)
				continue;
			const cv::Point2f c(float(centroids.at<double>(i, 0)), float(centroids.at<double>(i, 1)));
			if (radius >= 0 && cv::norm(c - near) > radius)
				continue;
			best = i;
			best_area = area;
		}
		return best;
	}

	cv::Rect2f box_of(int i) const
	{
		return cv::Rect2f(float(stats.at<int>(i, cv::CC_STAT_LEFT)), float(stats.at<int>(i, cv::CC_STAT_TOP)),
		                  float(stats.at<int>(i, cv::CC_STAT_WIDTH)), float(stats.at<int>(i, cv::CC_STAT_HEIGHT)));
	}

	cv::Point2f centroid_of(int i) const
	{
		return cv::Point2f(float(centroids.at<double>(i, 0)), float(centroids.at<double>(i, 1)));
	}

	// Component i and the parts joined to it (join_scale): their union box, their total area
	// and the centre (i's centroid alone, the union box's centre when parts were joined).
	struct Joined {
		cv::Rect2f box;
		cv::Point2f centre;
		double area = 0;
	};
	Joined join(int i) const
	{
		Joined j{box_of(i), centroid_of(i), double(stats.at<int>(i, cv::CC_STAT_AREA))};
		if (p.join_scale <= 0)
			return j;
		const double reach = p.join_scale * std::sqrt(j.area);
		const cv::Point2f c = j.centre;
		bool joined = false;
		for (int k = 1; k < stats.rows; ++k) {
			const int area = stats.at<int>(k, cv::CC_STAT_AREA);
			if (k == i || area < p.min_area_px || cv::norm(centroid_of(k) - c) > reach)
				continue;
			j.box |= box_of(k);
			j.area += area;
			joined = true;
		}
		if (joined)
			j.centre = cv::Point2f(j.box.x + j.box.width / 2, j.box.y + j.box.height / 2);
		return j;
	}
};

BlobTracker::BlobTracker(const BlobParams &p) : impl_(std::make_unique<Impl>()) { impl_->p = p; }
BlobTracker::~BlobTracker() = default;

bool BlobTracker::init(const cv::Mat &bgr, const cv::Rect &region, std::string &err)
{
	if (!tracker_frame_ok(bgr, err) || !tracker_region_ok(bgr, region, err))
		return false;
	Impl n;
	n.p = impl_->p;
	n.normalise(bgr);
	const int usable = cv::countNonZero(n.bright(region));
	if (usable < n.p.min_area_px) {
		err = "region has " + std::to_string(usable) + " pixels bright enough for colour, fewer than " +
		      std::to_string(n.p.min_area_px);
		return false;
	}
	cv::Scalar mean, sd;
	cv::meanStdDev(n.rg(region), mean, sd, n.bright(region));
	n.set_colour(mean, sd);
	n.init_rg = n.mean_rg;
	n.segment();
	// The target's blob is the component under the region (the region may be only its inside).
	const cv::Point2f c(region.x + region.width / 2.0f, region.y + region.height / 2.0f);
	const int i = n.pick(c, std::max(region.width, region.height));
	if (i == 0) {
		err = "the region's colour does not form a blob (too varied or too small)";
		return false;
	}
	const Impl::Joined j = n.join(i);
	n.learned_area = j.area;
	n.last_box = j.box;
	n.last_part = n.box_of(i);
	n.last = j.centre;
	n.lost = false;
	n.ready = true;
	*impl_ = std::move(n);
	return true;
}

TrackResult BlobTracker::track(const cv::Mat &bgr)
{
	Impl &m = *impl_;
	TrackResult r;
	r.centre = m.last;
	r.box = m.last_box;
	std::string err;
	if (!m.ready || !tracker_frame_ok(bgr, err))
		return r;
	m.normalise(bgr);
	m.segment();
	// While tracking only components near the last position count (the diver does not jump);
	// once lost, anywhere in the frame.
	const double radius = m.lost ? -1.0 : m.p.search_radius_frac * bgr.cols;
	const int i = m.pick(m.last, radius);
	if (i == 0) {
		m.lost = true;
		m.last_id = 0;
		return r;
	}
	const Impl::Joined j = m.join(i);
	const double area = j.area;
	const double area_term = std::min(area, m.learned_area) / std::max(area, m.learned_area);
	const cv::Scalar c = cv::mean(m.rg, m.labels == i);
	const double d = std::hypot(c[0] - m.mean_rg[0], c[1] - m.mean_rg[1]);
	const double colour_term = std::max(0.0, 1.0 - d / m.halfwidth);
	r.confidence = area_term * colour_term;
	r.box = j.box;
	r.centre = j.centre;
	r.found = r.confidence >= m.p.min_confidence;
	m.last_id = r.found ? i : 0;
	if (r.found) {
		m.last = r.centre;
		m.last_box = r.box;
		m.last_part = m.box_of(i);
		m.learned_area += std::clamp(m.p.area_adapt, 0.0, 1.0) * (area - m.learned_area);
	} else {
		r.centre = m.last;
		r.box = m.last_box;
	}
	m.lost = !r.found;
	return r;
}

cv::Rect2f BlobTracker::part_box() const { return impl_->last_part; }

bool BlobTracker::relearn(double max_drift, std::string &err)
{
	Impl &m = *impl_;
	if (!m.ready || m.last_id <= 0) {
		err = "the last frame did not find the target";
		return false;
	}
	// Its pixels in the colour band (the component's, after the closing, also holds the water
	// it filled in).
	cv::Mat band;
	cv::inRange(m.rg, m.lo, m.hi, band);
	const cv::Mat mask = (m.labels == m.last_id) & band & m.bright;
	const int n = cv::countNonZero(mask);
	if (n < m.p.min_area_px) {
		err = "the target has " + std::to_string(n) + " pixels of its colour, fewer than " + std::to_string(m.p.min_area_px);
		return false;
	}
	const cv::Scalar mean = cv::mean(m.rg, mask);
	const double drift = std::hypot(mean[0] - m.init_rg[0], mean[1] - m.init_rg[1]);
	if (!(drift <= max_drift)) {
		err = strfmt("its colour is %.3f from the one first learned (at most %.3f)", drift, max_drift);
		return false;
	}
	// The band keeps init()'s width: learned from one part's own pixels it would narrow to one
	// shade, and lose the fin that turns its other side to the light.
	const double hr = (m.hi[0] - m.lo[0]) / 2, hg = (m.hi[1] - m.lo[1]) / 2;
	m.lo = cv::Scalar(mean[0] - hr, mean[1] - hg);
	m.hi = cv::Scalar(mean[0] + hr, mean[1] + hg);
	m.mean_rg = cv::Vec2d(mean[0], mean[1]);
	return true;
}

// ==== HistogramTracker ==========================================================================

struct HistogramTracker::Impl {
	HistogramParams p;
	bool ready = false;
	cv::Mat model; // L1-normalised H-S histogram
	cv::Size win;
	cv::Point2f last;
	bool lost = true;
	cv::Mat hsv, mask, cand;

	// Bhattacharyya coefficient of the window at c, or -1 when the window is mostly off the frame
	// or holds too few coloured pixels to say.  compareHist's HISTCMP_BHATTACHARYYA returns the
	// distance d = sqrt(1 - BC) of normalised histograms, hence BC = 1 - d^2.
	double score(cv::Point2f c)
	{
		const cv::Rect w = window_at(c, win) & cv::Rect(0, 0, hsv.cols, hsv.rows);
		if (w.area() * 2 < win.area())
			return -1;
		const cv::Mat mk = mask(w);
		if (cv::countNonZero(mk) < p.hist.min_pixels)
			return -1;
		hs_hist(hsv(w), mk, p.hist, cand);
		const double d = cv::compareHist(model, cand, cv::HISTCMP_BHATTACHARYYA);
		return 1.0 - d * d;
	}
};

HistogramTracker::HistogramTracker(const HistogramParams &p) : impl_(std::make_unique<Impl>()) { impl_->p = p; }
HistogramTracker::~HistogramTracker() = default;

bool HistogramTracker::init(const cv::Mat &bgr, const cv::Rect &region, std::string &err)
{
	cv::Mat hist;
	if (!learn_hs(bgr, region, impl_->p.hist, hist, err))
		return false;
	Impl &m = *impl_;
	m.model = hist;
	m.win = region.size();
	m.last = cv::Point2f(region.x + region.width / 2.0f, region.y + region.height / 2.0f);
	m.lost = false;
	m.ready = true;
	return true;
}

TrackResult HistogramTracker::track(const cv::Mat &bgr)
{
	Impl &m = *impl_;
	TrackResult r;
	r.centre = m.last;
	r.box = cv::Rect2f(window_at(m.last, m.win));
	std::string err;
	if (!m.ready || !tracker_frame_ok(bgr, err))
		return r;
	hsv_and_mask(bgr, m.p.hist, m.hsv, m.mask);

	// Square spiral out from the last position: nearest candidates first, so the search can stop
	// at the first good match (the target moves little between frames).  OpenCV has no spiral
	// scan; its template and mean-shift searches are exhaustive or gradient-driven.
	const float step = std::max(2.0f, float(m.p.step_frac * std::min(m.win.width, m.win.height)));
	const int rings = m.lost ? m.p.lost_rings : m.p.rings;
	double best = -1;
	cv::Point2f best_c = m.last;
	auto visit = [&](int dx, int dy) {
		const cv::Point2f c = m.last + cv::Point2f(dx * step, dy * step);
		const double s = m.score(c);
		if (s > best) {
			best = s;
			best_c = c;
		}
		return best >= m.p.accept;
	};
	bool done = visit(0, 0);
	for (int ring = 1; ring <= rings && !done; ++ring) {
		// The ring's perimeter, clockwise from its top-left corner.
		for (int dx = -ring; dx < ring && !done; ++dx) done = visit(dx, -ring);
		for (int dy = -ring; dy < ring && !done; ++dy) done = visit(ring, dy);
		for (int dx = ring; dx > -ring && !done; --dx) done = visit(dx, ring);
		for (int dy = ring; dy > -ring && !done; --dy) done = visit(-ring, dy);
	}
	// Refine the coarse hit by hill-climbing at half and quarter steps.
	for (float s = step / 2; s >= 1.0f && best > 0; s /= 2) {
		const cv::Point2f base = best_c;
		for (int dy = -1; dy <= 1; ++dy)
			for (int dx = -1; dx <= 1; ++dx) {
				if (dx == 0 && dy == 0)
					continue;
				const cv::Point2f c = base + cv::Point2f(dx * s, dy * s);
				const double sc = m.score(c);
				if (sc > best) {
					best = sc;
					best_c = c;
				}
			}
	}
	r.confidence = std::clamp(best, 0.0, 1.0);
	r.found = best >= m.p.lost_below;
	if (r.found) {
		m.last = best_c;
		r.centre = best_c;
		r.box = cv::Rect2f(window_at(best_c, m.win));
	}
	m.lost = !r.found;
	return r;
}

// ==== MeanShiftTracker ==========================================================================

struct MeanShiftTracker::Impl {
	MeanShiftParams p;
	bool ready = false;
	cv::Mat model;         // H-S histogram scaled to 0..255 for back-projection
	double learned_mass = 0; // mean back-projection in the region at init
	cv::Rect window;
	cv::Size frame_size; // of the last frame; a new size restarts the search
	bool lost = true;
	cv::Mat hsv, mask, bp, smooth;

	void back_project(const cv::Mat &bgr)
	{
		hsv_and_mask(bgr, p.hist, hsv, mask);
		const int channels[] = {0, 1};
		const float hr[] = {0, 180}, sr[] = {0, 256};
		const float *ranges[] = {hr, sr};
		cv::calcBackProject(&hsv, 1, channels, model, bp, ranges);
		bp &= mask;
	}
};

MeanShiftTracker::MeanShiftTracker(const MeanShiftParams &p) : impl_(std::make_unique<Impl>()) { impl_->p = p; }
MeanShiftTracker::~MeanShiftTracker() = default;

bool MeanShiftTracker::init(const cv::Mat &bgr, const cv::Rect &region, std::string &err)
{
	cv::Mat hist;
	if (!learn_hs(bgr, region, impl_->p.hist, hist, err))
		return false;
	Impl &m = *impl_;
	const cv::Mat keep = m.model;
	const cv::Size ws0(std::max(1, int(std::lround(region.width * m.p.window_scale))),
	                   std::max(1, int(std::lround(region.height * m.p.window_scale))));
	if (m.p.background_ring > 0) {
		// The ring between the window and the window grown by background_ring on every side.
		const cv::Rect frame(0, 0, bgr.cols, bgr.rows);
		const cv::Point2f c = rect_centre(cv::Rect2f(region));
		const cv::Rect inner = window_at(c, ws0) & frame;
		const cv::Size os(int(std::lround(ws0.width * (1 + 2 * m.p.background_ring))),
		                  int(std::lround(ws0.height * (1 + 2 * m.p.background_ring))));
		const cv::Rect outer = window_at(c, os) & frame;
		cv::Mat hsv, mask, bg;
		hsv_and_mask(bgr(outer), m.p.hist, hsv, mask);
		mask(inner - outer.tl()).setTo(0);
		if (cv::countNonZero(mask) >= m.p.hist.min_pixels) {
			hs_hist(hsv, mask, m.p.hist, bg);
			double bmin = 0;
			for (int i = 0; i < bg.rows; i++)
				for (int j = 0; j < bg.cols; j++) {
					const float b = bg.at<float>(i, j);
					if (b > 0 && (bmin == 0 || b < bmin))
						bmin = b;
				}
			for (int i = 0; i < bg.rows; i++)
				for (int j = 0; j < bg.cols; j++) {
					const float b = bg.at<float>(i, j);
					if (b > bmin)
						hist.at<float>(i, j) *= float(bmin / b);
				}
		}
	}
	cv::normalize(hist, m.model, 0, 255, cv::NORM_MINMAX);
	m.back_project(bgr);
	const double mass = cv::mean(m.bp(region))[0];
	if (mass <= 0) {
		m.model = keep;
		err = "the region's histogram does not back-project onto the region";
		return false;
	}
	// The search window: the region scaled about its centre, clipped to the frame.
	const cv::Size ws(std::max(1, int(std::lround(region.width * m.p.window_scale))),
	                  std::max(1, int(std::lround(region.height * m.p.window_scale))));
	const cv::Rect win = window_at(rect_centre(cv::Rect2f(region)), ws) & cv::Rect(0, 0, bgr.cols, bgr.rows);
	const double win_mass = cv::mean(m.bp(win))[0];
	m.learned_mass = std::max(win_mass, 1e-6);
	m.window = win;
	m.frame_size = bgr.size();
	m.lost = false;
	m.ready = true;
	return true;
}

TrackResult MeanShiftTracker::track(const cv::Mat &bgr)
{
	Impl &m = *impl_;
	TrackResult r;
	r.centre = rect_centre(cv::Rect2f(m.window));
	r.box = cv::Rect2f(m.window);
	std::string err;
	if (!m.ready || !tracker_frame_ok(bgr, err) || bgr.cols < m.window.width || bgr.rows < m.window.height)
		return r;
	m.back_project(bgr);
	const cv::Rect frame(0, 0, bgr.cols, bgr.rows);
	cv::Rect w = m.window;
	if (bgr.size() != m.frame_size)
		m.lost = true;
	m.frame_size = bgr.size();
	if (m.lost) {
		// Mean shift only climbs from where it starts: once lost, restart from the window-sized
		// patch with the most back-projection mass anywhere in the frame.
		cv::boxFilter(m.bp, m.smooth, CV_32F, w.size());
		cv::Point at;
		cv::minMaxLoc(m.smooth, nullptr, nullptr, nullptr, &at);
		w = window_at(cv::Point2f(at), w.size());
	}
	// Keep the window on the frame (cv::meanShift wants it there).
	w.x = std::clamp(w.x, 0, bgr.cols - w.width);
	w.y = std::clamp(w.y, 0, bgr.rows - w.height);
	cv::meanShift(m.bp, w, cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
	                                        m.p.max_iter, m.p.eps_px));
	w &= frame;
	const double mass = w.area() > 0 ? cv::mean(m.bp(w))[0] : 0.0;
	r.confidence = std::clamp(mass / m.learned_mass, 0.0, 1.0);
	r.found = r.confidence >= m.p.lost_below;
	if (r.found) {
		m.window = cv::Rect(w.x, w.y, m.window.width, m.window.height);
		r.box = cv::Rect2f(w);
		r.centre = rect_centre(r.box);
	}
	m.lost = !r.found;
	return r;
}

// ==== factory ===================================================================================

std::unique_ptr<Tracker> tracker_create(const std::string &name, std::string &err)
{
	if (name == "blob")
		return std::make_unique<BlobTracker>();
	if (name == "histogram")
		return std::make_unique<HistogramTracker>();
	if (name == "meanshift")
		return std::make_unique<MeanShiftTracker>();
	if (name == "csrt")
		return std::make_unique<CsrtTracker>();
	if (name == "kcf")
		return std::make_unique<KcfTracker>();
	if (name == "fourier")
		return std::make_unique<FourierTracker>();
	if (name == "boosted")
		return std::make_unique<BoostedTracker>();
	if (name == "fourier-colour")
		return std::make_unique<FusedDiverTracker>();
	std::string all;
	for (const std::string &n : tracker_names())
		all += (all.empty() ? "" : ", ") + n;
	err = "unknown tracker '" + name + "' (" + all + ")";
	return nullptr;
}

std::unique_ptr<Tracker> tracker_create(const std::string &name, const TrackerOptions &opt,
					std::string &err)
{
	if (opt.fps < 0 || !std::isfinite(opt.fps)) {
		err = "frame rate " + std::to_string(opt.fps) + ": expected a rate > 0 (or 0 for the default)";
		return nullptr;
	}
	if (name == "fourier" && opt.fps > 0 && opt.model.empty()) {
		FourierTrackerParams p;
		p.detector.fps = opt.fps;
		return std::make_unique<FourierTracker>(p);
	}
	if (name == "fourier-colour" && opt.fps > 0 && opt.model.empty()) {
		FusedTrackerParams p;
		p.fourier.fps = opt.fps;
		return std::make_unique<FusedDiverTracker>(p);
	}
	if (name == "boosted" && !opt.model.empty()) {
		auto b = std::make_unique<BoostedTracker>();
		if (b->load_model(opt.model, err) != 0)
			return nullptr;
		return b;
	}
	if (!opt.model.empty()) {
		std::unique_ptr<Tracker> t = tracker_create(name, err);
		if (t)
			err = "tracker '" + name + "' takes no model file (only boosted does)";
		return nullptr;
	}
	return tracker_create(name, err);
}

std::vector<std::string> tracker_names()
{
	return {"blob", "histogram", "meanshift", "boosted", "fourier", "fourier-colour", "csrt", "kcf"};
}

} // namespace db::vision
