// SPDX-License-Identifier: Apache-2.0
//
// Records the rendered camera for offline evaluation: the frames as a video (Motion-JPEG in
// .avi, through cv::VideoWriter) and their ground truth as a text file, one line per frame in
// the same order.  The text format is described in the file's own header ('#' lines), written by
// open(); in short:
//
//   frame=N t_us=T diver=V,X,Y,W,H,XW,YW,ZW,XC,YC,ZC,D,KICK markers=K [marker=DICT,ID,V,X0,Y0,
//   X1,Y1,X2,Y2,X3,Y3,D]... targets=M [target=NAME,V,X,Y,W,H,XW,YW,ZW,XC,YC,ZC,D]...
//
// (render.h: FrameTruth for the meaning of every value; V is 0/1.)
#ifndef DB_SIM_RECORDER_H
#define DB_SIM_RECORDER_H

#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "camera.h"
#include "render.h"

namespace db::sim {

class FrameRecorder
{
      public:
	FrameRecorder();
	~FrameRecorder(); // closes
	FrameRecorder(const FrameRecorder &) = delete;
	FrameRecorder &operator=(const FrameRecorder &) = delete;

	// Create (truncate) both files for frames of cam's size at cam.fps.  false with err set
	// ("path: why") when either cannot be created; nothing stays open then.
	bool open(const std::string &video_path, const std::string &truth_path,
		  const CameraModel &cam, std::string &err);
	// Append one frame (CV_8UC3, the camera's size) and its truth line.  Ignored when not open;
	// a frame of another size is resized (and its truth written unchanged).
	void write(const cv::Mat &frame, const FrameTruth &truth);
	// Flush and close both files (safe to call twice).
	void close();
	bool is_open() const;
	uint64_t frames() const; // written since open()

	// The truth line write() puts in the file for truth (no newline): tests, tools.
	static std::string truth_line(const FrameTruth &truth);

      private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

} // namespace db::sim
#endif
