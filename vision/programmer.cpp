// SPDX-License-Identifier: Apache-2.0
//
// Tokens -> dialog -> executive (vision/programmer.h).
#include "programmer.h"

#include <algorithm>

namespace db::vision {

struct Programmer::Impl {
	std::unique_ptr<MarkerInput> input;
	std::unique_ptr<DialogEngine> engine;
	std::unique_ptr<DialogSession> session;
	std::unique_ptr<MediaStore> media;
	std::unique_ptr<FollowTracker> tracker;
	std::unique_ptr<Executive> exec;
	bool was_running = false;
};

Programmer::Programmer() : impl_(std::make_unique<Impl>()) {}
Programmer::~Programmer() = default;

std::unique_ptr<Programmer> Programmer::create(const ProgrammerConfig &cfg, const TokenMap &tokens, std::string &err)
{
	std::unique_ptr<Programmer> p(new Programmer());
	Impl &m = *p->impl_;
	MarkerInputParams mp;
	if (marker_flipbook_order(tokens, cfg.family, mp.card_order, err) < 0) {
		err = "dialog: the cards' order: " + err;
		return nullptr;
	}
	m.input = std::make_unique<MarkerInput>(mp);
	Hmm hmm;
	TrainReport rep;
	if (!hmm_train_from_corpus(cfg.corpus, *m.input, cfg.training, hmm, rep, err)) {
		err = "dialog: " + err;
		return nullptr;
	}
	DialogParams dp = cfg.dialog;
	if (!cfg.dialog_config.empty() && !dialog_cost_config_load(cfg.dialog_config, dp.cost, err))
		return nullptr;
	m.engine = std::make_unique<DialogEngine>(hmm, dp);
	m.session = std::make_unique<DialogSession>(*m.engine, m.input.get());
	m.media = std::make_unique<MediaStore>(cfg.media);
	FollowParams fp = cfg.follow;
	fp.servo.give_up_s = cfg.exec.follow_lost_s; // one clock for giving up
	fp.servo.search_s = std::min(fp.servo.search_s, std::max(0.0, fp.servo.give_up_s - fp.servo.hold_s));
	m.tracker = FollowTracker::create(fp, err);
	if (!m.tracker) {
		err = "follow: " + err;
		return nullptr;
	}
	m.exec = std::make_unique<Executive>(cfg.exec, m.media.get(), m.tracker.get());
	return p;
}

DialogEvent Programmer::on_token(const std::string &token, double quality, double t_s)
{
	Impl &m = *impl_;
	m.session->set_running(m.exec->running());
	DialogEvent ev = m.session->feed(token, quality);
	if (ev.kind == DialogEventKind::Stop) {
		Token tk;
		const bool reset = robochat_lex(token, tk) && tk.kind == TokenKind::Reset;
		stopped_by_card_ = m.exec->interrupt(reset ? Interrupt::ResetCard : Interrupt::StopCard, token, t_s);
	} else if (ev.kind == DialogEventKind::Run) {
		std::string why;
		stopped_by_card_ = false;
		if (!m.exec->start(ev.commands, ev.tokens, t_s, &why)) {
			ev.kind = DialogEventKind::Error;
			ev.say_kind = SayKind::Info;
			ev.say = ("cannot run: " + why).substr(0, kSayTextMax);
			ev.console = "the program cannot start: " + why;
		} else if (!m.exec->running()) {
			ended(m.exec->state() == ExecState::Done, m.exec->message()); // nothing to run (0 REPEAT ...)
		}
	}
	return ev;
}

void Programmer::ended(bool ok, const std::string &why)
{
	ended_++;
	last_ok_ = ok;
	last_end_ = why;
}

void Programmer::on_frame(const cv::Mat &bgr, double t_s)
{
	impl_->media->on_frame(bgr, t_s);
	impl_->tracker->on_frame(bgr, t_s);
}

void Programmer::step(double t_s, const RobotView &robot, ExecOutput &out)
{
	Impl &m = *impl_;
	m.exec->step(t_s, robot, out);
	const bool running = m.exec->running();
	if (m.was_running && !running)
		ended(m.exec->state() == ExecState::Done || stopped_by_card_, m.exec->message());
	m.was_running = running;
	m.session->set_running(running);
	// What the robot already did, for the next decisions: a tuned tracker, a GPS fix it still
	// holds at the surface.
	const bool fixed = robot.gps_fix_type >= 3 && robot.have_depth && robot.depth_m < 0.5;
	m.session->set_start(m.tracker->tuned(), fixed);
}

bool Programmer::running() const { return impl_->exec->running(); }
const Executive &Programmer::executive() const { return *impl_->exec; }
const MediaStore &Programmer::media() const { return *impl_->media; }
const FollowTracker &Programmer::follower() const { return *impl_->tracker; }

} // namespace db::vision
