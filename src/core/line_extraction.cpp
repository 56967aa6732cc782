#include "scanner/core/line_extraction.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>

#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

namespace scanner {
namespace {

constexpr int kRoiTile = 16;  // segmentation marks tiles of this size, px

// How to read the laser signal out of one image: the channel layout of its encoding.
struct SignalSource {
  cv::Mat image;          // 8U or 16U, 1, 3 or 4 channels (Bayer already demosaiced)
  int laser = -1;         // channel index of the laser colour; -1: brightness (white or mono)
  int others[2] = {0, 0}; // the two other colour channels
  float scale = 1.0f;     // to 8-bit grey levels
};

// Channel order of a colour encoding: index of R, G, B.
struct ChannelOrder {
  int r, g, b;
};

// An image of a sensor_msgs encoding with its channels known: Bayer demosaiced, the colour
// channels' order, its scale to 8-bit units.
struct DecodedImage {
  cv::Mat image;          // 8U or 16U, 1, 3 or 4 channels
  ChannelOrder order{0, 0, 0};
  bool colour = false;
  float scale = 1.0f;
};

DecodedImage decodeImage(const cv::Mat& image, const std::string& encoding) {
  if (image.empty()) throw std::invalid_argument("empty image");
  auto expect = [&](int type) {
    if (image.type() != type) {
      throw std::invalid_argument("image of encoding '" + encoding + "' must have OpenCV type " +
                                  std::to_string(type) + ", not " + std::to_string(image.type()));
    }
  };
  DecodedImage s;
  ChannelOrder& order = s.order;
  bool& colour = s.colour;
  if (encoding == "mono8") {
    expect(CV_8UC1);
    s.image = image;
  } else if (encoding == "mono16") {
    expect(CV_16UC1);
    s.image = image;
  } else if (encoding == "bgr8" || encoding == "rgb8" || encoding == "bgra8" ||
             encoding == "rgba8" || encoding == "bgr16" || encoding == "rgb16") {
    const bool wide = encoding.find("16") != std::string::npos;
    const int channels = encoding.find('a') != std::string::npos ? 4 : 3;
    expect(CV_MAKETYPE(wide ? CV_16U : CV_8U, channels));
    s.image = image;
    order = encoding[0] == 'b' ? ChannelOrder{2, 1, 0} : ChannelOrder{0, 1, 2};
    colour = true;
  } else if (encoding.rfind("bayer_", 0) == 0) {
    static const std::vector<std::pair<std::string, int>> codes = {
        {"rggb", cv::COLOR_BayerBG2BGR}, {"bggr", cv::COLOR_BayerRG2BGR},
        {"gbrg", cv::COLOR_BayerGR2BGR}, {"grbg", cv::COLOR_BayerGB2BGR}};
    const std::string pattern = encoding.substr(6, 4);
    const std::string depth = encoding.substr(10);
    const auto it = std::find_if(codes.begin(), codes.end(),
                                 [&](const auto& c) { return c.first == pattern; });
    if (it == codes.end() || (depth != "8" && depth != "16")) {
      throw std::invalid_argument("unsupported Bayer encoding '" + encoding + "'");
    }
    expect(depth == "8" ? CV_8UC1 : CV_16UC1);
    cv::cvtColor(image, s.image, it->second);
    order = ChannelOrder{2, 1, 0};
    colour = true;
  } else {
    throw std::invalid_argument("unsupported image encoding '" + encoding +
                                "'; use mono8, mono16, bgr8, rgb8, bgra8, rgba8, bgr16, rgb16 "
                                "or bayer_{rggb,bggr,gbrg,grbg}{8,16}");
  }
  s.scale = s.image.depth() == CV_16U ? 1.0f / 257.0f : 1.0f;
  return s;
}

SignalSource makeSource(const cv::Mat& image, const std::string& encoding, LaserColor color) {
  const DecodedImage decoded = decodeImage(image, encoding);
  SignalSource s;
  s.image = decoded.image;
  s.scale = decoded.scale;
  const ChannelOrder order = decoded.order;
  const bool colour = decoded.colour;
  if (colour && color != LaserColor::kWhite) {
    const int r = order.r, g = order.g, b = order.b;
    switch (color) {
      case LaserColor::kGreen: s.laser = g; s.others[0] = r; s.others[1] = b; break;
      case LaserColor::kRed: s.laser = r; s.others[0] = g; s.others[1] = b; break;
      case LaserColor::kBlue: s.laser = b; s.others[0] = r; s.others[1] = g; break;
      case LaserColor::kWhite: break;
    }
  }
  return s;
}

// A saturated laser channel gives the full-scale signal. Past saturation the other channels keep
// growing with the laser's spill into them while the laser channel cannot, so their difference
// would dip at the line's core and split one bright line into two ridges (a few pixels apart:
// millimetres at 1 m). Full scale instead makes the core a flat top, whose centre Steger finds.
constexpr float kSaturated8 = 254.5f;  // in 8-bit units: 255, or 16-bit values of 65408 and up

// The laser signal of one pixel: the laser channel minus the mean of the others, not below 0,
// full scale when the laser channel is saturated; or the brightness.
template <typename T>
inline float pixelSignal(const T* px, int channels, const SignalSource& s) {
  if (channels == 1) return px[0] * s.scale;
  if (s.laser < 0) return (px[0] + px[1] + px[2]) * (s.scale / 3.0f);
  if (px[s.laser] * s.scale >= kSaturated8) return 255.0f;
  const float v = px[s.laser] - 0.5f * (px[s.others[0]] + px[s.others[1]]);
  return v > 0 ? v * s.scale : 0.0f;
}

// The contrast signal of 8-bit colour pixels, channels fixed at compile time (see markColour8).
template <int kLaser, int kOtherA, int kOtherB>
void contrastRow8(const uint8_t* in, int width, float* out) {
  // Sixteen pixels at a time, in the same integers; then the rest one by one.
  int x = 0;
  const cv::v_int16x8 full = cv::v_setall_s16(255), saturated = cv::v_setall_s16(510),
                      zero = cv::v_setzero_s16();
  const cv::v_float32x4 half = cv::v_setall_f32(0.5f);
  for (; x + 16 <= width; x += 16, in += 48, out += 16) {
    cv::v_uint8x16 c[3];
    cv::v_load_deinterleave(in, c[0], c[1], c[2]);
    cv::v_uint16x8 laser[2], a[2], b[2];
    cv::v_expand(c[kLaser], laser[0], laser[1]);
    cv::v_expand(c[kOtherA], a[0], a[1]);
    cv::v_expand(c[kOtherB], b[0], b[1]);
    for (int h = 0; h < 2; ++h) {
      const cv::v_int16x8 l = cv::v_reinterpret_as_s16(laser[h]);
      cv::v_int16x8 v = l + l - cv::v_reinterpret_as_s16(a[h]) - cv::v_reinterpret_as_s16(b[h]);
      v = cv::v_select(l == full, saturated, cv::v_max(v, zero));
      cv::v_int32x4 lo, hi;
      cv::v_expand(v, lo, hi);
      cv::v_store(out + 8 * h, cv::v_cvt_f32(lo) * half);
      cv::v_store(out + 8 * h + 4, cv::v_cvt_f32(hi) * half);
    }
  }
  width -= x;
  for (x = 0; x < width; ++x, in += 3) {
    const int v = in[kLaser] == 255 ? 510 : 2 * in[kLaser] - in[kOtherA] - in[kOtherB];
    out[x] = v > 0 ? 0.5f * static_cast<float>(v) : 0.0f;
  }
}

// The signal of a rectangle of the source into `out` (CV_32F, the rectangle's size).
void signalInto(const SignalSource& s, const cv::Rect& rect, cv::Mat out) {
  const int channels = s.image.channels();
  for (int y = 0; y < rect.height; ++y) {
    float* o = out.ptr<float>(y);
    if (s.image.type() == CV_8UC3 && s.laser >= 0) {
      const uint8_t* in = s.image.ptr<uint8_t>(rect.y + y) + 3 * rect.x;
      switch (s.laser) {
        case 0: contrastRow8<0, 1, 2>(in, rect.width, o); break;
        case 1: contrastRow8<1, 0, 2>(in, rect.width, o); break;
        default: contrastRow8<2, 0, 1>(in, rect.width, o); break;
      }
    } else if (s.image.depth() == CV_8U) {
      const uint8_t* in = s.image.ptr<uint8_t>(rect.y + y) + rect.x * channels;
      for (int x = 0; x < rect.width; ++x) o[x] = pixelSignal(in + x * channels, channels, s);
    } else {
      const uint16_t* in = s.image.ptr<uint16_t>(rect.y + y) + rect.x * channels;
      for (int x = 0; x < rect.width; ++x) o[x] = pixelSignal(in + x * channels, channels, s);
    }
  }
}

cv::Mat signalOf(const SignalSource& s, const cv::Rect& rect) {
  cv::Mat out(rect.height, rect.width, CV_32F);
  signalInto(s, rect, out);
  return out;
}

// Regions of interest from marked tiles: grown by one tile, merged into runs along each row of
// tiles.
std::vector<cv::Rect> regionsFromTiles(cv::Mat marked, const cv::Size& size) {
  cv::dilate(marked, marked, cv::Mat::ones(3, 3, CV_8U));
  std::vector<cv::Rect> regions;
  for (int ty = 0; ty < marked.rows; ++ty) {
    const uint8_t* mark = marked.ptr<uint8_t>(ty);
    for (int tx = 0; tx < marked.cols;) {
      if (!mark[tx]) {
        ++tx;
        continue;
      }
      const int start = tx;
      while (tx < marked.cols && mark[tx]) ++tx;
      const cv::Rect r(start * kRoiTile, ty * kRoiTile, (tx - start) * kRoiTile, kRoiTile);
      regions.push_back(r & cv::Rect(0, 0, size.width, size.height));
    }
  }
  return regions;
}

cv::Mat emptyTiles(const cv::Size& size) {
  return cv::Mat::zeros((size.height + kRoiTile - 1) / kRoiTile,
                        (size.width + kRoiTile - 1) / kRoiTile, CV_8U);
}

// Tiles holding a sampled pixel whose (optionally high-passed) signal reaches the threshold.
std::vector<cv::Rect> segment(const std::function<cv::Mat(int step)>& sampled_signal,
                              const cv::Size& size, const SegmentationOptions& seg) {
  const int step = std::max(1, seg.sample_step);
  cv::Mat sampled = sampled_signal(step);
  if (seg.high_pass_sigma_px > 0) {
    cv::Mat blur;
    cv::GaussianBlur(sampled, blur, cv::Size(), seg.high_pass_sigma_px / step);
    sampled -= blur;
  }
  cv::Mat marked = emptyTiles(size);
  const float threshold = static_cast<float>(seg.min_signal);
  // The tile of each sampled column, looked up rather than divided per pixel.
  std::vector<int> tile_of(sampled.cols);
  for (int x = 0; x < sampled.cols; ++x) tile_of[x] = x * step / kRoiTile;
  for (int y = 0; y < sampled.rows; ++y) {
    const float* row = sampled.ptr<float>(y);
    uint8_t* mark = marked.ptr<uint8_t>(y * step / kRoiTile);
    for (int x = 0; x < sampled.cols; ++x) {
      if (row[x] >= threshold) mark[tile_of[x]] = 1;
    }
  }
  return regionsFromTiles(marked, size);
}

// The same for 8-bit colour without high-pass, straight from the pixels in integers: this is the
// one pass over the whole frame, so it does no more than it must. The channels are template
// arguments so that the loads have constant offsets.
template <int kLaser, int kOtherA, int kOtherB>
void markColour8(const cv::Mat& image, int step, int threshold2, cv::Mat* marked) {
  const cv::Size size = image.size();
  for (int ty = 0; ty < marked->rows; ++ty) {
    uint8_t* mark = marked->ptr<uint8_t>(ty);
    const int y_end = std::min(size.height, (ty + 1) * kRoiTile);
    for (int y = ty * kRoiTile; y < y_end; y += step) {
      const uint8_t* row = image.ptr<uint8_t>(y);
      for (int tx = 0; tx < marked->cols; ++tx) {
        if (mark[tx]) continue;
        const int x0 = tx * kRoiTile, x_end = std::min(size.width, x0 + kRoiTile);
        // The signal never exceeds the laser channel, so a span whose every byte is below the
        // threshold holds no line: in a dark scene that settles most tiles with a byte-wise max
        // the compiler vectorises, before any per-pixel arithmetic.
        uint8_t brightest = 0;
        for (const uint8_t* b = row + 3 * x0; b < row + 3 * x_end; ++b) {
          brightest = std::max(brightest, *b);
        }
        if (2 * brightest < threshold2) continue;
        int hit = 0;
        for (const uint8_t* px = row + 3 * x0; px < row + 3 * x_end; px += 3 * step) {
          hit |= px[kLaser] == 255 || 2 * px[kLaser] - px[kOtherA] - px[kOtherB] >= threshold2;
        }
        mark[tx] = static_cast<uint8_t>(hit);
      }
    }
  }
}

std::vector<cv::Rect> segmentColour8(const SignalSource& s, const SegmentationOptions& seg) {
  const int step = std::max(1, seg.sample_step);
  const int threshold2 = static_cast<int>(std::ceil(2.0 * seg.min_signal));
  cv::Mat marked = emptyTiles(s.image.size());
  switch (s.laser) {
    case 0: markColour8<0, 1, 2>(s.image, step, threshold2, &marked); break;
    case 1: markColour8<1, 0, 2>(s.image, step, threshold2, &marked); break;
    default: markColour8<2, 0, 1>(s.image, step, threshold2, &marked); break;
  }
  return regionsFromTiles(marked, s.image.size());
}

struct Kernels {
  cv::Mat g, g1, g2;  // Gaussian and its first and second derivatives, column vectors
  int radius;
};

// cv::filter2D correlates: dst(x) = sum_j k(j) src(x + j). The correlation kernels of the
// derivatives of a Gaussian are therefore k1(j) = -g'(j) = j g(j) / s^2 and k2(j) = g''(j).
// Each is normalised so that the discrete filter is exact on the polynomial it measures: g sums
// to 1; k1 gives 1 on a unit ramp; k2 has no response to a constant and 1 on x^2 / 2.
Kernels gaussianKernels(double sigma) {
  Kernels k;
  // The filtered images only pick the candidates and their first estimates, which the
  // refinement then makes exact with untruncated kernels: 2.5 sigma is plenty here.
  k.radius = static_cast<int>(std::ceil(2.5 * sigma));
  const int n = 2 * k.radius + 1;
  std::vector<double> g(n), k1(n), k2(n);
  double sum = 0;
  for (int i = 0; i < n; ++i) {
    const double x = i - k.radius;
    g[i] = std::exp(-0.5 * x * x / (sigma * sigma));
    sum += g[i];
  }
  double ramp = 0, dc = 0;
  for (int i = 0; i < n; ++i) {
    const double x = i - k.radius;
    g[i] /= sum;
    k1[i] = x / (sigma * sigma) * g[i];
    k2[i] = (x * x / (sigma * sigma) - 1.0) / (sigma * sigma) * g[i];
    ramp += x * k1[i];
    dc += k2[i];
  }
  double parabola = 0;
  for (int i = 0; i < n; ++i) {
    const double x = i - k.radius;
    k2[i] -= dc * g[i];
    parabola += 0.5 * x * x * k2[i];
  }
  k.g.create(n, 1, CV_32F);
  k.g1.create(n, 1, CV_32F);
  k.g2.create(n, 1, CV_32F);
  for (int i = 0; i < n; ++i) {
    k.g.at<float>(i) = static_cast<float>(g[i]);
    k.g1.at<float>(i) = static_cast<float>(k1[i] / ramp);
    k.g2.at<float>(i) = static_cast<float>(k2[i] / parabola);
  }
  return k;
}

// The Gaussian derivative images the per-pixel test needs: the signal filtered along rows by
// the Gaussian and its two derivatives, and the Hessian's diagonal (the rows' second derivative
// smoothed down the columns, the Gaussian rows' second derivative down the columns). Their sum,
// the trace, settles most pixels; the few that pass get the other three derivatives from the
// row images by one column of taps each (columnAt).
struct Filtered {
  cv::Mat row_g, row_g1, row_g2, rxx, ryy;
  Filtered view(const cv::Rect& r) const {
    return {row_g(r), row_g1(r), row_g2(r), rxx(r), ryy(r)};
  }
};

// The working memory of detect() on one thread, kept from call to call: a frame's canvas and
// its five filtered images are about 1 MB each, and allocating them afresh costs a page fault per
// 4 KB touched whenever the C library maps large blocks straight from the kernel (as glibc does
// until a freed block of that size raises its threshold), which doubled the extraction's time.
// Canvases larger than kMaxKeptPixels (a full frame's baseline) are allocated per call instead.
struct DetectScratch {
  static constexpr size_t kMaxKeptPixels = 1 << 20;
  std::vector<float> canvas, row_g, row_g1, row_g2, rxx, ryy;
};

DetectScratch& detectScratch() {
  thread_local DetectScratch scratch;
  return scratch;
}

// A continuous rows x cols CV_32F matrix over `buffer`, which grows to hold it (rows packed
// tightly, whatever size came before); a matrix of its own when it would be larger than the
// scratch keeps.
cv::Mat scratchView(std::vector<float>* buffer, int rows, int cols) {
  const size_t n = static_cast<size_t>(rows) * static_cast<size_t>(cols);
  if (n > DetectScratch::kMaxKeptPixels) return cv::Mat(rows, cols, CV_32F);
  if (buffer->size() < n) buffer->resize(n);
  return cv::Mat(rows, cols, CV_32F, buffer->data());
}

Filtered filterAll(const cv::Mat& signal, const Kernels& k) {
  DetectScratch& scratch = detectScratch();
  Filtered f;
  for (auto [view, buffer] : {std::pair{&f.row_g, &scratch.row_g}, {&f.row_g1, &scratch.row_g1},
                              {&f.row_g2, &scratch.row_g2}, {&f.rxx, &scratch.rxx},
                              {&f.ryy, &scratch.ryy}}) {
    *view = scratchView(buffer, signal.rows, signal.cols);  // filter2D writes into a view this size
  }
  const cv::Mat kt_g = k.g.t(), kt_g1 = k.g1.t(), kt_g2 = k.g2.t();
  const cv::Point anchor(-1, -1);
  const int border = cv::BORDER_REPLICATE;
  cv::filter2D(signal, f.row_g, CV_32F, kt_g, anchor, 0, border);
  cv::filter2D(signal, f.row_g1, CV_32F, kt_g1, anchor, 0, border);
  cv::filter2D(signal, f.row_g2, CV_32F, kt_g2, anchor, 0, border);
  cv::filter2D(f.row_g2, f.rxx, CV_32F, k.g, anchor, 0, border);
  cv::filter2D(f.row_g, f.ryy, CV_32F, k.g2, anchor, 0, border);
  return f;
}

// The column filter of a row image at one pixel at least the kernel's radius from the image's
// top and bottom: sum_j kernel(j) rows(y + j - radius, x), as cv::filter2D correlates.
inline float columnAt(const cv::Mat& rows, int x, int y, const cv::Mat& kernel, int radius) {
  const float* k = kernel.ptr<float>();
  const size_t step = rows.step1();
  const float* p = rows.ptr<float>(y - radius) + x;
  float sum = 0.0f;
  for (int j = 0; j <= 2 * radius; ++j) sum += k[j] * p[j * step];
  return sum;
}

// Half-width of the window the refinement evaluates its kernels over, px: 3.5 sigma leaves
// under 0.004 px of truncation bias.
int refineRadius(double sigma) { return static_cast<int>(std::ceil(3.5 * sigma)); }

// The Gaussian derivatives of the signal at one point.
struct Derivatives {
  double r, rx, ry, rxx, rxy, ryy;
};

// The continuous Gaussian of one scale, as the refinement evaluates it, its constants computed
// once per frame rather than at every point.
struct Refinement {
  explicit Refinement(double sigma_px)
      : radius(refineRadius(sigma_px)),
        inv_s2(1.0 / (sigma_px * sigma_px)),
        c(std::exp(-0.5 * inv_s2)),
        norm(std::sqrt(2.0 * 3.14159265358979323846) * sigma_px) {}
  int radius;     // half-width of the window, px
  double inv_s2;  // 1 / sigma^2
  double c;       // exp(-1 / (2 sigma^2))
  double norm;    // the Gaussian's normalisation, sqrt(2 pi) sigma
};

// The 1-D weights G(z), G'(z), G''(z) at z = x - i for the 2 * radius + 2 pixels i from
// floor(x) - radius: the continuous kernels, by a recurrence of two exp calls; zero from there
// to `width`.
void axisWeights(double x, const Refinement& r, int width, int* first, float* g, float* g1,
                 float* g2) {
  *first = static_cast<int>(std::floor(x)) - r.radius;
  const double inv_s2 = r.inv_s2;
  const double z0 = x - *first;  // z_k = z0 - k
  const double c = r.c;
  double term = std::exp(-0.5 * z0 * z0 * inv_s2) / r.norm;
  double factor = std::exp(z0 * inv_s2) * c;  // term_{k+1} / term_k = exp((2 z0 - 2k - 1) / 2 s2)
  const double c2 = c * c;
  const int n = 2 * r.radius + 2;
  for (int k = 0; k < n; ++k) {
    const double z = z0 - k;
    g[k] = static_cast<float>(term);
    g1[k] = static_cast<float>(-z * inv_s2 * term);
    g2[k] = static_cast<float>((z * z * inv_s2 - 1.0) * inv_s2 * term);
    term *= factor;
    factor *= c2;
  }
  for (int k = n; k < width; ++k) g[k] = g1[k] = g2[k] = 0.0f;
}

// The window's sums for derivativesAt: each column of the n x n window from (x0, y0) weighed
// down the rows by the three y-kernels, then those three column sums across by the x-kernels,
// over `w` columns, a multiple of 8 (the weights beyond n are zero), so that both loops
// vectorise.
Derivatives windowSums(const cv::Mat& signal, int x0, int y0, int n, int w,
                       const float* const wx[3], const float* const wy[3]) {
  constexpr int kMax = 2 * 70 + 8;  // sigma_px up to 20, padded
  alignas(32) float c0[kMax], c1[kMax], c2[kMax], values[kMax];
  std::fill(c0, c0 + w, 0.0f);
  std::fill(c1, c1 + w, 0.0f);
  std::fill(c2, c2 + w, 0.0f);
  const bool inside = x0 >= 0 && x0 + w <= signal.cols;
  for (int j = 0; j < n; ++j) {
    const float* row = signal.ptr<float>(std::clamp(y0 + j, 0, signal.rows - 1));
    const float* v = row + x0;
    if (!inside) {
      for (int i = 0; i < w; ++i) values[i] = row[std::clamp(x0 + i, 0, signal.cols - 1)];
      v = values;
    }
    const float w0 = wy[0][j], w1 = wy[1][j], w2 = wy[2][j];
    for (int i = 0; i < w; ++i) {
      c0[i] += w0 * v[i];
      c1[i] += w1 * v[i];
      c2[i] += w2 * v[i];
    }
  }
  // Eight partial sums per derivative, so that the sums vectorise as well.
  float sums[6][8] = {};
  for (int i = 0; i < w; i += 8) {
    for (int l = 0; l < 8; ++l) {
      sums[0][l] += wx[0][i + l] * c0[i + l];
      sums[1][l] += wx[1][i + l] * c0[i + l];
      sums[2][l] += wx[0][i + l] * c1[i + l];
      sums[3][l] += wx[2][i + l] * c0[i + l];
      sums[4][l] += wx[1][i + l] * c1[i + l];
      sums[5][l] += wx[0][i + l] * c2[i + l];
    }
  }
  double total[6];
  for (int k = 0; k < 6; ++k) {
    total[k] = 0;
    for (int l = 0; l < 8; ++l) total[k] += sums[k][l];
  }
  return {total[0], total[1], total[2], total[3], total[4], total[5]};
}

// Derivatives at a sub-pixel point (coordinates of `signal`), evaluating the continuous
// kernels there: exact anywhere, where the filtered images are exact only at pixel centres.
// Pixels beyond the signal's border repeat the border.
Derivatives derivativesAt(const cv::Mat& signal, double x, double y, const Refinement& r) {
  constexpr int kPadded = 2 * 70 + 8;  // sigma_px up to 20, rounded up to a multiple of 8
  int x0, y0;
  const int n = 2 * r.radius + 2;
  const int width = (n + 7) / 8 * 8;
  alignas(32) float wx[3][kPadded], wy[3][kPadded];
  axisWeights(x, r, width, &x0, wx[0], wx[1], wx[2]);
  axisWeights(y, r, width, &y0, wy[0], wy[1], wy[2]);
  const float* const px[3] = {wx[0], wx[1], wx[2]};
  const float* const py[3] = {wy[0], wy[1], wy[2]};
  return windowSums(signal, x0, y0, n, width, px, py);
}

// The curvature across the line (the most negative Hessian eigenvalue) and its unit direction.
// False when the Hessian has no negative eigenvalue.
bool ridgeDirection(double a, double b, double c, double* lambda, double* other, double* nx,
                    double* ny) {
  const double mean = 0.5 * (a + c);
  const double root = std::sqrt(0.25 * (a - c) * (a - c) + b * b);
  *lambda = mean - root;
  *other = mean + root;
  if (*lambda >= 0) return false;
  // Its eigenvector: (b, lambda - a) or (lambda - c, b), whichever is better conditioned.
  double x, y;
  if (std::abs(a - *lambda) > std::abs(c - *lambda)) {
    x = b;
    y = *lambda - a;
  } else {
    x = *lambda - c;
    y = b;
  }
  const double norm = std::sqrt(x * x + y * y);
  if (norm < 1e-300) return false;
  *nx = x / norm;
  *ny = y / norm;
  return true;
}

// Steger's test at every pixel of `core` (within `rect`, whose signal is given): a centre where
// the gradient along the Hessian's strongest (negative) curvature direction vanishes within
// the pixel.
void stegerInRegion(const cv::Mat& signal, const Filtered& f, const Kernels& k,
                    const cv::Rect& rect, const cv::Rect& core, double sigma,
                    const StegerOptions& opt, std::vector<LinePoint>* points) {
  const cv::Mat &rxx = f.rxx, &ryy = f.ryy;
  const float min_strength = static_cast<float>(opt.min_strength);
  const float anisotropy = static_cast<float>(opt.min_anisotropy);
  const float sigma2 = static_cast<float>(sigma * sigma);
  const float trace_limit = -min_strength * (1.0f - 1.0f / anisotropy);
  const Refinement refinement(sigma);
  // A centre exactly on a pixel border belongs to both neighbours; rounding must not drop it.
  constexpr double kHalfPixel = 0.5 + 1e-4;  // the refined centre is good to about 1e-5 px
  for (int y = core.y; y < core.y + core.height; ++y) {
    const int ly = y - rect.y;
    const float* pxx = rxx.ptr<float>(ly);
    const float* pyy = ryy.ptr<float>(ly);
    // The pixel at lx of this row, whose trace already passed.
    auto candidate = [&](int lx, float a, float c) {
      const float b = columnAt(f.row_g1, lx, ly, k.g1, k.radius);
      double lambda, other, nx, ny;
      if (!ridgeDirection(a, b, c, &lambda, &other, &nx, &ny)) return;
      if (-lambda < min_strength || std::abs(other) * anisotropy > -lambda) return;
      const float gx = columnAt(f.row_g1, lx, ly, k.g, k.radius);
      const float gy = columnAt(f.row_g, lx, ly, k.g1, k.radius);
      double t = -(gx * nx + gy * ny) / lambda;
      // Candidates whose first step lands near the pixel; the step is a Taylor estimate, biased
      // by t^3 / sigma^2 (0.2 px at t = 0.7 for a 1 px line), so it is refined by Newton steps
      // on derivatives evaluated exactly at the point reached.
      if (std::abs(t * nx) > 0.65 || std::abs(t * ny) > 0.65) return;
      double cu = lx + t * nx, cv = ly + t * ny;
      Derivatives d{};
      bool ridge = true;
      // Two steps at most: the Taylor estimate is within 0.25 px, and Newton's method converges
      // cubically here (the error after a step of t is about t^3 / sigma^2), so a step below
      // 0.02 px leaves under 1e-5 px and needs no successor.
      for (int iter = 0; iter < 2; ++iter) {
        d = derivativesAt(signal, cu, cv, refinement);
        if (!ridgeDirection(d.rxx, d.rxy, d.ryy, &lambda, &other, &nx, &ny)) {
          ridge = false;
          break;
        }
        t = -(d.rx * nx + d.ry * ny) / lambda;
        cu += t * nx;
        cv += t * ny;
        // A centre that leaves the pixel is another pixel's to find.
        if (std::abs(t) < 0.02 || std::abs(cu - lx) > 0.6 || std::abs(cv - ly) > 0.6) break;
      }
      // Each pixel keeps the centre that falls inside it, so a crossing is found once per pixel.
      if (!ridge || std::abs(cu - lx) > kHalfPixel || std::abs(cv - ly) > kHalfPixel) return;
      if (-lambda < min_strength) return;
      LinePoint p;
      p.u = static_cast<float>(rect.x + cu);
      p.v = static_cast<float>(rect.y + cv);
      p.strength = static_cast<float>(-lambda);
      // For a Gaussian profile of sigma w smoothed by sigma s, value / curvature at the peak is
      // -(w^2 + s^2); the peak value is the point's plus the parabola's rise over the last step.
      const double peak = d.r + 0.5 * (d.rx * nx + d.ry * ny) * t;
      p.width = static_cast<float>(std::sqrt(std::max(0.0, -peak / lambda - sigma2)));
      p.normal_u = static_cast<float>(nx);
      p.normal_v = static_cast<float>(ny);
      points->push_back(p);
    };
    // A ridge has lambda <= -min_strength and |other| <= -lambda / anisotropy, so its trace
    // a + c is at most -min_strength (1 - 1 / anisotropy): most pixels stop there, four at a
    // time and sqrt-free.
    const int x0 = core.x - rect.x, x_end = x0 + core.width;
    const cv::v_float32x4 limit = cv::v_setall_f32(trace_limit);
    int lx = x0;
    for (; lx + 4 <= x_end; lx += 4) {
      if (cv::v_check_all(cv::v_load(pxx + lx) + cv::v_load(pyy + lx) > limit)) continue;
      for (int i = lx; i < lx + 4; ++i) {
        if (!(pxx[i] + pyy[i] > trace_limit)) candidate(i, pxx[i], pyy[i]);
      }
    }
    for (; lx < x_end; ++lx) {
      if (!(pxx[lx] + pyy[lx] > trace_limit)) candidate(lx, pxx[lx], pyy[lx]);
    }
  }
}

// An int per pixel of a frame, -1 where none was set, stored only for the 16 x 16 blocks that
// hold one: a frame's few thousand centres touch a few hundred blocks, so this costs a fraction
// of a full-frame grid to set up, and a look-up is two array reads, not a hash.
class PixelIndex {
 public:
  explicit PixelIndex(const cv::Size& size)
      : blocks_x_((size.width + kBlock - 1) / kBlock),
        block_of_(static_cast<size_t>(blocks_x_) * ((size.height + kBlock - 1) / kBlock), -1) {}
  // The value at a pixel inside the frame, -1 if none was set.
  int find(int x, int y) const {
    const int b = block_of_[blockIndex(x, y)];
    return b < 0 ? -1 : values_[static_cast<size_t>(b) * kBlock * kBlock + offset(x, y)];
  }
  // The value at a pixel inside the frame, to be set.
  int& at(int x, int y) {
    int& b = block_of_[blockIndex(x, y)];
    if (b < 0) {
      b = static_cast<int>(values_.size() / (kBlock * kBlock));
      values_.resize(values_.size() + kBlock * kBlock, -1);
    }
    return values_[static_cast<size_t>(b) * kBlock * kBlock + offset(x, y)];
  }

