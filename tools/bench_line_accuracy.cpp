// Benchmark (prints JSON; not a test): accuracy of the laser-line centres on synthetic stripes
// with exactly known centre curves (test/support/synthetic_stripes.h), against the issue 3
// targets, with the centre of mass and the three-point parabola side by side.
//   bench_line_accuracy [--set all|clean|noisy|arcs|colour] [--seeds N]
//                       [--filter-factor F] [--filter-min PX]
// One JSON object: "configurations" (one object per configuration) and "summary" (every
// figure next to its target). For each configuration, RMS and bias are over the centres whose
// foot lies in the stripe's interior (away from the image border and the stripe's ends by
// `margin_px`); completeness is over that interior; false points are counted over the image.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "../test/support/synthetic_stripes.h"
#include "scanner/core/line_estimators_baseline.h"
#include "scanner/core/line_extraction.h"
#include "tool_args.h"

namespace {

using namespace scanner;
using namespace scanner::synthetic;

// Targets of issue 3, "Accuracy, measured".
constexpr double kCleanRmsTargetPx = 0.01;
constexpr double kCrbRatioTarget = 1.5;
constexpr double kCompletenessTarget = 0.99;
constexpr double kFalseTarget = 0.005;

struct Config {
  std::string kind = "line";  // line | arc
  double angle_deg = 0, offset_px = 0;  // line
  double radius_px = 0;                 // arc
  double sigma_px = 2;
  bool sixteen_bit = false, bgr = false;
  double snr = 0;  // 0: noise-free
};

// Errors of one estimator over all images of a configuration.
struct Pooled {
  size_t points = 0, judged = 0, false_points = 0;
  double sum2 = 0, sum = 0, max = 0, completeness_min = 1, completeness_sum = 0;
  int images = 0;
  void add(const Accuracy& a) {
    points += a.points;
    judged += a.judged;
    false_points += a.false_points;
    sum2 += a.rms_px * a.rms_px * a.judged;
    sum += a.mean_signed_px * a.judged;
    max = std::max(max, a.max_px);
    completeness_min = std::min(completeness_min, a.completeness);
    completeness_sum += a.completeness;
    ++images;
  }
  double rms() const { return judged ? std::sqrt(sum2 / judged) : NAN; }
  double bias() const { return judged ? sum / judged : NAN; }
  double completeness() const { return images ? completeness_sum / images : 0; }
  double falseFraction() const { return points ? double(false_points) / points : 0; }
};

std::string number(double x, int precision = 5) {
  if (!std::isfinite(x)) return "null";
  std::ostringstream s;
  s << std::setprecision(precision) << x;
  return s.str();
}

std::string json(const Pooled& p) {
  std::ostringstream s;
  s << "{\"rms_px\": " << number(p.rms()) << ", \"bias_px\": " << number(p.bias())
    << ", \"max_px\": " << number(p.max) << ", \"completeness\": " << number(p.completeness())
    << ", \"completeness_min\": " << number(p.completeness_min)
    << ", \"false_fraction\": " << number(p.falseFraction()) << ", \"points\": " << p.points
    << ", \"judged\": " << p.judged << "}";
  return s.str();
}

StripeSpec specOf(const Config& c) {
  StripeSpec s;
  s.sigma_px = c.sigma_px;
  s.sixteen_bit = c.sixteen_bit;
  s.bgr = c.bgr;
  s.snr = c.snr;
  if (c.kind == "line") {
    s.width = s.height = 256;
    s.curve = lineAcrossImage(s.width, s.height, c.angle_deg, c.offset_px);
  } else {
    s.curve = arcAcrossImage(c.radius_px, c.sigma_px, &s.width, &s.height);
  }
  return s;
}

struct Result {
  Config config;
  double filter_sigma_px = 0, margin_px = 0, interior_px = 0;
  Pooled steger, com, parabola;
  double crb_px = NAN, crb_window_px = NAN;
  double ratio() const { return steger.rms() / crb_px; }
  bool beatsBoth() const {
    return steger.rms() < com.rms() && steger.rms() < parabola.rms();
  }
};

Result run(const Config& c, int seeds, const Tuning& tuning) {
  Result r;
  r.config = c;
  StripeSpec spec = specOf(c);
  const LineExtractorOptions options = extractorOptions(spec, tuning);
  const LineExtractor extractor(options);
  r.filter_sigma_px = options.steger.sigma_px;
  r.margin_px = std::ceil(3.0 * (r.filter_sigma_px + spec.sigma_px)) + 2.0;
  const Span span = interiorSpan(spec.curve, spec.width, spec.height, r.margin_px);
  r.interior_px = span.length();
  const bool near_vertical = c.kind == "arc" || std::abs(std::cos(c.angle_deg * kPi / 180)) >=
                                                    std::sqrt(0.5) - 1e-9;
  const PeakEstimatorOptions peak = peakOptions(spec, near_vertical);
  const int images = c.snr > 0 ? seeds : 1;
  for (int i = 0; i < images; ++i) {
    spec.seed = 1000 + i;
    const RenderedStripe stripe = renderStripe(spec);
    r.steger.add(judge(spec.curve, centresOf(extractor.extract(stripe.image, stripe.encoding)),
                       span));
    const cv::Mat signal =
        laserSignal(stripe.image, stripe.encoding, options.segmentation.color);
    r.com.add(judge(spec.curve, centresOf(centreOfMassPeaks(signal, peak)), span));
    r.parabola.add(judge(spec.curve, centresOf(parabolaPeaks(signal, peak)), span));
    if (i == 0 && c.snr > 0) {
      r.crb_px = crbAcrossLine(spec, stripe.noise, span).rms_px;
      r.crb_window_px = alongWindowBound(r.crb_px, r.filter_sigma_px);
    }
  }
  return r;
}

std::string json(const Result& r) {
  const Config& c = r.config;
  std::ostringstream s;
  s << "{\"kind\": \"" << c.kind << "\", ";
  if (c.kind == "line") {
    s << "\"angle_deg\": " << number(c.angle_deg) << ", \"offset_px\": " << number(c.offset_px);
  } else {
    s << "\"radius_px\": " << number(c.radius_px);
  }
  s << ", \"profile_sigma_px\": " << number(c.sigma_px)
    << ", \"encoding\": \"" << (c.bgr ? "bgr" : "mono") << (c.sixteen_bit ? "16" : "8")
    << "\", \"snr\": " << number(c.snr) << ", \"filter_sigma_px\": " << number(r.filter_sigma_px)
    << ", \"margin_px\": " << number(r.margin_px)
    << ", \"interior_px\": " << number(r.interior_px, 4) << ",\n    \"steger\": " << json(r.steger)
    << ",\n    \"centre_of_mass\": " << json(r.com) << ",\n    \"parabola\": " << json(r.parabola);
  if (c.snr > 0) {
    s << ",\n    \"crb_px\": " << number(r.crb_px)
      << ", \"crb_along_filter_window_px\": " << number(r.crb_window_px)
      << ", \"steger_rms_over_crb\": " << number(r.ratio(), 4)
      << ", \"steger_rms_over_crb_along_filter_window\": "
      << number(r.steger.rms() / r.crb_window_px, 4);
  }
  s << ", \"steger_beats_both\": " << (r.beatsBoth() ? "true" : "false") << "}";
  return s.str();
}

std::vector<Config> configurations(const std::string& set) {
  std::vector<Config> out;
  const bool all = set == "all";
  if (all || set == "clean") {
    for (bool sixteen : {false, true}) {
      for (double sigma : {1.0, 1.5, 2.0, 3.0, 4.0, 6.0}) {
        for (double angle : {0.0, 3.0, 10.0, 22.5, 30.0, 45.0, 60.0, 77.0, 90.0, 135.0}) {
          for (double offset : {0.0, 0.15, 0.3, 0.5}) {
            Config c;
            c.angle_deg = angle;
            c.offset_px = offset;
            c.sigma_px = sigma;
            c.sixteen_bit = sixteen;
            out.push_back(c);
          }
        }
      }
    }
  }
  if (all || set == "noisy") {
    for (bool sixteen : {false, true}) {
      for (double snr : {10.0, 20.0, 50.0, 100.0}) {
        for (double sigma : {1.0, 2.0, 3.0, 4.0, 6.0}) {
          for (double angle : {0.0, 30.0, 45.0, 80.0}) {
            Config c;
            c.angle_deg = angle;
            c.offset_px = 0.25;
            c.sigma_px = sigma;
            c.sixteen_bit = sixteen;
            c.snr = snr;
            out.push_back(c);
          }
        }
      }
    }
  }
  if (all || set == "arcs") {
    const std::vector<std::pair<double, double>> arcs = {
        {25, 1}, {50, 1}, {50, 2}, {100, 2}, {100, 4}, {200, 4}, {200, 6}};
    for (double snr : {0.0, 20.0, 50.0}) {
      for (bool sixteen : {false, true}) {
        if (snr > 0 && sixteen) continue;
        for (const auto& [radius, sigma] : arcs) {
          Config c;
          c.kind = "arc";
          c.radius_px = radius;
          c.sigma_px = sigma;
          c.sixteen_bit = sixteen;
          c.snr = snr;
          out.push_back(c);
        }
      }
    }
  }
  if (all || set == "colour") {
    for (double snr : {0.0, 20.0, 50.0}) {
      for (double sigma : {1.5, 3.0}) {
        for (double angle : {10.0, 45.0}) {
          Config c;
          c.angle_deg = angle;
          c.offset_px = 0.25;
          c.sigma_px = sigma;
          c.bgr = true;
          c.snr = snr;
          out.push_back(c);
        }
      }
    }
  }
  return out;
}

std::string label(const Result& r) {
  const Config& c = r.config;
  std::ostringstream s;
  s << c.kind << (c.kind == "line" ? " angle " + number(c.angle_deg) + " offset " +
                                         number(c.offset_px)
                                   : " R " + number(c.radius_px))
    << " sigma " << number(c.sigma_px) << " " << (c.bgr ? "bgr" : "mono")
    << (c.sixteen_bit ? "16" : "8") << " snr " << number(c.snr);
  return s.str();
}

// Summary of the results against the targets.
std::string summary(const std::vector<Result>& results) {
  double clean_worst = 0, ratio_worst = 0, window_ratio_worst = 0, completeness_min = 1;
  double false_max = 0;
  int beats = 0, noisy = 0, clean = 0, without_centres = 0;
  std::vector<std::string> failures;
  for (const Result& r : results) {
    const bool is_clean = r.config.snr <= 0;
    const double rms = r.steger.rms();
    std::vector<std::string> why;
    if (r.steger.judged == 0) {
      ++without_centres;
      why.push_back("no centres found");
    } else if (is_clean) {
      clean_worst = std::max(clean_worst, rms);
      if (!(rms <= kCleanRmsTargetPx)) why.push_back("rms " + number(rms, 3));
    } else {
      ratio_worst = std::max(ratio_worst, r.ratio());
      window_ratio_worst = std::max(window_ratio_worst, r.steger.rms() / r.crb_window_px);
      if (!(r.ratio() <= kCrbRatioTarget)) why.push_back("rms/crb " + number(r.ratio(), 3));
    }
    ++(is_clean ? clean : noisy);
    // Noise-free, the per-row estimators are exact wherever the stripe is symmetric about a
    // row's pixels (a line through pixel centres or along their borders), so "Steger beats both"
    // is judged on the noisy configurations; the noise-free figures of all three are printed.
    if (!is_clean) {
      if (r.beatsBoth()) {
        ++beats;
      } else {
        why.push_back("not better than com " + number(r.com.rms(), 3) + " / parabola " +
                      number(r.parabola.rms(), 3));
      }
    }
    completeness_min = std::min(completeness_min, r.steger.completeness_min);
    false_max = std::max(false_max, r.steger.falseFraction());
    if (r.steger.completeness_min < kCompletenessTarget) {
      why.push_back("completeness " + number(r.steger.completeness_min, 4));
    }
    if (r.steger.falseFraction() >= kFalseTarget) {
      why.push_back("false " + number(r.steger.falseFraction(), 3));
    }
    if (!why.empty()) {
      std::string w = label(r) + ":";
      for (const std::string& x : why) w += " " + x + ";";
      failures.push_back(w);
    }
  }
  std::ostringstream s;
  s << "{\"configurations\": " << results.size() << ", \"noise_free\": " << clean
    << ", \"noisy\": " << noisy << ", \"without_centres\": " << without_centres
    << ",\n  \"noise_free_rms_worst_px\": " << number(clean_worst)
    << ", \"target_px\": " << kCleanRmsTargetPx
    << ",\n  \"rms_over_crb_worst\": " << number(ratio_worst, 4)
    << ", \"target_ratio\": " << kCrbRatioTarget
    << ", \"rms_over_crb_along_filter_window_worst\": " << number(window_ratio_worst, 4)
    << ",\n  \"steger_beats_both_with_noise\": " << beats << ", \"of\": " << noisy
    << ",\n  \"completeness_min\": " << number(completeness_min)
    << ", \"target_completeness\": " << kCompletenessTarget
    << ",\n  \"false_fraction_max\": " << number(false_max)
    << ", \"target_false\": " << kFalseTarget << ",\n  \"failures\": [";
  for (size_t i = 0; i < failures.size(); ++i) {
    s << (i ? ",\n    " : "\n    ") << "\"" << failures[i] << "\"";
  }
  s << "]}";
  return s.str();
}


}  // namespace

