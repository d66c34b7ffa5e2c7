// SPDX-License-Identifier: Apache-2.0
//
// Fourier tags (thesis §3.4; Sattar, Bourque, Giguère, Dudek, CRV 2007): an 8-bit payload held in
// the amplitude spectrum of a radial intensity signal, the most significant bit at the lowest
// frequency, so that as the tag loses resolution the low bits fade first and the high bits stay
// right.  fourier_tag_render draws one; fourier_tag_detect finds the tags in a grey image and
// decodes each bit with a confidence, reporting bits the tag's size cannot resolve as unknown.
// docs/vision.md describes the encoding, the decoder and the measured degradation.
#ifndef DB_VISION_FOURIER_TAG_H
#define DB_VISION_FOURIER_TAG_H

#include <array>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace db::vision {

constexpr int kFourierTagBits = 8;
// Samples in one period of the radial signal (the DFT length): bands 1..8 sit well below its
// Nyquist bin (32), so the spectrum is symmetric about bin 32 with nothing near it.
constexpr int kFourierTagSignalLen = 64;

// Tag geometry, as fractions of the tag's half-size (the image is size_px square):
//   r < data             the radial signal (one period from the centre to r = data)
//   data .. ring_in      guard band: the signal runs on into its next period, so that blur
//                        across the edge of the decoded window brings in signal, not a step
//   ring_in .. ring_out  black locating annulus (what the detector finds)
//   ring_out .. 1        white margin
struct FourierTagStyle {
	double data_frac = 0.60;
	double ring_in_frac = 0.66;
	double ring_out_frac = 0.86;
};

struct FourierTagDetectParams {
	// tunable: rays averaged into the radial profile (more rays: less noise, more time).
	int n_rays = 32;
	// tunable: the resolution rule.  A band of f cycles across a data radius of R px has a
	// period of R/f px; the bit is known only if that period is at least min_period_px.  2
	// would be the sampling limit; 4 keeps a 1 bit's amplitude above about 0.6 of its encoded
	// value through pixel integration and a blur of sigma 0.5 px (measured, docs/vision.md).
	double min_period_px = 4.0;
	// tunable: no bit is known unless the locating ring is at least this thick (px): below it
	// the ring's black level, the decoder's reference for contrast, is blurred into the margin.
	double min_ring_px = 2.25;
	// A bit is known only if its confidence (see FourierTagBit) is at least this.
	double min_confidence = 0.25;
	// tunable: the blur rule.  The decoder measures the blur from the border's outer edge (a
	// black-to-white step: its 25-75 % rise is 1.35 sigma) and with it the attenuation that a
	// Gaussian of that sigma gives each band, exp(-2 pi^2 sigma^2 (f / R)^2); each band's
	// amplitude is divided by its attenuation, and a band attenuated below min_band_gain is
	// unknown (defocus, motion blur and turbid water take the high bands, and a weakened 1 bit
	// would read as a confident 0).
	double min_band_gain = 0.6;
	// tunable: the agreement rule.  A band whose mean over the rays is below a 1 bit's half
	// (a 0) is known only if the rays agree: each ray's own amplitude of it, averaged, is
	// below max_ray_amplitude_zero, or the mean keeps at least min_ray_coherence of it.  Rays
	// that disagree (strong perspective close up, a bent card) cancel a 1 bit in their mean:
	// such 1 bits measured 0.05-0.32 with their rays at 0.28-0.49 (coherence at most 0.68),
	// where a flat tag's 0 bits measure 0.04, and a 24 px tag's leak 0.28 alike on every ray
	// (fourier_tag_test's close-up warps; without the rule, 23 wrong bits at the strongest).
	double max_ray_amplitude_zero = 0.25;
	double min_ray_coherence = 0.8;
	// Border checks: the margin brighter than the ring by at least min_border_contrast grey
	// levels on average and half that on every ray; a quarter and three quarters of the way
	// across the ring and the margin, their levels within max_border_ripple of the contrast.
	double min_border_contrast = 25.0;
	double max_border_ripple = 0.35;
	// The decoded signal's mean (normalised to the border's black and white) within this
	// fraction of full scale of kFourierTagDc.
	double max_dc_error = 0.15;
	// Candidates: contours of at least this many points, axis ratio at most max_axis_ratio
	// (about 70 degrees of tilt), and at least min_inlier_fraction of the points within
	// max_fit_error (a fraction of the radius, or 0.75 px if more) of the fitted ellipse.
	int min_contour_points = 12;
	double max_axis_ratio = 3.0;
	double max_fit_error = 0.06;
	double min_inlier_fraction = 0.75;
	// tunable: adaptive threshold block (odd, px; 0: a quarter of the image's shorter side) and
	// offset in grey levels.
	int threshold_block_px = 0;
	double threshold_offset = 7.0;
	int max_detections = 8;
	// The border's outer radius, from the ellipse fit, must be at least this (px).
	double min_border_radius_px = 4.0;
	FourierTagStyle style{};
};