 private:
  static constexpr int kBlock = 16;
  // Unsigned: the pixels are inside the frame, and the divisions become shifts.
  size_t blockIndex(int x, int y) const {
    return static_cast<size_t>(static_cast<unsigned>(y) / kBlock) * blocks_x_ +
           static_cast<unsigned>(x) / kBlock;
  }
  static unsigned offset(int x, int y) {
    return (static_cast<unsigned>(y) % kBlock) * kBlock + static_cast<unsigned>(x) % kBlock;
  }
  int blocks_x_;
  std::vector<int> block_of_;
  std::vector<int> values_;
};

// Links centres into polylines: from the strongest unused centre, walk both ways along the line
// to the best next centre within reach whose normal turns little.
std::vector<LinePolyline> link(const std::vector<LinePoint>& points, const cv::Size& size,
                               const StegerOptions& opt) {
  std::vector<LinePolyline> lines;
  if (points.empty()) return lines;
  // One centre per pixel (the strongest), found by its rounded position.
  PixelIndex grid(size);
  auto cellOf = [&](const LinePoint& p, int* x, int* y) {
    *x = std::clamp(static_cast<int>(std::lround(p.u)), 0, size.width - 1);
    *y = std::clamp(static_cast<int>(std::lround(p.v)), 0, size.height - 1);
  };
  std::vector<std::pair<int, int>> cells;  // the occupied pixels, each once
  cells.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    int x, y;
    cellOf(points[i], &x, &y);
    int& at = grid.at(x, y);
    if (at < 0) {
      cells.emplace_back(x, y);
      at = static_cast<int>(i);
    } else if (points[at].strength < points[i].strength) {
      at = static_cast<int>(i);
    }
  }
  // A centre on a pixel border is found from both sides, and rounding may put the twins into
  // neighbouring cells: keep one.
  std::vector<std::pair<int, int>> twins;
  for (const auto& [x, y] : cells) {
    const LinePoint& p = points[grid.at(x, y)];
    for (const auto& [dx, dy] : {std::pair<int, int>{1, 0}, {0, 1}, {1, 1}, {1, -1}}) {
      if (x + dx >= size.width || y + dy < 0 || y + dy >= size.height) continue;
      const int other = grid.find(x + dx, y + dy);
      if (other < 0) continue;
      const LinePoint& q = points[other];
      if (std::abs(p.u - q.u) < 0.05f && std::abs(p.v - q.v) < 0.05f) {
        twins.push_back(q.strength <= p.strength ? std::pair<int, int>{x + dx, y + dy}
                                                 : std::pair<int, int>{x, y});
      }
    }
  }
  for (const auto& [x, y] : twins) grid.at(x, y) = -1;
  std::vector<int> order;
  order.reserve(cells.size());
  for (const auto& [x, y] : cells) {
    if (grid.find(x, y) >= 0) order.push_back(grid.find(x, y));
  }
  // Strongest first; ties broken by index.
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return points[a].strength != points[b].strength ? points[a].strength > points[b].strength
                                                    : a < b;
  });
  std::vector<uint8_t> used(points.size(), 0);
  const double reach = opt.max_link_distance_px;
  const int radius = static_cast<int>(std::ceil(reach));
  const double min_cos = std::cos(opt.max_link_angle_deg * 3.14159265358979323846 / 180.0);

  // How far a centre may lie from the middle of the pixel it is filed under: half a pixel's
  // diagonal, and a little for the centres on a pixel border that kHalfPixel keeps.
  constexpr double kCellReach = 0.75;
  const double reach_pixel2 = (reach + kCellReach) * (reach + kCellReach);
  auto walk = [&](int start, double dir_u, double dir_v, std::vector<int>* out) {
    int current = start;
    for (;;) {
      const LinePoint& p = points[current];
      int best = -1;
      double best_cost = 1e30, best_du = 0, best_dv = 0;
      const int cx = static_cast<int>(std::lround(p.u)), cy = static_cast<int>(std::lround(p.v));
      for (int y = std::max(0, cy - radius); y <= std::min(size.height - 1, cy + radius); ++y) {
        for (int x = std::max(0, cx - radius); x <= std::min(size.width - 1, cx + radius); ++x) {
          // A centre lies within kCellReach of its pixel's middle, so a pixel behind us or
          // beyond reach by more than that holds none that could pass the tests below.
          const double ou = x - p.u, ov = y - p.v;
          if (ou * dir_u + ov * dir_v < -kCellReach || ou * ou + ov * ov > reach_pixel2) continue;
          const int q = grid.find(x, y);
          if (q < 0 || used[q]) continue;
          const double wu = points[q].u - p.u, wv = points[q].v - p.v;
          const double dist = std::sqrt(wu * wu + wv * wv);
          if (dist > reach || dist < 1e-6) continue;
          const double ahead = (wu * dir_u + wv * dir_v) / dist;
          if (ahead < 0.5) continue;  // within 60 degrees of the line's direction
          const double turn =
              std::abs(points[q].normal_u * p.normal_u + points[q].normal_v * p.normal_v);
          if (turn < min_cos) continue;
          const double cost = dist + 2.0 * (1.0 - turn) + (1.0 - ahead);
          if (cost < best_cost) {
            best_cost = cost;
            best = q;
            best_du = wu / dist;
            best_dv = wv / dist;
          }
        }
      }
      if (best < 0) return;
      used[best] = 1;
      out->push_back(best);
      // Continue along the new centre's own direction, oriented the way we are going.
      double du = -points[best].normal_v, dv = points[best].normal_u;
      if (du * best_du + dv * best_dv < 0) {
        du = -du;
        dv = -dv;
      }
      dir_u = du;
      dir_v = dv;
      current = best;
    }
  };

  for (int seed : order) {
    if (used[seed]) continue;
    used[seed] = 1;
    const LinePoint& s = points[seed];
    std::vector<int> forward, backward;
    walk(seed, -s.normal_v, s.normal_u, &forward);
    walk(seed, s.normal_v, -s.normal_u, &backward);
    if (static_cast<int>(forward.size() + backward.size() + 1) < opt.min_points) continue;
    LinePolyline line;
    line.points.reserve(forward.size() + backward.size() + 1);
    for (auto it = backward.rbegin(); it != backward.rend(); ++it) line.points.push_back(points[*it]);
    line.points.push_back(s);
    for (int i : forward) line.points.push_back(points[i]);
    lines.push_back(std::move(line));
  }
  return lines;
}

