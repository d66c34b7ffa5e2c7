// SPDX-License-Identifier: Apache-2.0
//
// CSRT and KCF through opencv2/tracking.hpp (vision/tracker_opencv.h).
#include "tracker_opencv.h"

#include <opencv2/tracking.hpp>

namespace db::vision {

namespace {

// What both adapters share: the OpenCV tracker, its last box, the frame size it was made for.
struct Adapter {
	OpenCvTrackerParams p;
	cv::Ptr<cv::Tracker> t;
	cv::Rect last;
	cv::Size size;
	bool ready = false;

	bool init(cv::Ptr<cv::Tracker> fresh, const cv::Mat &bgr, const cv::Rect &region,
		  std::string &err)
	{
		if (!tracker_frame_ok(bgr, err) || !tracker_region_ok(bgr, region, err))
			return false;
		if (region.width < p.min_side_px || region.height < p.min_side_px) {
			err = "region " + std::to_string(region.width) + "x" + std::to_string(region.height) +
			      " is smaller than " + std::to_string(p.min_side_px) + " px a side";
			return false;
		}
		try {
			fresh->init(bgr, region);
		} catch (const cv::Exception &e) {
			err = std::string("OpenCV: ") + e.what();
			return false;
		}
		t = fresh;
		last = region;
		size = bgr.size();
		ready = true;
		return true;
	}

	TrackResult track(const cv::Mat &bgr)
	{
		TrackResult r;
		r.box = cv::Rect2f(last);
		r.centre = cv::Point2f(last.x + 0.5f * last.width, last.y + 0.5f * last.height);
		// a frame of another size would make OpenCV index outside it
		if (!ready || bgr.empty() || bgr.type() != CV_8UC3 || bgr.size() != size)
			return r;
		cv::Rect box;
		bool ok = false;
		try {
			ok = t->update(bgr, box);
		} catch (const cv::Exception &) {
			ok = false;
		}
		if (!ok || box.width <= 0 || box.height <= 0 || (box & cv::Rect(0, 0, bgr.cols, bgr.rows)).empty())
			return r;
		last = box;
		r.found = true;
		r.confidence = 1;
		r.box = cv::Rect2f(box);
		r.centre = cv::Point2f(box.x + 0.5f * box.width, box.y + 0.5f * box.height);
		return r;
	}
};

} // namespace

struct CsrtTracker::Impl : Adapter {};
struct KcfTracker::Impl : Adapter {};

CsrtTracker::CsrtTracker(const OpenCvTrackerParams &p) : impl_(std::make_unique<Impl>())
{
	impl_->p = p;
}
CsrtTracker::~CsrtTracker() = default;

bool CsrtTracker::init(const cv::Mat &bgr, const cv::Rect &region, std::string &err)
{
	cv::TrackerCSRT::Params cp;
	return impl_->init(cv::TrackerCSRT::create(cp), bgr, region, err);
}

TrackResult CsrtTracker::track(const cv::Mat &bgr)
{
	return impl_->track(bgr);
}

KcfTracker::KcfTracker(const OpenCvTrackerParams &p) : impl_(std::make_unique<Impl>())
{
	impl_->p = p;
}
KcfTracker::~KcfTracker() = default;

bool KcfTracker::init(const cv::Mat &bgr, const cv::Rect &region, std::string &err)
{
	cv::TrackerKCF::Params kp;
	return impl_->init(cv::TrackerKCF::create(kp), bgr, region, err);
}

TrackResult KcfTracker::track(const cv::Mat &bgr)
{
	return impl_->track(bgr);
}

} // namespace db::vision
