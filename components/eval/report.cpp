// fb-eval's report: totals and percentiles, the same per category (distance ring, bearing sector,
// rolling, camera, field) so weaknesses show, each run's row; a time-to-ball histogram.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "eval.hpp"
#include "fb/blackboard.hpp"

namespace fb::eval {

namespace {

double pct(std::vector<double> v, double p) {
  if (v.empty())
    return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(p * double(v.size())))];
}

std::string jnum(double d) {
  return std::isfinite(d) ? fb::to_string(fb::Value{d}) : "null";
}
// A JSON string: quotes, backslashes and control characters escaped, bytes that are not UTF-8
// replaced (a scenario file's or a binary's path is the user's, any bytes).
std::string jstr(const std::string &s) {
  return nlohmann::json(s).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}
const char *jbool(bool b) {
  return b ? "true" : "false";
}

struct Summary {
  int ok = 0, falls = 0;
  std::int64_t overlap = 0, violations = 0, steps = 0;
  std::vector<double> times, ratios, rtfs;
};

Summary summarise(const std::vector<const Run *> &runs) {
  Summary m;
  for (const Run *r : runs) {
    m.ok += r->success;
    m.falls += r->fell;
    m.steps += r->steps;
    m.overlap += r->overlap;
    m.violations += r->violations;
    if (r->wall > 0)
      m.rtfs.push_back(r->sim_s / r->wall);
    if (r->success) {
      m.times.push_back(r->time);
      if (r->oracle > 0)
        m.ratios.push_back(r->time / r->oracle);
    }
  }
  return m;
}

double rate(const Summary &m, std::size_t n) {
  return n ? double(m.ok) / double(n) : 0.0;
}

// The categories a run falls in, one per axis.
const std::vector<std::pair<const char *, std::function<std::string(const RunSetup &)>>> &axes() {
  static const std::vector<std::pair<const char *, std::function<std::string(const RunSetup &)>>> a{
      {"distance",
       [](const RunSetup &s) {
         return s.dist0 < 0.5 ? "0-0.5 m"
                : s.dist0 < 2 ? "0.5-2 m"
                : s.dist0 < 5 ? "2-5 m"
                              : "5+ m";
       }},
      {"bearing",
       [](const RunSetup &s) {
         double b = s.bearing0 * 180 / M_PI;
         return std::abs(b) <= 45   ? "front"
                : std::abs(b) > 135 ? "behind"
                : b > 0             ? "left"
                                    : "right";
       }},
      {"ball", [](const RunSetup &s) { return s.rolling() ? "rolling" : "still"; }},
      {"camera", [](const RunSetup &s) { return s.camera; }},
      // [perception]: a dark hall (lighting < 0.4) and heavy noise (sigma > 15) on their own rows.
      {"light", [](const RunSetup &s) { return s.lighting < 0.4 ? "dark" : "lit"; }},
      {"noise",
       [](const RunSetup &s) { return s.noise > 15  ? "noisy"
                                      : s.noise > 0 ? "some"
                                                    : "none"; }},
      {"field", [](const RunSetup &s) { return s.field; }}};
  return a;
}

std::string categories_json(const std::vector<Run> &runs) {
  std::string js;
  for (auto &[axis, of] : axes()) {
    std::map<std::string, std::vector<const Run *>> groups;
    for (auto &r : runs)
      groups[of(r.setup)].push_back(&r);
    for (auto &[value, g] : groups) {
      Summary m = summarise(g);
      js += std::string(js.empty() ? "" : ",\n") + "    {\"by\": \"" + axis + "\", \"value\": \"" +
            value + "\", \"runs\": " + std::to_string(g.size()) +
            ", \"successes\": " + std::to_string(m.ok) +
            ", \"success_rate\": " + jnum(rate(m, g.size())) +
            ", \"time_p50\": " + jnum(pct(m.times, 0.5)) +
            ", \"oracle_ratio_p50\": " + jnum(pct(m.ratios, 0.5)) + "}";
    }
  }
  return js;
}

std::string run_json(const Run &r) {
  const RunSetup &s = r.setup;
  return "    {\"name\": " + jstr(r.name) + ", \"success\": " + jbool(r.success) +
         ", \"stopped\": " + jbool(r.stopped) + ", \"time_s\": " + jnum(r.time) +
         ", \"distance_m\": " + jnum(r.distance) +
         ", \"bearing_deg\": " + jnum(r.bearing * 180 / M_PI) +
         ", \"start_distance_m\": " + jnum(s.dist0) +
         ", \"start_bearing_deg\": " + jnum(s.bearing0 * 180 / M_PI) +
         ", \"oracle_s\": " + jnum(r.oracle) + ", \"wall_s\": " + jnum(r.wall) +
         ", \"rolling\": " + jbool(s.rolling()) +
         ", \"ball_speed_mps\": " + jnum(std::hypot(s.vx, s.vy)) +
         ", \"noise\": " + jbool(s.noisy) + ", \"noise_sigma\": " + jnum(s.noise) +
         ", \"lighting\": " + jnum(s.lighting) + ", \"camera\": \"" + s.camera +
         "\", \"field\": \"" + s.field + "\", \"overlap_cycles\": " + std::to_string(r.overlap) +
         ", \"fell\": " + jbool(r.fell) + ", \"steps\": " + std::to_string(r.steps) +
         ", \"miss\": " + jstr(r.miss) + ", \"error\": " + jstr(r.error) + "}";
}

} // namespace