// Solves the symmetric positive definite 3 x 3 system m x = b by Cholesky's method, as
// cv::solve(DECOMP_CHOLESKY) does (false for a pivot under the machine epsilon), without its
// per-call set-up, which cost more than the arithmetic for every centre of every frame.
bool solveSymmetric3(const double m[3][3], const double b[3], double x[3]) {
  double l[3][3] = {};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j <= i; ++j) {
      double s = m[i][j];
      for (int k = 0; k < j; ++k) s -= l[i][k] * l[j][k];
      if (i == j) {
        if (s < std::numeric_limits<double>::epsilon()) return false;
        l[i][i] = std::sqrt(s);
      } else {
        l[i][j] = s / l[j][j];
      }
    }
  }
  double y[3];
  for (int i = 0; i < 3; ++i) {
    double s = b[i];
    for (int k = 0; k < i; ++k) s -= l[i][k] * y[k];
    y[i] = s / l[i][i];
  }
  for (int i = 2; i >= 0; --i) {
    double s = y[i];
    for (int k = i + 1; k < 3; ++k) s -= l[k][i] * x[k];
    x[i] = s / l[i][i];
  }
  return true;
}

// Smoothing along a curved line moves its ridge towards the centre of curvature by
// kappa sigma^2 / 2 (the mean of kappa s^2 / 2 over the kernel along the line). kappa is taken
// from the polyline itself, a parabola fitted to the centres within `reach` px of each, which
// averages over far more of the line than a third derivative at one point would (that one is
// too noisy on real images). Then the centres within 2 sigma of a polyline's ends are dropped:
// there the filter sees the line end and pulls the centres off it.
void finishPolylines(double sigma, const StegerOptions& opt, std::vector<LinePolyline>* lines) {
  const double reach = std::max(4.0, 3.0 * sigma);
  const int trim = static_cast<int>(std::ceil(2.0 * sigma));
  std::vector<LinePolyline> kept;
  for (LinePolyline& line : *lines) {
    std::vector<LinePoint>& pts = line.points;
    std::vector<LinePoint> corrected = pts;
    for (size_t i = 0; i < pts.size(); ++i) {
      const double nx = pts[i].normal_u, ny = pts[i].normal_v, tx = -ny, ty = nx;
      // Least squares o = c0 + c1 s + c2 s^2 over the neighbours along the polyline.
      double m[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}, b[3] = {0, 0, 0};
      int count = 0;
      for (int dir : {-1, 1}) {
        for (long j = static_cast<long>(i) + (dir > 0 ? 0 : -1);
             j >= 0 && j < static_cast<long>(pts.size()); j += dir) {
          const double du = pts[j].u - pts[i].u, dv = pts[j].v - pts[i].v;
          if (du * du + dv * dv > reach * reach) break;
          const double s = du * tx + dv * ty, o = du * nx + dv * ny;
          const double f[3] = {1.0, s, s * s};
          for (int r = 0; r < 3; ++r) {
            for (int c = 0; c < 3; ++c) m[r][c] += f[r] * f[c];
            b[r] += f[r] * o;
          }
          ++count;
        }
      }
      if (count < 5) continue;
      double c[3];
      if (!solveSymmetric3(m, b, c)) continue;
      const double kappa = 2.0 * c[2];  // the centres bend towards +n with this curvature
      corrected[i].u -= static_cast<float>(0.5 * sigma * sigma * kappa * nx);
      corrected[i].v -= static_cast<float>(0.5 * sigma * sigma * kappa * ny);
    }
    if (static_cast<int>(corrected.size()) - 2 * trim < opt.min_points) continue;
    kept.emplace_back();
    kept.back().points.assign(corrected.begin() + trim, corrected.end() - trim);
  }
  *lines = std::move(kept);
}