struct FourierTagBit {
	bool value = false;
	// false when the band is beyond the resolution rule or its confidence is below
	// min_confidence; value is then the best guess only.
	bool known = false;
	// |amplitude - threshold| / threshold, clipped to [0, 1], where the threshold is half the
	// encoded amplitude of a 1 bit; 0 for a band beyond the resolution rule.
	double confidence = 0;
	// Measured amplitude of the band, divided by the attenuation the measured blur gives it,
	// relative to a 1 bit's encoded amplitude (1 = a clean 1 bit); and the same of each ray's
	// own profile, averaged over the rays (about the same as amplitude when the rays agree,
	// more when they do not).
	double amplitude = 0;
	double ray_amplitude = 0;
};

struct FourierTagDetection {
	double blur_sigma_px = 0;   // the blur measured at the border's outer edge (px)
	double border_contrast = 0; // mid-margin minus mid-ring grey level, mean over the rays
	cv::Point2f centre; // the tag's centre (px), corrected for perspective (not the ellipse's)
	cv::RotatedRect ellipse;   // the locating border's outer edge (full axes, px)
	double radius_px = 0;	   // border outer radius: mean semi-axis (px)
	double data_radius_px = 0; // the signal's radius along the ellipse's minor semi-axis (px)
	std::array<FourierTagBit, kFourierTagBits> bits{}; // bits[0] is the MSB
	// The known high bits: bits[0 .. known_bits-1] in place, the rest zero.
	uint8_t payload = 0;
	// Bits known from the MSB down, up to the first unknown one (0..8).
	int known_bits = 0;
	// Mean confidence over all 8 bits (unknown bits count 0): 1 for a clean, large tag.
	double quality = 0;
};

// The tag for payload as an 8-bit grey size_px x size_px image (size_px >= 8; smaller gives an
// empty Mat).  Allocates the image; the caller owns it.
cv::Mat fourier_tag_render(uint8_t payload, int size_px, const FourierTagStyle &style = {});

// The tags in gray (8-bit, 1 channel; 3- or 4-channel BGR(A) 8-bit is converted; anything else,
// or an image smaller than 8 x 8, gives no detections).  Largest tag first.  Reentrant: scratch
// buffers are per thread.
std::vector<FourierTagDetection> fourier_tag_detect(const cv::Mat &gray,
						    const FourierTagDetectParams &params = {});

// The encoded amplitude of a 1 bit, in grey levels, and the signal's mean (DC): 127.5 +- the
// worst-case peak stays within [kFourierTagMarginGrey, 255 - kFourierTagMarginGrey].
constexpr double kFourierTagDc = 127.5;
constexpr double kFourierTagMarginGrey = 20.0;
double fourier_tag_bit_amplitude();

} // namespace db::vision

#endif
