// SPDX-License-Identifier: Apache-2.0
//
// divebuddy-vision's camera mode end to end: rendered card frames (ArUco cards from vision/ on a
// white canvas, moved a little, blurred and noisy, some noise-only frames) as a PNG sequence
// through --camera images:..., the tokens it accepts, alone (--no-link) and against a running
// control stack (--backend host), whose console and OLED must acknowledge each one.  Then bad
// input: missing sources, an unreadable image in the sequence, bad config keys and flags, --show
// without a display, --record.  Run from the repository root (config/ is read).
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <netinet/in.h>
#include <random>
#include <sstream>
#include <string>
#include <sys/socket.h>
#include <thread>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <poll.h>

#include "../../firmware/oled.h"
#include "../../vision/fiducials.h"
#include "db_frame_ring.h"
#include "db_mav.h"
#include "hal_display.h"
#include "test_proc.h"

namespace {

using dbtest::bin;
using dbtest::run;
using db::vision::MarkerFamily;

constexpr int kW = 480, kH = 360;
constexpr int kCardA = 12, kCardB = 13; // config/tokens.ini [aruco]: PLUS, MINUS

// What each frame shows: a card id, or -1 for none; noisy: heavy noise and clutter.
struct Shot {
	int card;
	bool noisy;
};

// The sequence of the brief: card A held up for 8 frames, nothing for 6 (three of them noise and
// clutter), card A again for 8, card B for 8, and two empty frames at the end.
std::vector<Shot> sequence()
{
	std::vector<Shot> s;
	for (int i = 0; i < 8; i++)
		s.push_back({kCardA, false});
	for (int i = 0; i < 6; i++)
		s.push_back({-1, i % 2 == 1});
	for (int i = 0; i < 8; i++)
		s.push_back({kCardA, false});
	for (int i = 0; i < 8; i++)
		s.push_back({kCardB, false});
	s.push_back({-1, false});
	s.push_back({-1, true});
	return s;
}

// One frame: a white canvas (a little uneven, like a slate), the card held somewhere near the
// middle and drifting, blur sigma 0.8 px, Gaussian noise sigma 4 grey levels (noisy: 30, with
// dark rectangles and circles).
cv::Mat render_frame(const db::vision::Fiducials &f, const Shot &s, int k, std::mt19937 &rng)
{
	cv::Mat img(kH, kW, CV_8UC3, cv::Scalar(235, 238, 240));
	cv::rectangle(img, {0, kH - 60}, {kW, kH}, cv::Scalar(200, 205, 210), cv::FILLED);
	if (s.card >= 0) {
		cv::Mat card = f.render(MarkerFamily::Aruco, s.card, 140);
		if (card.channels() == 1)
			cv::cvtColor(card, card, cv::COLOR_GRAY2BGR);
		const int x = 150 + (k * 7) % 40, y = 90 + (k * 5) % 30; // a hand is never still
		card.copyTo(img(cv::Rect(x, y, card.cols, card.rows)));
	}
	if (s.noisy) {
		std::uniform_int_distribution<int> px(0, kW - 1), py(0, kH - 1), sz(10, 80);
		for (int i = 0; i < 12; i++) {
			cv::Point p(px(rng), py(rng));
			if (i % 2)
				cv::rectangle(img, p, p + cv::Point(sz(rng), sz(rng)), cv::Scalar::all(20 + 10 * i), cv::FILLED);
			else
				cv::circle(img, p, sz(rng) / 2, cv::Scalar::all(30), 3);
		}
	}
	cv::GaussianBlur(img, img, cv::Size(0, 0), 0.8);
	cv::Mat noise(img.size(), CV_16SC3);
	cv::randn(noise, 0, s.noisy ? 30 : 4);
	cv::Mat out;
	img.convertTo(out, CV_16SC3);
	out += noise;
	out.convertTo(out, CV_8UC3);
	return out;
}

// Write the sequence as DIR/frame-NNN.png; with a garbage file and a 4 x 4 image among the good
// ones when asked.
// Returns the number of good frames written.
int write_sequence(const dbtest::TempDir &dir, bool with_unreadable)
{
	db::vision::FiducialConfig fc;
	fc.use_apriltag = fc.use_fourier = false;
	db::vision::Fiducials f(fc);
	std::mt19937 rng(6);
	const std::vector<Shot> shots = sequence();
	int n = 0;
	for (size_t k = 0; k < shots.size(); k++) {
		char name[32];
		std::snprintf(name, sizeof name, "frame-%03zu.png", 2 * k);
		EXPECT_TRUE(cv::imwrite(dir.file(name), render_frame(f, shots[k], (int)k, rng))) << name;
		n++;
		if (with_unreadable && k == 3) {
			// Between two frames of card A's first showing: the source skips it, the card
			// is still one showing.
			std::snprintf(name, sizeof name, "frame-%03zu.png", 2 * k + 1);
			std::ofstream(dir.file(name)) << "this is not a PNG\n";
		}
		if (with_unreadable && k == 20) {
			// A frame no card fits in (the source delivers it; the pipeline skips it).
			std::snprintf(name, sizeof name, "frame-%03zu.png", 2 * k + 1);
			EXPECT_TRUE(cv::imwrite(dir.file(name), cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(128))));
		}
	}
	return n;
}

