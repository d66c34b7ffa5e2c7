// SPDX-License-Identifier: Apache-2.0
#include "aruco_markers.h"

#include <algorithm>
#include <cmath>

#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

#include "marker_quality.h"

namespace db::vision {

struct ArucoMarkers::Impl {
	ArucoParams p;
	cv::Ptr<cv::aruco::Dictionary> dict;
	cv::Ptr<cv::aruco::DetectorParameters> params;
};

ArucoMarkers::ArucoMarkers(const ArucoParams &p) : impl_(new Impl)
{
	impl_->p = p;
	impl_->dict = cv::aruco::getPredefinedDictionary(p.dictionary);
	auto &d = impl_->params = cv::aruco::DetectorParameters::create();
	if (p.opencv_default)
		return;
	const int win = std::max(3, p.thresh_win | 1);
	d->adaptiveThreshWinSizeMin = win;
	d->adaptiveThreshWinSizeMax = win;
	d->adaptiveThreshWinSizeStep = 10;
	d->adaptiveThreshConstant = p.thresh_offset;
	// Sub-pixel refinement is done once, at full resolution, below.
	d->cornerRefinementMethod = cv::aruco::CORNER_REFINE_NONE;
}

ArucoMarkers::~ArucoMarkers() = default;

namespace {

// The predefined dictionaries' minimum distance between words (OpenCV's dictionary.hpp), in
// cv::aruco::PREDEFINED_DICTIONARY_NAME order.
int min_distance(int dictionary)
{
	static const int d[] = {4, 3, 3, 2, 8, 7, 6, 5, 13, 12, 11, 9, 19, 18, 17, 14, 3, 5, 9, 10, 11};
	return dictionary >= 0 && dictionary < (int)(sizeof d / sizeof d[0]) ? d[dictionary] : 2;
}

// The marker's cells sampled from the image (the inner markerSize x markerSize bits), and the
// mean grey of its black border ring and of the white margin just outside it.
void sample(const cv::Mat &grey, const std::array<cv::Point2f, 4> &c, int bits, cv::Mat &code, double &border,
	    double &margin)
{
	const int cells = bits + 2, px = 8, side = (cells + 2) * px; // + one cell of margin each side
	std::array<cv::Point2f, 4> dst = {cv::Point2f(px, px), cv::Point2f(side - px, px), cv::Point2f(side - px, side - px),
					  cv::Point2f(px, side - px)};
	cv::Mat h = cv::getPerspectiveTransform(c.data(), dst.data()), warped;
	cv::warpPerspective(grey, warped, h, cv::Size(side, side), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
	auto cell_mean = [&](int cx, int cy) { // cell coordinates with the margin at -1
		cv::Rect r((cx + 1) * px + px / 4, (cy + 1) * px + px / 4, px / 2, px / 2);
		return cv::mean(warped(r))[0];
	};
	double b = 0, m = 0;
	int nb = 0, nm = 0;
	for (int i = -1; i <= cells; i++)
		for (int j = -1; j <= cells; j++) {
			bool outer = i == -1 || j == -1 || i == cells || j == cells;
			bool ring = !outer && (i == 0 || j == 0 || i == cells - 1 || j == cells - 1);
			if (outer)
				m += cell_mean(i, j), nm++;
			else if (ring)
				b += cell_mean(i, j), nb++;
		}
	border = b / nb;
	margin = m / nm;
	const double mid = (border + margin) / 2;
	code.create(bits, bits, CV_8UC1);
	for (int y = 0; y < bits; y++)
		for (int x = 0; x < bits; x++)
			code.at<uint8_t>(y, x) = cell_mean(x + 1, y + 1) > mid ? 1 : 0;
}

} // namespace

std::vector<ArucoDetection> ArucoMarkers::detect(const cv::Mat &image) const
{
	std::vector<ArucoDetection> out;
	cv::Mat grey;
	if (!marker_input_grey(image, grey))
		return out;
	std::vector<std::vector<cv::Point2f>> corners;
	std::vector<int> ids;
	const ArucoParams &p = impl_->p;
	if (p.opencv_default) {
		cv::aruco::detectMarkers(grey, impl_->dict, corners, ids, impl_->params);
	} else {
		// The pyramid: level l is the image at 1 / 2^l.  A marker found at a coarser level
		// is kept unless a finer level found the same id at the same place.
		cv::Mat level = grey;
		float scale = 1;
		// Per call, so that detect() stays const and reentrant (a copy of some 40 numbers).
		cv::Ptr<cv::aruco::DetectorParameters> params = cv::makePtr<cv::aruco::DetectorParameters>(*impl_->params);
		const int passes = std::max(1, p.pyramid_levels) + (p.small_marker_pass ? 1 : 0);
		for (int pass = 0, l = 0; pass < passes; pass++) {
			// Pass 1 of a small-marker run is the extra full-resolution one; l is the level.
			const bool small = p.small_marker_pass && pass == 1;
			const int dim = std::max(level.cols, level.rows);
			const double min_side = small ? p.small_min_side_px : l == 0 ? p.min_side_px : p.min_side_coarse_px;
			if (dim < 4 * min_side)
				break;
			auto &dp = *params;
			const int win = std::max(3, (small ? p.small_thresh_win : p.thresh_win) | 1);
			dp.adaptiveThreshWinSizeMin = dp.adaptiveThreshWinSizeMax = win;
			dp.adaptiveThreshConstant = small ? p.small_thresh_offset : p.thresh_offset;
			dp.minMarkerPerimeterRate = 4 * min_side / dim;
			std::vector<std::vector<cv::Point2f>> lc;
			std::vector<int> li;
			cv::aruco::detectMarkers(level, impl_->dict, lc, li, params);
			for (size_t k = 0; k < li.size(); k++) {
				if (lc[k].size() != 4)
					continue;
				for (auto &q : lc[k]) // pixel centres at integers at every level
					q = (q + cv::Point2f(0.5f, 0.5f)) * scale - cv::Point2f(0.5f, 0.5f);
				cv::Point2f c = (lc[k][0] + lc[k][1] + lc[k][2] + lc[k][3]) * 0.25f;
				double side = cv::norm(lc[k][0] - lc[k][2]) / std::sqrt(2.0);
				bool dup = false;
				for (size_t j = 0; j < ids.size() && !dup; j++) {
					cv::Point2f cj = (corners[j][0] + corners[j][1] + corners[j][2] + corners[j][3]) * 0.25f;
					dup = ids[j] == li[k] && cv::norm(cj - c) < 0.3 * side;
				}
				if (!dup) {
					corners.push_back(lc[k]);
					ids.push_back(li[k]);
				}
			}
			if (p.small_marker_pass && pass == 0)
				continue; // the small-marker pass next, on the same level
			if (l + 1 < p.pyramid_levels) {
				cv::Mat next;
				cv::resize(level, next, cv::Size(level.cols / 2, level.rows / 2), 0, 0, cv::INTER_AREA);
				level = next;
				scale *= 2;
			}
			l++;
		}
		if (p.subpixel) {
			// Refine within a window of about a third of a cell (at least 2 px, which is
			// what a coarse level's corner can be off by).
			const int cells = impl_->dict->markerSize + 2;
			for (auto &c : corners) {
				double side = (cv::norm(c[0] - c[1]) + cv::norm(c[1] - c[2]) + cv::norm(c[2] - c[3]) +
					       cv::norm(c[3] - c[0])) / 4;
				int w = std::clamp((int)std::lround(side / cells / 3), 2, 12);
				std::vector<cv::Point2f> r = c;
				cv::cornerSubPix(grey, r, cv::Size(w, w), cv::Size(-1, -1),
						 cv::TermCriteria(cv::TermCriteria::MAX_ITER | cv::TermCriteria::EPS, 30, 0.01));
				// A corner that ran off (further than its window: a blurred or cut corner)
				// keeps the detector's estimate.
				for (int i = 0; i < 4; i++)
					if (cv::norm(r[i] - c[i]) <= w)
						c[i] = r[i];
			}
		}
	}
	// Bit errors are accepted only with a margin: e errors need 2e + 2 <= the dictionary's
	// minimum distance, so that the word read is still at least two bits nearer its own than
	// any other (DICT_4X4_50, 4 apart, may have one; DICT_ARUCO_ORIGINAL, 3, none).
	const int max_errors = std::min(p.max_bit_errors, std::max(0, (min_distance(p.dictionary) - 2) / 2));
	for (size_t k = 0; k < ids.size(); k++) {
		if (corners[k].size() != 4)
			continue;
		ArucoDetection d;
		d.id = ids[k];
		for (int i = 0; i < 4; i++)
			d.corners[i] = corners[k][i];
		double side = 0;
		for (int i = 0; i < 4; i++)
			side += cv::norm(d.corners[i] - d.corners[(i + 1) % 4]);
		d.side_px = side / 4;
		const double min_side = p.small_marker_pass ? std::min(p.min_side_px, p.small_min_side_px) : p.min_side_px;
		if (!p.opencv_default && (d.side_px < min_side || !cv::isContourConvex(corners[k])))
			continue;
		cv::Mat code;
		double border = 0, margin = 0;
		sample(grey, d.corners, impl_->dict->markerSize, code, border, margin);
		d.bit_errors = impl_->dict->getDistanceToId(code, d.id, false);
		d.edge_contrast = margin - border;
		if (d.bit_errors > max_errors || d.edge_contrast < p.min_edge_contrast)
			continue;
		d.quality = square_marker_quality(d.bit_errors, d.side_px, d.edge_contrast, impl_->p.full_contrast);
		out.push_back(d);
	}
	std::sort(out.begin(), out.end(), [](const ArucoDetection &a, const ArucoDetection &b) { return a.id < b.id; });
	return out;
}

int ArucoMarkers::size() const { return impl_->dict->bytesList.rows; }
int ArucoMarkers::dictionary() const { return impl_->p.dictionary; }

cv::Mat ArucoMarkers::render(int id, int side_px) const
{
	const int cells = impl_->dict->markerSize + 2;
	const int cell = std::max(1, side_px / cells);
	cv::Mat m;
	impl_->dict->drawMarker(id, cell * cells, m, 1);
	cv::Mat out(m.rows + 2 * cell, m.cols + 2 * cell, CV_8UC1, cv::Scalar(255));
	m.copyTo(out(cv::Rect(cell, cell, m.cols, m.rows)));
	return out;
}

} // namespace db::vision
