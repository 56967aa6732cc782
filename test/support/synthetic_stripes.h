// Synthetic laser stripes with exactly known centre curves: the yardstick of the line-extraction
// accuracy tests and benchmark (issue 3, "Accuracy, measured"). Header-only, ROS-free, so that
// test_core, test_sim and tools/bench_line_accuracy share it without another library.
//
// A stripe is I(x) = background + amplitude * exp(-q(x)^2 / (2 sigma^2)), q the distance of x
// from the centre curve, and each pixel holds the integral of I over its square (what a sensor
// records), not a point sample at its centre. Pixel (u, v) is the square [u - 1/2, u + 1/2] x
// [v - 1/2, v + 1/2] (docs/design.md, "Frames": (0, 0) is the centre of the top-left pixel).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/core.hpp>

#include "scanner/core/geometry.h"
#include "scanner/core/line_estimators_baseline.h"
#include "scanner/core/line_extraction.h"
#include "scanner/core/types.h"

namespace scanner {
namespace synthetic {

// A centre curve in pixels: a straight segment or a circular arc. Its ends are rounded: beyond
// them the stripe's profile is taken in the distance from the end point.
class Curve {
 public:
  // The segment from `from` to `to`; its normal is the direction turned +90 degrees (u to v).
  static Curve segment(const Pixel& from, const Pixel& to) {
    Curve c;
    c.arc_ = false;
    c.a_ = from;
    c.length_ = (to - from).norm();
    if (!(c.length_ > 0)) throw std::invalid_argument("a segment needs two distinct points");
    c.dir_ = (to - from) / c.length_;
    return c;
  }

  // The arc of the circle (centre, radius_px) from angle start_rad to end_rad (counter-clockwise
  // in (u, v), i.e. towards +v from +u; end > start, span below 2 pi); its normal points outward.
  static Curve arc(const Pixel& centre, double radius_px, double start_rad, double end_rad) {
    if (!(radius_px > 0) || !(end_rad > start_rad) || end_rad - start_rad >= 2 * kPi) {
      throw std::invalid_argument("an arc needs radius > 0 and 0 < end - start < 2 pi");
    }
    Curve c;
    c.arc_ = true;
    c.a_ = centre;
    c.radius_ = radius_px;
    c.start_ = start_rad;
    c.span_ = end_rad - start_rad;
    c.length_ = radius_px * c.span_;
    return c;
  }

  bool isArc() const { return arc_; }
  const Pixel& centre() const { return a_; }  // arc only
  double radius() const { return radius_; }   // arc only
  double length() const { return length_; }   // px

  // The point at arc length s (px) from the start, and the unit normal there.
  Pixel at(double s) const {
    if (!arc_) return a_ + s * dir_;
    const double phi = start_ + s / radius_;
    return a_ + radius_ * Pixel(std::cos(phi), std::sin(phi));
  }
  Eigen::Vector2d normalAt(double s) const {
    if (!arc_) return Eigen::Vector2d(-dir_.y(), dir_.x());
    const double phi = start_ + s / radius_;
    return Eigen::Vector2d(std::cos(phi), std::sin(phi));
  }

  // Signed distance of p from the untruncated curve (infinite line, whole circle), along the
  // normal, px.
  double signedDistance(const Pixel& p) const {
    if (!arc_) return Eigen::Vector2d(-dir_.y(), dir_.x()).dot(p - a_);
    return (p - a_).norm() - radius_;
  }
  // Arc length of p's foot on the untruncated curve, measured from the start; below 0 or above
  // length() beyond the ends (for an arc, the far side of the circle maps to the nearer end).
  double along(const Pixel& p) const {
    if (!arc_) return dir_.dot(p - a_);
    const double mid = start_ + 0.5 * span_;
    double d = std::atan2(p.y() - a_.y(), p.x() - a_.x()) - mid;
    d -= 2 * kPi * std::floor((d + kPi) / (2 * kPi));  // into [-pi, pi)
    return radius_ * (d + 0.5 * span_);
  }
  // Distance of p from the curve with its ends, px: what "how far from the true line" means.
  double distance(const Pixel& p) const {
    const double s = along(p);
    if (s >= 0 && s <= length_) return std::abs(signedDistance(p));
    return (p - at(s < 0 ? 0.0 : length_)).norm();
  }