// The "token: NAME (...)" lines of the vision stack's stdout.
std::vector<std::string> tokens_of(const std::string &out)
{
	std::vector<std::string> v;
	std::istringstream in(out);
	std::string line;
	while (std::getline(in, line))
		if (line.rfind("token: ", 0) == 0)
			v.push_back(line.substr(7, line.find(' ', 7) - 7));
	return v;
}

std::string joined(const std::vector<std::string> &v)
{
	std::string s;
	for (const auto &t : v)
		s += (s.empty() ? "" : " ") + t;
	return s;
}

const std::vector<std::string> kExpected = {"PLUS", "PLUS", "MINUS"};

TEST(VisionTokens, ImageSequenceWithoutLinkAcceptsExactlyTheShownCardsInOrder)
{
	dbtest::TempDir d;
	const int frames = write_sequence(d, false);
	auto t0 = std::chrono::steady_clock::now();
	auto r = run({bin("divebuddy-vision"), "--camera", "images:" + d.path + "/*.png", "--no-link"});
	double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
	ASSERT_EQ(r.status, 0) << r.out << r.err;
	EXPECT_EQ(joined(tokens_of(r.out)), joined(kExpected)) << "stdout:\n" << r.out << "stderr:\n" << r.err;
	// The line names the marker and its quality.
	EXPECT_NE(r.out.find("token: PLUS (aruco 12, quality "), std::string::npos) << r.out;
	EXPECT_NE(r.out.find("token: MINUS (aruco 13, quality "), std::string::npos) << r.out;
	// Each token line names its quality; the dialog's answers follow on lines of their own.
	std::istringstream in(r.out);
	std::string line;
	while (std::getline(in, line)) {
		if (line.rfind("token: ", 0) != 0) {
			EXPECT_EQ(line.rfind("dialog: ", 0), 0u) << line;
			continue;
		}
		double quality = -1;
		ASSERT_EQ(std::sscanf(line.c_str() + line.find("quality ") + 8, "%lf", &quality), 1) << line;
		EXPECT_GT(quality, 0.5) << "a clean 140 px card: " << line;
		EXPECT_LE(quality, 1.0) << line;
	}
	EXPECT_NE(r.err.find(std::to_string(frames) + " frames looked at, 0 unusable, 0 skipped by the source"),
		  std::string::npos)
		<< r.err;
	EXPECT_NE(r.err.find("3 tokens accepted"), std::string::npos) << r.err;
	std::printf("[   info   ] %d frames, all three families, %.2f s\n", frames, wall_s);

	// The same from a config file, and the command line overriding it: with stable_frames = 9
	// no showing of 8 frames counts, unless --stable-frames says 5 again.
	const std::string ini = d.file("vision.ini");
	std::ofstream(ini) << "[camera]\nsource = images:" << d.path << "/*.png\n[fiducials]\nfamilies = aruco\n"
			   << "[tokens]\nmap = config/tokens.ini\nstable_frames = 9\ngone_frames = 5\n";
	r = run({bin("divebuddy-vision"), "--config", ini});
	ASSERT_EQ(r.status, 0) << r.err;
	EXPECT_EQ(joined(tokens_of(r.out)), "") << r.out;
	r = run({bin("divebuddy-vision"), "--config", ini, "--stable-frames", "5"});
	ASSERT_EQ(r.status, 0) << r.err;
	EXPECT_EQ(joined(tokens_of(r.out)), joined(kExpected)) << r.out << r.err;
	// A gap of 6 frames is not enough when a card must be gone for 7 to count again.
	r = run({bin("divebuddy-vision"), "--config", ini, "--stable-frames", "5", "--gone-frames", "7"});
	ASSERT_EQ(r.status, 0) << r.err;
	EXPECT_EQ(joined(tokens_of(r.out)), "PLUS MINUS") << r.out << r.err;
}

