// SPDX-License-Identifier: Apache-2.0
//
// The spatio-chromatic tracker's building blocks (thesis ch. 5; docs/boosted-tracker.md): the
// decimated normalised-RGB cell image, the four types of weak tracker of §5.2.3, the boosted
// model (weak trackers with their AdaBoost weights, Algorithm 1) and its text file.
//
// Cell image.  The frame is cut into square cells of cell_px (= frame width / cells_across,
// at least 1) and each cell's mean colour is normalised: r = R/S, g = G/S, b = B/S with
// S = R+G+B summed over the cell (the chromaticity of the cell's mean colour) (thesis §5.2.2: normalised RGB "more robust against lighting
// variations").  Cells darker than min_sum (mean S) have no reliable chromaticity and become
// neutral grey, r = g = b = 1/3.  The grid is padded by kBoostPad cells on every side
// (replicating the border) so every block a model may use is defined at every cell; block
// averages come from the integral image of the padded grid (§5.2.3: "the individual blocks in
// the trackers calculate the average color intensity in a square neighborhood").
//
// Weak tracker (§5.2.3).  1 to 4 square blocks of n x n cells, each on one channel with one
// threshold and a direction (mean >= threshold, or mean < threshold).  Offsets are cells
// relative to the evaluated cell (its top-left corner is (0, 0)).  The tracker says +1 at a
// cell when every block's test passes, -1 otherwise, times its sign (+1 or -1):
//   Type 1    one block: "one single threshold of either R, G or B channel".
//   Type 2    two adjacent blocks, two channels, two thresholds: variant 'h' side by side
//             (Type 2.a, a horizontal arrangement: finds left/right borders), 'v' one above
//             the other (Type 2.b: top/bottom borders).
//   Type 3    three blocks in a line, centre and both neighbours ("on-centre-off-surround" and
//             "off-centre-on-surround"), variant 'h' or 'v'.
//   Type 4    four blocks: at the location and immediately to the right, below and diagonally
//             right-below.
// Channels may repeat ("four channels" of Type 4 are four channel-blocks over R, G, B).
//
// Model file (text; '#' starts a comment, blank lines ignored; docs/boosted-tracker.md):
//   divebuddy-boost 1
//   object diver
//   cells_across 128
//   min_sum 30
//   weak_trackers K
//   weak TYPE VARIANT SIGN ALPHA BLOCK...      (K lines; VARIANT h|v for types 2, 3, '-' else;
//                                               SIGN + or -; BLOCK = ch,dx,dy,n,op,threshold
//                                               with ch r|g|b and op >= or <)
// plus optional lines "key value" the trainer writes (rounds, training_error, ...), kept in
// BoostModel::info and ignored otherwise.
#ifndef DB_VISION_BOOSTED_MODEL_H
#define DB_VISION_BOOSTED_MODEL_H

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