// ",\n  "components": {"NAME": "BINARY", ...}" for the components run in place of the tree's own.
static std::string components_json(const std::map<std::string, std::string> &replaced) {
  if (replaced.empty())
    return "";
  std::string js = ",\n  \"components\": {";
  for (auto &[name, binary] : replaced)
    js += (js.back() == '{' ? "" : ", ") + jstr(name) + ": " + jstr(binary);
  return js + "}";
}

std::string results_json(const std::vector<Run> &runs, std::uint64_t seed, Profile p, bool files,
                         const std::map<std::string, std::string> &replaced) {
  std::vector<const Run *> all;
  all.reserve(runs.size());
  for (auto &r : runs)
    all.push_back(&r);
  Summary m = summarise(all);
  const auto &t = m.times;
  std::string js =
      "{\n  \"profile\": \"" + std::string(files ? "files" : profile_name(p)) +
      "\",\n  \"runs\": " + std::to_string(runs.size()) +
      ",\n  \"successes\": " + std::to_string(m.ok) +
      ",\n  \"success_rate\": " + jnum(rate(m, runs.size())) +
      ",\n  \"time_to_ball_s\": {\"p50\": " + jnum(pct(t, 0.5)) +
      ", \"p90\": " + jnum(pct(t, 0.9)) +
      ", \"max\": " + jnum(t.empty() ? NAN : *std::max_element(t.begin(), t.end())) +
      "},\n  \"oracle_ratio_p50\": " + jnum(pct(m.ratios, 0.5)) +
      ",\n  \"rtf_p50\": " + jnum(pct(m.rtfs, 0.5)) +
      ",\n  \"turn_gostraight_overlap_cycles\": " + std::to_string(m.overlap) +
      ",\n  \"head_limit_violations\": " + std::to_string(m.violations) +
      ",\n  \"falls\": " + std::to_string(m.falls) + ",\n  \"steps\": " + std::to_string(m.steps) +
      ",\n  \"seed\": " + std::to_string(seed) + components_json(replaced) +
      ",\n  \"categories\": [\n" + categories_json(runs) + "\n  ],\n  \"per_run\": [\n";
  for (std::size_t i = 0; i < runs.size(); ++i)
    js += run_json(runs[i]) + (i + 1 < runs.size() ? ",\n" : "\n");
  return js + "  ]\n}\n";
}

// Time-to-ball histogram, 2 s bins up to 60 s.
bool write_histogram(const std::vector<Run> &runs, const std::string &file) {
  cv::Mat img(300, 640, CV_8UC3, cv::Scalar(255, 255, 255));
  std::vector<int> bins(30, 0);
  int ok = 0;
  for (auto &r : runs)
    if (r.success)
      ++ok, bins[std::min<std::size_t>(29, std::size_t(r.time / 2))]++;
  int mx = std::max(1, *std::max_element(bins.begin(), bins.end()));
  for (int i = 0; i < 30; ++i) {
    int h = 240 * bins[std::size_t(i)] / mx;
    cv::rectangle(img, cv::Point(20 + i * 20, 270 - h), cv::Point(20 + i * 20 + 16, 270),
                  cv::Scalar(40, 120, 220), cv::FILLED);
  }
  cv::putText(img,
              "time to ball [s], 0..60, successes " + std::to_string(ok) + "/" +
                  std::to_string(runs.size()),
              cv::Point(20, 292), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1);
  try {
    return cv::imwrite(file, img);
  } catch (const cv::Exception &) { // an unknown extension
    return false;
  }
}

std::string progress_line(const Run &r, std::size_t i, std::size_t n) {
  const RunSetup &s = r.setup;
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "fb-eval: [%zu/%zu] %-12s %s t=%5.1fs (oracle %5.1fs) d=%.3fm bearing=%+5.1fdeg "
                "| from %.2fm %+4.0fdeg%s %s %s%s%s",
                i + 1, n, r.name.c_str(), r.success ? "ok  " : "FAIL", r.time, r.oracle, r.distance,
                r.bearing * 180 / M_PI, s.dist0, s.bearing0 * 180 / M_PI,
                s.rolling() ? " rolling" : "", s.camera.c_str(), s.field.c_str(),
                r.miss.empty() ? "" : (" (" + r.miss + ")").c_str(),
                r.error.empty() ? "" : (" (" + r.error + ")").c_str());
  return buf;
}

} // namespace fb::eval