// Two different UDP ports free right now (the kernel's choice, both held until both are known),
// for child processes to bind.
bool free_udp_ports(uint16_t &a, uint16_t &b)
{
	int fd[2] = {socket(AF_INET, SOCK_DGRAM, 0), socket(AF_INET, SOCK_DGRAM, 0)};
	uint16_t port[2] = {0, 0};
	for (int i = 0; i < 2; i++) {
		sockaddr_in in{};
		in.sin_family = AF_INET;
		in.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
		socklen_t len = sizeof in;
		if (fd[i] >= 0 && !bind(fd[i], (sockaddr *)&in, sizeof in) && !getsockname(fd[i], (sockaddr *)&in, &len))
			port[i] = ntohs(in.sin_port);
	}
	for (int i = 0; i < 2; i++)
		if (fd[i] >= 0)
			close(fd[i]);
	a = port[0];
	b = port[1];
	return a && b && a != b;
}

bool wait_for(const std::string &path, const std::string &what, int count, double timeout_s)
{
	auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
	while (std::chrono::steady_clock::now() < until) {
		std::string s = dbtest::slurp(path);
		int n = 0;
		for (size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1))
			n++;
		if (n >= count)
			return true;
		std::this_thread::sleep_for(std::chrono::milliseconds(20));
	}
	return false;
}

// The control stack's console lines that acknowledge a token ("   1.234 TOKEN   PLUS"), in order.
std::vector<std::string> acknowledged(const std::string &console)
{
	std::vector<std::string> v;
	std::istringstream in(console);
	std::string line;
	while (std::getline(in, line)) {
		size_t p = line.find(" TOKEN ");
		if (p != std::string::npos)
			v.push_back(line.substr(line.find_first_not_of(' ', p + 7)));
	}
	return v;
}