 private:
  bool arc_ = false;
  Pixel a_ = Pixel::Zero();  // segment: start; arc: centre
  Eigen::Vector2d dir_ = Eigen::Vector2d::UnitX();
  double radius_ = 0, start_ = 0, span_ = 0, length_ = 0;
};

// A straight line through the centre of pixel (width / 2, height / 2) shifted by offset_px
// along its normal, spanning the whole image: for a vertical or horizontal line the offset is
// the sub-pixel phase (0: through pixel centres, 0.5: along pixel borders). angle_deg is its
// direction from the image's vertical (v) axis towards +u, as the rig's line_angle_deg: 0 is a
// vertical line, 90 a horizontal one.
inline Curve lineAcrossImage(int width, int height, double angle_deg, double offset_px) {
  const double a = angle_deg * kPi / 180.0;
  const Eigen::Vector2d dir(std::sin(a), std::cos(a));
  const Eigen::Vector2d normal(-dir.y(), dir.x());
  const Pixel mid = Pixel(width / 2, height / 2) + offset_px * normal;
  const double half = static_cast<double>(width + height);  // well beyond the image
  return Curve::segment(mid - half * dir, mid + half * dir);
}

// A circular arc of radius_px that crosses the image from its bottom-left to its top-left
// corner through the middle of its right half, and the image's size for it (*width, *height):
// the part of the circle within 50 degrees of +u, so that its tangent stays within 50 degrees of
// vertical (one centre per row for the per-row estimators) and its ends lie outside the image (no
// end caps to judge). Room of 4 sigma + 10 px is left on the convex side.
inline Curve arcAcrossImage(double radius_px, double sigma_px, int* width, int* height) {
  const double half_angle = 50.0 * kPi / 180.0;
  const double room = 4.0 * sigma_px + 10.0;
  *height = static_cast<int>(std::floor(2.0 * radius_px * std::sin(half_angle)));
  *width = static_cast<int>(std::ceil(radius_px * (1.0 - std::cos(half_angle)) + room));
  // Centre to the left of the image, so that the visible arc starts at the left border.
  const Pixel centre(-radius_px * std::cos(half_angle), 0.5 * (*height - 1));
  const double beyond = 80.0 * kPi / 180.0;  // the ends, well outside the image
  return Curve::arc(centre, radius_px, -beyond, beyond);
}

// How the pixels' noise is drawn: shot noise (Poisson in electrons) plus Gaussian read noise,
// then rounding to an integer grey level. Variance of a pixel with expected value mu (DN):
// mu / gain + read_noise^2 + 1/12 (the last from rounding).
struct NoiseModel {
  bool enabled = false;
  double gain_e_per_dn = 1.0;  // electrons per grey level
  double read_noise_dn = 0.0;  // RMS, grey levels
  double varianceDn2(double expected_dn) const {
    const double quantisation = 1.0 / 12.0;
    if (!enabled) return quantisation;
    return std::max(0.0, expected_dn) / gain_e_per_dn + read_noise_dn * read_noise_dn +
           quantisation;
  }
};

struct StripeSpec {
  int width = 256, height = 256;  // image size, px
  Curve curve = Curve::segment(Pixel(0, 0), Pixel(1, 0));
  double sigma_px = 2.0;  // Gaussian sigma of the cross-profile before pixel integration
  // Peak of the continuous profile above the background, and the background, in 8-bit grey
  // levels; a 16-bit image holds them times 257 (the extractor's 8-bit units again).
  double amplitude = 150.0;
  double background = 20.0;
  bool sixteen_bit = false;  // CV_16U rather than CV_8U
  bool bgr = false;  // bgr8/bgr16 with the laser in green and the background in all three
                     // channels; else mono8/mono16
  // SNR = amplitude / (noise std of a pixel whose expected value is background + amplitude),
  // rounding excluded; 0: no noise (the image is only rounded). Of that pixel's noise variance,
  // read_noise_share comes from read noise and the rest from shot noise.
  double snr = 0.0;
  double read_noise_share = 0.1;
  uint64_t seed = 1;
};

// The noise model a spec asks for, in the image's grey levels (8- or 16-bit).
inline NoiseModel noiseModelOf(const StripeSpec& spec) {
  NoiseModel n;
  if (spec.snr <= 0) return n;
  if (!(spec.read_noise_share >= 0 && spec.read_noise_share < 1)) {
    throw std::invalid_argument("read_noise_share must lie in [0, 1)");
  }
  const double scale = spec.sixteen_bit ? 257.0 : 1.0;
  const double peak_std = spec.amplitude * scale / spec.snr;
  const double peak_var = peak_std * peak_std;
  n.enabled = true;
  n.read_noise_dn = std::sqrt(spec.read_noise_share * peak_var);
  n.gain_e_per_dn =
      (spec.background + spec.amplitude) * scale / ((1.0 - spec.read_noise_share) * peak_var);
  return n;
}

namespace detail {

// 8-point Gauss-Legendre rule on [-1, 1].
constexpr std::array<double, 8> kGlNodes = {-0.9602898564975363, -0.7966664774136267,
                                            -0.5255324099163290, -0.1834346424956498,
                                            0.1834346424956498,  0.5255324099163290,
                                            0.7966664774136267,  0.9602898564975363};
constexpr std::array<double, 8> kGlWeights = {0.1012285362903763, 0.2223810344533745,
                                              0.3137066458778873, 0.3626837833783620,
                                              0.3626837833783620, 0.3137066458778873,
                                              0.2223810344533745, 0.1012285362903763};
// Each pixel is split into kCells x kCells squares with the 8 x 8 rule in each: 16 nodes per
// side integrate a sigma = 1 px Gaussian over a pixel to about 1e-12 (the tests check it against
// the closed form of a straight line).
constexpr int kCells = 2;

// The profile distance q (shifted by `shift` along the normal) of point p.
inline double profileDistance(const Curve& curve, const Pixel& p, double shift) {
  const double s = curve.along(p);
  if (s >= 0 && s <= curve.length()) return curve.signedDistance(p) - shift;
  return (p - curve.at(s < 0 ? 0.0 : curve.length())).norm();
}

// Integral over pixel (u, v) of f(q), q the profile distance; f takes q and returns a vector of
// values (so one pass gives the profile and its derivatives).
template <int N, typename F>
Eigen::Matrix<double, N, 1> integratePixel(const Curve& curve, double u, double v, double shift,
                                           const F& f) {
  Eigen::Matrix<double, N, 1> sum = Eigen::Matrix<double, N, 1>::Zero();
  const double h = 1.0 / kCells;
  for (int cy = 0; cy < kCells; ++cy) {
    for (int cx = 0; cx < kCells; ++cx) {
      const double u0 = u - 0.5 + (cx + 0.5) * h, v0 = v - 0.5 + (cy + 0.5) * h;
      for (size_t j = 0; j < kGlNodes.size(); ++j) {
        for (size_t i = 0; i < kGlNodes.size(); ++i) {
          const Pixel p(u0 + 0.5 * h * kGlNodes[i], v0 + 0.5 * h * kGlNodes[j]);
          sum += (kGlWeights[i] * kGlWeights[j]) * f(profileDistance(curve, p, shift));
        }
      }
    }
  }
  return sum * (0.25 * h * h);  // the rule's weights sum to 2 per side
}

// Second antiderivative of exp(-t^2 / (2 s^2)).
inline double gaussAntiderivative2(double t, double s) {
  const double r = t / (s * std::sqrt(2.0));
  return s * std::sqrt(kPi / 2.0) * (t * std::erf(r) + s * std::sqrt(2.0 / kPi) * std::exp(-r * r));
}

}  // namespace detail

// Mean over the pixel square centred at signed distance t0 from a straight line with unit normal
// (nu, nv) of exp(-q^2 / (2 sigma^2)): the closed form. Over the square the distance is t0 + |nu| x
// + |nv| y with x, y uniform in [-1/2, 1/2], so the mean is the second difference of the profile's
// second antiderivative over the rectangle [|nu|, |nv|], divided by its area.
inline double straightPixelMean(double t0, double nu, double nv, double sigma) {
  double a = std::abs(nu), b = std::abs(nv);
  if (a < b) std::swap(a, b);
  const double s = sigma;
  if (b < 1e-6) {  // axis-aligned: the first antiderivative, the difference of two erf
    const double k = s * std::sqrt(kPi / 2.0);
    const double r = 1.0 / (s * std::sqrt(2.0));
    return k * (std::erf((t0 + 0.5 * a) * r) - std::erf((t0 - 0.5 * a) * r)) / a;
  }
  using detail::gaussAntiderivative2;
  const double ha = 0.5 * a, hb = 0.5 * b;
  return (gaussAntiderivative2(t0 + ha + hb, s) - gaussAntiderivative2(t0 + ha - hb, s) -
          gaussAntiderivative2(t0 - ha + hb, s) + gaussAntiderivative2(t0 - ha - hb, s)) /
         (a * b);
}

// Mean over pixel (u, v) of the unit-amplitude profile: closed form for a straight line away
// from its ends, Gauss-Legendre quadrature otherwise.
inline double pixelProfile(const Curve& curve, double sigma, double u, double v) {
  const Pixel p(u, v);
  const double cutoff = 8.0 * sigma + 1.0;  // exp(-32) is below 1e-13
  if (curve.distance(p) > cutoff) return 0.0;
  if (!curve.isArc()) {
    const double s = curve.along(p);
    if (s > 1.0 && s < curve.length() - 1.0) {
      const Eigen::Vector2d n = curve.normalAt(0.0);
      return straightPixelMean(curve.signedDistance(p), n.x(), n.y(), sigma);
    }
  }
  const double k = -0.5 / (sigma * sigma);
  return detail::integratePixel<1>(curve, u, v, 0.0, [&](double q) {
    return Eigen::Matrix<double, 1, 1>(std::exp(k * q * q));
  })(0);
}

// A rendered stripe: the image, and what the yardstick needs to judge centres found in it.
struct RenderedStripe {
  cv::Mat image;         // CV_8UC1, CV_16UC1, CV_8UC3 or CV_16UC3
  std::string encoding;  // mono8, mono16, bgr8 or bgr16
  cv::Mat expected;      // CV_64F, the laser channel's expected grey levels before noise/rounding
  NoiseModel noise;      // of every channel, in the image's grey levels
  double scale = 1.0;    // grey levels per 8-bit level: 1 or 257
};

// Renders the stripe of a spec. Deterministic for a given seed.
inline RenderedStripe renderStripe(const StripeSpec& spec) {
  if (spec.width < 8 || spec.height < 8 || !(spec.sigma_px > 0) || spec.amplitude < 0) {
    throw std::invalid_argument("stripe: image at least 8x8, sigma > 0, amplitude >= 0");
  }
  RenderedStripe r;
  r.scale = spec.sixteen_bit ? 257.0 : 1.0;
  r.noise = noiseModelOf(spec);
  const double full_scale = spec.sixteen_bit ? 65535.0 : 255.0;
  r.expected.create(spec.height, spec.width, CV_64F);
  for (int v = 0; v < spec.height; ++v) {
    double* e = r.expected.ptr<double>(v);
    for (int u = 0; u < spec.width; ++u) {
      e[u] = r.scale * (spec.background + spec.amplitude * pixelProfile(spec.curve, spec.sigma_px,
                                                                          u, v));
    }
  }
  std::mt19937_64 rng(spec.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  auto draw = [&](double mu) {
    double x = mu;
    if (r.noise.enabled) {
      std::poisson_distribution<long long> shot(std::max(0.0, mu) * r.noise.gain_e_per_dn);
      x = static_cast<double>(shot(rng)) / r.noise.gain_e_per_dn +
          r.noise.read_noise_dn * gauss(rng);
    }
    return std::clamp(std::round(x), 0.0, full_scale);
  };
  const int channels = spec.bgr ? 3 : 1;
  const int depth = spec.sixteen_bit ? CV_16U : CV_8U;
  cv::Mat out(spec.height, spec.width, CV_MAKETYPE(CV_64F, channels));
  const double bg = r.scale * spec.background;
  for (int v = 0; v < spec.height; ++v) {
    const double* e = r.expected.ptr<double>(v);
    double* o = out.ptr<double>(v);
    for (int u = 0; u < spec.width; ++u) {
      if (channels == 1) {
        o[u] = draw(e[u]);
      } else {  // b, g, r
        o[3 * u + 0] = draw(bg);
        o[3 * u + 1] = draw(e[u]);
        o[3 * u + 2] = draw(bg);
      }
    }
  }
  out.convertTo(r.image, CV_MAKETYPE(depth, channels));
  r.encoding = std::string(spec.bgr ? "bgr" : "mono") + (spec.sixteen_bit ? "16" : "8");
  return r;
}

// The part of a curve whose points lie at least margin_px from every image border and (along
// the curve) from its ends: where centres are judged, free of border and end effects.
struct Span {
  double from = 0, to = 0;  // arc length, px
  double length() const { return std::max(0.0, to - from); }
};

inline Span interiorSpan(const Curve& curve, int width, int height, double margin_px) {
  constexpr double kStep = 0.25;
  Span best, current;
  bool inside = false;
  const int n = static_cast<int>(std::floor(curve.length() / kStep));
  for (int i = 0; i <= n; ++i) {
    const double s = i * kStep;
    const Pixel p = curve.at(s);
    const bool ok = s >= margin_px && s <= curve.length() - margin_px && p.x() >= margin_px &&
                    p.y() >= margin_px && p.x() <= width - 1 - margin_px &&
                    p.y() <= height - 1 - margin_px;
    if (ok && !inside) current.from = s;
    if (ok) current.to = s;
    inside = ok;
    if (ok && current.length() > best.length()) best = current;
  }
  return best;
}

// The Cramer-Rao bound of a centre's position across the line, for the pixels of one
// cross-section of the stripe, i.e. 1 px of its length.
//
// Which bound, and why. The pixels are independent, each Gaussian-approximated with mean mu_i and
// the noise model's variance v_i = mu_i / gain + read^2 + 1/12; the Fisher information is
// sum_i (d mu_i / d theta)(d mu_i / d theta)^T / v_i. (The Gaussian model would add a term from
// d v_i / d theta; it is dropped because for the Poisson shot noise the image really has, the
// information is exactly (d mu / d theta)^2 / mu: the variance carries no extra information.)
// theta = (c, A, B, sigma): c the shift of the curve along its normal (the position we want), and
// the amplitude, background and profile width as unknown nuisances, as they are for a real
// laser. The pixels are grouped into cross-sections by where their centre's foot falls along the
// curve, 1 px bins, keeping those within 5 sigma + 1 of it; each bin's 4 x 4 Fisher matrix is
// inverted and [F^-1]_cc is the variance of c from that cross-section alone.
//
// Steger's filters also smooth along the line (an isotropic Gaussian of sigma_f), so each of its
// centres uses about 2 sqrt(pi) sigma_f px of the line, and an estimator that averages that much
// could go below this per-1-px bound by sqrt(2 sqrt(pi) sigma_f). The per-1-px bound is the one
// the targets use (the "CRB of that image", the same yardstick for per-row estimators
// that use one row), so a ratio RMS / CRB below 1 is possible and not a paradox;
// alongWindowBound() gives the other figure for reference.
struct CrbResult {
  std::vector<double> std_px;  // per 1-px cross-section in the span, in order
  double rms_px = 0.0;         // sqrt(mean variance): comparable with an RMS over the centres
};

inline CrbResult crbAcrossLine(const StripeSpec& spec, const NoiseModel& noise, const Span& span) {
  if (!noise.enabled) throw std::invalid_argument("the CRB needs a noise model");
  const Curve& curve = spec.curve;
  const double sigma = spec.sigma_px;
  const double scale = spec.sixteen_bit ? 257.0 : 1.0;
  const double amp = spec.amplitude * scale, bg = spec.background * scale;
  const int bins = static_cast<int>(std::floor(span.length()));
  std::vector<Eigen::Matrix4d> fisher(std::max(bins, 0), Eigen::Matrix4d::Zero());
  const double reach = 5.0 * sigma + 1.0;
  const double k = -0.5 / (sigma * sigma);
  for (int v = 0; v < spec.height; ++v) {
    for (int u = 0; u < spec.width; ++u) {
      const Pixel p(u, v);
      const int bin = static_cast<int>(std::floor(curve.along(p) - span.from));
      if (bin < 0 || bin >= bins || std::abs(curve.signedDistance(p)) > reach) continue;
      // Integrals of g, dg/dc and dg/dsigma over the pixel, g = exp(-(d - c)^2 / (2 sigma^2)).
      const Eigen::Vector3d m = detail::integratePixel<3>(curve, u, v, 0.0, [&](double q) {
        const double g = std::exp(k * q * q);
        return Eigen::Vector3d(g, g * q / (sigma * sigma), g * q * q / (sigma * sigma * sigma));
      });
      const double mu = bg + amp * m(0);
      const Eigen::Vector4d grad(amp * m(1), m(0), 1.0, amp * m(2));
      fisher[bin] += grad * grad.transpose() / noise.varianceDn2(mu);
    }
  }
  CrbResult r;
  double sum = 0.0;
  for (const Eigen::Matrix4d& f : fisher) {
    const double var = f.inverse()(0, 0);
    r.std_px.push_back(std::sqrt(var));
    sum += var;
  }
  r.rms_px = r.std_px.empty() ? 0.0 : std::sqrt(sum / r.std_px.size());
  return r;
}

// The per-1-px bound of crbAcrossLine divided by the square root of the length, 2 sqrt(pi)
// filter_sigma_px, that a Gaussian window of that sigma along the line averages over: the bound
// for an estimator that pools as much of the line as Steger's smoothing does. For reference.
inline double alongWindowBound(double crb_px, double filter_sigma_px) {
  return crb_px / std::sqrt(2.0 * std::sqrt(kPi) * filter_sigma_px);
}

// How well a set of centres matches a curve.
struct Accuracy {
  size_t points = 0;          // all centres given
  size_t judged = 0;          // of them, true ones (see below) whose foot lies in the span
  size_t false_points = 0;    // centres farther than kFalseDistancePx from the curve
  double rms_px = 0.0;        // RMS distance of the judged centres from the curve
  double mean_signed_px = 0;  // their mean signed distance (bias; positive along the normal)
  double max_px = 0.0;        // their largest distance
  double completeness = 0.0;  // fraction of the span with a true centre within 0.75 px along
  double falseFraction() const { return points ? double(false_points) / points : 0.0; }
};

constexpr double kFalseDistancePx = 2.0;

// Judges centres against the curve: RMS over the span, completeness of the span, false points
// over the whole image.
inline Accuracy judge(const Curve& curve, const std::vector<Pixel>& centres, const Span& span) {
  constexpr double kStep = 0.25, kCover = 0.75;
  Accuracy a;
  a.points = centres.size();
  const int samples = std::max(0, static_cast<int>(std::floor(span.length() / kStep)) + 1);
  std::vector<uint8_t> covered(samples, 0);
  double sum2 = 0.0, sum = 0.0;
  for (const Pixel& p : centres) {
    if (curve.distance(p) > kFalseDistancePx) {
      ++a.false_points;
      continue;
    }
    const double s = curve.along(p) - span.from;
    const int lo = std::max(0, static_cast<int>(std::ceil((s - kCover) / kStep)));
    const int hi = std::min(samples - 1, static_cast<int>(std::floor((s + kCover) / kStep)));
    for (int i = lo; i <= hi; ++i) covered[i] = 1;
    if (s < 0 || s > span.length()) continue;
    const double d = curve.signedDistance(p);
    ++a.judged;
    sum += d;
    sum2 += d * d;
    a.max_px = std::max(a.max_px, std::abs(d));
  }
  if (a.judged) {
    a.rms_px = std::sqrt(sum2 / a.judged);
    a.mean_signed_px = sum / a.judged;
  }
  size_t hit = 0;
  for (uint8_t c : covered) hit += c;
  a.completeness = samples ? double(hit) / samples : 0.0;
  return a;
}

// How a user who knows the laser's profile width and brightness tunes the detectors for it; the
// tests and the benchmark all use these rules, so that they judge one set-up.
struct Tuning {
  double filter_sigma_factor = 1.0;  // Steger's sigma_px = max(min, factor * profile sigma)
  double filter_sigma_min_px = 1.0;
};

// Steger's sigma_px for a stripe of profile sigma: the Gaussian matched to the profile (sigma_f =
// sigma) gave the lowest RMS / CRB of the factors tried (0.58, 0.75, 1, 1.5); never below 1 px,
// because a narrower filter leaves the smoothed profile too narrow for the sub-pixel step
// (sigma_f = 0.58 on a sigma 1 px stripe left 0.06 px errors). Steger's width / sqrt(3) is the
// rule for a bar-shaped line of half-width w, not for a Gaussian laser profile.
inline double filterSigma(double profile_sigma_px, const Tuning& tuning = Tuning()) {
  return std::max(tuning.filter_sigma_min_px, tuning.filter_sigma_factor * profile_sigma_px);
}

// Extractor options for a stripe of the spec's width and brightness: the ridge strength a
// centre must reach is a quarter of what the noise-free stripe gives (A sigma / S^3 for a
// Gaussian of sigma smoothed to S^2 = sigma^2 + sigma_f^2 + 1/12 px^2 with the pixel), and
// segmentation looks for a third of the amplitude above the background.
inline LineExtractorOptions extractorOptions(const StripeSpec& spec,
                                             const Tuning& tuning = Tuning()) {
  LineExtractorOptions o;
  o.segmentation.color = spec.bgr ? LaserColor::kGreen : LaserColor::kWhite;
  const double background = spec.bgr ? 0.0 : spec.background;  // green minus red and blue
  o.segmentation.min_signal = background + spec.amplitude / 3.0;
  o.steger.sigma_px = filterSigma(spec.sigma_px, tuning);
  const double f = o.steger.sigma_px;
  const double s2 = spec.sigma_px * spec.sigma_px + f * f + 1.0 / 12;
  o.steger.min_strength = 0.25 * spec.amplitude * spec.sigma_px / (s2 * std::sqrt(s2));
  return o;
}

// Options of the per-row estimators for the same stripe: rows for lines within 45 degrees of
// vertical, columns otherwise; weights above 10 % of the amplitude over +-3 sigma (the window
// then never cuts the weighted profile); a row counts when its peak reaches half the amplitude.
inline PeakEstimatorOptions peakOptions(const StripeSpec& spec, bool near_vertical) {
  PeakEstimatorOptions o;
  o.axis = near_vertical ? ScanAxis::kRows : ScanAxis::kColumns;
  const double background = spec.bgr ? 0.0 : spec.background;
  o.min_peak = background + 0.5 * spec.amplitude;
  o.threshold = background + 0.1 * spec.amplitude;
  o.half_window = static_cast<int>(std::ceil(3.0 * spec.sigma_px));
  return o;
}

// The centres of a detection, as pixels.
inline std::vector<Pixel> centresOf(const LineDetections& d) {
  std::vector<Pixel> out;
  for (const LinePolyline& l : d.lines) {
    for (const LinePoint& p : l.points) out.emplace_back(p.u, p.v);
  }
  return out;
}
inline std::vector<Pixel> centresOf(const std::vector<LinePoint>& points) {
  std::vector<Pixel> out;
  for (const LinePoint& p : points) out.emplace_back(p.u, p.v);
  return out;
}

}  // namespace synthetic
}  // namespace scanner
