#include "hb/app/report_files.hpp"

#include <algorithm>
#include <future>

#include "hb/app/files.hpp"
#include "hb/report/formats.hpp"

namespace hb::app {

std::string certificate_prefix(const analysis::StationProfile& station, const db::RunRecord& run,
                               const std::string& book, bool simulated) {
  const std::string& when = run.ended_at ? *run.ended_at : run.started_at;
  const std::string year = when.substr(0, 4);
  const std::string number = station.id.empty() ? run.station + "-" + year + "-"
                                                : station.id + "-" + year + "-" + book + "-";
  return (simulated ? "SIM-" : "") + number;
}

std::string report_file_base(const report::Report& r, const std::string& dir) {
  // serial, UTC date and a short run UUID: unique in every database, and sorted by date in
  // a serial's folder.
  std::string date = r.run.started.substr(0, std::min<std::size_t>(10, r.run.started.size()));
  date.erase(std::remove(date.begin(), date.end(), '-'), date.end());
  const std::string serial = safe_file_name(r.serial);
  // A draft and each amendment get names of their own, so the issued certificate's files
  // never meet a draft's or an earlier certificate's.
  std::string tail;
  if (r.certificate && r.certificate->amendment > 0)
    tail += "_A" + std::to_string(r.certificate->amendment);
  if (r.certificate && r.certificate->draft()) tail += "_draft";
  return dir + "/" + serial + "/" + serial + "_" + date + "_" + r.run.uuid.substr(0, 8) + tail;
}

std::string write_report_files(const report::Report& r, const std::string& dir,
                               report::RenderThread* ahead) {
  const std::string base = report_file_base(r, dir);
  std::future<std::string> rendered;
  // Waits for the other thread before `r` can go, whatever is thrown here meanwhile.
  struct Wait {
    std::future<std::string>& f;
    ~Wait() {
      if (f.valid()) f.wait();
    }
  } wait{rendered};
  if (ahead) rendered = ahead->render(r);
  for (const auto& format : report::formats()) {
    const std::string file = base + "." + std::string(format.extension);
    const bool elsewhere = ahead && &format == &ahead->format();
    write_new_file(file, elsewhere ? rendered.get() : format.render(r));
  }
  return base;
}

}  // namespace hb::app
