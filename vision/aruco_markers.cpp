// SPDX-License-Identifier: Apache-2.0
#include "aruco_markers.h"

#include <algorithm>
#include <cmath>

#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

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
	d->adaptiveThreshWinSizeMin = p.thresh_win_min;
	d->adaptiveThreshWinSizeMax = p.thresh_win_max;
	d->adaptiveThreshWinSizeStep = p.thresh_win_step;
	d->minMarkerPerimeterRate = p.min_perimeter_rate;
	d->cornerRefinementMethod = p.subpixel ? cv::aruco::CORNER_REFINE_SUBPIX : cv::aruco::CORNER_REFINE_NONE;
}

ArucoMarkers::~ArucoMarkers() = default;

namespace {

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
	if (image.empty() || image.depth() != CV_8U || image.rows < 8 || image.cols < 8 ||
	    (image.channels() != 1 && image.channels() != 3))
		return out;
	cv::Mat grey;
	if (image.channels() == 3)
		cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
	else
		grey = image;
	std::vector<std::vector<cv::Point2f>> corners;
	std::vector<int> ids;
	cv::aruco::detectMarkers(grey, impl_->dict, corners, ids, impl_->params);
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
		cv::Mat code;
		double border = 0, margin = 0;
		sample(grey, d.corners, impl_->dict->markerSize, code, border, margin);
		d.bit_errors = impl_->dict->getDistanceToId(code, d.id, false);
		d.edge_contrast = margin - border;
		if (d.bit_errors > impl_->p.max_bit_errors || d.edge_contrast < impl_->p.min_edge_contrast)
			continue;
		// Quality: each bit error costs a third; a marker under 20 px or with less than
		// full_contrast is proportionally less sure (tunable).
		double q = std::max(0.0, 1.0 - d.bit_errors / 3.0);
		q *= std::min(1.0, d.side_px / 20.0) * std::clamp(d.edge_contrast / impl_->p.full_contrast, 0.0, 1.0);
		d.quality = q;
		out.push_back(d);
	}
	std::sort(out.begin(), out.end(), [](const ArucoDetection &a, const ArucoDetection &b) { return a.id < b.id; });
	return out;
}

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
