// SPDX-License-Identifier: Apache-2.0
#include "apriltag_markers.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h10.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagCircle21h7.h>
#include <apriltag/tagCircle49h12.h>
#include <apriltag/tagCustom48h12.h>
#include <apriltag/tagStandard41h12.h>
#include <apriltag/tagStandard52h13.h>
}

#include "marker_quality.h"

namespace db::vision {

namespace {

struct FamilyEntry {
	const char *name;
	apriltag_family_t *(*create)();
	void (*destroy)(apriltag_family_t *);
};

const FamilyEntry kFamilies[] = {
	{"tag36h11", tag36h11_create, tag36h11_destroy},
	{"tag25h9", tag25h9_create, tag25h9_destroy},
	{"tag16h5", tag16h5_create, tag16h5_destroy},
	{"tag36h10", tag36h10_create, tag36h10_destroy},
	{"tagStandard41h12", tagStandard41h12_create, tagStandard41h12_destroy},
	{"tagStandard52h13", tagStandard52h13_create, tagStandard52h13_destroy},
	{"tagCircle21h7", tagCircle21h7_create, tagCircle21h7_destroy},
	{"tagCircle49h12", tagCircle49h12_create, tagCircle49h12_destroy},
	{"tagCustom48h12", tagCustom48h12_create, tagCustom48h12_destroy},
};

// The library's corners wrap counter-clockwise in the image starting at the tag's bottom-left
// as printed (apriltag_to_image's last row); ours start at its top-left and go clockwise, as
// OpenCV's ArUco corners do.  Its pixel centres are at half-integers (AprilRobotics/apriltag
// issues 121 and 345): corners are moved by half a pixel to OpenCV's convention.
constexpr int kFromLibrary[4] = {3, 2, 1, 0};

} // namespace

struct AprilTagMarkers::Impl {
	AprilTagParams p;
	const FamilyEntry *entry = nullptr;
	apriltag_family_t *fam = nullptr;
	apriltag_detector_t *td = nullptr;
	// The family's cell layout: the black-border square spans cells [off, off + border) of a
	// total x total grid.
	int total = 0, border = 0, off = 0;

	~Impl()
	{
		if (td)
			apriltag_detector_destroy(td);
		if (fam)
			entry->destroy(fam);
	}

