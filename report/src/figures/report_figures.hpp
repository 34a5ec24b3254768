#pragma once
// The figures of a report, as plots: the same in the HTML report and the PDF certificate.
#include <functional>
#include <string>
#include <vector>

#include "hb/report/report.hpp"
#include "plot.hpp"

namespace hb::report::figures {

struct Figure {
  std::string id;       // "zero-field-x", for file names and anchors
  std::string group;    // figures of one group are shown side by side
  std::string caption;  // for people, under the figure
  Plot plot;
};

// Paper Fig. 1 (zero-field session means with B0 and its ±U band, one panel per axis),
// Fig. 3 (output − B0 against input with the fitted lines), residuals per excitation axis
// with ±2 standard errors, validation errors with ±U and the limit, and the serial's history
// (one panel per axis, ±U bands).
std::vector<Figure> report_figures(const Report& r);

// What the fit measured a sweep dwell's output from: the zero-field mean of the dwell's own
// power session under the session-referenced estimator (B0 where that session has no
// zero-field dwell), B0 under the paper's. The lines and their residuals are drawn from it.
std::function<Vec3(const StepPoint&)> line_reference(const Report& r);

}  // namespace hb::report::figures
