// SPDX-License-Identifier: Apache-2.0
#include "recorder.h"

#include <cstdio>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace db::sim {

namespace {

// clang-format off
const char kHeader[] =
	"# divebuddy camera ground truth, format 1 (sim/recorder.h)\n"
	"# One line per video frame, in the video's order; fields are separated by one space:\n"
	"#   frame=N t_us=T  frame number, counting from 1 (the number in the frame ring, the vision\n"
	"#       stack's VSTEP and divebuddy-framegrab's file names); time of the middle of the exposure, us\n"
	"#   diver=V,X,Y,W,H,XW,YW,ZW,XC,YC,ZC,D,KICK\n"
	"#       V: 1 if the diver is in view; X,Y,W,H: tight box of the drawn diver (body,\n"
	"#       head, tank, arms, legs, fins, the card in hand) inside the image, px;\n"
	"#       XW,YW,ZW: the chest in the world (x forward, y left, z up, m); XC,YC,ZC: the same\n"
	"#       in the camera frame (x right, y down, z ahead, m); D: distance, m; KICK: Hz\n"
	"#   markers=K  then K fields  marker=DICT,ID,V,X0,Y0,X1,Y1,X2,Y2,X3,Y3,D\n"
	"#       aruco dictionary and id; V: visible (facing the camera, inside the image, not\n"
	"#       covered by the diver); corners TL,TR,BR,BL of the marker as drawn (the order\n"
	"#       aruco's detector returns), px; D: distance to the marker's centre, m\n"
	"#   targets=M  then M fields  target=NAME,V,X,Y,W,H,XW,YW,ZW,XC,YC,ZC,D\n"
	"#       as the diver's, for the target's centre\n"
	"# Pixel coordinates: the centre of the top-left pixel is (0, 0), the image spans -0.5 ..\n"
	"# width - 0.5 (OpenCV's calibration convention).  Spaces and commas in names become '_'.\n";
// clang-format on

std::string clean(const std::string &s)
{
	std::string o = s.empty() ? "_" : s;
	for (char &c : o)
		if (c == ' ' || c == ',' || c == '=' || c == '\t' || c == '\n')
			c = '_';
	return o;
}

void put_box(std::string &o, const BoxTruth &b)
{
	char buf[320];
	std::snprintf(buf, sizeof buf, "%d,%.3f,%.3f,%.3f,%.3f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f",
		      b.visible ? 1 : 0, b.x_px, b.y_px, b.w_px, b.h_px, b.pos_world_m[0],
		      b.pos_world_m[1], b.pos_world_m[2], b.pos_cam_m[0], b.pos_cam_m[1],
		      b.pos_cam_m[2], b.distance_m);
	o += buf;
}

} // namespace

struct FrameRecorder::Impl {
	cv::VideoWriter video;
	std::FILE *truth = nullptr;
	cv::Size size;
	cv::Mat resized;
	uint64_t frames = 0;
};

FrameRecorder::FrameRecorder() : impl_(std::make_unique<Impl>()) {}

FrameRecorder::~FrameRecorder()
{
	close();
}

bool FrameRecorder::open(const std::string &video_path, const std::string &truth_path,
			 const CameraModel &cam, std::string &err)
{
	close();
	impl_->size = cv::Size(cam.width, cam.height);
	impl_->frames = 0;
	if (!impl_->video.open(video_path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), cam.fps,
			       impl_->size, true)) {
		err = video_path +
		      ": cannot create the video (Motion-JPEG .avi through OpenCV's videoio)";
		return false;
	}
	impl_->truth = std::fopen(truth_path.c_str(), "w");
	if (!impl_->truth) {
		impl_->video.release();
		err = truth_path + ": cannot create the ground-truth file";
		return false;
	}
	std::fputs(kHeader, impl_->truth);
	std::fprintf(
	    impl_->truth,
	    "# camera name=%s width=%d height=%d fx=%.6g fy=%.6g cx=%.6g cy=%.6g fps=%.6g\n",
	    clean(cam.name).c_str(), cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy,
	    cam.fps);
	return true;
}

std::string FrameRecorder::truth_line(const FrameTruth &t)
{
	std::string o;
	char buf[160];
	std::snprintf(buf, sizeof buf, "frame=%llu t_us=%llu diver=", (unsigned long long)t.frame,
		      (unsigned long long)t.t_us);
	o += buf;
	put_box(o, t.diver);
	std::snprintf(buf, sizeof buf, ",%.3f markers=%zu", t.diver_kick_hz, t.markers.size());
	o += buf;
	for (const MarkerTruth &m : t.markers) {
		o += " marker=" + clean(m.dictionary);
		std::snprintf(buf, sizeof buf, ",%d,%d", m.id, m.visible ? 1 : 0);
		o += buf;
		for (int i = 0; i < 4; i++) {
			std::snprintf(buf, sizeof buf, ",%.3f,%.3f", m.corners_px[i][0],
				      m.corners_px[i][1]);
			o += buf;
		}
		std::snprintf(buf, sizeof buf, ",%.4f", m.distance_m);
		o += buf;
	}
	std::snprintf(buf, sizeof buf, " targets=%zu", t.targets.size());
	o += buf;
	for (const BoxTruth &b : t.targets) {
		o += " target=" + clean(b.name) + ",";
		put_box(o, b);
	}
	return o;
}

void FrameRecorder::write(const cv::Mat &frame, const FrameTruth &truth)
{
	if (!impl_->truth)
		return;
	if (frame.size() == impl_->size && frame.type() == CV_8UC3) {
		impl_->video.write(frame);
	} else {
		cv::resize(frame, impl_->resized, impl_->size);
		if (impl_->resized.type() != CV_8UC3)
			cv::cvtColor(impl_->resized, impl_->resized, cv::COLOR_GRAY2BGR);
		impl_->video.write(impl_->resized);
	}
	const std::string line = truth_line(truth);
	std::fputs(line.c_str(), impl_->truth);
	std::fputc('\n', impl_->truth);
	impl_->frames++;
}

void FrameRecorder::close()
{
	if (!impl_)
		return;
	if (impl_->video.isOpened())
		impl_->video.release();
	if (impl_->truth) {
		std::fclose(impl_->truth);
		impl_->truth = nullptr;
	}
}

bool FrameRecorder::is_open() const
{
	return impl_->truth != nullptr;
}

uint64_t FrameRecorder::frames() const
{
	return impl_->frames;
}

} // namespace db::sim
