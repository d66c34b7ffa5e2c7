// SPDX-License-Identifier: Apache-2.0
#include "pipeline.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstring>

#include <opencv2/imgproc.hpp>

#include "db_config.h"

namespace db::vision {

// ---- config/vision.ini --------------------------------------------------------------------------

namespace {

// The loader writes into a plain struct (db_config needs fixed-size storage), then we copy.
struct VisionRaw {
	char source[256];
	int width, height;
	double fps;
	int reconnect_ms;
	bool loop;
	char families[192];
	char token_map[256];
	int stable_frames, gone_frames;
};

// clang-format off
#define OFF(f) offsetof(VisionRaw, f)
const db_config_key keys[] = {
    {"camera", "source", DB_CONFIG_STRING, OFF(source), sizeof(VisionRaw::source), 0, 0, "",
     "a frame source: v4l2:/dev/videoN, file:VIDEO, images:GLOB or FOLDER, sim:/RING; empty: none"},
    {"camera", "width", DB_CONFIG_INT, OFF(width), 0, 0, kMaxFrameSide, "0", "px to ask a camera for; 0: the driver's"},
    {"camera", "height", DB_CONFIG_INT, OFF(height), 0, 0, kMaxFrameSide, "0", "px to ask a camera for; 0: the driver's"},
    {"camera", "fps", DB_CONFIG_DOUBLE, OFF(fps), 0, 0, 1000, "0",
     "frames per second to ask a camera for, or an image sequence's rate; 0: the driver's (sequences 15)"},
    {"camera", "reconnect_ms", DB_CONFIG_INT, OFF(reconnect_ms), 0, 50, 60000, "500",
     "how often to try a camera again once it is gone, ms"},
    {"camera", "loop", DB_CONFIG_BOOL, OFF(loop), 0, 0, 0, "false", "files and sequences: start again at the end"},
    {"fiducials", "families", DB_CONFIG_STRING, OFF(families), sizeof(VisionRaw::families), 0, 0,
     "aruco apriltag fourier", "aruco[:DICT] apriltag[:FAMILY] fourier, or all"},
    {"tokens", "map", DB_CONFIG_STRING, OFF(token_map), sizeof(VisionRaw::token_map), 0, 0,
     "config/tokens.ini", "the token map file"},
    {"tokens", "stable_frames", DB_CONFIG_INT, OFF(stable_frames), 0, 1, 1000, "5",
     "frames in a row before a token counts"},
    {"tokens", "gone_frames", DB_CONFIG_INT, OFF(gone_frames), 0, 1, 1000, "5",
     "frames without it before the same card counts again"},
};
#undef OFF
// clang-format on
constexpr size_t kKeys = sizeof keys / sizeof keys[0];

// The line a key was set on (0: it took its default), for errors found after loading.
int line_of(const int *lines, const char *section, const char *name)
{
	for (size_t i = 0; i < kKeys; i++)
		if (!std::strcmp(keys[i].section, section) && !std::strcmp(keys[i].name, name))
			return lines[i];
	return 0;
}

} // namespace

VisionConfig vision_config_defaults()
{
	return VisionConfig{};
}

bool vision_config_load(const std::string &path, VisionConfig &cfg, std::string &err)
{
	VisionRaw raw{};
	int lines[kKeys] = {0};
	char e[DB_CONFIG_ERR_LEN];
	if (db_config_load_lines(path.c_str(), keys, kKeys, &raw, nullptr, nullptr, lines, e)) {
		err = e;
		return false;
	}
	VisionConfig c;
	c.source = raw.source;
	c.camera.width = raw.width;
	c.camera.height = raw.height;
	c.camera.fps = raw.fps;
	c.camera.reconnect_ms = raw.reconnect_ms;
	c.camera.loop = raw.loop;
	c.families = raw.families;
	std::string why;
	if (!parse_families(c.families, c.fiducials, why)) {
		// parse_families sees only the value; the line is the loader's.
		err = path + ":" + std::to_string(line_of(lines, "fiducials", "families")) + ": [fiducials] families: " + why;
		return false;
	}
	c.token_map = raw.token_map;
	if (c.token_map.empty()) {
		err = path + ":" + std::to_string(line_of(lines, "tokens", "map")) + ": [tokens] map: empty (expected the token map file)";
		return false;
	}
	c.debounce.stable_frames = (unsigned)raw.stable_frames;
	c.debounce.gone_frames = (unsigned)raw.gone_frames;
	cfg = c;
	return true;
}

// ---- the pipeline ---------------------------------------------------------------------------------

bool frame_is_usable(const cv::Mat &bgr)
{
	return !bgr.empty() && bgr.type() == CV_8UC3 && bgr.dims == 2 && bgr.cols >= kMinFrameSide &&
	       bgr.rows >= kMinFrameSide && bgr.cols <= kMaxFrameSide && bgr.rows <= kMaxFrameSide;
}

std::string token_line(const AcceptedToken &t)
{
	char q[16];
	std::snprintf(q, sizeof q, "%.2f", t.quality);
	return "token: " + t.token + " (" + to_string(t.family) + " " + std::to_string(t.marker_id) + ", quality " + q + ")";
}

struct TokenPipeline::Impl {
	Fiducials fiducials;
	TokenMap map;
	TokenDebouncer debouncer;
	PipelineStats stats;
	std::vector<TokenSighting> sightings; // reused from frame to frame
	Impl(const FiducialConfig &f, const TokenMap &m, const TokenDebounceParams &d) : fiducials(f), map(m), debouncer(d) {}
};

TokenPipeline::TokenPipeline(const FiducialConfig &fiducials, const TokenMap &map, const TokenDebounceParams &debounce)
	: impl_(new Impl(fiducials, map, debounce))
{
}

TokenPipeline::~TokenPipeline() = default;

bool TokenPipeline::process(const Frame &frame, FrameReport &out)
{
	Impl &d = *impl_;
	out = FrameReport{};
	if (!frame_is_usable(frame.bgr)) {
		d.stats.bad_frames++;
		return false;
	}
	d.stats.frames++;
	out.markers = d.fiducials.detect(frame.bgr);
	out.tokens.assign(out.markers.size(), std::string());
	d.sightings.clear();
	for (size_t i = 0; i < out.markers.size(); i++) {
		const Marker &m = out.markers[i];
		// A partial Fourier read says a card is there, not which one (tokens.h).
		if (!m.complete)
			continue;
		if (const std::string *tok = d.map.find(m.family, m.id)) {
			out.tokens[i] = *tok;
			d.sightings.push_back({*tok, m.quality});
		}
	}
	d.stats.markers += out.markers.size();
	d.stats.sightings += d.sightings.size();
	std::string accepted = d.debouncer.update(d.sightings);
	if (accepted.empty())
		return true;
	// The marker behind it: the best sighting of that token, as the debouncer chose.
	size_t best = out.markers.size();
	for (size_t i = 0; i < out.markers.size(); i++)
		if (out.tokens[i] == accepted && (best == out.markers.size() || out.markers[i].quality > out.markers[best].quality))
			best = i;
	out.accepted = true;
	out.token.token = accepted;
	if (best < out.markers.size()) {
		out.token.family = out.markers[best].family;
		out.token.marker_id = out.markers[best].id;
		out.token.quality = out.markers[best].quality;
	}
	out.token.frame_seq = frame.seq;
	out.token.timestamp_us = frame.timestamp_us;
	d.stats.accepted++;
	return true;
}

void TokenPipeline::reset()
{
	impl_->debouncer.reset();
}

const PipelineStats &TokenPipeline::stats() const
{
	return impl_->stats;
}

const std::string &TokenPipeline::last_accepted() const
{
	return impl_->debouncer.last_accepted();
}

// ---- the overlay ----------------------------------------------------------------------------------

namespace {

// Text with a dark outline, readable on any background; moved left or down as far as it takes to
// stay inside the image.
void label(cv::Mat &img, const std::string &s, cv::Point at, double scale, const cv::Scalar &colour)
{
	const int thick = std::max(1, (int)std::lround(scale * 2));
	int base = 0;
	const cv::Size size = cv::getTextSize(s, cv::FONT_HERSHEY_SIMPLEX, scale, thick + 2, &base);
	at.x = std::max(2, std::min(at.x, img.cols - size.width - 2));
	at.y = std::max(size.height + 2, std::min(at.y, img.rows - base - 2));
	cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), thick + 2, cv::LINE_AA);
	cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, colour, thick, cv::LINE_AA);
}

} // namespace