int main(int argc, char** argv) {
  const scanner::tools::ToolArgs args(
      argc, argv,
      "usage: bench_line_accuracy [--set all|clean|noisy|arcs|colour] [--seeds N]\n"
      "                           [--filter-factor F] [--filter-min PX]\n",
      {}, {"set", "seeds", "filter-factor", "filter-min"});
  const std::string set = args.get("set", "all");
  const int seeds = args.integer("seeds", 4, 1, 1000);
  Tuning tuning;
  tuning.filter_sigma_factor =
      args.number("filter-factor", tuning.filter_sigma_factor, 0.0, 100.0);
  tuning.filter_sigma_min_px = args.number("filter-min", tuning.filter_sigma_min_px, 0.0, 100.0);
  const std::vector<Config> configs = configurations(set);
  if (configs.empty()) args.fail("unknown set '" + set + "'");
  cv::setNumThreads(1);
  try {
    std::vector<Result> results;
    std::cout << "{\"filter_sigma_rule\": \"sigma_f = max(" << tuning.filter_sigma_min_px
              << ", " << tuning.filter_sigma_factor << " * profile sigma)\", \"seeds\": " << seeds
              << ",\n\"configurations\": [\n";
    for (size_t i = 0; i < configs.size(); ++i) {
      results.push_back(run(configs[i], seeds, tuning));
      std::cout << (i ? ",\n  " : "  ") << json(results.back()) << std::flush;
    }
    std::cout << "\n],\n\"summary\": " << summary(results) << "}\n";
  } catch (const std::exception& e) {
    std::cerr << "bench_line_accuracy: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