TEST(VisionTokens, AControlStackAcknowledgesEachTokenOnItsConsoleAndOled)
{
	dbtest::TempDir d, seq;
	write_sequence(seq, false);
	const std::string key = d.file("key");
	ASSERT_EQ(run({bin("divebuddy-keygen"), key}).status, 0);
	uint16_t control_port, vision_port;
	ASSERT_TRUE(free_udp_ports(control_port, vision_port));
	const std::string oled = d.file("oled.png");
	pid_t control = dbtest::start({bin("divebuddy-control"), "--backend", "host", "--key", key, "--udp-port",
				       "127.0.0.1:" + std::to_string(control_port), "--udp-peer",
				       "127.0.0.1:" + std::to_string(vision_port), "--oled-png", oled},
				      d.file("control.out"), d.file("control.err"));
	ASSERT_GT(control, 0);
	// Its start-up line comes after the UDP port is bound.
	if (!wait_for(d.file("control.err"), "host backend", 1, 10)) {
		kill(control, SIGKILL);
		dbtest::wait_exit(control);
		FAIL() << "divebuddy-control did not start:\n" << dbtest::slurp(d.file("control.err"));
	}
	// --no-dialog: the acknowledgements alone (PLUS PLUS MINUS is no program; the dialog's answers
	// to cards are tested with programs in DiverProgramsTheRobot...).
	auto r = run({bin("divebuddy-vision"), "--camera", "images:" + seq.path + "/*.png", "--families", "aruco",
		      "--target", "127.0.0.1:" + std::to_string(control_port), "--port", std::to_string(vision_port),
		      "--key", key, "--no-dialog"});
	EXPECT_EQ(r.status, 0) << r.out << r.err;
	EXPECT_EQ(joined(tokens_of(r.out)), joined(kExpected)) << r.out << r.err;
	EXPECT_NE(r.err.find("tokens to the control stack at 127.0.0.1:" + std::to_string(control_port)), std::string::npos)
		<< r.err;
	// The acknowledgements, then one more OLED redraw (5 Hz) before the frame is saved.
	bool acked = wait_for(d.file("control.out"), " TOKEN ", 3, 5);
	std::this_thread::sleep_for(std::chrono::milliseconds(400));
	kill(control, SIGTERM);
	EXPECT_EQ(dbtest::wait_exit(control), 0) << dbtest::slurp(d.file("control.err"));
	const std::string console = dbtest::slurp(d.file("control.out"));
	EXPECT_TRUE(acked) << "console:\n" << console;
	EXPECT_EQ(joined(acknowledged(console)), joined(kExpected)) << "console:\n" << console;
	const std::string cerr = dbtest::slurp(d.file("control.err"));
	EXPECT_NE(cerr.find("operator lines from the vision stack: 3 shown, 0 refused"), std::string::npos) << cerr;

	// The OLED: its token stream row (the bottom one, without a prompt) reads "> PLUS PLUS MINUS".
	cv::Mat png = cv::imread(oled, cv::IMREAD_GRAYSCALE);
	ASSERT_EQ(png.cols, HAL_DISPLAY_WIDTH * 4) << oled;
	ASSERT_EQ(png.rows, HAL_DISPLAY_HEIGHT * 4) << oled;
	uint8_t want[HAL_DISPLAY_FB_BYTES];
	oled_clear(want);
	oled_text(want, 0, OLED_ROWS - 1, "> PLUS PLUS MINUS");
	int wrong = 0, lit = 0;
	for (int y = (OLED_ROWS - 1) * OLED_CELL_H; y < HAL_DISPLAY_HEIGHT; y++)
		for (int x = 0; x < HAL_DISPLAY_WIDTH; x++) {
			bool on = png.at<uint8_t>(y * 4 + 2, x * 4 + 2) > 127;
			wrong += on != hal_fb_get(want, x, y);
			lit += on;
		}
	EXPECT_GT(lit, 50) << "the token row is drawn";
	EXPECT_EQ(wrong, 0) << "pixels of the OLED's token row that differ from '> PLUS PLUS MINUS'";
}

void collect(void *user, const mavlink_message_t *msg)
{
	static_cast<std::vector<mavlink_message_t> *>(user)->push_back(*msg);
}