void validate(const StegerOptions& s) {
  if (!(s.sigma_px >= 0.5 && s.sigma_px <= 20.0)) {
    throw std::invalid_argument("steger sigma_px must lie in [0.5, 20], not " +
                                std::to_string(s.sigma_px));
  }
  if (!(s.min_strength > 0)) throw std::invalid_argument("steger min_strength must be positive");
  if (!(s.min_anisotropy >= 1.0)) throw std::invalid_argument("steger min_anisotropy must be >= 1");
  if (!(s.max_link_distance_px >= 1.0 && s.max_link_distance_px <= 10.0)) {
    throw std::invalid_argument("steger max_link_distance_px must lie in [1, 10]");
  }
  if (!(s.max_link_angle_deg > 0 && s.max_link_angle_deg <= 90)) {
    throw std::invalid_argument("steger max_link_angle_deg must lie in (0, 90]");
  }
  if (s.min_points < 1) throw std::invalid_argument("steger min_points must be >= 1");
}

// Steger in every region, each region's signal computed once with a margin for the filters.
// signal_into(rect, out) writes the signal of a rectangle of the frame into `out`.
LineDetections detect(const std::function<void(const cv::Rect&, cv::Mat)>& signal_into,
                      const cv::Size& size, std::vector<cv::Rect> regions,
                      const StegerOptions& opt) {
  const Kernels k = gaussianKernels(opt.sigma_px);
  const cv::Rect frame(0, 0, size.width, size.height);
  // Every region gets a margin for the filters and for the refinement's window around a centre
  // up to a pixel outside it.
  const int margin = std::max(k.radius, refineRadius(opt.sigma_px)) + 2;
  // Neighbouring regions (a line's tiles in consecutive rows) share one block where that filters
  // fewer pixels than apart: each region alone pays its margins, which double a 16-row strip.
  // Each region's centres are still searched in its own core only, so the result is the same.
  std::vector<cv::Rect> blocks;
  std::vector<int> block_of;
  for (const cv::Rect& core : regions) {
    // Unclipped: beyond the frame the canvas repeats the border, as a full-frame filter does.
    const cv::Rect padded(core.x - margin, core.y - margin, core.width + 2 * margin,
                          core.height + 2 * margin);
    int best = -1;
    long best_growth = static_cast<long>(padded.area());  // what a block of its own costs
    for (size_t b = 0; b < blocks.size(); ++b) {
      if ((blocks[b] & padded).empty()) continue;
      const long growth = static_cast<long>((blocks[b] | padded).area()) - blocks[b].area();
      if (growth < best_growth) {
        best_growth = growth;
        best = static_cast<int>(b);
      }
    }
    if (best < 0) {
      block_of.push_back(static_cast<int>(blocks.size()));
      blocks.push_back(padded);
    } else {
      block_of.push_back(best);
      blocks[best] |= padded;
    }
  }
  // The blocks packed into one canvas, so that the filters run once: per call, OpenCV's set-up
  // costs more than small blocks' arithmetic. Each core is a margin away from its block's edges,
  // so nothing leaks between blocks side by side. They go tallest first, left to right, in
  // shelves: stacked one under another, the narrower ones' rows were padded to the widest and
  // filtered too (a quarter of the canvas, for a diagonal line). The shelves' width is the one
  // of a few multiples of the widest block's that gives the smallest canvas.
  std::vector<int> tallest_first(blocks.size());
  for (size_t b = 0; b < blocks.size(); ++b) tallest_first[b] = static_cast<int>(b);
  std::stable_sort(tallest_first.begin(), tallest_first.end(),
                   [&](int a, int b) { return blocks[a].height > blocks[b].height; });
  int widest = 0;
  for (const cv::Rect& b : blocks) widest = std::max(widest, b.width);
  std::vector<cv::Rect> places(blocks.size());
  std::vector<cv::Rect> gaps;  // canvas no block covers
  // Places the blocks in shelves `width` wide; the canvas's height.
  auto pack = [&](int width) {
    places.assign(blocks.size(), cv::Rect());
    gaps.clear();
    int shelf_y = 0, shelf_height = 0, x = 0;
    for (const int b : tallest_first) {
      const cv::Rect& r = blocks[b];
      if (x + r.width > width) {
        gaps.emplace_back(x, shelf_y, width - x, shelf_height);
        shelf_y += shelf_height;
        shelf_height = 0;
        x = 0;
      }
      if (shelf_height == 0) shelf_height = r.height;  // the shelf's first block is its tallest
      places[b] = cv::Rect(x, shelf_y, r.width, r.height);
      gaps.emplace_back(x, shelf_y + r.height, r.width, shelf_height - r.height);
      x += r.width;
    }
    gaps.emplace_back(x, shelf_y, width - x, shelf_height);
    return shelf_y + shelf_height;
  };
  int width = widest;
  long best_area = -1;
  for (int m = 1; m <= 4; ++m) {
    const long area = static_cast<long>(pack(m * widest)) * m * widest;
    if (best_area < 0 || area < best_area) {
      best_area = area;
      width = m * widest;
    }
  }
  const int height = pack(width);
  std::vector<LinePoint> points;
  if (!blocks.empty()) {
    cv::Mat canvas = scratchView(&detectScratch().canvas, height, width);
    // Zeros where no block is, as a fresh canvas would hold (the filters read them).
    for (const cv::Rect& gap : gaps) canvas(gap).setTo(0.0f);
    for (size_t b = 0; b < blocks.size(); ++b) {
      const cv::Rect& r = blocks[b];
      const cv::Rect inside = r & frame;
      if (inside == r) {
        signal_into(inside, canvas(places[b]));
      } else {
        cv::Mat signal(inside.size(), CV_32F);
        signal_into(inside, signal);
        cv::copyMakeBorder(signal, canvas(places[b]), inside.y - r.y,
                           r.br().y - inside.br().y, inside.x - r.x, r.br().x - inside.br().x,
                           cv::BORDER_REPLICATE);
      }
    }
    const Filtered f = filterAll(canvas, k);
    for (size_t i = 0; i < regions.size(); ++i) {
      const int b = block_of[i];
      stegerInRegion(canvas(places[b]), f.view(places[b]), k, blocks[b], regions[i],
                     opt.sigma_px, opt, &points);
    }
  }
  LineDetections d;
  d.lines = link(points, size, opt);
  finishPolylines(opt.sigma_px, opt, &d.lines);
  d.regions = std::move(regions);
  return d;
}

}  // namespace