void draw_overlay(cv::Mat &bgr, const FrameReport &r, const std::string &last_token, double fps)
{
	if (!frame_is_usable(bgr))
		return;
	// Text scaled to the frame: legible at 320 px and at 1920 px.
	const double scale = std::max(0.4, bgr.cols / 1280.0);
	const cv::Scalar mapped(80, 220, 80), unmapped(0, 200, 255), accepted(255, 120, 40), white(255, 255, 255);
	for (size_t i = 0; i < r.markers.size(); i++) {
		const Marker &m = r.markers[i];
		const bool is_accepted = r.accepted && r.tokens[i] == r.token.token && m.id == r.token.marker_id &&
					 m.family == r.token.family;
		const cv::Scalar &c = is_accepted ? accepted : r.tokens[i].empty() ? unmapped : mapped;
		std::vector<cv::Point> poly;
		for (const auto &p : m.corners)
			poly.emplace_back((int)std::lround(p.x), (int)std::lround(p.y));
		cv::polylines(bgr, poly, true, c, is_accepted ? 4 : 2, cv::LINE_AA);
		cv::circle(bgr, poly[0], 4, c, cv::FILLED, cv::LINE_AA); // the printed top-left
		char q[16];
		std::snprintf(q, sizeof q, "%.2f", m.quality);
		std::string text = std::string(to_string(m.family)) + " " + std::to_string(m.id);
		if (!m.complete)
			text += " (" + std::to_string(m.known_bits) + "/8 bits)";
		text += r.tokens[i].empty() ? std::string() : " " + r.tokens[i];
		text += std::string("  q ") + q;
		int top = poly[0].y;
		for (const auto &p : poly)
			top = std::min(top, p.y);
		label(bgr, text, cv::Point((int)std::lround(m.centre.x) - 40, std::max(14, top - 8)), scale, c);
	}
	char head[96];
	std::snprintf(head, sizeof head, "%.1f fps  %zu marker%s", fps, r.markers.size(), r.markers.size() == 1 ? "" : "s");
	label(bgr, head, cv::Point(8, (int)std::lround(24 * scale / 0.5)), scale, white);
	const std::string last = "last token: " + (last_token.empty() ? std::string("-") : last_token);
	label(bgr, last, cv::Point(8, (int)std::lround(48 * scale / 0.5)), scale * 1.3, r.accepted ? accepted : white);
}

} // namespace db::vision