// A live camera that stops delivering (the simulator's frame ring, its writer gone quiet) and
// comes back: divebuddy-vision says so, keeps its heartbeats going the whole time, reads the
// next card after it, and stops cleanly on SIGTERM.  The test is the control stack's end of the
// link: a signed MAVLink peer on a UDP port.
TEST(VisionTokens, ACameraThatGoesQuietKeepsTheLinkUpAndSigtermStopsCleanly)
{
	dbtest::TempDir d;
	const std::string key_file = d.file("key");
	ASSERT_EQ(run({bin("divebuddy-keygen"), key_file}).status, 0);
	uint8_t key[DB_MAV_KEY_BYTES];
	char kerr[DB_MAV_ERR_LEN];
	ASSERT_EQ(db_mav_key_load(key_file.c_str(), key, kerr), 0) << kerr;
	db_mav peer;
	ASSERT_EQ(db_mav_init(&peer, DB_MAV_SYSID, DB_MAV_COMPID_CONTROL, 0, key, false, 0), 0);
	int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
	ASSERT_GE(fd, 0);
	sockaddr_in in{};
	in.sin_family = AF_INET;
	in.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	socklen_t len = sizeof in;
	ASSERT_EQ(bind(fd, (sockaddr *)&in, sizeof in), 0);
	ASSERT_EQ(getsockname(fd, (sockaddr *)&in, &len), 0);

	const std::string ring_name = "/divebuddy-vt-" + std::to_string(getpid());
	db_frame_ring ring DB_FRAME_RING_CLOSED;
	char rerr[DB_FRAME_RING_ERR_LEN];
	ASSERT_EQ(db_frame_ring_create(&ring, ring_name.c_str(), kW, kH, rerr), 0) << rerr;
	db::vision::FiducialConfig fc;
	fc.use_apriltag = fc.use_fourier = false;
	db::vision::Fiducials f(fc);
	std::mt19937 rng(3);
	uint64_t frame_no = 0;

	std::vector<mavlink_message_t> got;
	auto serve = [&](double seconds, int card) { // write frames at ~30 Hz (card >= 0), read the link
		auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
		while (std::chrono::steady_clock::now() < until) {
			if (card >= 0) {
				cv::Mat img = render_frame(f, {card, false}, (int)frame_no, rng);
				uint8_t *px = db_frame_ring_begin(&ring, ++frame_no);
				for (int y = 0; y < kH; y++)
					std::memcpy(px + (size_t)y * ring.stride, img.ptr(y), (size_t)kW * 3);
				db_frame_ring_commit(&ring, frame_no, frame_no * 33333);
			}
			pollfd p{fd, POLLIN, 0};
			while (poll(&p, 1, card >= 0 ? 0 : 30) == 1) {
				uint8_t buf[2048];
				ssize_t n = recv(fd, buf, sizeof buf, 0);
				if (n > 0)
					db_mav_parse(&peer, buf, (size_t)n, 0, collect, &got);
			}
			if (card >= 0)
				std::this_thread::sleep_for(std::chrono::milliseconds(33));
		}
	};
	auto heartbeats = [&]() {
		int n = 0;
		for (const auto &m : got)
			n += m.msgid == MAVLINK_MSG_ID_HEARTBEAT && m.compid == DB_MAV_COMPID_VISION;
		return n;
	};

	serve(0.1, kCardA); // a first frame before it opens the ring
	// --no-dialog: only the tokens' acknowledgements go to the control stack (PLUS MINUS is no
	// program, and the dialog would say so).
	pid_t vision = dbtest::start({bin("divebuddy-vision"), "--camera", "sim:" + ring_name, "--families", "aruco",
				      "--target", "127.0.0.1:" + std::to_string(ntohs(in.sin_port)), "--port", "0",
				      "--key", key_file, "--no-dialog"},
				     d.file("out"), d.file("err"));
	ASSERT_GT(vision, 0);
	serve(1.5, kCardA);
	const int before = heartbeats();
	serve(3.2, -1); // the camera is gone quiet
	const int during = heartbeats() - before;
	serve(1.5, kCardB);
	kill(vision, SIGTERM);
	const int status = dbtest::wait_exit(vision);
	serve(0.1, -1);
	db_frame_ring_close(&ring);
	close(fd);

	const std::string out = dbtest::slurp(d.file("out")), err = dbtest::slurp(d.file("err"));
	EXPECT_EQ(status, 0) << err;
	EXPECT_EQ(joined(tokens_of(out)), "PLUS MINUS") << out << err;
	EXPECT_GE(during, 2) << "heartbeats while no frame came (1 Hz for 3.2 s):\n" << err;
	EXPECT_NE(err.find("no frame from sim:" + ring_name + " for 2 s"), std::string::npos) << err;
	EXPECT_NE(err.find("frames again after"), std::string::npos) << err;
	EXPECT_NE(err.find("(stopped by a signal)"), std::string::npos) << err;
	// Each token went to the control stack as DIVEBUDDY_OPERATOR_TEXT, kind TOKEN, addressed to it.
	std::vector<std::string> sent;
	for (const auto &m : got)
		if (m.msgid == MAVLINK_MSG_ID_DIVEBUDDY_OPERATOR_TEXT) {
			mavlink_divebuddy_operator_text_t ot;
			mavlink_msg_divebuddy_operator_text_decode(&m, &ot);
			EXPECT_EQ(ot.kind, DIVEBUDDY_OPERATOR_TOKEN);
			EXPECT_EQ(ot.target_system, DB_MAV_SYSID);
			EXPECT_EQ(ot.target_component, DB_MAV_COMPID_CONTROL);
			sent.emplace_back(ot.text, strnlen(ot.text, sizeof ot.text));
		}
	EXPECT_EQ(joined(sent), "PLUS MINUS");
	EXPECT_EQ(peer.stats.rx_bad_signature + peer.stats.rx_unsigned + peer.stats.rx_bad_crc, 0u);
}

