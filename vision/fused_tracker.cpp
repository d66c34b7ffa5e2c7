// SPDX-License-Identifier: Apache-2.0
//
// The fused Fourier + colour diver tracker of fused_tracker.h; docs/fused-tracker.md.
#include "fused_tracker.h"

#include <algorithm>
#include <cmath>

#include "ukf.h"

namespace db::vision {

namespace {

using Filter = Ukf<2, 2>;

double dist(cv::Point2f a, cv::Point2f b) { return std::hypot(double(a.x - b.x), double(a.y - b.y)); }

cv::Point2f centre_of(const cv::Rect2f &r) { return {r.x + 0.5f * r.width, r.y + 0.5f * r.height}; }

cv::Rect2f centred(const cv::Rect2f &r, cv::Point2f c)
{
	return {c.x - 0.5f * r.width, c.y - 0.5f * r.height, r.width, r.height};
}

} // namespace

struct FusedDiverTracker::Impl {
	FusedTrackerParams p;
	FourierDetector det;
	BoostedTracker colour, probe;
	BoostModel model;
	Filter ukf;
	bool ready = false;
	cv::Size size;
	cv::Size region_size;   // init()'s region: the size a re-positioned colour tracker starts with
	cv::Rect2f box;         // the last colour box
	cv::Point2f fin_offset; // fins - body, px (learned while both agree)
	bool have_offset = false;
	double support = 0.5;   // unknown at the start
	double conf = 0;
	int since_meas = 0;
	int since_colour = 0;
	int since_probe = 1000;
	int repositions = 0;
	int disagree = 0;
	int lockout = 0;
	bool colour_used = false;
	std::vector<FourierDetection> none;

	explicit Impl(const FusedTrackerParams &q) : p(q), det(q.fourier), colour(q.colour), probe(q.colour) {}

	double W() const { return double(size.width); }

	cv::Rect region_at(cv::Point2f c) const
	{
		const cv::Rect r(int(std::lround(c.x - 0.5 * region_size.width)),
		                 int(std::lround(c.y - 0.5 * region_size.height)), region_size.width,
		                 region_size.height);
		return r & cv::Rect(0, 0, size.width, size.height);
	}

	// The kick detection best supporting a body box: before a body-to-fin offset is learned,
	// its centre inside the box grown by the fin radius; after, the body it implies (fins -
	// offset) within agree_frac of the box's centre.  nullptr when none.
	const FourierDetection *kick_near(const cv::Rect2f &b) const
	{
		const double g = p.fin_radius_box * std::max(b.width, b.height) + p.fin_radius_frac * W();
		const cv::Rect2f grown(float(b.x - g), float(b.y - g), float(b.width + 2 * g), float(b.height + 2 * g));
		const cv::Point2f c = centre_of(b);
		const FourierDetection *best = nullptr;
		for (const FourierDetection &d : det.detections()) {
			const bool in = have_offset ? dist(d.centre - fin_offset, c) < p.agree_frac * W()
			                            : grown.contains(d.centre);
			if (in && (!best || d.score > best->score))
				best = &d;
		}
		return best;
	}

	// Put the colour tracker at body position c (the model stays: set_model makes init() only
	// position it).  false when the region would leave the frame.
	bool reposition(const cv::Mat &bgr, cv::Point2f c)
	{
		const cv::Rect r = region_at(c);
		if (r.width < region_size.width / 2 || r.height < region_size.height / 2)
			return false;
		std::string e;
		if (!colour.init(bgr, r, e))
			return false;
		repositions++;
		return true;
	}

	// Does the colour model find the diver at body position c?  The probe result, or found =
	// false.  Costs one boosted track() on a window there.
	TrackResult probe_at(const cv::Mat &bgr, cv::Point2f c)
	{
		TrackResult none_r;
		const cv::Rect r = region_at(c);
		if (r.width < region_size.width / 2 || r.height < region_size.height / 2)
			return none_r;
		std::string e;
		if (!probe.init(bgr, r, e))
			return none_r;
		return probe.track(bgr);
	}

	void reset_filter(cv::Point2f c)
	{
		const double s = 0.02 * W(); // tunable: initial s.d., x frame width
		ukf.init(Filter::State(c.x, c.y), Filter::StateCov::Identity() * s * s);
	}

