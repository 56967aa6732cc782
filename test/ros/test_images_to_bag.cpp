// images_to_bag: image sequences with joint angles become bags that reconstruct_bag turns into
// clouds. Simulated frames (known answer), and the real turntable sequence of ../shared/data.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <opencv2/imgcodecs.hpp>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>

#include "scanner/TriggerEvent.h"
#include "scanner/core/geometry.h"
#include "scanner/core/scan_cloud.h"
#include "scanner/core/scan_frames.h"
#include "scanner/sim/renderer.h"
#include "scanner/sim/scan_evaluation.h"
#include "../support/processes.h"
#include "../support/real_data.h"

namespace scanner {
namespace {

using test_support::run;


const std::string kSource = SCANNER_SOURCE_DIR;

TEST(ImagesToBag, SimulatedFramesWithAnglesReconstructAccurately) {
  const std::string dir = test_support::freshFolder("scanner_images_to_bag");
  std::filesystem::create_directories(dir + "/images");
  const sim::Scene scene = sim::loadScene(kSource + "/config/scenes/tank_clear.yaml");
  const sim::RigConfig rig = sim::loadRig(kSource + "/config/sim_rig.yaml");
  sim::Renderer renderer(scene, rig);
  saveCalibration(sim::trueCalibration(rig, scene.medium), dir + "/calibration.yaml");
  // A step-and-shoot sequence: 24 frames every 1.5 degrees past the red block, lasers in turn.
  std::ofstream csv(dir + "/angles.csv");
  csv << "image,joint_angle_deg,laser_id\n";
  for (int i = 0; i < 24; ++i) {
    const double deg = -18.0 + 1.5 * i;
    sim::FrameSpec spec;
    spec.joint_angle_rad = degToRad(deg);
    spec.lasers_on = {i % 2};
    const std::string name = "frame" + std::to_string(i) + ".png";
    cv::imwrite(dir + "/images/" + name, renderer.render(spec, sim::PixelFormat::kBgr8, 50 + i));
    csv << name << "," << deg << "," << i % 2 << "\n";
  }
  csv.close();
  std::string out;
  ASSERT_EQ(run(std::string(SCANNER_IMAGES_TO_BAG) + " --images " + dir + "/images --csv " + dir +
                    "/angles.csv -o " + dir + "/seq.bag --calibration " + dir +
                    "/calibration.yaml",
                &out),
            0)
      << out;
  ASSERT_EQ(run(std::string(SCANNER_RECONSTRUCT_BAG) + " " + dir + "/seq.bag -o " + dir +
                    "/seq.ply",
                &out),
            0)
      << out;
  EXPECT_NE(out.find("from 24 frames"), std::string::npos) << out;
  const std::vector<ScanPoint> points = loadPly(dir + "/seq.ply");
  ASSERT_GT(points.size(), 10000u);
  // Scored by what the camera saw, through the frames reconstruct_bag saved beside the cloud.
  const std::vector<PlacedFrame> frames = loadFrames(framesPathFor(dir + "/seq.ply"));
  EXPECT_EQ(frames.size(), 24u);
  sim::EvaluationOptions options;
  options.coverage = false;
  const sim::ScanEvaluation eval = sim::evaluateScan(scene, &rig, points, options, &frames);
  ASSERT_TRUE(eval.scored_by_sight);
  EXPECT_EQ(eval.outliers, 0u);
  for (const auto& o : eval.objects) {
    if (o.name == "red_block") {
      EXPECT_GT(o.distance.points, 500u);
      EXPECT_LT(o.distance.rms_mm, 0.5);
    }
  }
  EXPECT_LT(eval.inliers.rms_mm, 1.0);
  test_support::removeUnlessFailed(dir, ::testing::Test::HasFailure());
}

TEST(ImagesToBag, TheRealTurntableSequenceBecomesABag) {
  SCANNER_NEEDS_REAL_DATA(std::string(SCANNER_SHARED_DATA) + "/real/turntable_vase");
  const std::string data = std::string(SCANNER_SHARED_DATA) + "/real/turntable_vase";
  const std::string dir = test_support::freshFolder("scanner_turntable");
  std::string out;
  // The turntable turns the object: the scanner, seen from it, turns the other way.
  ASSERT_EQ(run(std::string(SCANNER_IMAGES_TO_BAG) + " --images " + data + "/images --csv " +
                    data + "/turntable_angles.csv -o " + dir + "/vase.bag --negate-angles --lz4",
                &out),
            0)
      << out;
  EXPECT_NE(out.find("72 frames (1152x768)"), std::string::npos) << out;
  rosbag::Bag bag(dir + "/vase.bag");
  size_t images = 0, triggers = 0, joints = 0;
  double last_angle = 1.0;
  std::ifstream csv(data + "/turntable_angles.csv");
  std::string line;
  std::getline(csv, line);
  std::vector<double> csv_angles;
  while (std::getline(csv, line)) csv_angles.push_back(std::stod(line.substr(line.find(',') + 1)));
  for (const rosbag::MessageInstance& m : rosbag::View(bag)) {
    if (auto image = m.instantiate<sensor_msgs::Image>()) {
      EXPECT_EQ(image->width, 1152u);
      ++images;
    } else if (m.instantiate<TriggerEvent>()) {
      ++triggers;
    } else if (auto js = m.instantiate<sensor_msgs::JointState>()) {
      if (joints < csv_angles.size()) {
        EXPECT_DOUBLE_EQ(js->position[0], -csv_angles[joints]);
      }
      last_angle = js->position[0];
      ++joints;
    }
  }
  EXPECT_EQ(images, 72u);
  EXPECT_EQ(triggers, 72u);
  EXPECT_EQ(joints, 73u);
  EXPECT_NEAR(last_angle, 6.26, 0.01);
  // Without a calibration of its own, reconstruct_bag says what to give it; with the simulator's
  // (another camera) it names the mismatch and writes the (empty) cloud.
  EXPECT_EQ(run(std::string(SCANNER_RECONSTRUCT_BAG) + " " + dir + "/vase.bag -o " + dir +
                    "/vase.ply",
                &out),
            2);
  EXPECT_NE(out.find("--calibration"), std::string::npos) << out;
  EXPECT_EQ(run(std::string(SCANNER_RECONSTRUCT_BAG) + " " + dir + "/vase.bag -o " + dir +
                    "/vase.ply --calibration " + kSource + "/config/calibration_sim_truth.yaml",
                &out),
            1);
  EXPECT_NE(out.find("1152x768 images but the calibration"), std::string::npos) << out;
  EXPECT_NE(out.find("is for 1920x1200"), std::string::npos) << out;
  // A CSV row with a bad number is named.
  std::ofstream(dir + "/bad.csv") << "image,angle_rad\nimage001.png,zero\n";
  EXPECT_EQ(run(std::string(SCANNER_IMAGES_TO_BAG) + " --images " + data + "/images --csv " + dir +
                    "/bad.csv -o " + dir + "/bad.bag",
                &out),
            2);
  EXPECT_NE(out.find("line 2: 'angle_rad' is 'zero'"), std::string::npos) << out;
  test_support::removeUnlessFailed(dir, ::testing::Test::HasFailure());
}

}  // namespace
}  // namespace scanner