TEST(VisionTokens, BadInputIsAClearErrorWithTheDocumentedExitStatus)
{
	dbtest::TempDir d;
	const std::string vision = bin("divebuddy-vision");
	struct Case {
		std::vector<std::string> args;
		int status;
		std::string in_stderr;
	};
	auto ini = [&](const std::string &name, const std::string &text) {
		std::ofstream(d.file(name)) << text;
		return d.file(name);
	};
	const std::string unknown_key = ini("k.ini", "[camera]\nsource = images:/tmp/x\n[tokens]\nstable_frame = 5\n");
	const std::string bad_value = ini("v.ini", "[tokens]\nstable_frames = many\n");
	const std::string bad_family = ini("f.ini", "[camera]\nsource = images:/tmp/x\n\n[fiducials]\nfamilies = aruco sift\n");
	const std::string bad_map = ini("m.ini", "[camera]\nsource = images:" + d.path + "\n[tokens]\nmap = /nonexistent.ini\n");
	const std::string no_source = ini("n.ini", "[tokens]\nstable_frames = 3\n");
	write_sequence(d, false);
	const std::string images = "images:" + d.path + "/*.png";
	const Case cases[] = {
		{{vision, "--camera", "images:/nonexistent/*.png"}, 2, "frame source 'images:/nonexistent/*.png': no image matches"},
		{{vision, "--camera", "file:/nonexistent.avi"}, 2, "frame source 'file:/nonexistent.avi'"},
		{{vision, "--camera", "warp:/x"}, 2, "frame source 'warp:/x'"},
		{{vision, "--config", "/nonexistent.ini"}, 2, "/nonexistent.ini"},
		{{vision, "--config", unknown_key}, 2, unknown_key + ":4: [tokens] stable_frame: unknown key"},
		{{vision, "--config", bad_value}, 2, bad_value + ":2: [tokens] stable_frames: 'many' is not an integer"},
		{{vision, "--config", bad_family}, 2, bad_family + ":5: [fiducials] families: bad marker family 'sift'"},
		{{vision, "--config", bad_map}, 2, "/nonexistent.ini"},
		{{vision, "--config", no_source}, 2, "has no [camera] source"},
		{{vision, "--camera", images, "--stable-frames", "0"}, 2, "--stable-frames '0'"},
		{{vision, "--camera", images, "--families", "sift"}, 2, "--families 'sift': bad marker family 'sift'"},
		{{vision, "--camera", images, "--no-link", "--target", "127.0.0.1:14550"}, 2, "--no-link and --target"},
		{{vision, "--camera", images, "--target", "127.0.0.1:14550"}, 2, "no MAVLink signing key"},
		{{vision, "--camera", images, "--target", "nohost"}, 2, "--target 'nohost'"},
		{{vision, "--camera", images, "--lockstep", "/tmp/x.sock"}, 2, "--lockstep"},
		{{vision, "--camera", images, "--record", "/nonexistent/dir/out.avi"}, 2, "--record /nonexistent/dir/out.avi: cannot create"},
		{{vision, "--mission", "config/missions/first-dive.mission", "--camera", images}, 2, "--mission flies a scripted mission"},
		{{vision}, 2, "give --camera SOURCE"},
	};
	for (const Case &c : cases) {
		auto r = run(c.args);
		std::string cmd;
		for (const auto &a : c.args)
			cmd += a + " ";
		EXPECT_EQ(r.status, c.status) << cmd << "\n" << r.err;
		EXPECT_NE(r.err.find(c.in_stderr), std::string::npos) << cmd << "\nexpected '" << c.in_stderr << "' in: " << r.err;
		EXPECT_EQ(r.err.find("terminate called"), std::string::npos) << cmd << ": " << r.err;
	}

	// An unreadable image and a 4 x 4 one among the good ones: skipped and counted, the tokens
	// are the same.
	dbtest::TempDir u;
	write_sequence(u, true);
	auto r = run({vision, "--camera", "images:" + u.path + "/*.png", "--families", "aruco"});
	EXPECT_EQ(r.status, 0) << r.err;
	EXPECT_EQ(joined(tokens_of(r.out)), joined(kExpected)) << r.out << r.err;
	EXPECT_NE(r.err.find("1 bad frame(s) skipped by the source"), std::string::npos) << r.err;
	EXPECT_NE(r.err.find("is not usable (4x4"), std::string::npos) << r.err;
	EXPECT_NE(r.err.find("1 unusable, 1 skipped by the source"), std::string::npos) << r.err;
}

