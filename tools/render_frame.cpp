// Renders one simulated camera frame to an image file, with the true calibration beside it.
//   render_frame [--scene FILE] [--rig FILE] [--angle-deg A] [--lasers 0,1] [--encoding E]
//                [--no-noise] [--seed N] [--calibration-out FILE] [--overlay FILE.png]
//                --out IMAGE.png
// --overlay writes the frame brightened, with the laser lines traced from the projector's side
// drawn over it as red dots where the camera sees them: the line must lie under the dots.
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "scanner/core/calibration.h"
#include "scanner/core/geometry.h"
#include "scanner/core/yaml_strict.h"
#include "scanner/sim/renderer.h"
#include "tool_args.h"

namespace {

constexpr const char* kUsage =
    "usage: render_frame [--scene FILE] [--rig FILE] [--angle-deg A] [--lasers 0,1]\n"
    "                    [--encoding bgr8|mono8|bayer_rggb8|bgr16|mono16|bayer_rggb16]\n"
    "                    [--no-noise] [--seed N] [--calibration-out FILE]\n"
    "                    [--overlay FILE.png] --out IMAGE\n";

// The frame as 8-bit colour, brightened, with red dots where the camera sees the traced lines.
void writeOverlay(const scanner::sim::Renderer& renderer, const scanner::sim::FrameSpec& frame,
                  const cv::Mat& image, const std::string& path) {
  cv::Mat shown;
  image.convertTo(shown, CV_8U, image.depth() == CV_16U ? 4.0 / 257.0 : 4.0);
  if (shown.channels() == 1) cv::cvtColor(shown, shown, cv::COLOR_GRAY2BGR);
  const scanner::CameraModel& camera = renderer.camera();
  for (int id : frame.lasers_on) {
    for (const scanner::Point3& p : renderer.laserLineOnScene(frame.joint_angle_rad, id, 4000)) {
      const auto px = camera.project(p);
      if (!px || !camera.inImage(*px)) continue;
      // Visible when the pixel's own ray reaches this point and nothing nearer.
      const scanner::Ray ray = camera.pixelToRay(*px);
      const auto t = renderer.firstHit(frame.joint_angle_rad, ray);
      if (!t || *t < (p - ray.origin).norm() - 1e-4) continue;
      // One pixel, so that the rendered line stays visible beside and under the dots.
      shown.at<cv::Vec3b>(cvRound(px->y()), cvRound(px->x())) = cv::Vec3b(0, 0, 255);
    }
  }
  if (!cv::imwrite(path, shown)) throw std::runtime_error("cannot write " + path);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace scanner;
  const tools::ToolArgs args(argc, argv, kUsage, {"no-noise"},
                             {"scene", "rig", "angle-deg", "lasers", "encoding", "seed",
                              "calibration-out", "out", "overlay"});
  const std::string scene_path =
      args.get("scene", std::string(SCANNER_SOURCE_DIR) + "/config/scenes/tank_clear.yaml");
  const std::string rig_path =
      args.get("rig", std::string(SCANNER_SOURCE_DIR) + "/config/sim_rig.yaml");
  const std::string out = args.get("out"), calibration_out = args.get("calibration-out", ""),
                    overlay = args.get("overlay", ""), encoding = args.get("encoding", "bgr8"),
                    lasers = args.get("lasers", "0");
  const double angle_deg = args.number("angle-deg", 0.0, -1e4, 1e4);
  const bool noise = !args.has("no-noise");
  const uint64_t seed = static_cast<uint64_t>(args.integer("seed", 1, 0, 2147483647));
  try {
    const sim::Scene scene = sim::loadScene(scene_path);
    const sim::RigConfig rig = sim::loadRig(rig_path);
    const sim::PixelFormat format = sim::pixelFormatFromName(encoding);
    sim::Renderer renderer(scene, rig);
    sim::FrameSpec frame;
    frame.joint_angle_rad = degToRad(angle_deg);
    std::stringstream ids(lasers);
    for (std::string id; std::getline(ids, id, ',');) {
      if (!id.empty()) frame.lasers_on.push_back(std::stoi(id));
    }
    const cv::Mat image = renderer.render(frame, format, seed, noise);
    if (!cv::imwrite(out, image)) {
      std::cerr << "render_frame: cannot write " << out << "\n";
      return 1;
    }
    if (!overlay.empty()) writeOverlay(renderer, frame, image, overlay);
    if (!calibration_out.empty()) {
      saveCalibration(sim::trueCalibration(rig, scene.medium), calibration_out);
    }
    std::cout << "wrote " << out << " (" << image.cols << "x" << image.rows << " " << encoding
              << ")\n";
  } catch (const std::exception& e) {
    std::cerr << "render_frame: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
