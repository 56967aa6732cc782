#include "scanner/core/scan_accumulator.h"

#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace scanner {

namespace {
constexpr double kTwoPi = 6.283185307179586476925286766559;

// 21 bits per axis: +-1 million voxels either side, 10 km at 5 mm.
uint64_t voxelKey(const Eigen::Vector3f& p, float inv_voxel) {
  auto axis = [inv_voxel](float v) {
    const int64_t i = static_cast<int64_t>(std::floor(v * inv_voxel)) + (int64_t{1} << 20);
    return static_cast<uint64_t>(i) & ((uint64_t{1} << 21) - 1);
  };
  return (axis(p.x()) << 42) | (axis(p.y()) << 21) | axis(p.z());
}
}  // namespace

ScanAccumulator::ScanAccumulator(const AccumulatorOptions& options) : options_(options) {
  if (!(options.voxel_m >= 0)) throw std::invalid_argument("voxel_m must be >= 0");
  if (!(options.revolutions >= 0)) throw std::invalid_argument("revolutions must be >= 0");
  if (!(options.standstill_rad >= 0)) throw std::invalid_argument("standstill_rad must be >= 0");
}

size_t ScanAccumulator::addFrame(const std::vector<ScanPoint>& camera_points,
                                 const Rigid3& base_T_camera, double joint_angle_rad,
                                 double joint_travel_rad) {
  if (!have_first_angle_) {
    have_first_angle_ = true;
    first_angle_ = joint_angle_rad;
  }
  const Eigen::Matrix3f r = base_T_camera.linear().cast<float>();
  const Eigen::Vector3f t = base_T_camera.translation().cast<float>();
  const float inv_voxel = options_.voxel_m > 0 ? static_cast<float>(1.0 / options_.voxel_m) : 0;
  // Which of the frame's lasers bring a new view: decided once per laser, before any is updated.
  const double still = options_.standstill_rad;
  const bool standing = still > 0 && joint_travel_rad <= still;
  std::unordered_map<int32_t, bool> fresh;
  for (const ScanPoint& c : camera_points) {
    if (fresh.count(c.laser_id)) continue;
    const auto last = laser_angle_.find(c.laser_id);
    fresh[c.laser_id] = !standing || last == laser_angle_.end() ||
                        std::abs(joint_angle_rad - last->second) > still;
  }
  size_t added = 0, repeated = 0;
  for (const ScanPoint& c : camera_points) {
    if (!fresh[c.laser_id]) {
      ++repeated;
      continue;
    }
    const Eigen::Vector3f p = r * Eigen::Vector3f(c.x, c.y, c.z) + t;
    if (inv_voxel > 0 && !voxels_.insert(voxelKey(p, inv_voxel)).second) {
      ++progress_.voxel_rejected;
      continue;
    }
    ScanPoint b = c;
    b.x = p.x();
    b.y = p.y();
    b.z = p.z();
    cloud_.append(b);
    ++added;
  }
  if (added > 0) {
    frames_.push_back(PlacedFrame{camera_points.front().time, joint_angle_rad, base_T_camera,
                                  static_cast<uint32_t>(added)});
  }
  for (const auto& [laser, is_fresh] : fresh) {
    if (is_fresh) laser_angle_[laser] = joint_angle_rad;
  }
  progress_.repeated_points += repeated;
  if (repeated > 0 && repeated == camera_points.size()) {
    ++progress_.repeated_frames;
  } else {
    ++progress_.frames;
  }
  progress_.points = cloud_.size();
  progress_.turned_rad = std::max(progress_.turned_rad, std::abs(joint_angle_rad - first_angle_));
  const double step = have_last_angle_ ? std::abs(joint_angle_rad - last_angle_) : 0.0;
  last_angle_ = joint_angle_rad;
  have_last_angle_ = true;
  if (options_.revolutions > 0) {
    const double target = kTwoPi * options_.revolutions;
    // Each frame stands for the joint's travel from the previous one: the revolution is complete
    // once the next frame would start a new one, so that n frames of 360/n degrees make a whole
    // turn.
    progress_.fraction = std::min(1.0, (progress_.turned_rad + step) / target);
    progress_.complete = progress_.turned_rad + step >= target * (1 - 1e-9);
  }
  return added;
}

std::string progressSummary(const AccumulationProgress& progress, double revolutions) {
  std::ostringstream s;
  s << progress.points << " points from " << progress.frames << " frames ("
    << progress.dropped_frames << " dropped";
  if (progress.repeated_frames > 0) s << ", " << progress.repeated_frames << " at a standstill";
  s << "), ";
  if (revolutions > 0) {
    s << std::fixed << std::setprecision(1) << 100.0 * progress.fraction << "% of "
      << std::defaultfloat << revolutions << " revolution(s)";
  } else {
    s << std::fixed << std::setprecision(1) << progress.turned_rad * 360.0 / kTwoPi
      << " deg turned";
  }
  return s.str();
}

}  // namespace scanner