TEST(VisionTokens, ShowWithoutADisplayRunsHeadlessAndRecordWritesTheAnnotatedVideo)
{
	dbtest::TempDir d, seq;
	const int frames = write_sequence(seq, false);
	const char *display = std::getenv("DISPLAY");
	const std::string saved = display ? display : "";
	unsetenv("DISPLAY");
	unsetenv("WAYLAND_DISPLAY"); // restored below only for DISPLAY: nothing here sets Wayland
	const std::string avi = d.file("tokens.avi");
	auto r = run({bin("divebuddy-vision"), "--camera", "images:" + seq.path + "/*.png", "--families", "aruco",
		      "--show", "--record", avi, "--fps", "10"});
	if (display)
		setenv("DISPLAY", saved.c_str(), 1);
	EXPECT_EQ(r.status, 0) << r.err;
	EXPECT_NE(r.err.find("--show: no display"), std::string::npos) << r.err;
	EXPECT_EQ(joined(tokens_of(r.out)), joined(kExpected)) << r.out << r.err;
	cv::VideoCapture cap(avi);
	ASSERT_TRUE(cap.isOpened()) << avi;
	EXPECT_NEAR(cap.get(cv::CAP_PROP_FPS), 10, 0.01);
	int n = 0, annotated = 0;
	cv::Mat f;
	while (cap.read(f)) {
		n++;
		EXPECT_EQ(f.cols, kW);
		EXPECT_EQ(f.rows, kH);
		// The overlay's colours (green for a mapped card, blue-orange for the accepted one, the
		// outline of the text) are nowhere in the grey rendered frames.
		cv::Mat hsv;
		cv::cvtColor(f, hsv, cv::COLOR_BGR2HSV);
		cv::Mat coloured;
		cv::inRange(hsv, cv::Scalar(0, 120, 80), cv::Scalar(180, 255, 255), coloured);
		annotated += cv::countNonZero(coloured) > 100;
	}
	EXPECT_EQ(n, frames);
	EXPECT_GE(annotated, 24) << "every frame with a card has its outline drawn";
}

} // namespace
