#pragma once
// What every format of a report says in the same words, so that the PDF, the HTML, the
// Markdown and the terminal never disagree: the title, the notice of a simulated run, the
// certificate's rows, which uncertainty the numbers carry, the diagnostics and the model
// comparison in words, and how to get the uncertainty of a corrected reading. Plain text:
// each renderer escapes it for its format.
#include <string>
#include <vector>

#include "hb/report/report.hpp"

namespace hb::report::wording {

// "Calibration certificate" (a numbered one), "Check report" or "Calibration report".
std::string title(const Report& r);

// The word every page of a simulated run's report carries, and the sentence that says what
// it means.
inline constexpr const char* kSimulated = "SIMULATED";
std::string simulated_notice();

// A certificate that is not simply issued says so on every page: "DRAFT" until it is
// approved, "SUPERSEDED" once an amended one replaces it; "" otherwise. The notice says what
// the word means, and for an amended certificate which one it replaces and why ("" when there
// is nothing to say).
std::string status_mark(const Report& r);
std::string status_notice(const Report& r);

struct Row {
  std::string label, value;
};
// The certificate's facts, in this order, in every format: laboratory, item, customer, dates
// (or the run), operator, station, reference standard, conditions, method, software.
std::vector<Row> certificate_rows(const Report& r);
// A validation vector's applied field, with the sensor's temperature of a thermal run's:
// "(20000, 20000, 20000) at -20.0 °C".
std::string applied_text(const analysis::ValidationRow& row);

// What the ± of the results carries, beside the numbers: "± U (95 %, k = 1.96 to 2.26)" or
// "± 1σ (standard uncertainty)".
enum class Of { parameters, cross_terms, decomposition };
std::string uncertainty_label(const analysis::FitSummary& p, Of of = Of::parameters);
// The uncertainties the results show: the expanded ones where the analysis gives them, else 1σ.
analysis::ParameterFigures shown_uncertainty(const analysis::FitSummary& p);

// A table as every format prints it: the first row is the header.
using Table = std::vector<std::vector<std::string>>;
// The parameters with their uncertainty, the header saying which (uncertainty_label()).
Table results_table(const Report& r);
// "Coverage factors k: B0 (…); b (…); A from … to …", or "" without them.
std::string coverage_text(const analysis::FitSummary& p);
// b_ij, the shift of output i when axis j carries a field, with its uncertainty; empty for a
// model without them.
Table cross_terms_table(const Report& r);
// A as scale, non-orthogonality and misalignment, each with its uncertainty; empty without.
Table decomposition_table(const Report& r);
// The run's models side by side: validation RMS, leave-one-out, the largest error, result.
Table comparison_table(const Report& r);

// The sensor's power-up repeatability in a sentence, or "" when the fit does not state it.
std::string repeatability_text(const analysis::FitSummary& p);

// How the uncertainty of a reading corrected with this calibration is made (as `bench correct
// --with-uncertainty` makes it), with the run's examples; "" without an uncertainty budget.
std::string reading_uncertainty_text(const Report& r);

// A diagnostic for a person: a few words for its kind, the step, and its message without
// the analysis's shorthand ("Lack of fit: line x from y: χ² 31.2 for 8 degrees of freedom …").
std::string diagnostic_text(const analysis::Diagnostic& d);

// What the models' leave-one-out error and validation error measure, and, when the former
// ties, why it cannot tell the models apart.
std::string model_comparison_text(const Report& r);

}  // namespace hb::report::wording
