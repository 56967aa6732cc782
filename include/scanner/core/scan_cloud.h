// The scanner's point cloud: one compact point layout shared by the per-frame clouds, the
// accumulated 360-degree cloud and the files it is saved in. ROS-free, PCL-free header.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace scanner {

// One measured point, 32 bytes: ten million points take 320 MB. The same layout is the
// PointCloud2 point (fields x y z intensity quality laser_id time, offsets below) and the PLY/PCD
// vertex, so messages and files are written without rearranging.
struct ScanPoint {
  float x = 0, y = 0, z = 0;  // metres, in the cloud's frame (camera_optical or scanner_base)
  float intensity = 0;        // the line's ridge strength at the centre, 8-bit grey levels / px^2
  float quality = 0;          // 0..1 confidence from the line's strength and width
  int32_t laser_id = -1;      // the laser (sheet) whose plane made the point
  double time = 0;            // middle of the frame's exposure, ROS time, seconds
};
static_assert(sizeof(ScanPoint) == 32, "ScanPoint is the wire and file layout");

// The fields of ScanPoint as PointCloud2 / PCD describe them.
struct ScanPointField {
  const char* name;
  uint32_t offset;
  enum Type { kFloat32, kInt32, kFloat64 } type;
};
const std::vector<ScanPointField>& scanPointFields();

// Points stored in fixed-size blocks: appending never moves what is stored, and a snapshot is a
// list of shared blocks, so a saver or publisher can read the cloud while it grows. Not
// thread-safe by itself: the owner serialises append() and snapshot().
class BlockCloud {
 public:
  using Block = std::vector<ScanPoint>;
  explicit BlockCloud(size_t block_points = 65536);

  void append(const ScanPoint& point);
  size_t size() const { return size_; }
  // The blocks as they are now. The last one may still be filled afterwards, but only beyond the
  // size() recorded with the snapshot, so readers stop there.
  struct Snapshot {
    std::vector<std::shared_ptr<const Block>> blocks;
    size_t size = 0;
    template <typename F>
    void forEach(F f) const {
      size_t left = size;
      for (const auto& block : blocks) {
        const size_t n = std::min(left, block->size());
        for (size_t i = 0; i < n; ++i) f((*block)[i]);
        left -= n;
      }
    }
    std::vector<ScanPoint> flatten() const;
  };
  Snapshot snapshot() const;
  void clear();

 private:
  size_t block_points_;
  std::vector<std::shared_ptr<Block>> blocks_;
  size_t size_ = 0;
};

// Writes binary little-endian PLY: vertex properties float x y z, float intensity, float
// quality, int laser_id, double time. Throws std::runtime_error naming the path when it cannot.
void savePly(const std::string& path, const std::vector<ScanPoint>& points);
// Writes binary PCD (v0.7) with the same fields. Throws std::runtime_error as savePly.
void savePcd(const std::string& path, const std::vector<ScanPoint>& points);
// Reads a PLY written by savePly, or any PLY (ascii or binary little-endian) whose vertices have
// float or double x y z; the other fields are read when present (intensity, quality, laser_id,
// time), else left at their defaults. Throws std::runtime_error naming the path and the problem.
std::vector<ScanPoint> loadPly(const std::string& path);

}  // namespace scanner
