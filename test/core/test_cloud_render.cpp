// Orthographic pictures of a cloud on fixed numbers: the scale, the margins, the depth test.
#include <gtest/gtest.h>

#include <stdexcept>

#include "scanner/core/cloud_render.h"

namespace scanner {
namespace {

TEST(CloudRender, PointsLandWhereTheScaleSaysAndTheNearerWins) {
  auto point = [](double x, double y, double z) {
    ScanPoint p;
    p.x = static_cast<float>(x), p.y = static_cast<float>(y), p.z = static_cast<float>(z);
    return p;
  };
  OrthoViewOptions o;  // side view: x right, z up, looking along +y
  o.px_per_m = 1000;
  o.margin_px = 2;
  o.point_radius_px = 0;
  const cv::Vec3b red(0, 0, 255), blue(255, 0, 0), green(0, 255, 0);
  const cv::Mat image = renderOrthographic(
      {point(0, 0, 0), point(0.010, 0.01, 0.005), point(0.010, -0.01, 0.005)},
      {green, blue, red}, o);
  ASSERT_EQ(image.cols, 15);  // 10 mm at 1 mm a pixel, the margins and the end pixel
  ASSERT_EQ(image.rows, 10);
  EXPECT_EQ(image.at<cv::Vec3b>(7, 2), green);  // the lowest point, at the bottom margin
  EXPECT_EQ(image.at<cv::Vec3b>(2, 12), red);   // y = -10 mm is nearer the viewer at -y
  EXPECT_EQ(image.at<cv::Vec3b>(0, 0), o.background);
  EXPECT_EQ(hueColour(0.0), red);
  EXPECT_EQ(hueColour(1.0 / 3), green);
  EXPECT_EQ(hueColour(2.0 / 3), blue);
  EXPECT_EQ(rampColour(-1.0), rampColour(0.0));      // clamped
  EXPECT_EQ(rampColour(1.0), cv::Vec3b(26, 230, 250));  // yellow, BGR
  EXPECT_EQ(rampColour(0.0), cv::Vec3b(140, 26, 26));   // dark blue
  o.up = Vector3(0, 2, 0);  // not unit
  EXPECT_THROW(renderOrthographic({}, {}, o), std::invalid_argument);
  o.up = Vector3::UnitX();  // not perpendicular to right
  EXPECT_THROW(renderOrthographic({}, {}, o), std::invalid_argument);
}

}  // namespace
}  // namespace scanner
