// SPDX-License-Identifier: Apache-2.0
//
// The user study's figures (thesis Figs. 8.10-8.12, 6.4; docs/user-study.md) as PNG files drawn
// with cairo, every one kStudyPlotWidth x kStudyPlotHeight pixels, white background, axes with
// units, a legend where there is more than one series.
//
//   study_plot_times       Fig. 8.10(a): programming time per program, with and without
//                          confirmations (bars, mean +- s.d. over the trials)
//   study_plot_attempts    Fig. 8.10(b): attempts, confirmations and erroneous entries per program
//   study_plot_efr         Fig. 8.11: the error filter rate per user and overall
//   study_plot_mistakes    Fig. 8.12: the users' slips per entry against program length
//   study_plot_safety_likelihood  Fig. 6.4: one decision's candidates in the Safety-Likelihood
//                          plane, coloured by region, the chosen one marked, tau as a line
//
// Each returns 0, or -EIO with err when the file cannot be written (-EINVAL for nothing to draw).
#ifndef DB_VISION_STUDY_PLOTS_H
#define DB_VISION_STUDY_PLOTS_H

#include <string>
#include <vector>

#include "dialog.h"
#include "user_study.h"

namespace db::vision {

constexpr int kStudyPlotWidth = 900, kStudyPlotHeight = 560;

int study_plot_times(const StudyResult &r, const std::string &path, std::string &err);
int study_plot_attempts(const StudyResult &r, const std::string &path, std::string &err);
int study_plot_efr(const StudyResult &r, const std::string &path, std::string &err);
int study_plot_mistakes(const StudyResult &r, const std::string &path, std::string &err);
// likely_fraction: DecisionParams' (the vertical line: likely = at least this x the best's).
// -EINVAL when o has no candidates.
int study_plot_safety_likelihood(const DialogOutcome &o, double likely_fraction,
				 const std::string &title, const std::string &path,
				 std::string &err);

// All five into dir: PREFIX8_10a.png, PREFIX8_10b.png, PREFIX8_11.png, PREFIX8_12.png and, when
// the result holds the worked error's decision, PREFIX6_4.png.  written: the paths, in that order.
int study_plot_all(const StudyResult &r, const std::string &dir, const std::string &prefix,
		   std::vector<std::string> &written, std::string &err,
		   double likely_fraction = 0.1);

} // namespace db::vision

#endif
