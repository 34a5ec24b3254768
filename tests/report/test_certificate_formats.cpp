// One certificate in every format: the PDF, the HTML and the Markdown carry the same title,
// the same rows, the same results with the same named uncertainty, the same words for what the
// analysis found, and a simulated run says so on every page of each.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "figures/report_figures.hpp"
#include "hb/analysis/correct.hpp"
#include "hb/calib/uncertainty.hpp"
#include "hb/report/report.hpp"
#include "hb/sim/physics.hpp"
#include "numbers.hpp"
#include "readable_text.hpp"
#include "run_fixture.hpp"

namespace hb::test {
namespace {

constexpr const char* kCustomerFormats[] = {"pdf", "html", "md"};

// What a reader of `format` reads: without the HTML's tags and entities or the Markdown's
// backslashes, and with every run of white space (a PDF's line breaks too) one space.
std::string plain(const std::string& format, const std::string& text) {
  std::string s;
  if (format == "html") {
    std::string page = text;  // without its style sheet, which no reader reads
    if (const auto a = page.find("<style>"), b = page.find("</style>");
        a != std::string::npos && b != std::string::npos)
      page.erase(a, b - a);
    bool in_tag = false;
    for (char c : page) {
      if (c == '<') in_tag = true;
      if (!in_tag) s += c;
      if (c == '>') {
        in_tag = false;
        s += ' ';
      }
    }
  } else if (format == "md") {
    for (std::size_t i = 0; i < text.size(); ++i)
      if (!(text[i] == '\\' && i + 1 < text.size() &&
            std::ispunct(static_cast<unsigned char>(text[i + 1]))))
        s += text[i];
  } else {
    s = text;
  }
  if (format != "pdf")
    for (const auto& [entity, c] : std::vector<std::pair<std::string, std::string>>{
             {"&lt;", "<"}, {"&gt;", ">"}, {"&quot;", "\""}, {"&#39;", "'"}, {"&amp;", "&"}})
      for (auto at = s.find(entity); at != std::string::npos; at = s.find(entity, at))
        s.replace(at, entity.size(), c);
  std::string out;
  for (char c : s) {
    const bool space = std::isspace(static_cast<unsigned char>(c));
    if (space && (out.empty() || out.back() == ' ')) continue;
    out += space ? ' ' : c;
  }
  return out;
}

std::string vec_text(const Vec3& v, int decimals) { return report::numbers::vec(v, decimals); }

class CertificateFormats : public RunFixtureTest {
 protected:
  void SetUp() override { store_.emplace(open_store(db_path())); }

  // A calibration run with a named lab and customer, and its certificate.
  Report certificate(const std::string& recipe_path, const std::string& sim_json = "{}") {
    NewRun run;
    run.db_path = db_path();
    run.customer = "Acme Geophysics";
    run.operator_name = "A. Tech";
    run.config.station.lab.name = "Magnetics Lab";
    run.config.station.lab.address = "1 Coil Road";
    run.config.sim = nlohmann::json::parse(sim_json);
    RunHooks hooks;
    hooks.assume_yes = true;
    const auto end = run_recipe(*store_, load_recipe(recipe_path), run, hooks);
    publish(*store_, end.run_id, "", hooks);
    return build_report(*store_, end.run_id, "");
  }

  std::map<std::string, std::string> read(const Report& r, const std::string& name) {
    std::map<std::string, std::string> out;
    for (const auto& [format, text] : readable_text(r, dir_.file(name)))
      out[format] = plain(format, text);
    return out;
  }

