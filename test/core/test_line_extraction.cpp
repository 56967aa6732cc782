// Functional tests of the line extractor: encodings, what is not a laser line, options. Accuracy
// against the Cramer-Rao bound is in test_line_accuracy.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "scanner/core/line_extraction.h"

namespace scanner {
namespace {

// A green Gaussian stripe of sigma `width` px through (u0, v0) at angle_deg from the vertical,
// on a grey background, as bgr8.
cv::Mat greenStripe(cv::Size size, double u0, double v0, double angle_deg, double width,
                    double amplitude = 180.0, double background = 30.0) {
  const double a = angle_deg * 3.14159265358979323846 / 180.0;
  const double nx = std::cos(a), ny = -std::sin(a);  // the stripe's normal
  cv::Mat image(size, CV_8UC3);
  for (int v = 0; v < size.height; ++v) {
    for (int u = 0; u < size.width; ++u) {
      const double d = (u - u0) * nx + (v - v0) * ny;
      const double g = amplitude * std::exp(-0.5 * d * d / (width * width));
      image.at<cv::Vec3b>(v, u) = cv::Vec3b(cv::saturate_cast<uint8_t>(background + 0.2 * g),
                                            cv::saturate_cast<uint8_t>(background + g),
                                            cv::saturate_cast<uint8_t>(background + 0.1 * g));
    }
  }
  return image;
}

double meanDistance(const LineDetections& d, double u0, double v0, double angle_deg) {
  const double a = angle_deg * 3.14159265358979323846 / 180.0;
  const double nx = std::cos(a), ny = -std::sin(a);
  double sum = 0;
  size_t n = 0;
  for (const auto& line : d.lines) {
    for (const auto& p : line.points) {
      sum += std::abs((p.u - u0) * nx + (p.v - v0) * ny);
      ++n;
    }
  }
  return n ? sum / n : 1e9;
}

class LineExtraction : public ::testing::Test {
 protected:
  LineExtractorOptions options_;
};

TEST_F(LineExtraction, FindsAVerticalStripeAsOneLineWithItsWidth) {
  const cv::Mat image = greenStripe(cv::Size(320, 240), 160.3, 120, 0.0, 2.0);
  const LineDetections d = LineExtractor(options_).extract(image, "bgr8");
  ASSERT_EQ(d.lines.size(), 1u);
  // One centre per row, except near the top and bottom border.
  EXPECT_GE(d.points(), 220u);
  EXPECT_LT(meanDistance(d, 160.3, 120, 0.0), 0.05);
  const LinePoint& mid = d.lines[0].points[d.lines[0].points.size() / 2];
  EXPECT_NEAR(mid.width, 2.0, 0.3);
  EXPECT_NEAR(std::abs(mid.normal_u), 1.0, 1e-3);
  EXPECT_GT(mid.strength, options_.steger.min_strength);
  EXPECT_FALSE(d.regions.empty());
}

// A line so bright that green saturates while its spill into blue and red keeps growing (a white
// target at 1 m): the colour difference would dip at the core and split the line in two.
TEST_F(LineExtraction, ASaturatedLineGivesOneCentreLineAtItsMiddle) {
  const double u0 = 160.4, v0 = 120, angle = 30.0;
  const cv::Mat image = greenStripe(cv::Size(320, 240), u0, v0, angle, 1.5, 900.0);
  int saturated = 0;
  for (int u = 0; u < image.cols; ++u) saturated += image.at<cv::Vec3b>(120, u)[1] == 255;
  ASSERT_GE(saturated, 4);  // a flat top several pixels wide
  const LineDetections d = LineExtractor(options_).extract(image, "bgr8");
  ASSERT_EQ(d.lines.size(), 1u);
  EXPECT_GE(d.points(), 200u);
  EXPECT_LT(meanDistance(d, u0, v0, angle), 0.05);
  cv::Mat image16;
  image.convertTo(image16, CV_16U, 257.0);
  const LineDetections d16 = LineExtractor(options_).extract(image16, "bgr16");
  ASSERT_EQ(d16.lines.size(), 1u);
  EXPECT_LT(meanDistance(d16, u0, v0, angle), 0.05);
}

TEST_F(LineExtraction, EveryEncodingGivesTheSameCentres) {
  const cv::Mat bgr = greenStripe(cv::Size(200, 160), 90.7, 80, 30.0, 1.8);
  const LineExtractor extractor(options_);
  const LineDetections reference = extractor.extract(bgr, "bgr8");
  ASSERT_GT(reference.points(), 100u);
  cv::Mat rgb, bgra, bgr16, mono, mono16;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  cv::cvtColor(bgr, bgra, cv::COLOR_BGR2BGRA);
  bgr.convertTo(bgr16, CV_16U, 257.0);
  for (const auto& [image, encoding] :
       std::vector<std::pair<cv::Mat, std::string>>{{rgb, "rgb8"}, {bgra, "bgra8"}, {bgr16, "bgr16"}}) {
    const LineDetections d = extractor.extract(image, encoding);
    ASSERT_EQ(d.points(), reference.points()) << encoding;
    EXPECT_NEAR(d.lines[0].points[5].u, reference.lines[0].points[5].u, 1e-4) << encoding;
  }
  // A mono camera sees brightness: the white detector on the green channel alone.
  cv::extractChannel(bgr, mono, 1);
  mono.convertTo(mono16, CV_16U, 257.0);
  options_.segmentation.color = LaserColor::kWhite;
  const LineExtractor white(options_);
  EXPECT_LT(meanDistance(white.extract(mono, "mono8"), 90.7, 80, 30.0), 0.05);
  EXPECT_LT(meanDistance(white.extract(mono16, "mono16"), 90.7, 80, 30.0), 0.05);
}

TEST_F(LineExtraction, BayerImagesAreDemosaicedOnce) {
  const cv::Mat bgr = greenStripe(cv::Size(200, 160), 100.2, 80, -20.0, 2.0);
  // Mosaic RGGB: R at even row and column, B at odd row and column.
  cv::Mat bayer(bgr.size(), CV_8UC1);
  for (int v = 0; v < bgr.rows; ++v) {
    for (int u = 0; u < bgr.cols; ++u) {
      const cv::Vec3b& p = bgr.at<cv::Vec3b>(v, u);
      bayer.at<uint8_t>(v, u) = (v % 2 == 0 && u % 2 == 0) ? p[2] : (v % 2 && u % 2) ? p[0] : p[1];
    }
  }
  const LineDetections d = LineExtractor(options_).extract(bayer, "bayer_rggb8");
  EXPECT_GT(d.points(), 100u);
  EXPECT_LT(meanDistance(d, 100.2, 80, -20.0), 0.15);
}

TEST_F(LineExtraction, BadEncodingsAreRejectedByName) {
  const LineExtractor extractor(options_);
  const cv::Mat bgr = greenStripe(cv::Size(64, 48), 30, 20, 0, 2);
  try {
    extractor.extract(bgr, "yuv422");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("yuv422"), std::string::npos);
  }
  EXPECT_THROW(extractor.extract(bgr, "mono8"), std::invalid_argument);  // 3 channels
  EXPECT_THROW(extractor.extract(cv::Mat(), "bgr8"), std::invalid_argument);
}

TEST_F(LineExtraction, IgnoresEdgesCheckerboardsAndDarkLines) {
  // A black-and-white checkerboard, a bright white block and a dark line on a bright field:
  // strong edges and corners, no laser light.
  cv::Mat image(240, 320, CV_8UC3, cv::Scalar(200, 200, 200));
  for (int v = 0; v < 120; ++v) {
    for (int u = 0; u < 160; ++u) {
      if (((u / 20) + (v / 20)) % 2) image.at<cv::Vec3b>(v, u) = cv::Vec3b(10, 10, 10);
    }
  }
  cv::rectangle(image, cv::Rect(200, 20, 60, 60), cv::Scalar(255, 255, 255), cv::FILLED);
  cv::line(image, cv::Point(170, 150), cv::Point(300, 230), cv::Scalar(20, 20, 20), 3);
  cv::GaussianBlur(image, image, cv::Size(0, 0), 1.0);
  const LineDetections colour = LineExtractor(options_).extract(image, "bgr8");
  EXPECT_EQ(colour.points(), 0u);
  // Even by brightness alone, edges and corners are not ridges; only the bright block's border
  // could be mistaken, and is not.
  options_.segmentation.color = LaserColor::kWhite;
  const LineDetections white = LineExtractor(options_).extract(image, "bgr8");
  EXPECT_EQ(white.points(), 0u);
}

TEST_F(LineExtraction, ShortFragmentsAreDropped) {
  cv::Mat image(120, 160, CV_8UC3, cv::Scalar(20, 20, 20));
  // Specks of green: each a blob of a few pixels, not a line.
  std::mt19937 rng(3);
  for (int i = 0; i < 30; ++i) {
    cv::circle(image, cv::Point(rng() % 160, rng() % 120), 1, cv::Scalar(40, 220, 40), cv::FILLED);
  }
  cv::GaussianBlur(image, image, cv::Size(0, 0), 1.0);
  EXPECT_EQ(LineExtractor(options_).extract(image, "bgr8").lines.size(), 0u);
}

TEST_F(LineExtraction, SegmentedAndFullFrameAgree) {
  const cv::Mat image = greenStripe(cv::Size(400, 300), 210.4, 150, 60.0, 1.5);
  const LineDetections fast = LineExtractor(options_).extract(image, "bgr8");
  const LineDetections full =
      extractFullFrame(laserSignal(image, "bgr8", LaserColor::kGreen), options_.steger);
  EXPECT_EQ(fast.points(), full.points());
  EXPECT_NEAR(meanDistance(fast, 210.4, 150, 60.0), meanDistance(full, 210.4, 150, 60.0), 1e-6);
}

// The extractor keeps its working memory from call to call (per thread): what an earlier, larger
// frame left there must not reach a later one's centres.
TEST_F(LineExtraction, WorkingMemoryKeptBetweenCallsChangesNoCentre) {
  const cv::Mat small = greenStripe(cv::Size(200, 150), 90.6, 75, 25.0, 1.5);
  cv::Mat large = greenStripe(cv::Size(640, 480), 300.2, 240, -40.0, 2.5);
  cv::max(large, greenStripe(cv::Size(640, 480), 120.7, 240, 10.0, 1.2), large);
  const LineExtractor extractor(options_);
  auto centres = [&](const cv::Mat& image) {
    std::vector<cv::Point2f> out;
    for (const auto& line : extractor.extract(image, "bgr8").lines) {
      for (const auto& p : line.points) out.emplace_back(p.u, p.v);
    }
    return out;
  };
  const std::vector<cv::Point2f> first = centres(small);
  ASSERT_GT(first.size(), 100u);
  ASSERT_GT(centres(large).size(), first.size());
  EXPECT_EQ(centres(small), first);
  // On another thread, with its own memory, while this one works on the large frame.
  std::vector<cv::Point2f> other;
  std::thread worker([&] { other = centres(small); });
  centres(large);
  worker.join();
  EXPECT_EQ(other, first);
}

TEST_F(LineExtraction, ImpossibleOptionsAreRejected) {
  options_.steger.sigma_px = 0.1;
  EXPECT_THROW(LineExtractor{options_}, std::invalid_argument);
  options_.steger.sigma_px = 1.5;
  options_.segmentation.sample_step = 0;
  EXPECT_THROW(LineExtractor{options_}, std::invalid_argument);
  EXPECT_THROW(laserColorFromName("infrared"), std::invalid_argument);
  EXPECT_EQ(laserColorFromName("red"), LaserColor::kRed);
}

}  // namespace
}  // namespace scanner