	void update(cv::Point2f z, double sd)
	{
		const Filter::MeasCov R = Filter::MeasCov::Identity() * sd * sd;
		// A failed update (-EDOM: a covariance no longer positive definite, from extreme
		// inputs) would leave every later step failing: restart the filter on the measurement.
		if (ukf.update([](const Filter::State &x) { return Filter::Meas(x); }, Filter::Meas(z.x, z.y), R) != 0)
			reset_filter(z);
	}

	TrackResult result(bool found) const
	{
		TrackResult r;
		r.centre = cv::Point2f(float(ukf.mean()(0)), float(ukf.mean()(1)));
		r.box = centred(box, r.centre);
		r.confidence = std::clamp(conf, 0.0, 1.0);
		r.found = found;
		return r;
	}

	TrackResult track(const cv::Mat &bgr)
	{
		colour_used = false;
		if (!ready || bgr.empty() || bgr.type() != CV_8UC3 || bgr.size() != size)
			return ready ? result(false) : TrackResult{};
		const TrackResult cr = colour.track(bgr);
		det.process(bgr); // -ERANGE (tiny frame) leaves no detections: the colour carries on
		const double w = W();
		const double q = p.process_frac * w * (1 + 0.2 * std::min(since_meas, 10)); // grows while coasting
		if (ukf.predict([](const Filter::State &x) { return x; }, Filter::StateCov::Identity() * q * q) != 0)
			reset_filter(cv::Point2f(float(ukf.mean()(0)), float(ukf.mean()(1))));
		const cv::Point2f pred(float(ukf.mean()(0)), float(ukf.mean()(1)));
		const double sd = std::sqrt(0.5 * ukf.cov().trace());
		const cv::Rect2f pred_box = centred(box, pred);
		const FourierDetection *pk = kick_near(pred_box);
		const FourierDetection *ck = cr.found ? kick_near(cr.box) : nullptr;
		const bool warm = det.frames() >= uint64_t(p.fourier.run_length);

		bool use_colour = false;
		if (lockout > 0)
			lockout--;
		if (cr.found) {
			// After a look-alike was rejected, the colour must come back close to the estimate.
			const double gate = lockout > 0 ? p.agree_frac * w : p.colour_gate_frac * w + 2 * sd;
			const bool near = dist(cr.centre, pred) < gate;
			if (near && pk && !ck && pk->score >= p.reacquire_score) {
				// The colour moved off the kick that stays with the estimate: a look-alike
				// (not kicking) taking the colour tracker; after disagree_frames, back to her.
				lockout = p.lockout_frames;
				if (++disagree >= p.disagree_frames) {
					reposition(bgr, pred);
					disagree = 0;
				}
			} else if (near) {
				use_colour = true;
				disagree = 0;
			} else if (ck && !pk) {
				// The colour jumped, and the kick went with it: the diver moved (or was
				// re-acquired by the colour tracker); follow.
				reset_filter(cr.centre);
				use_colour = true;
			} else if (pk) {
				// The colour jumped away from a kicking diver: a look-alike.  Back to her.
				reposition(bgr, pred);
			} else if ((!warm && lockout == 0 && cr.confidence >= p.probe_confidence) ||
			           since_colour > p.coast_frames) {
				// A jump nothing explains: taken only before the kicks can say anything, or
				// after the colour has been refused for long (the estimate is the stale one).
				reset_filter(cr.centre);
				use_colour = true;
			}
		}
		if (warm)
			support += p.support_rate * ((use_colour && ck ? 1.0 : 0.0) - support);

		if (use_colour) {
			colour_used = true;
			since_colour = 0;
			since_meas = 0;
			box = cr.box;
			if (ck) {
				const cv::Point2f off = ck->centre - cr.centre;
				fin_offset = have_offset ? fin_offset + float(p.offset_rate) * (off - fin_offset) : off;
				have_offset = true;
				const double n = dist(fin_offset, {0, 0}), mx = p.max_offset_frac * w;
				if (n > mx)
					fin_offset *= float(mx / n);
			}
			update(cr.centre, p.colour_sigma_frac * w / std::max(0.2, cr.confidence));
			conf = std::max(0.3, cr.confidence) * (0.7 + 0.3 * support);
		} else {
			since_colour++;
		}

		// Kicks near the estimate: the body is the fins minus the learned offset.
		const cv::Point2f est(float(ukf.mean()(0)), float(ukf.mean()(1)));
		const FourierDetection *ek = use_colour ? ck : kick_near(centred(box, est));
		if (ek && (p.use_kick_updates || !use_colour)) {
			const cv::Point2f off = have_offset ? fin_offset : cv::Point2f(0, 0);
			const double ksd = p.kick_sigma_frac * w * (have_offset ? 1.0 : 2.0) / std::max(0.2, ek->score);
			update(ek->centre - off, ksd);
			if (!use_colour) {
				since_meas = 0;
				conf = std::max(conf * 0.9, 0.5 * ek->score);
			}
		}

		// Re-acquisition: the colour is lost or has not seen a kick for long; a strong kick
		// the colour model also finds re-positions it (at most every few frames: a probe costs
		// a boosted track).
		since_probe++;
		const bool doubtful = since_colour > 2 || (warm && support < p.reacquire_support);
		if (doubtful && since_probe >= 3 && !det.detections().empty()) {
			const FourierDetection &best = det.detections().front();
			const bool elsewhere = !use_colour || !cr.box.contains(best.centre);
			if (best.score >= p.reacquire_score && elsewhere) {
				since_probe = 0;
				const cv::Point2f body = best.centre - (have_offset ? fin_offset : cv::Point2f(0, 0));
				const TrackResult pr = probe_at(bgr, body);
				if (pr.found && pr.confidence >= p.probe_confidence && kick_near(pr.box) == &best) {
					if (reposition(bgr, pr.centre)) {
						reset_filter(pr.centre);
						box = pr.box;
						since_meas = since_colour = 0;
						support = 0.5;
						conf = std::max(0.3, pr.confidence) * 0.85;
					}
				}
			}
		}

		if (since_meas > 0) {
			conf *= 0.9; // tunable: confidence fades while coasting
			since_meas++;
		}
		if (!use_colour && !ek && since_meas == 0)
			since_meas = 1;
		return result(conf > p.min_confidence && since_meas <= p.coast_frames);
	}
};

FusedDiverTracker::FusedDiverTracker(const FusedTrackerParams &p) : impl_(std::make_unique<Impl>(p)) {}
FusedDiverTracker::~FusedDiverTracker() = default;

bool FusedDiverTracker::init(const cv::Mat &bgr, const cv::Rect &region, std::string &err)
{
	Impl &m = *impl_;
	if (bgr.empty() || bgr.type() != CV_8UC3) {
		err = "the frame must be non-empty 8-bit BGR (CV_8UC3)";
		return false;
	}
	if (region.width <= 0 || region.height <= 0 || (region & cv::Rect(0, 0, bgr.cols, bgr.rows)) != region) {
		err = "the region must be non-empty and wholly inside the frame";
		return false;
	}
	BoostedTracker fresh(m.p.colour);
	if (!fresh.init(bgr, region, err))
		return false;
	// The model trained, the colour tracker from now on only gets positioned (cheaply).
	m.model = fresh.model();
	m.colour.set_model(m.model);
	m.probe.set_model(m.model);
	if (!m.colour.init(bgr, region, err))
		return false;
	m.det.reset();
	m.det.process(bgr);
	m.size = bgr.size();
	m.region_size = region.size();
	m.box = cv::Rect2f(region);
	m.ready = true;
	m.have_offset = false;
	m.fin_offset = {0, 0};
	m.support = 0.5;
	m.conf = 1;
	m.since_meas = m.since_colour = 0;
	m.since_probe = 1000;
	m.repositions = 0;
	m.disagree = 0;
	m.lockout = 0;
	m.reset_filter(centre_of(cv::Rect2f(region)));
	return true;
}

TrackResult FusedDiverTracker::track(const cv::Mat &bgr) { return impl_->track(bgr); }

const std::vector<FourierDetection> &FusedDiverTracker::detections() const
{
	return impl_->ready ? impl_->det.detections() : impl_->none;
}
double FusedDiverTracker::kick_support() const { return impl_->support; }
bool FusedDiverTracker::colour_used() const { return impl_->colour_used; }
int FusedDiverTracker::repositions() const { return impl_->repositions; }

} // namespace db::vision