  std::optional<db::Store> store_;
};

// A check run's Markdown said "Calibration report" while its PDF said CHECK REPORT.
TEST_F(CertificateFormats, EveryFormatOfACheckRunHasTheSameTitle) {
  const auto end = run(*store_, "quick.json");
  const Report r = build_report(*store_, end.run_id, "");
  ASSERT_EQ(r.run.purpose, "check");
  const auto text = read(r, "check");
  EXPECT_NE(text.at("pdf").find("CHECK REPORT"), std::string::npos) << text.at("pdf");
  EXPECT_NE(text.at("html").find("Check report: sensor SIM-0001"), std::string::npos);
  EXPECT_NE(text.at("md").find("# Check report: sensor SIM-0001"), std::string::npos)
      << text.at("md");
  for (const char* format : kCustomerFormats) {
    std::string lower = text.at(format);
    for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    EXPECT_EQ(lower.find("calibration report"), std::string::npos) << format;
    EXPECT_EQ(lower.find("calibration certificate"), std::string::npos) << format;
  }
}

// The HTML had no Customer or Laboratory row; only the PDF named the conditions' row.
TEST_F(CertificateFormats, EveryFormatHasTheCertificatesRows) {
  const Report r = certificate(quick_calibration());
  const auto text = read(r, "rows");
  const std::pair<std::string, std::string> rows[] = {
      {"Laboratory", "Magnetics Lab, 1 Coil Road"},
      {"Customer", "Acme Geophysics"},
      {"Conditions", "ambient temperature not recorded"},
      {"Performed by (operator)", "A. Tech"}};
  for (const char* format : kCustomerFormats) {
    const std::string& t = text.at(format);
    for (const auto& [label, value] : rows) {
      // The label and its value side by side: one table row.
      const std::string expected =
          std::string(format) == "md" ? "| " + label + " | " + value + " |" : label + " " + value;
      EXPECT_NE(t.find(expected), std::string::npos) << format << ": " << expected << "\n" << t;
    }
  }
  const std::string html = render_html(r);
  EXPECT_NE(html.find("<th>Customer</th>"), std::string::npos);
  EXPECT_NE(html.find("<th>Laboratory</th>"), std::string::npos);
}

// The Markdown printed 1σ in the same "±" form as the PDF's U, without saying which.
TEST_F(CertificateFormats, EveryFormatNamesTheUncertaintyBesideTheNumbers) {
  const Report r = certificate(quick_calibration());
  ASSERT_TRUE(r.parameters.expanded);
  const auto& p = r.parameters;
  // The B0 x row as the results show it: the value and its U.
  const std::string b0 = report::numbers::plus_minus(p.B0_nT[0], p.expanded->B0_nT[0], 2);
  const auto text = read(r, "labels");
  for (const char* format : kCustomerFormats) {
    const std::string& t = text.at(format);
    const auto label = t.find("± U (95 %, k = ");
    EXPECT_NE(label, std::string::npos) << format << "\n" << t;
    EXPECT_NE(t.find(b0, label), std::string::npos) << format << ": " << b0;
    EXPECT_EQ(t.find(report::numbers::plus_minus(p.B0_nT[0], p.B0_sigma_nT[0], 2)),
              std::string::npos)
        << format << ": a 1σ in the place of U";
  }
}

// The certificate gave b_ij without U (Markdown) or not at all (PDF, HTML), no power-up
// repeatability, the decomposition without U (PDF, HTML), and nothing on corrected readings.
TEST_F(CertificateFormats, TheCertificateGivesCrossTermsRepeatabilityAndTheUOfAReading) {
  const Report r = certificate(quick_calibration());
  const auto& p = r.parameters;
  ASSERT_TRUE(p.b_ij_nT && p.expanded && p.expanded->decomposition && p.decomposition);
  ASSERT_TRUE(p.repeatability && p.repeatability->sd_nT);
  // The U of one reading at zero field, as `bench correct --with-uncertainty` computes it from
  // the calibration document.
  const auto doc = render_json(r);
  const auto budget = analysis::correction_budget_from_document(doc, "doc");
  const auto cal = analysis::calibration_from_document(doc, "doc", "");
  const auto u = calib::correction_uncertainty(cal, budget.components, cal.forward(Vec3::Zero()),
                                               budget.reading);
  const std::string reading_U = vec_text(Vec3(u[0].U, u[1].U, u[2].U), 1);
  const std::string cross =
      report::numbers::plus_minus((*p.b_ij_nT)(1, 2), p.expanded->b_ij_nT(1, 2), 2);
  const std::string non_orthogonality =
      report::numbers::plus_minus(p.decomposition->non_orthogonality_deg[0],
                                  p.expanded->decomposition->non_orthogonality_deg[0], 4);
  const auto text = read(r, "additions");
  for (const char* format : kCustomerFormats) {
    const std::string& t = text.at(format);
    EXPECT_NE(t.find("Cross terms b"), std::string::npos) << format;
    EXPECT_NE(t.find(cross), std::string::npos) << format << ": b_yz " << cross;
    EXPECT_NE(t.find("Power-up repeatability"), std::string::npos) << format;
    EXPECT_NE(t.find(vec_text(*p.repeatability->sd_nT, 2) + " nT"), std::string::npos) << format;
    EXPECT_NE(t.find(non_orthogonality), std::string::npos) << format << ": " << non_orthogonality;
    EXPECT_NE(t.find("bench correct --with-uncertainty"), std::string::npos) << format;
    EXPECT_NE(t.find("at zero field: U = " + reading_U + " nT"), std::string::npos)
        << format << ": " << reading_U << "\n"
        << t;
  }
}

// pdftotext's pages, split at its form feeds (the last is empty).
std::vector<std::string> pages_of(const std::string& pdf_text) {
  std::vector<std::string> pages;
  std::size_t from = 0;
  for (auto at = pdf_text.find('\f'); at != std::string::npos; at = pdf_text.find('\f', from)) {
    pages.push_back(pdf_text.substr(from, at - from));
    from = at + 1;
  }
  return pages;
}

// A run on the simulated bench had a numbered "CALIBRATION CERTIFICATE" and the word
// simulated nowhere.
TEST_F(CertificateFormats, ASimulatedRunSaysSoOnEveryPageOfEveryFormat) {
  const Report r = certificate(recipe("hmr2300-paper.json"));
  ASSERT_TRUE(r.certificate);
  EXPECT_TRUE(r.simulated);
  const auto json = render_json(r);
  EXPECT_EQ(json.at("certificate").at("simulated"), true);
  EXPECT_EQ(json.at("run").at("simulated"), true);
  std::map<std::string, std::string> raw;
  for (const auto& [format, text] : readable_text(r, dir_.file("simulated"))) raw[format] = text;
  const auto pages = pages_of(raw.at("pdf"));
  ASSERT_GE(pages.size(), 2u) << "the paper's certificate runs over pages";
  for (std::size_t k = 0; k < pages.size(); ++k)
    EXPECT_NE(pages[k].find("SIMULATED"), std::string::npos) << "page " << k + 1 << "\n"
                                                             << pages[k];
  // At the top: before the verdict and the tables.
  const std::string html = raw.at("html"), md = raw.at("md"), text = render_text(r);
  EXPECT_LT(html.find("SIMULATED"), html.find("<h1>"));
  EXPECT_LT(md.find("SIMULATED"), md.find("**Result"));
  EXPECT_EQ(text.rfind("SIMULATED", 0), 0u) << text;
}

TEST_F(CertificateFormats, ARunOnRealInstrumentsIsNotMarkedSimulated) {
  Report r = certificate(quick_calibration());
  // What the store records of a run on the lab's instruments.
  r.run.config = {{"coil", "modbus-tcp://192.168.1.20:502?unit=1"},
                  {"magnetometer", "hmr2300:///dev/ttyUSB0?baud=9600&id=00"},
                  {"power", "coil-relay"}};
  r.run.coil = {"VMS-12", "VMS12-0457", "1.0"};
  r.run.magnetometer = {"HMR2300R", "H23-88120", "2.15"};
  EXPECT_FALSE(simulated_run(r.run));
  r.simulated = simulated_run(r.run);
  EXPECT_EQ(render_json(r).at("certificate").at("simulated"), false);
  for (const auto& [format, text] : readable_text(r, dir_.file("real"))) {
    std::string lower = text;
    for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (format != "json") {  // whose configuration says nothing of a simulator either
      EXPECT_EQ(plain(format, lower).find("simulated"), std::string::npos) << format;
    }
  }
  // The simulator behind the real protocols (`bench sim`) is reached by ordinary URIs, but
  // answers with its own identity.
  RunInfo sensor_only = r.run, coil_only = r.run;
  sensor_only.magnetometer.firmware = sim::SensorTruth{}.firmware;
  coil_only.coil.serial = sim::CoilParams{}.serial;
  EXPECT_TRUE(simulated_run(sensor_only));
  EXPECT_TRUE(simulated_run(coil_only));
  RunInfo in_process = r.run;
  in_process.config["magnetometer"] = "sim";
  EXPECT_TRUE(simulated_run(in_process));
}

// Codes of the analysis ("lack_of_fit: chi2 …") reached the customer.
TEST_F(CertificateFormats, DiagnosticsReachACustomerInWordsAndTheJsonKeepsTheirCodes) {
  Report r = certificate(quick_calibration());
  // Diagnostics as the analysis writes them (calib's fit and its diagnostics).
  r.parameters.diagnostics = {
      {"lack_of_fit",
       "line x from y: chi2 31.2 for 8 dof, beyond what the noise explains; its uncertainty "
       "is scaled by sqrt(chi2/dof) = 1.97",
       std::nullopt},
      {"sweep_without_session_zero",
       "the field-on dwells from step 7 ran in a power session without a zero-field dwell", 7},
      {"single_session", "one zero-field session: the power-up repeatability is not measured",
       std::nullopt}};
  std::map<std::string, std::string> raw;
  for (const auto& [format, text] : readable_text(r, dir_.file("codes"))) raw[format] = text;
  raw["text"] = render_text(r);
  for (const char* format : {"pdf", "html", "md", "text"}) {
    const std::string t = plain(format, raw.at(format));
    for (const char* code :
         {"lack_of_fit", "sweep_without_session_zero", "single_session", "chi2", "sqrt("})
      EXPECT_EQ(t.find(code), std::string::npos) << format << ": " << code << "\n" << t;
    EXPECT_NE(t.find("Lack of fit"), std::string::npos) << format;
    EXPECT_NE(t.find("χ² 31.2 for 8 degrees of freedom"), std::string::npos) << format;
  }
  const auto json = render_json(r);
  EXPECT_EQ(json.at("diagnostics").at(0).at("code"), "lack_of_fit") << json.at("diagnostics");
}

// "leave-one-out 0.6 nT" stood beside three models whose validation errors were 5.7, 39.5 and
// 25.3 nT, with no word why.
TEST_F(CertificateFormats, TheModelComparisonShowsWhatSeparatesTheModels) {
  const Report r = certificate(recipe("hmr2300-paper.json"));
  ASSERT_EQ(r.comparison.size(), 3u);
  const auto text = read(r, "models");
  for (const char* format : kCustomerFormats) {
    const std::string& t = text.at(format);
    EXPECT_NE(t.find("validation RMS"), std::string::npos) << format;
    EXPECT_NE(t.find("Leave-one-out: the RMS error"), std::string::npos) << format;
    for (const auto& c : r.comparison) {
      ASSERT_TRUE(c.validation_rms_nT);
      EXPECT_NE(t.find(report::numbers::num(*c.validation_rms_nT, 1)), std::string::npos)
          << format << ": " << c.model;
    }
  }
  // On the paper's single-axis sweeps the three leave-one-out errors tie, and the report says
  // why they cannot separate the models.
  EXPECT_NE(text.at("pdf").find("cannot separate the models"), std::string::npos);
}

// A word of a PDF page where pdftotext -bbox finds it, in points from the page's top left.
struct Word {
  double x0, y0, x1, y1;
  std::string text;
  double height() const { return y1 - y0; }
};

std::vector<std::vector<Word>> pdf_words(const std::string& pdf, const std::string& prefix) {
  const std::string path = prefix + ".pdf", boxes = prefix + ".bbox.html";
  std::ofstream(path, std::ios::binary) << pdf;
  EXPECT_EQ(std::system(("pdftotext -bbox '" + path + "' '" + boxes + "'").c_str()), 0);
  std::ifstream in(boxes);
  std::vector<std::vector<Word>> pages;
  std::string line;
  while (std::getline(in, line)) {
    if (line.find("<page ") != std::string::npos) pages.emplace_back();
    const auto at = line.find("<word ");
    if (at == std::string::npos || pages.empty()) continue;
    auto attribute = [&](const char* name) {
      const auto a = line.find(std::string(name) + "=\"", at);
      return std::stod(line.substr(a + std::string(name).size() + 2));
    };
    const auto open = line.find('>', at), close = line.find("</word>");
    pages.back().push_back({attribute("xMin"), attribute("yMin"), attribute("xMax"),
                            attribute("yMax"), line.substr(open + 1, close - open - 1)});
  }
  return pages;
}

// pdftotext's box of a word is its font's ascent plus descent: for DejaVu Sans (the reports'
// font) 1901 + 483 units of 2048 to the em.
constexpr double kDejaVuBoxPerPt = (1901.0 + 483.0) / 2048.0;

// The captions under the figures were 7 pt, the plots' own text 6.5.
TEST_F(CertificateFormats, ThePdfsFigureCaptionsAreAtLeast8Points) {
  const Report r = certificate(recipe("hmr2300-paper.json"));
  const auto pages = pdf_words(render_pdf(r), dir_.file("captions"));
  std::vector<Word> words;
  for (const auto& p : pages) words.insert(words.end(), p.begin(), p.end());
  int found = 0;
  for (const auto& f : figures::report_figures(r)) {
    std::istringstream caption(f.caption);
    std::vector<std::string> first(3);
    for (auto& w : first) caption >> w;
    for (std::size_t k = 0; k + 2 < words.size(); ++k) {
      if (words[k].text != first[0] || words[k + 1].text != first[1] ||
          words[k + 2].text != first[2])
        continue;
      ++found;
      for (std::size_t j = k; j < k + 3; ++j)
        EXPECT_GE(words[j].height() / kDejaVuBoxPerPt, 8.0 - 0.01)
            << f.id << ": '" << words[j].text << "'";
      break;
    }
  }
  EXPECT_GE(found, 10) << "every figure's caption is found on the pages";
}

// Headings ("Figures", "Validation") were left alone at the foot of a page, their content on
// the next. However long the content before them (here: three more diagnostics at a time, a few
// lines), no page ends with a heading.
TEST_F(CertificateFormats, APdfPageNeverEndsWithAHeading) {
  Report r = certificate(recipe("hmr2300-paper.json"));
  constexpr double kHeadingPt = 11.0;                  // the PDF's section headings
  constexpr double kFooterTop = 841.89 - 42.0 - 12.0;  // A4, its margin, the page-number line
  for (int n = 0; n <= 24; n += 3) {
    r.parameters.diagnostics.assign(
        static_cast<std::size_t>(n),
        {"hysteresis", "the dwells at (1000, 0, 0) nT differ by (9.0, 0.1, 0.2) nT", 21});
    const auto pages = pdf_words(render_pdf(r), dir_.file("headings"));
    for (std::size_t p = 0; p + 1 < pages.size(); ++p) {
      const Word* lowest = nullptr;
      for (const auto& w : pages[p]) {
        const double pt = w.height() / kDejaVuBoxPerPt;
        if (w.y0 > kFooterTop || pt > 30.0) continue;  // the page number; a watermark
        if (!lowest || w.y1 > lowest->y1) lowest = &w;
      }
      ASSERT_TRUE(lowest);
      EXPECT_LT(lowest->height() / kDejaVuBoxPerPt, kHeadingPt - 0.5)
          << n << " diagnostics: page " << p + 1 << " ends with the heading word '" << lowest->text
          << "'";
    }
  }
}

}  // namespace
}  // namespace hb::test