LaserColor laserColorFromName(const std::string& name) {
  if (name == "green") return LaserColor::kGreen;
  if (name == "red") return LaserColor::kRed;
  if (name == "blue") return LaserColor::kBlue;
  if (name == "white") return LaserColor::kWhite;
  throw std::invalid_argument("unknown laser colour '" + name +
                              "'; use green, red, blue or white");
}

std::string laserColorName(LaserColor color) {
  switch (color) {
    case LaserColor::kGreen: return "green";
    case LaserColor::kRed: return "red";
    case LaserColor::kBlue: return "blue";
    case LaserColor::kWhite: return "white";
  }
  return "";
}

size_t LineDetections::points() const {
  size_t n = 0;
  for (const auto& l : lines) n += l.points.size();
  return n;
}

LineExtractor::LineExtractor(const LineExtractorOptions& options) : options_(options) {
  validate(options_.steger);
  const SegmentationOptions& s = options_.segmentation;
  if (!(s.min_signal > 0)) throw std::invalid_argument("segmentation min_signal must be positive");
  if (s.high_pass_sigma_px < 0) {
    throw std::invalid_argument("segmentation high_pass_sigma_px must not be negative");
  }
  if (s.sample_step < 1 || s.sample_step > 8) {
    throw std::invalid_argument("segmentation sample_step must lie in 1..8");
  }
}