namespace db::vision {

constexpr int kBoostMaxBlocks = 4;
constexpr int kBoostMaxReach = 24;           // |offset| and offset + n stay within this, cells
constexpr int kBoostPad = kBoostMaxReach + 1; // padding of the cell grid, cells
constexpr int kBoostMaxBlockCells = 12;      // largest block side, cells

// Chromaticity is held in fixed point, kBoostOne = 1.0, so that block sums are exact integers:
// the tracker's quantised block means and the trainer's (boost_block_mean, then x 256) agree
// exactly, with no floating-point sums anywhere.
constexpr int kBoostOneShift = 16;
constexpr uint32_t kBoostOne = 1u << kBoostOneShift;

struct CellImage {
	int cell_px = 0;
	int cols = 0, rows = 0; // the frame's cells (the padded grid is cols + 2*kBoostPad wide)
	// Per channel (0 r, 1 g, 2 b), padded (rows + 2*pad) x (cols + 2*pad): the cell's
	// chromaticity x kBoostOne (CV_32S, 0..kBoostOne).
	cv::Mat chroma[3];
	// Per channel, (rows + 2*pad + 1) x (cols + 2*pad + 1) CV_32S read as uint32: the integral
	// of chroma.  It may wrap around 2^32 on large grids; block sums (at most 144 cells x
	// kBoostOne) are exact in modular arithmetic all the same.
	cv::Mat integral[3];
	std::vector<uint32_t> scratch; // per-band column sums, reused between frames
};

// The cell side for a frame width: width / cells_across, at least 1.
int boost_cell_px(int width, int cells_across);
// Build out from a CV_8UC3 BGR frame (the last width % cell_px columns and rows are left out).
// One pass over the frame; reuses out's buffers when the size is unchanged (no allocation then).
void boost_cell_image(const cv::Mat &bgr, int cells_across, int min_sum, CellImage &out);
// Channel ch (0 r, 1 g, 2 b) of cell (x, y), frame cell coordinates (-kBoostPad .. cols +
// kBoostPad - 1; the padding replicates the border), in [0, 1].
float boost_cell_value(const CellImage &ci, int ch, int x, int y);
// The sum of channel ch x kBoostOne over the n x n block whose top-left cell is (x, y) in the
// frame's cell coordinates (may be negative, down to -kBoostPad, and up to cols + kBoostPad - n).
inline uint32_t boost_block_sum(const CellImage &ci, int ch, int x, int y, int n)
{
	const cv::Mat &I = ci.integral[ch];
	const int x0 = x + kBoostPad, y0 = y + kBoostPad;
	const uint32_t *r0 = reinterpret_cast<const uint32_t *>(I.ptr<int32_t>(y0));
	const uint32_t *r1 = reinterpret_cast<const uint32_t *>(I.ptr<int32_t>(y0 + n));
	return r1[x0 + n] - r1[x0] - r0[x0 + n] + r0[x0];
}
// The block's mean, in [0, 1] (the sum / (n^2 kBoostOne), rounded once to float).
float boost_block_mean(const CellImage &ci, int ch, int x, int y, int n);
// The block's mean in 1/256 levels, floor(mean x 256) clamped to 0..255: exactly the trainer's
// quantisation of boost_block_mean, and mean >= t / 256 <=> level >= t for integer t.
inline int boost_block_level(uint32_t sum, int n)
{
	const uint32_t q = (sum >> (kBoostOneShift - 8)) / uint32_t(n * n);
	return q > 255 ? 255 : int(q);
}

struct WeakBlock {
	uint8_t ch = 0;      // 0 r, 1 g, 2 b
	int8_t dx = 0, dy = 0; // top-left of the block relative to the evaluated cell, cells
	uint8_t n = 1;       // side, cells
	bool above = true;   // the test: mean >= thr (true) or mean < thr (false)
	float thr = 0.5f;    // in [0, 1]
	bool test(float mean) const { return above ? mean >= thr : mean < thr; }
};

struct WeakTracker {
	int type = 1;        // 1..4 (the number of blocks)
	char variant = '-';  // 'h' / 'v' for types 2 and 3, '-' for 1 and 4
	int sign = 1;        // +1: says +1 when all blocks pass; -1: the opposite
	double alpha = 0;    // AdaBoost weight (> 0)
	std::array<WeakBlock, kBoostMaxBlocks> b{};
	int blocks() const { return type; }
};

struct BoostModel {
	std::string object = "target"; // what it was trained on ("diver", ...)
	int cells_across = 128;        // the cell grid's width in cells, any frame size
	int min_sum = 30;              // darker cells (mean R+G+B) are neutral
	std::vector<WeakTracker> weak;
	std::vector<std::pair<std::string, std::string>> info; // extra "key value" lines, in order
	double total_alpha() const;
};

// The strong classifier's normalised margin at cell (x, y): sum alpha_m y_m / sum alpha_m, in
// [-1, 1]; > 0 is the target (thesis eq. 5.5).  0 for an empty model.
double boost_margin(const BoostModel &m, const CellImage &ci, int x, int y);
// One weak tracker's output (+1 / -1) at cell (x, y).
int boost_weak_output(const WeakTracker &w, const CellImage &ci, int x, int y);

// Check a weak tracker's shape: block count for its type, variant, offsets within
// kBoostMaxReach, n in 1..kBoostMaxBlockCells, thresholds in [0, 1], alpha finite and > 0
// (unless allow_zero_alpha).  false with what is wrong.
bool boost_weak_valid(const WeakTracker &w, std::string &why, bool allow_zero_alpha = false);

// Write the model file.  0; -EIO with err "path: why" when it cannot be written.
int boost_model_save(const BoostModel &m, const std::string &path, std::string &err);
// Read one.  0; -ENOENT when it cannot be opened; -EINVAL with err "path:LINE: what is wrong"
// for a malformed file (out is left unchanged then).  Never throws.
int boost_model_load(const std::string &path, BoostModel &out, std::string &err);
int boost_model_parse(const std::string &text, const std::string &name, BoostModel &out,
		      std::string &err);
// The text boost_model_save writes.
std::string boost_model_format(const BoostModel &m);

// The thesis's Fig. 9.5: how many weak trackers of each type (and variant) were chosen, their
// share of the total alpha, and how often each channel is used by their blocks.
struct BoostTypeReport {
	struct Row {
		std::string label;     // "1", "2.a (h)", "2.b (v)", "3h", "3v", "4"
		int count = 0;
		double alpha = 0;
		int channel_blocks[3] = {0, 0, 0}; // r, g, b
	};
	std::vector<Row> rows; // fixed order, all six present
	int total = 0;
	double total_alpha = 0;
};
BoostTypeReport boost_type_report(const BoostModel &m);
std::string boost_type_report_text(const BoostTypeReport &r);
// The report as a PNG bar chart (cairo).  0; -EIO with err.
int boost_type_report_png(const BoostTypeReport &r, const std::string &title,
			  const std::string &path, std::string &err);

} // namespace db::vision

#endif // DB_VISION_BOOSTED_MODEL_H