	// The tag's cells as printed (255 white, 0 black), total x total: the layout of the
	// library's apriltag_to_image, built here because the library does not export the function
	// that frees that image.  A white ring one cell inside the black border (outside it for a
	// reversed border), the code's 1 bits white at (bit_x, bit_y) from the border's corner, MSB
	// first.  Unit-tested against apriltag_to_image.
	cv::Mat template_of(int id) const
	{
		cv::Mat t(total, total, CV_8UC1, cv::Scalar(0));
		const int ww = border + (fam->reversed_border ? 0 : 2), ws = (total - ww) / 2;
		cv::rectangle(t, cv::Rect(ws, ws, ww, ww), cv::Scalar(255), 1);
		const uint64_t code = fam->codes[id];
		for (uint32_t i = 0; i < fam->nbits; i++)
			if (code & (uint64_t(1) << (fam->nbits - i - 1)))
				t.at<uint8_t>((int)fam->bit_y[i] + off, (int)fam->bit_x[i] + off) = 255;
		return t;
	}
};

AprilTagMarkers::AprilTagMarkers(const AprilTagParams &p) : impl_(new Impl)
{
	impl_->p = p;
	for (const auto &f : kFamilies)
		if (p.family == f.name)
			impl_->entry = &f;
	if (!impl_->entry)
		throw std::invalid_argument("unknown AprilTag family '" + p.family + "' (known: " + known_families() + ")");
	impl_->fam = impl_->entry->create();
	impl_->total = impl_->fam->total_width;
	impl_->border = impl_->fam->width_at_border;
	impl_->off = (impl_->total - impl_->border) / 2;
	apriltag_detector_t *td = impl_->td = apriltag_detector_create();
	apriltag_detector_add_family_bits(td, impl_->fam, std::clamp(p.max_hamming, 0, 3));
	td->quad_decimate = std::max(1.0f, p.quad_decimate);
	td->quad_sigma = p.quad_sigma;
	td->refine_edges = p.refine_edges;
	td->decode_sharpening = p.decode_sharpening;
	td->nthreads = std::max(1, p.nthreads);
	td->qtp.min_white_black_diff = p.min_white_black_diff;
	td->qtp.min_cluster_pixels = p.min_cluster_pixels;
	td->qtp.max_nmaxima = p.max_nmaxima;
}

AprilTagMarkers::~AprilTagMarkers() = default;

int AprilTagMarkers::size() const { return (int)impl_->fam->ncodes; }
const std::string &AprilTagMarkers::family() const { return impl_->p.family; }

const char *AprilTagMarkers::known_families()
{
	return "tag36h11 tag25h9 tag16h5 tag36h10 tagStandard41h12 tagStandard52h13 tagCircle21h7 tagCircle49h12 "
	       "tagCustom48h12";
}

std::vector<AprilTagDetection> AprilTagMarkers::detect(const cv::Mat &image) const
{
	std::vector<AprilTagDetection> out;
	cv::Mat grey;
	if (!marker_input_grey(image, grey))
		return out;
	image_u8_t im = {grey.cols, grey.rows, (int32_t)grey.step[0], grey.data};
	zarray_t *dets = apriltag_detector_detect(impl_->td, &im);
	const Impl &I = *impl_;
	const int px = 8, side = I.total * px;
	for (int k = 0; k < zarray_size(dets); k++) {
		apriltag_detection_t *det;
		zarray_get(dets, k, &det);
		AprilTagDetection d;
		d.id = det->id;
		d.bit_errors = det->hamming;
		d.decision_margin = det->decision_margin;
		// The library puts pixel centres at (0.5, 0.5), OpenCV (and every Marker) at integers.
		for (int i = 0; i < 4; i++)
			d.corners[i] = cv::Point2f((float)det->p[kFromLibrary[i]][0] - 0.5f, (float)det->p[kFromLibrary[i]][1] - 0.5f);
		double per = 0;
		for (int i = 0; i < 4; i++)
			per += cv::norm(d.corners[i] - d.corners[(i + 1) % 4]);
		d.side_px = per / 4;
		// Contrast: the tag warped onto its cell grid, the mean of the cells printed white
		// minus the mean of those printed black (the centre half of each cell).
		const float a = (float)(I.off * px), b = (float)((I.off + I.border) * px);
		std::array<cv::Point2f, 4> dst = {cv::Point2f(a, a), cv::Point2f(b, a), cv::Point2f(b, b), cv::Point2f(a, b)};
		cv::Mat h = cv::getPerspectiveTransform(d.corners.data(), dst.data()), warped;
		cv::warpPerspective(grey, warped, h, cv::Size(side, side), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
		cv::Mat t = I.template_of(d.id);
		double w = 0, bl = 0;
		int nw = 0, nb = 0;
		for (int y = 0; y < I.total; y++)
			for (int x = 0; x < I.total; x++) {
				double m = cv::mean(warped(cv::Rect(x * px + px / 4, y * px + px / 4, px / 2, px / 2)))[0];
				if (t.at<uint8_t>(y, x) > 127)
					w += m, nw++;
				else
					bl += m, nb++;
			}
		d.edge_contrast = nw && nb ? w / nw - bl / nb : 0;
		if (d.bit_errors > I.p.max_bit_errors || d.edge_contrast < I.p.min_edge_contrast)
			continue;
		d.quality = square_marker_quality(d.bit_errors, d.side_px, d.edge_contrast, I.p.full_contrast);
		out.push_back(d);
	}
	apriltag_detections_destroy(dets);
	std::sort(out.begin(), out.end(), [](const AprilTagDetection &x, const AprilTagDetection &y) { return x.id < y.id; });
	return out;
}

cv::Mat AprilTagMarkers::render(int id, int side_px) const
{
	if (id < 0 || id >= size() || side_px <= 0)
		return {};
	cv::Mat t = impl_->template_of(id);
	// A family whose outer ring holds data (tagStandard*, tagCircle*) gets one more white cell.
	bool outer_white = true;
	for (int i = 0; i < t.cols; i++)
		outer_white = outer_white && t.at<uint8_t>(0, i) > 127 && t.at<uint8_t>(t.rows - 1, i) > 127 &&
			      t.at<uint8_t>(i, 0) > 127 && t.at<uint8_t>(i, t.cols - 1) > 127;
	if (!outer_white)
		cv::copyMakeBorder(t, t, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(255));
	const int cell = std::max(1, side_px / t.cols);
	cv::Mat out;
	cv::resize(t, out, cv::Size(t.cols * cell, t.rows * cell), 0, 0, cv::INTER_NEAREST);
	return out;
}

} // namespace db::vision
