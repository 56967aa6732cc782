// Accuracy of the laser-line centres on synthetic stripes with exactly known centre curves (issue
// 3, "Accuracy, measured"): the checks of tools/bench_line_accuracy with looser bounds and fewer
// configurations. First the yardstick itself (pixel integration, noise, Cramer-Rao bound), then
// the per-row baseline estimators, then Steger's detector.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "../support/synthetic_stripes.h"
#include "scanner/core/line_estimators_baseline.h"
#include "scanner/core/line_extraction.h"

namespace scanner {
namespace synthetic {
namespace {

// ---- The yardstick ------------------------------------------------------------------------------

// The quadrature that renders arcs agrees with the closed form of a straight line's pixel
// integral, including a 1 px sigma and pixels on the flank.
TEST(SyntheticStripes, QuadratureMatchesClosedFormPixelIntegral) {
  double worst = 0;
  for (double angle_deg : {0.0, 17.0, 45.0, 71.0}) {
    const Curve line = lineAcrossImage(64, 64, angle_deg, 0.37);
    const Eigen::Vector2d n = line.normalAt(0);
    for (double sigma : {1.0, 2.5}) {
      for (int v = 28; v < 36; ++v) {
        for (int u = 24; u < 40; ++u) {
          const double k = -0.5 / (sigma * sigma);
          const double numeric = detail::integratePixel<1>(line, u, v, 0.0, [&](double q) {
            return Eigen::Matrix<double, 1, 1>(std::exp(k * q * q));
          })(0);
          const double closed =
              straightPixelMean(line.signedDistance(Pixel(u, v)), n.x(), n.y(), sigma);
          worst = std::max(worst, std::abs(numeric - closed));
        }
      }
    }
  }
  std::printf("[ measure  ] quadrature vs closed form: worst %.3g (profile peak 1)\n", worst);
  EXPECT_LT(worst, 1e-9);
}

// A row across a vertical stripe holds the profile's whole integral, A sigma sqrt(2 pi), whatever
// its sub-pixel phase: the rendering conserves the light, which point samples would only
// approximate.
TEST(SyntheticStripes, RowSumIsTheProfileIntegral) {
  StripeSpec spec;
  spec.width = spec.height = 64;
  spec.sixteen_bit = true;
  spec.background = 0;
  spec.sigma_px = 1.3;
  for (double offset : {0.0, 0.21, 0.5}) {
    spec.curve = lineAcrossImage(spec.width, spec.height, 0.0, offset);
    const RenderedStripe r = renderStripe(spec);
    const double sum = cv::sum(r.expected.row(10))[0];
    EXPECT_NEAR(sum, 257.0 * spec.amplitude * spec.sigma_px * std::sqrt(2 * kPi), 1e-6)
        << "offset " << offset;
  }
}

// The rendered noise has the variance the spec's SNR promises at the peak and that the noise
// model (shot + read + rounding) gives on the background.
TEST(SyntheticStripes, NoiseMatchesTheSnrDefinition) {
  StripeSpec spec;
  spec.width = 64;
  spec.height = 2000;
  spec.sigma_px = 4.0;
  spec.sixteen_bit = true;
  spec.snr = 20;
  spec.curve = lineAcrossImage(spec.width, spec.height, 0.0, 0.0);  // through column 32
  const RenderedStripe r = renderStripe(spec);
  auto columnVariance = [&](int u) {
    double sum = 0, sum2 = 0;
    for (int v = 0; v < spec.height; ++v) {
      const double d = r.image.at<uint16_t>(v, u) - r.expected.at<double>(v, u);
      sum += d;
      sum2 += d * d;
    }
    const double mean = sum / spec.height;
    return sum2 / spec.height - mean * mean;
  };
  // Column 32 is the peak; its expected value is a little under background + amplitude because
  // of the pixel integration, so compare with the model at that value.
  const double peak_mu = r.expected.at<double>(0, 32);
  EXPECT_NEAR(std::sqrt(columnVariance(32)) / std::sqrt(r.noise.varianceDn2(peak_mu)), 1.0, 0.05);
  EXPECT_NEAR(spec.amplitude * 257.0 / std::sqrt(r.noise.varianceDn2(257.0 * (spec.amplitude +
                                                                               spec.background)) -
                                                 1.0 / 12),
              spec.snr, 1e-9);
  const double bg_mu = r.expected.at<double>(0, 0);
  EXPECT_NEAR(std::sqrt(columnVariance(0)) / std::sqrt(r.noise.varianceDn2(bg_mu)), 1.0, 0.05);
}

// For a wide vertical stripe under (nearly) constant noise variance v, the per-1-px bound tends
// to the continuous one, sqrt(2 sigma v / (A^2 sqrt(pi))): the Fisher information of the position
// is A^2 / v times the integral of the profile's squared slope, sqrt(pi) / (2 sigma).
TEST(SyntheticStripes, CrbMatchesTheContinuousLimit) {
  StripeSpec spec;
  spec.width = spec.height = 96;
  spec.sigma_px = 4.0;
  spec.sixteen_bit = true;
  spec.snr = 30;
  spec.read_noise_share = 0.999;  // read noise only, in effect: variance independent of signal
  spec.curve = lineAcrossImage(spec.width, spec.height, 0.0, 0.0);
  const NoiseModel noise = noiseModelOf(spec);
  const Span span = interiorSpan(spec.curve, spec.width, spec.height, 20);
  const CrbResult crb = crbAcrossLine(spec, noise, span);
  const double amp = 257.0 * spec.amplitude;
  const double v = noise.varianceDn2(257.0 * spec.background);
  const double limit = std::sqrt(2.0 * spec.sigma_px * v / (amp * amp * std::sqrt(kPi)));
  std::printf("[ measure  ] CRB %.5f px, continuous limit %.5f px\n", crb.rms_px, limit);
  EXPECT_EQ(crb.std_px.size(), static_cast<size_t>(std::floor(span.length())));
  EXPECT_NEAR(crb.rms_px / limit, 1.0, 0.02);
}

// The judge: a known offset of every centre is measured as such, gaps cost completeness, and
// far points are false.
TEST(SyntheticStripes, JudgeMeasuresOffsetsGapsAndFalsePoints) {
  const Curve line = lineAcrossImage(100, 100, 0.0, 0.0);  // u = 50
  const double sign = line.normalAt(0).x();                 // which way the normal points
  std::vector<Pixel> centres;
  for (int v = 0; v < 100; ++v) {
    if (v >= 40 && v < 50) continue;  // a 10 px gap
    centres.emplace_back(50 + 0.1 * sign, v);
  }
  centres.emplace_back(55, 20);  // 5 px off: false
  const Span span = interiorSpan(line, 100, 100, 10);
  const Accuracy a = judge(line, centres, span);
  EXPECT_NEAR(a.rms_px, 0.1, 1e-12);
  EXPECT_NEAR(a.mean_signed_px, 0.1, 1e-12);
  EXPECT_EQ(a.false_points, 1u);
  // Centres at v = 39 and 50 cover up to 0.75 px either side: 11 - 1.5 px of the span is bare.
  EXPECT_NEAR(a.completeness, 1.0 - 9.5 / span.length(), 0.01);
}

// ---- The baseline estimators ------------------------------------------------------------------

TEST(BaselineEstimators, CentreOfMassAndParabolaOnKnownRows) {
  cv::Mat signal = cv::Mat::zeros(2, 7, CV_32F);
  const float row0[7] = {0, 0, 2, 4, 3, 0, 0};
  const float row1[7] = {0, 1, 1, 1, 1, 1, 0};  // peak 1: below min_peak, no centre
  for (int u = 0; u < 7; ++u) {
    signal.at<float>(0, u) = row0[u];
    signal.at<float>(1, u) = row1[u];
  }
  PeakEstimatorOptions o;
  o.min_peak = 2.0;
  o.half_window = 3;
  const std::vector<LinePoint> com = centreOfMassPeaks(signal, o);
  ASSERT_EQ(com.size(), 1u);
  EXPECT_NEAR(com[0].u, (2 * 2 + 3 * 4 + 4 * 3) / 9.0, 1e-6);
  EXPECT_EQ(com[0].v, 0.0f);
  o.threshold = 1.0;  // weights 1, 3, 2
  EXPECT_NEAR(centreOfMassPeaks(signal, o).at(0).u, (2 * 1 + 3 * 3 + 4 * 2) / 6.0, 1e-6);
  const std::vector<LinePoint> parabola = parabolaPeaks(signal, o);
  ASSERT_EQ(parabola.size(), 1u);
  EXPECT_NEAR(parabola[0].u, 3 + 0.5 * (2.0 - 3.0) / (2.0 - 8.0 + 3.0), 1e-6);
  // Columns: the same row transposed gives the same centre in v.
  o.axis = ScanAxis::kColumns;
  const cv::Mat column = signal.t();
  EXPECT_NEAR(parabolaPeaks(column, o).at(0).v, parabola[0].u, 1e-6);
  EXPECT_EQ(parabolaPeaks(column, o).at(0).u, 0.0f);
  o.half_window = 0;
  EXPECT_THROW(centreOfMassPeaks(signal, o), std::invalid_argument);
  EXPECT_THROW(parabolaPeaks(cv::Mat::zeros(3, 3, CV_8U), o), std::invalid_argument);
}

TEST(BaselineEstimators, GreyCentroidOnKnownRowsOfAColourImage) {
  // Grey levels 0 0 20 40 30 0 0 in row 0 (a brightest pixel of 40 at u = 3), 10 everywhere in
  // row 1 (below min_peak: no centre). A grey pixel's BGR values are all its level.
  cv::Mat grey = cv::Mat::zeros(2, 7, CV_8U);
  const uint8_t row0[7] = {0, 0, 20, 40, 30, 0, 0};
  for (int u = 0; u < 7; ++u) {
    grey.at<uint8_t>(0, u) = row0[u];
    grey.at<uint8_t>(1, u) = 10;
  }
  cv::Mat bgr;
  cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
  PeakEstimatorOptions o;
  o.min_peak = 25.0;
  o.half_window = 3;
  o.threshold = 10.0;  // weights 10, 30, 20
  for (const cv::Mat& image : {grey, bgr}) {
    const std::vector<LinePoint> c = greyCentroidPeaks(image, o);
    ASSERT_EQ(c.size(), 1u);
    EXPECT_NEAR(c[0].u, (2 * 10 + 3 * 30 + 4 * 20) / 60.0, 1e-6);
    EXPECT_EQ(c[0].v, 0.0f);
    EXPECT_EQ(c[0].strength, 40.0f);
  }
  // A window of one pixel either side still weighs all three.
  o.half_window = 1;
  EXPECT_NEAR(greyCentroidPeaks(grey, o).at(0).u, 190.0 / 60.0, 1e-6);
  o.axis = ScanAxis::kColumns;
  const cv::Mat column = grey.t();
  EXPECT_NEAR(greyCentroidPeaks(column, o).at(0).v, 190.0 / 60.0, 1e-6);
  EXPECT_EQ(greyCentroidPeaks(column, o).at(0).u, 0.0f);
  o.half_window = 0;
  EXPECT_THROW(greyCentroidPeaks(grey, o), std::invalid_argument);
  o.half_window = 3;
  EXPECT_THROW(greyCentroidPeaks(cv::Mat::zeros(3, 3, CV_32F), o), std::invalid_argument);
}

// ---- Steger's detector --------------------------------------------------------------------------

// One estimator's errors pooled over several images of one stripe: RMS over all judged centres,
// the worst image's completeness, false points over all centres.
struct Pooled {
  size_t judged = 0, points = 0, false_points = 0;
  double sum2 = 0, sum = 0, completeness = 1.0;
  void add(const Accuracy& a) {
    judged += a.judged;
    points += a.points;
    false_points += a.false_points;
    sum2 += a.rms_px * a.rms_px * a.judged;
    sum += a.mean_signed_px * a.judged;
    completeness = std::min(completeness, a.completeness);
  }
  double rms() const { return judged ? std::sqrt(sum2 / judged) : 1e9; }
  double bias() const { return judged ? sum / judged : 0.0; }
  double falseFraction() const { return points ? double(false_points) / points : 0.0; }
};

struct Measured {
  Pooled steger, com, parabola;
  double crb_px = 0;
};

// Renders a spec `images` times (seeds 1..images), runs the three estimators tuned for it
// (synthetic::extractorOptions, peakOptions) and pools their errors.
Measured measure(StripeSpec spec, bool near_vertical, int images = 1) {
  const LineExtractorOptions options = extractorOptions(spec);
  const LineExtractor extractor(options);
  const double margin = std::ceil(3.0 * (options.steger.sigma_px + spec.sigma_px)) + 2.0;
  const Span span = interiorSpan(spec.curve, spec.width, spec.height, margin);
  const PeakEstimatorOptions peak = peakOptions(spec, near_vertical);
  Measured m;
  for (int i = 0; i < images; ++i) {
    spec.seed = 1 + i;
    const RenderedStripe r = renderStripe(spec);
    m.steger.add(judge(spec.curve, centresOf(extractor.extract(r.image, r.encoding)), span));
    const cv::Mat signal = laserSignal(r.image, r.encoding, options.segmentation.color);
    m.com.add(judge(spec.curve, centresOf(centreOfMassPeaks(signal, peak)), span));
    m.parabola.add(judge(spec.curve, centresOf(parabolaPeaks(signal, peak)), span));
    if (i == 0 && spec.snr > 0) m.crb_px = crbAcrossLine(spec, r.noise, span).rms_px;
  }
  return m;
}

StripeSpec lineSpec(double angle_deg, double offset_px, double sigma_px, bool sixteen_bit = false,
                    double snr = 0) {
  StripeSpec s;
  s.width = s.height = 160;
  s.curve = lineAcrossImage(s.width, s.height, angle_deg, offset_px);
  s.sigma_px = sigma_px;
  s.sixteen_bit = sixteen_bit;
  s.snr = snr;
  return s;
}

bool nearVertical(double angle_deg) {
  return std::abs(std::cos(angle_deg * kPi / 180.0)) >= std::sqrt(0.5) - 1e-9;
}

// Noise-free stripes: centres within 0.02 px RMS of the true line, over angles (with a line
// along pixel borders among them), widths and both bit depths; all of the line found.
TEST(LineAccuracy, NoiseFreeStraightLines) {
  struct Case {
    double angle_deg, offset_px, sigma_px;
    bool sixteen_bit;
  };
  const std::vector<Case> cases = {
      {0, 0.3, 1.0, false}, {0, 0.5, 2.0, false}, {10, 0.0, 1.0, false}, {30, 0.2, 1.0, false},
      {45, 0.25, 1.5, false}, {80, 0.1, 3.0, false}, {30, 0.0, 2.0, true}, {60, 0.4, 6.0, true}};
  for (const Case& c : cases) {
    const Measured m = measure(lineSpec(c.angle_deg, c.offset_px, c.sigma_px, c.sixteen_bit),
                               nearVertical(c.angle_deg));
    std::printf("[ measure  ] line %5.1f deg, offset %.2f, sigma %.1f, %s: Steger RMS %.4f px, "
                "completeness %.4f, false %zu of %zu; CoM %.4f, parabola %.4f\n",
                c.angle_deg, c.offset_px, c.sigma_px, c.sixteen_bit ? "16-bit" : "8-bit",
                m.steger.rms(), m.steger.completeness, m.steger.false_points, m.steger.points,
                m.com.rms(), m.parabola.rms());
    SCOPED_TRACE(testing::Message() << "angle " << c.angle_deg << " offset " << c.offset_px
                                    << " sigma " << c.sigma_px);
    EXPECT_GT(m.steger.judged, 100u);
    EXPECT_LT(m.steger.rms(), 0.02);
    EXPECT_GT(m.steger.completeness, 0.98);
    EXPECT_LT(m.steger.falseFraction(), 0.01);
  }
}

// A curved stripe (radius 50 px, sigma 2 px, noise-free): smoothing a curved ridge pulls its
// maximum towards the centre of curvature by sigma_f^2 / (2 R), 0.04 px here unless corrected.
TEST(LineAccuracy, NoiseFreeArc) {
  StripeSpec spec;
  spec.sigma_px = 2.0;
  spec.curve = arcAcrossImage(50.0, spec.sigma_px, &spec.width, &spec.height);
  const Measured m = measure(spec, true);
  std::printf("[ measure  ] arc R 50, sigma 2: Steger RMS %.4f px (bias %+.4f), completeness "
              "%.4f; CoM %.4f, parabola %.4f\n",
              m.steger.rms(), m.steger.bias(), m.steger.completeness, m.com.rms(),
              m.parabola.rms());
  EXPECT_GT(m.steger.judged, 30u);
  EXPECT_LT(m.steger.rms(), 0.02);
  EXPECT_GT(m.steger.completeness, 0.98);
  EXPECT_LT(m.steger.falseFraction(), 0.01);
}

// Noisy stripes (shot + read noise, SNR 20 and 50): Steger within twice the per-1-px Cramer-Rao
// bound of the image and better than both per-row estimators; the line found, nothing false.
TEST(LineAccuracy, NoisyStraightLinesNearTheCramerRaoBound) {
  struct Case {
    double angle_deg, sigma_px, snr;
    bool sixteen_bit;
  };
  const std::vector<Case> cases = {
      {0, 1.0, 50, false}, {30, 1.5, 20, false}, {45, 3.0, 20, true}, {80, 2.0, 50, false}};
  for (const Case& c : cases) {
    StripeSpec spec = lineSpec(c.angle_deg, 0.25, c.sigma_px, c.sixteen_bit, c.snr);
    const Measured m = measure(spec, nearVertical(c.angle_deg), 3);
    std::printf("[ measure  ] line %4.1f deg, sigma %.1f, SNR %.0f: Steger RMS %.4f px, CRB "
                "%.4f px (ratio %.2f), CoM %.4f, parabola %.4f, completeness %.4f, false %.4f\n",
                c.angle_deg, c.sigma_px, c.snr, m.steger.rms(), m.crb_px,
                m.steger.rms() / m.crb_px, m.com.rms(), m.parabola.rms(),
                m.steger.completeness, m.steger.falseFraction());
    SCOPED_TRACE(testing::Message() << "angle " << c.angle_deg << " sigma " << c.sigma_px
                                    << " snr " << c.snr);
    EXPECT_GT(m.crb_px, 0.0);
    EXPECT_LT(m.steger.rms(), 2.0 * m.crb_px);
    EXPECT_LT(m.steger.rms(), m.com.rms());
    EXPECT_LT(m.steger.rms(), m.parabola.rms());
    EXPECT_GT(m.steger.completeness, 0.98);
    EXPECT_LT(m.steger.falseFraction(), 0.01);
  }
}

// A colour camera (bgr8, the laser in green): the signal is green minus the mean of red and blue,
// which removes the background but adds their noise; still close to the bound.
TEST(LineAccuracy, NoisyColourLine) {
  StripeSpec spec = lineSpec(20, 0.1, 2.0, false, 30);
  spec.bgr = true;
  const Measured m = measure(spec, true, 2);
  std::printf("[ measure  ] bgr8 line 20 deg, sigma 2, SNR 30: Steger RMS %.4f px, CRB %.4f px, "
              "CoM %.4f, parabola %.4f\n",
              m.steger.rms(), m.crb_px, m.com.rms(), m.parabola.rms());
  EXPECT_LT(m.steger.rms(), 2.0 * m.crb_px);
  EXPECT_LT(m.steger.rms(), m.com.rms());
  EXPECT_LT(m.steger.rms(), m.parabola.rms());
  EXPECT_LT(m.steger.falseFraction(), 0.01);
}

}  // namespace
}  // namespace synthetic
}  // namespace scanner