cv::Mat colorImageRgb(const cv::Mat& image, const std::string& encoding) {
  const DecodedImage d = decodeImage(image, encoding);
  if (!d.colour) {
    throw std::invalid_argument("the coded projector's lines need a colour image, not " +
                                encoding + "; set the camera to a colour or Bayer format");
  }
  std::vector<cv::Mat> channels;
  cv::split(d.image, channels);
  cv::Mat rgb;
  cv::merge(std::vector<cv::Mat>{channels[d.order.r], channels[d.order.g], channels[d.order.b]},
            rgb);
  rgb.convertTo(rgb, CV_32FC3, d.scale);
  return rgb;
}

cv::Mat drawableImage(const cv::Mat& image, const std::string& encoding) {
  const DecodedImage d = decodeImage(image, encoding);
  cv::Mat out;
  d.image.convertTo(out, CV_8U, d.scale);
  if (!d.colour) {
    cv::cvtColor(out, out, cv::COLOR_GRAY2BGR);
    return out;
  }
  std::vector<cv::Mat> channels;
  cv::split(out, channels);
  cv::merge(std::vector<cv::Mat>{channels[d.order.b], channels[d.order.g], channels[d.order.r]},
            out);
  return out;
}

cv::Mat laserSignal(const cv::Mat& image, const std::string& encoding, LaserColor color) {
  const SignalSource s = makeSource(image, encoding, color);
  return signalOf(s, cv::Rect(0, 0, s.image.cols, s.image.rows));
}

