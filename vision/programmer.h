// SPDX-License-Identifier: Apache-2.0
//
// The diver programs the robot (docs/dialog.md "On the robot"): the cards the token pipeline
// accepts go through the dialog (vision/dialog.h), whose accepted programs the executive runs
// (vision/executive.h), saving pictures and movies in a mission folder (vision/media_store.h).
// This is the glue the vision stack's loops (vision/main.cpp, mission and camera mode) share: one
// object, fed tokens, frames and telemetry, saying what to send.
//
// Time is an input (t_s, the loop's clock); no I/O but the media store's files and the model files
// read at create().
#ifndef DB_VISION_PROGRAMMER_H
#define DB_VISION_PROGRAMMER_H

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "dialog.h"
#include "executive.h"
#include "follow.h"
#include "media_store.h"
#include "tokens.h"

namespace db::vision {

struct ProgrammerConfig {
	std::string corpus = "config/robochat-corpus.txt"; // the language model's programs
	std::string dialog_config = "config/dialog.ini";    // [tasksim] [assessor.*] [decision]; "" = defaults
	MarkerFamily family = MarkerFamily::AprilTag;      // whose flipbook order the card confusions follow
	MediaStoreParams media;                             // media.root: where mission folders go
	ExecParams exec;
	// TUNETRACKER and FOLLOW: the tracker and the visual servo (config/servo.ini through
	// follow_config_load; the executive's follow_lost_s is the servo's give_up_s).
	FollowParams follow;
	DialogParams dialog; // its cost part is replaced by dialog_config's when that is given
	// The language model's training.  Π and A are counted from the corpus and B is the cards'
	// confusion model, so Baum-Welch only polishes: a few iterations keep the start-up short.
	CorpusTrainParams training = [] {
		CorpusTrainParams t;
		t.baum_welch.max_iterations = 5; // tunable: start-up time (~0.3 s per iteration, 52 cards)
		return t;
	}();
};

class Programmer {
public:
	// Train the dialog's model on the corpus for the card input (about 1 s) and set up the
	// executive and the tracker.  nullptr with err (naming the file and line) on a bad corpus or
	// config, or an unknown tracker.
	static std::unique_ptr<Programmer> create(const ProgrammerConfig &cfg, const TokenMap &tokens,
						  std::string &err);
	~Programmer();
	Programmer(const Programmer &) = delete;
	Programmer &operator=(const Programmer &) = delete;

	// A token the debouncer accepted at t_s, with its reading's quality.  The event says what to
	// show (say, on the control stack's console and OLED; console, on ours).
	DialogEvent on_token(const std::string &token, double quality, double t_s);
	// A camera frame: pictures and movies are cut from these, and the tracker tunes and tracks on
	// them (FollowTracker::on_frame; a few ms at the default half scale).
	void on_frame(const cv::Mat &bgr, double t_s);
	// Advance the executive; out: what to send (ExecOutput's order).  Call on every loop pass.
	void step(double t_s, const RobotView &robot, ExecOutput &out);

	// A program runs (the mission's own commands must wait).
	bool running() const;
	// Programs that came to an end (done, interrupted or failed) since the start, and how the
	// last one ended: ok when it ran to its end or the diver stopped it with a card; not after a
	// failsafe, a lost link or a refusal (then why).
	uint32_t programs_ended() const { return ended_; }
	bool last_ok() const { return last_ok_; }
	const std::string &last_end() const { return last_end_; }
	const Executive &executive() const;
	const MediaStore &media() const;
	const FollowTracker &follower() const;

private:
	Programmer();
	struct Impl;
	std::unique_ptr<Impl> impl_;
	void ended(bool ok, const std::string &why);
	uint32_t ended_ = 0;
	bool last_ok_ = true;
	bool stopped_by_card_ = false;
	std::string last_end_;
};

} // namespace db::vision

#endif
