// SPDX-License-Identifier: Apache-2.0
//
// divebuddy-tags: print the RoboChat cards (vision/cards.h), and read markers in images as the
// vision stack does (vision/fiducials.h), one JSON line an image, for checking a printed set
// with a phone photograph.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <set>
#include <memory>
#include <string>
#include <sys/stat.h>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include "../cards.h"
#include "../fiducials.h"
#include "../fourier_tag.h"
#include "../tokens.h"

using namespace db::vision;

namespace {

const char *const kDefaultTokens = "config/tokens.ini";

void usage(FILE *f)
{
	std::fprintf(f,
		"usage: divebuddy-tags generate [--family aruco|apriltag|fourier|all] [--tokens FILE]\n"
		"                               [--layout sheet|flipbook|both] [--format pdf|png|both]\n"
		"                               [--marker-mm N] [--dpi N] --out DIR\n"
		"       divebuddy-tags detect [--families LIST] [--tokens FILE] [--fast] IMAGE...\n"
		"       divebuddy-tags decode-fourier [--tokens FILE] IMAGE...\n"
		"       divebuddy-tags --help\n"
		"\n"
		"generate  the RoboChat cards of every token --tokens maps (default %s), per family:\n"
		"          DIR/cards-FAMILY.pdf (A4 sheets of cards to cut apart), DIR/flipbook-FAMILY.pdf\n"
		"          (A5 leaves, print double-sided flipping on the long edge, with tabs by token\n"
		"          group), the PNG pages DIR/STEM-01.png ... at --dpi, and DIR/STEM.json, the\n"
		"          layout with every marker's corners in mm and in PNG pixels.  Defaults: --family\n"
		"          all, --layout both, --format both, --marker-mm 60 (black square; a Fourier\n"
		"          tag's ring), --dpi 300.  DIR is created if missing.\n"
		"detect    the markers in each image, one JSON line an image: id, token, corners, quality.\n"
		"          --families as divebuddy-vision: aruco[:DICT], apriltag[:FAMILY], fourier, all (the\n"
		"          cards': DICT_4X4_50, tag36h11, fourier) or any (default: every family a photograph\n"
		"          is likely to show: ArUco 4x4 (DICT_4X4_50), 5x5, 6x6 and 7x7 (the _1000\n"
		"          dictionaries, whose first ids are the smaller ones'), ARUCO_ORIGINAL, AprilTag\n"
		"          tag36h11, tag25h9 and tagStandard41h12, and Fourier tags).  Markers from about 12 px\n"
		"          a side (the thorough parameters, about 3 x slower); --fast: the vision stack's\n"
		"          real-time parameters.\n"
		"decode-fourier  each image's Fourier tags bit by bit: value, known, confidence, amplitude.\n"
		"\n"
		"Exit status: 0 done, 1 an image could not be read or a file not written, 2 usage or\n"
		"configuration error.\n",
		kDefaultTokens);
}

int bad_usage(const std::string &msg)
{
	std::fprintf(stderr, "divebuddy-tags: %s\n", msg.c_str());
	usage(stderr);
	return 2;
}

// The command line after the subcommand: --name VALUE / --name=VALUE options (all of which take
// a value) and positional arguments; "--" ends the options.
struct Args {
	std::map<std::string, std::string> opt;
	std::vector<std::string> pos;
	std::set<std::string> flags; // options without a value that were given
	bool help = false;
};

bool parse_args(int argc, char **argv, const std::vector<std::string> &known, Args &a, std::string &err,
		const std::vector<std::string> &known_flags = {})
{
	bool opts = true;
	for (int i = 0; i < argc; i++) {
		std::string s = argv[i];
		if (opts && s == "--") {
			opts = false;
		} else if (opts && (s == "--help" || s == "-h")) {
			a.help = true;
		} else if (opts && s.size() > 1 && s[0] == '-') {
			std::string name = s, value;
			bool inline_value = false;
			size_t eq = s.find('=');
			if (eq != std::string::npos)
				name = s.substr(0, eq), value = s.substr(eq + 1), inline_value = true;
			bool flag = false;
			for (const auto &k : known_flags)
				flag = flag || k == name;
			if (flag) {
				if (inline_value) {
					err = "option '" + name + "' takes no value";
					return false;
				}
				a.flags.insert(name);
				continue;
			}
			bool ok = false;
			for (const auto &k : known)
				ok = ok || k == name;
			if (!ok) {
				err = "unknown option '" + name + "'";
				return false;
			}
			if (!inline_value) {
				if (i + 1 >= argc) {
					err = "option '" + name + "' needs a value";
					return false;
				}
				value = argv[++i];
			}
			a.opt[name] = value;
		} else {
			a.pos.push_back(s);
		}
	}
	return true;
}

bool parse_number(const std::string &s, double lo, double hi, double &v)
{
	if (s.empty())
		return false;
	char *end = nullptr;
	errno = 0;
	v = std::strtod(s.c_str(), &end);
	return !errno && end && !*end && std::isfinite(v) && v >= lo && v <= hi;
}

std::string get(const Args &a, const std::string &k, const std::string &dflt)
{
	auto it = a.opt.find(k);
	return it == a.opt.end() ? dflt : it->second;
}

// The token map: --tokens FILE (an error if it cannot be read), else the default file when there
// is one.  Returns 0, or 2 after printing the problem.
int load_tokens(const Args &a, bool required, TokenMap &tokens, bool &have)
{
	std::string err;
	have = false;
	auto it = a.opt.find("--tokens");
	const std::string path = it == a.opt.end() ? kDefaultTokens : it->second;
	if (it == a.opt.end() && !required) {
		struct stat st;
		if (stat(path.c_str(), &st) != 0)
			return 0; // detection without names: token is null
	}
	if (!tokens.load(path, err)) {
		std::fprintf(stderr, "divebuddy-tags: %s\n", err.c_str());
		return 2;
	}
	have = true;
	return 0;
}

std::string pt_json(const cv::Point2f &p)
{
	return "[" + json_number(p.x, 2) + "," + json_number(p.y, 2) + "]";
}

// An image as 8-bit grey; false with err saying why not.
bool read_image(const std::string &path, cv::Mat &img, std::string &err)
{
	struct stat st;
	if (stat(path.c_str(), &st) != 0) {
		err = std::string("cannot open: ") + std::strerror(errno);
		return false;
	}
	if (!S_ISREG(st.st_mode)) {
		err = "not a regular file";
		return false;
	}
	try {
		img = cv::imread(path, cv::IMREAD_GRAYSCALE);
	} catch (const cv::Exception &e) {
		img.release();
	}
	if (img.empty()) {
		err = "not an image OpenCV can read";
		return false;
	}
	return true;
}

// The tokens apply to the dictionaries config/tokens.ini is written for; an id in another
// dictionary is not the same card.
const std::string *token_of(const TokenMap &tokens, bool have, const Marker &m)
{
	if (!have || !m.complete)
		return nullptr;
	if (m.family == MarkerFamily::Aruco && m.dictionary != "DICT_4X4_50")
		return nullptr;
	if (m.family == MarkerFamily::AprilTag && m.dictionary != "tag36h11")
		return nullptr;
	return tokens.find(m.family, m.id);
}

int cmd_detect(int argc, char **argv)
{
	Args a;
	std::string err;
	if (!parse_args(argc, argv, {"--families", "--tokens"}, a, err, {"--fast"}))
		return bad_usage(err);
	if (a.help) {
		usage(stdout);
		return 0;
	}
	if (a.pos.empty())
		return bad_usage("detect: give at least one IMAGE");
	FiducialConfig cfg;
	if (!parse_families(get(a, "--families", "any"), cfg, err))
		return bad_usage("--families: " + err);
	if (!a.flags.count("--fast"))
		cfg = fiducials_thorough(cfg);
	TokenMap tokens;
	bool have = false;
	if (int rc = load_tokens(a, false, tokens, have))
		return rc;
	std::unique_ptr<Fiducials> fid;
	try {
		fid = std::make_unique<Fiducials>(cfg);
	} catch (const std::exception &e) {
		return bad_usage(std::string("--families: ") + e.what());
	}
	int failed = 0;
	for (const auto &path : a.pos) {
		cv::Mat img;
		if (!read_image(path, img, err)) {
			std::printf("{\"image\":%s,\"error\":%s}\n", json_string(path).c_str(), json_string(err).c_str());
			std::fflush(stdout);
			std::fprintf(stderr, "divebuddy-tags: %s: %s\n", path.c_str(), err.c_str());
			failed++;
			continue;
		}
		std::string o = "{\"image\":" + json_string(path) + ",\"width\":" + std::to_string(img.cols) +
				",\"height\":" + std::to_string(img.rows) + ",\"markers\":[";
		bool first = true;
		for (const Marker &m : fid->detect(img)) {
			const std::string *tok = token_of(tokens, have, m);
			o += first ? "" : ",";
			first = false;
			o += "{\"family\":" + json_string(to_string(m.family)) + ",\"dictionary\":" + json_string(m.dictionary) +
			     ",\"id\":" + std::to_string(m.id) + ",\"token\":" + (tok ? json_string(*tok) : "null");
			if (m.family == MarkerFamily::Fourier)
				o += ",\"known_bits\":" + std::to_string(m.known_bits) + ",\"complete\":" + (m.complete ? "true" : "false");
			o += ",\"corners\":[";
			for (int k = 0; k < 4; k++)
				o += (k ? "," : "") + pt_json(m.corners[k]);
			o += "],\"centre\":" + pt_json(m.centre) + ",\"quality\":{\"bit_errors\":" + std::to_string(m.bit_errors) +
			     ",\"side_px\":" + json_number(m.side_px, 1) + ",\"edge_contrast\":" + json_number(m.edge_contrast, 1) +
			     ",\"confidence\":" + json_number(m.quality, 3) + "}}";
		}
		o += "]}";
		std::printf("%s\n", o.c_str());
		std::fflush(stdout);
	}
	return failed ? 1 : 0;
}

int cmd_decode_fourier(int argc, char **argv)
{
	Args a;
	std::string err;
	if (!parse_args(argc, argv, {"--tokens"}, a, err))
		return bad_usage(err);
	if (a.help) {
		usage(stdout);
		return 0;
	}
	if (a.pos.empty())
		return bad_usage("decode-fourier: give at least one IMAGE");
	TokenMap tokens;
	bool have = false;
	if (int rc = load_tokens(a, false, tokens, have))
		return rc;
	int failed = 0;
	for (const auto &path : a.pos) {
		cv::Mat img;
		if (!read_image(path, img, err)) {
			std::printf("{\"image\":%s,\"error\":%s}\n", json_string(path).c_str(), json_string(err).c_str());
			std::fflush(stdout);
			std::fprintf(stderr, "divebuddy-tags: %s: %s\n", path.c_str(), err.c_str());
			failed++;
			continue;
		}
		const auto tags = fourier_tag_detect(img);
		std::string o = "{\"image\":" + json_string(path) + ",\"width\":" + std::to_string(img.cols) +
				",\"height\":" + std::to_string(img.rows) + ",\"tags\":[";
		for (size_t i = 0; i < tags.size(); i++) {
			const auto &t = tags[i];
			const bool complete = t.known_bits == kFourierTagBits;
			const std::string *tok = have && complete ? tokens.find(MarkerFamily::Fourier, t.payload) : nullptr;
			char hex[8];
			std::snprintf(hex, sizeof hex, "0x%02X", t.payload);
			o += (i ? "," : "");
			o += "{\"centre\":" + pt_json(t.centre) + ",\"radius_px\":" + json_number(t.radius_px, 2) +
			     ",\"data_radius_px\":" + json_number(t.data_radius_px, 2) + ",\"payload\":" + std::to_string(t.payload) +
			     ",\"payload_hex\":" + json_string(hex) + ",\"known_bits\":" + std::to_string(t.known_bits) +
			     ",\"complete\":" + (complete ? "true" : "false") + ",\"token\":" + (tok ? json_string(*tok) : "null") +
			     ",\"quality\":" + json_number(t.quality, 3) + ",\"bits\":[";
			std::string bits;
			for (int b = 0; b < kFourierTagBits; b++) {
				const auto &bit = t.bits[b];
				o += (b ? "," : "");
				// bits[0] is the MSB: "bit" is the bit's weight's exponent, 7 for the MSB.
				o += "{\"bit\":" + std::to_string(kFourierTagBits - 1 - b) + ",\"value\":" + (bit.value ? "1" : "0") +
				     ",\"known\":" + (bit.known ? "true" : "false") + ",\"confidence\":" + json_number(bit.confidence, 3) +
				     ",\"amplitude\":" + json_number(bit.amplitude, 3) + "}";
				bits += bit.known ? (bit.value ? '1' : '0') : '?';
			}
			o += "]}";
			std::fprintf(stderr, "%s: tag at (%.1f, %.1f) r %.1f px: bits %s, payload %s (%d/8 known)%s%s\n",
				     path.c_str(), t.centre.x, t.centre.y, t.radius_px, bits.c_str(), hex, t.known_bits,
				     tok ? " = " : "", tok ? tok->c_str() : "");
		}
		o += "]}";
		std::printf("%s\n", o.c_str());
		std::fflush(stdout);
	}
	return failed ? 1 : 0;
}

bool write_text(const std::string &path, const std::string &text, std::string &err)
{
	FILE *f = std::fopen(path.c_str(), "w");
	if (!f) {
		err = path + ": cannot write: " + std::strerror(errno);
		return false;
	}
	bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
	ok = std::fclose(f) == 0 && ok;
	if (!ok)
		err = path + ": cannot write: " + std::strerror(errno);
	return ok;
}

int cmd_generate(int argc, char **argv)
{
	Args a;
	std::string err;
	if (!parse_args(argc, argv, {"--family", "--tokens", "--layout", "--format", "--marker-mm", "--dpi", "--out"}, a, err))
		return bad_usage(err);
	if (a.help) {
		usage(stdout);
		return 0;
	}
	if (!a.pos.empty())
		return bad_usage("generate: unexpected argument '" + a.pos[0] + "'");
	std::vector<MarkerFamily> families;
	const std::string fam = get(a, "--family", "all");
	if (fam == "aruco" || fam == "all")
		families.push_back(MarkerFamily::Aruco);
	if (fam == "apriltag" || fam == "all")
		families.push_back(MarkerFamily::AprilTag);
	if (fam == "fourier" || fam == "all")
		families.push_back(MarkerFamily::Fourier);
	if (families.empty())
		return bad_usage("--family '" + fam + "': expected aruco, apriltag, fourier or all");
	std::vector<CardLayout> layouts;
	const std::string lay = get(a, "--layout", "both");
	if (lay == "sheet" || lay == "both")
		layouts.push_back(CardLayout::Sheet);
	if (lay == "flipbook" || lay == "both")
		layouts.push_back(CardLayout::Flipbook);
	if (layouts.empty())
		return bad_usage("--layout '" + lay + "': expected sheet, flipbook or both");
	const std::string fmt = get(a, "--format", "both");
	if (fmt != "pdf" && fmt != "png" && fmt != "both")
		return bad_usage("--format '" + fmt + "': expected pdf, png or both");
	CardParams params;
	double dpi = 300;
	if (a.opt.count("--marker-mm") && !parse_number(a.opt["--marker-mm"], 10, 250, params.marker_mm))
		return bad_usage("--marker-mm '" + a.opt["--marker-mm"] + "': expected a side in mm, 10..250");
	if (a.opt.count("--dpi") && !parse_number(a.opt["--dpi"], 30, 1200, dpi))
		return bad_usage("--dpi '" + a.opt["--dpi"] + "': expected 30..1200");
	if (!a.opt.count("--out") || a.opt["--out"].empty())
		return bad_usage("generate: --out DIR is required");
	const std::string dir = a.opt["--out"];
	TokenMap tokens;
	bool have = false;
	if (int rc = load_tokens(a, true, tokens, have))
		return rc;
	// Every layout first, so a marker size that does not fit fails before anything is written.
	std::vector<CardDocument> docs;
	for (MarkerFamily f : families)
		for (CardLayout l : layouts) {
			CardDocument d;
			if (!cards_layout(tokens, f, l, params, d, err)) {
				std::fprintf(stderr, "divebuddy-tags: %s %s: %s\n", to_string(f), to_string(l), err.c_str());
				return 2;
			}
			docs.push_back(std::move(d));
		}
	struct stat st;
	if (stat(dir.c_str(), &st) != 0) {
		if (mkdir(dir.c_str(), 0777) != 0) {
			std::fprintf(stderr, "divebuddy-tags: %s: cannot create: %s\n", dir.c_str(), std::strerror(errno));
			return 1;
		}
	} else if (!S_ISDIR(st.st_mode)) {
		std::fprintf(stderr, "divebuddy-tags: %s: not a directory\n", dir.c_str());
		return 1;
	}
	for (const auto &d : docs) {
		const std::string base = dir + "/" + cards_file_stem(d);
		const std::string what = std::to_string(d.cards.size()) + " cards, " + std::to_string(d.pages.size()) + " pages";
		if (fmt != "png") {
			if (!cards_write_pdf(d, base + ".pdf", err)) {
				std::fprintf(stderr, "divebuddy-tags: %s\n", err.c_str());
				return 1;
			}
			std::printf("wrote %s.pdf (%s)\n", base.c_str(), what.c_str());
		}
		if (fmt != "pdf") {
			std::vector<std::string> files;
			if (!cards_write_png(d, base, dpi, files, err)) {
				std::fprintf(stderr, "divebuddy-tags: %s\n", err.c_str());
				return 1;
			}
			std::printf("wrote %s-01.png .. %s (%zu pages, %g dpi)\n", base.c_str(), files.back().c_str(), files.size(),
				    dpi);
		}
		if (!write_text(base + ".json", cards_layout_json(d, dpi), err)) {
			std::fprintf(stderr, "divebuddy-tags: %s\n", err.c_str());
			return 1;
		}
		std::printf("wrote %s.json (layout: corners in mm and at %g dpi)\n", base.c_str(), dpi);
		std::fflush(stdout);
	}
	return 0;
}

} // namespace

int main(int argc, char **argv)
{
	cv::setNumThreads(1); // one image at a time; the tool should not take the machine
	if (argc < 2)
		return bad_usage("give a command: generate, detect or decode-fourier");
	const std::string cmd = argv[1];
	if (cmd == "--help" || cmd == "-h" || cmd == "help") {
		usage(stdout);
		return 0;
	}
	if (cmd == "generate")
		return cmd_generate(argc - 2, argv + 2);
	if (cmd == "detect")
		return cmd_detect(argc - 2, argv + 2);
	if (cmd == "decode-fourier")
		return cmd_decode_fourier(argc - 2, argv + 2);
	if (cmd[0] == '-')
		return bad_usage("unknown option '" + cmd + "' (give a command first)");
	return bad_usage("unknown command '" + cmd + "'");
}