LineDetections LineExtractor::extract(const cv::Mat& image, const std::string& encoding) const {
  const SignalSource source = makeSource(image, encoding, options_.segmentation.color);
  const cv::Size size = source.image.size();
  const int channels = source.image.channels();
  auto sampled = [&](int step) {
    cv::Mat out((size.height + step - 1) / step, (size.width + step - 1) / step, CV_32F);
    for (int y = 0; y < out.rows; ++y) {
      float* o = out.ptr<float>(y);
      if (source.image.depth() == CV_8U) {
        const uint8_t* in = source.image.ptr<uint8_t>(y * step);
        for (int x = 0; x < out.cols; ++x) o[x] = pixelSignal(in + x * step * channels, channels, source);
      } else {
        const uint16_t* in = source.image.ptr<uint16_t>(y * step);
        for (int x = 0; x < out.cols; ++x) o[x] = pixelSignal(in + x * step * channels, channels, source);
      }
    }
    return out;
  };
  const bool fast = source.image.type() == CV_8UC3 && source.laser >= 0 &&
                    options_.segmentation.high_pass_sigma_px <= 0;
  std::vector<cv::Rect> regions = fast ? segmentColour8(source, options_.segmentation)
                                       : segment(sampled, size, options_.segmentation);
  return detect([&](const cv::Rect& r, cv::Mat out) { signalInto(source, r, out); }, size,
                std::move(regions), options_.steger);
}

LineDetections LineExtractor::extractFromSignal(const cv::Mat& signal) const {
  CV_Assert(signal.type() == CV_32F);
  auto sampled = [&](int step) {
    cv::Mat out;
    cv::resize(signal, out, cv::Size((signal.cols + step - 1) / step, (signal.rows + step - 1) / step),
               0, 0, cv::INTER_NEAREST);
    return out;
  };
  std::vector<cv::Rect> regions = segment(sampled, signal.size(), options_.segmentation);
  return detect([&](const cv::Rect& r, cv::Mat out) { signal(r).copyTo(out); }, signal.size(),
                std::move(regions), options_.steger);
}

LineDetections extractFullFrame(const cv::Mat& signal, const StegerOptions& options) {
  CV_Assert(signal.type() == CV_32F);
  validate(options);
  return detect([&](const cv::Rect& r, cv::Mat out) { signal(r).copyTo(out); }, signal.size(),
                {cv::Rect(0, 0, signal.cols, signal.rows)}, options);
}

}  // namespace scanner
