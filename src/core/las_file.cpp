#include "scanner/core/las_file.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <ctime>
#include <fstream>
#include <stdexcept>

namespace scanner {
namespace {

constexpr int kHeaderSize = 375;            // LAS 1.4
constexpr int kVlrHeaderSize = 54;
constexpr int kExtraBytesDescriptor = 192;  // one EXTRA_BYTES struct
constexpr int kFormat6Length = 30;
constexpr double kScale = 0.0001;           // 0.1 mm
// Unix seconds to adjusted standard GPS time: the GPS epoch (1980-01-06, Unix 315964800), the
// 18 leap seconds GPS has run ahead of UTC since 2017, and the 10^9 the adjusted time takes off.
constexpr double kUnixToAdjustedGps = 315964800.0 - 18.0 + 1e9;
constexpr double kWallClockFrom = 1e9;      // ROS times after September 2001 are a wall clock
constexpr uint16_t kAdjustedGpsTime = 1;    // global encoding bit 0
constexpr uint16_t kWkt = 1 << 4;           // bit 4, which formats 6 and up must set

// The extra bytes attributes saveLas writes after the format 6 fields.
struct Extra {
  const char* name;
  uint8_t type;  // the spec's data type: 6 long (int32), 9 float
  const char* description;
};
constexpr Extra kExtras[] = {
    {"ridge_strength", 9, "Steger strength, grey/px^2"},
    {"quality", 9, "line quality 0..1"},
    {"laser_id", 6, "laser (sheet) id"},
};
constexpr int kExtraLength = 12;

template <typename T>
void put(std::vector<char>* b, size_t at, T v) {
  std::memcpy(b->data() + at, &v, sizeof(T));
}
template <typename T>
T get(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}
void putText(std::vector<char>* b, size_t at, size_t size, const std::string& text) {
  std::memcpy(b->data() + at, text.data(), std::min(size, text.size()));
}

}  // namespace

void saveLas(const std::string& path, const std::vector<ScanPoint>& points) {
  std::array<double, 3> lo{0, 0, 0}, hi{0, 0, 0};
  bool wall_clock = !points.empty();
  for (size_t i = 0; i < points.size(); ++i) {
    const ScanPoint& p = points[i];
    const double xyz[3] = {p.x, p.y, p.z};
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(xyz[k])) {
        throw std::runtime_error("cannot write '" + path + "' as LAS: point " + std::to_string(i) +
                                 " is not finite");
      }
      lo[k] = i == 0 ? xyz[k] : std::min(lo[k], xyz[k]);
      hi[k] = i == 0 ? xyz[k] : std::max(hi[k], xyz[k]);
    }
    wall_clock &= p.time >= kWallClockFrom;
  }
  // Offsets of whole metres at or below the minimum: every stored integer is non-negative.
  std::array<double, 3> offset{};
  for (int k = 0; k < 3; ++k) {
    offset[k] = std::floor(lo[k]);
    if ((hi[k] - offset[k]) / kScale > 2147483647.0) {
      throw std::runtime_error("cannot write '" + path + "' as LAS: the cloud spans " +
                               std::to_string(hi[k] - lo[k]) +
                               " m along an axis, more than 0.1 mm integers hold (214 km)");
    }
  }
  // The stored coordinates, and the header's bounds from them (what a reader gets back).
  auto stored = [&](double v, int k) {
    return static_cast<int32_t>(std::lround((v - offset[k]) / kScale));
  };
  std::array<int32_t, 3> qlo{0, 0, 0}, qhi{0, 0, 0};
  for (size_t i = 0; i < points.size(); ++i) {
    const double xyz[3] = {points[i].x, points[i].y, points[i].z};
    for (int k = 0; k < 3; ++k) {
      const int32_t q = stored(xyz[k], k);
      qlo[k] = i == 0 ? q : std::min(qlo[k], q);
      qhi[k] = i == 0 ? q : std::max(qhi[k], q);
    }
  }

  const int vlr_length = kVlrHeaderSize + kExtraBytesDescriptor * 3;
  const uint32_t offset_to_points = kHeaderSize + vlr_length;
  const uint16_t record_length = kFormat6Length + kExtraLength;
  std::vector<char> head(offset_to_points, 0);
  putText(&head, 0, 4, "LASF");
  put<uint16_t>(&head, 6, static_cast<uint16_t>(kWkt | (wall_clock ? kAdjustedGpsTime : 0)));
  head[24] = 1;
  head[25] = 4;
  putText(&head, 26, 32, "scanner structured light");
  putText(&head, 58, 32, "scanner saveLas");
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  put<uint16_t>(&head, 90, static_cast<uint16_t>(utc.tm_yday + 1));
  put<uint16_t>(&head, 92, static_cast<uint16_t>(utc.tm_year + 1900));
  put<uint16_t>(&head, 94, kHeaderSize);
  put<uint32_t>(&head, 96, offset_to_points);
  put<uint32_t>(&head, 100, 1);  // one VLR: the extra bytes
  head[104] = 6;
  put<uint16_t>(&head, 105, record_length);
  // 107, 111: the legacy counts, 0 as format 6 requires.
  for (int k = 0; k < 3; ++k) {
    put<double>(&head, 131 + 8 * k, kScale);
    put<double>(&head, 155 + 8 * k, offset[k]);
    put<double>(&head, 179 + 16 * k, qhi[k] * kScale + offset[k]);
    put<double>(&head, 187 + 16 * k, qlo[k] * kScale + offset[k]);
  }
  put<uint64_t>(&head, 247, points.size());
  put<uint64_t>(&head, 255, points.size());  // all of them first returns
  // The extra bytes VLR.
  size_t v = kHeaderSize;
  putText(&head, v + 2, 16, "LASF_Spec");
  put<uint16_t>(&head, v + 18, 4);
  put<uint16_t>(&head, v + 20, static_cast<uint16_t>(kExtraBytesDescriptor * 3));
  putText(&head, v + 22, 32, "scanner point attributes");
  v += kVlrHeaderSize;
  for (const Extra& e : kExtras) {
    head[v + 2] = static_cast<char>(e.type);
    putText(&head, v + 4, 32, e.name);
    putText(&head, v + 160, 32, e.description);
    v += kExtraBytesDescriptor;
  }

  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error("cannot open '" + path + "' for writing the LAS cloud");
  out.write(head.data(), static_cast<std::streamsize>(head.size()));
  std::vector<char> block;
  constexpr size_t kBlockPoints = 65536;
  for (size_t start = 0; start < points.size(); start += kBlockPoints) {
    const size_t n = std::min(kBlockPoints, points.size() - start);
    block.assign(n * record_length, 0);
    for (size_t i = 0; i < n; ++i) {
      const ScanPoint& p = points[start + i];
      const size_t at = i * record_length;
      put<int32_t>(&block, at, stored(p.x, 0));
      put<int32_t>(&block, at + 4, stored(p.y, 1));
      put<int32_t>(&block, at + 8, stored(p.z, 2));
      const double intensity = std::clamp(std::round(p.intensity * 256.0), 0.0, 65535.0);
      put<uint16_t>(&block, at + 12, static_cast<uint16_t>(intensity));
      block[at + 14] = 0x11;  // return 1 of 1
      block[at + 17] = static_cast<char>(
          static_cast<uint8_t>(std::clamp(std::round(p.quality * 255.0), 0.0, 255.0)));
      put<uint16_t>(&block, at + 20,
                    static_cast<uint16_t>(std::clamp(p.laser_id, 0, 65535)));
      put<double>(&block, at + 22, wall_clock ? p.time - kUnixToAdjustedGps : p.time);
      put<float>(&block, at + 30, p.intensity);
      put<float>(&block, at + 34, p.quality);
      put<int32_t>(&block, at + 38, p.laser_id);
    }
    out.write(block.data(), static_cast<std::streamsize>(block.size()));
  }
  out.close();
  if (!out) throw std::runtime_error("writing '" + path + "' failed (disk full?)");
}

namespace {

// The whole file, checked to be LAS and long enough for its header.
std::vector<char> readLasBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open '" + path + "'");
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() < 227 || std::memcmp(bytes.data(), "LASF", 4) != 0) {
    throw std::runtime_error("'" + path + "' is not a LAS file (no LASF signature)");
  }
  return bytes;
}

LasHeader parseHeader(const std::vector<char>& b, const std::string& path) {
  LasHeader h;
  const char* p = b.data();
  h.version_major = static_cast<uint8_t>(p[24]);
  h.version_minor = static_cast<uint8_t>(p[25]);
  if (h.version_major != 1 || h.version_minor < 2 || h.version_minor > 4) {
    throw std::runtime_error("'" + path + "' is LAS " + std::to_string(h.version_major) + "." +
                             std::to_string(h.version_minor) + "; LAS 1.2 to 1.4 are read");
  }
  h.global_encoding = get<uint16_t>(p + 6);
  const uint16_t header_size = get<uint16_t>(p + 94);
  h.offset_to_points = get<uint32_t>(p + 96);
  h.vlrs = get<uint32_t>(p + 100);
  h.point_format = static_cast<uint8_t>(p[104]) & 0x3F;  // bits 6, 7: LAZ compression
  h.record_length = get<uint16_t>(p + 105);
  h.legacy_points = get<uint32_t>(p + 107);
  for (int k = 0; k < 3; ++k) {
    h.scale[k] = get<double>(p + 131 + 8 * k);
    h.offset[k] = get<double>(p + 155 + 8 * k);
    h.max[k] = get<double>(p + 179 + 16 * k);
    h.min[k] = get<double>(p + 187 + 16 * k);
  }
  h.points = h.legacy_points;
  if (h.version_minor == 4 && header_size >= kHeaderSize && b.size() >= kHeaderSize) {
    const uint64_t points = get<uint64_t>(p + 247);
    if (points > 0 || h.point_format >= 6) h.points = points;
  }
  if ((static_cast<uint8_t>(p[104]) & 0xC0) != 0) {
    throw std::runtime_error("'" + path + "' is compressed (LAZ); decompress it first (laszip)");
  }
  return h;
}

}  // namespace

LasHeader readLasHeader(const std::string& path) { return parseHeader(readLasBytes(path), path); }

std::vector<ScanPoint> loadLas(const std::string& path) {
  const std::vector<char> b = readLasBytes(path);
  const LasHeader h = parseHeader(b, path);
  static const int kBaseLength[11] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
  if (h.point_format > 10) {
    throw std::runtime_error("'" + path + "' has point format " + std::to_string(h.point_format) +
                             "; formats 0 to 10 are read");
  }
  const int base = kBaseLength[h.point_format];
  if (h.record_length < base) {
    throw std::runtime_error("'" + path + "': records of " + std::to_string(h.record_length) +
                             " bytes are shorter than point format " +
                             std::to_string(h.point_format) + "'s " + std::to_string(base));
  }
  // The extra bytes attributes, by name, at their offsets after the base record.
  int strength_at = -1, quality_at = -1, laser_at = -1;
  size_t v = get<uint16_t>(b.data() + 94);
  for (uint32_t i = 0; i < h.vlrs && v + kVlrHeaderSize <= b.size(); ++i) {
    const std::string user(b.data() + v + 2, strnlen(b.data() + v + 2, 16));
    const uint16_t id = get<uint16_t>(b.data() + v + 18);
    const uint16_t length = get<uint16_t>(b.data() + v + 20);
    if (user == "LASF_Spec" && id == 4 && v + kVlrHeaderSize + length <= b.size()) {
      static const int kTypeSize[11] = {0, 1, 1, 2, 2, 4, 4, 8, 8, 4, 8};
      int at = base;
      for (int d = 0; d + kExtraBytesDescriptor <= length; d += kExtraBytesDescriptor) {
        const char* e = b.data() + v + kVlrHeaderSize + d;
        const int type = static_cast<uint8_t>(e[2]);
        const std::string name(e + 4, strnlen(e + 4, 32));
        if (name == "ridge_strength" && type == 9) strength_at = at;
        if (name == "quality" && type == 9) quality_at = at;
        if (name == "laser_id" && type == 6) laser_at = at;
        at += type >= 1 && type <= 10 ? kTypeSize[type] : static_cast<uint8_t>(e[3]);
      }
    }
    v += kVlrHeaderSize + length;
  }
  if (h.offset_to_points + h.points * h.record_length > b.size()) {
    throw std::runtime_error("'" + path + "' ends before its " + std::to_string(h.points) +
                             " points (the file was cut off)");
  }
  const bool extended = h.point_format >= 6;
  const bool has_time = h.point_format == 1 || h.point_format >= 3;
  const bool adjusted = (h.global_encoding & kAdjustedGpsTime) != 0;
  std::vector<ScanPoint> points(h.points);
  for (uint64_t i = 0; i < h.points; ++i) {
    const char* r = b.data() + h.offset_to_points + i * h.record_length;
    ScanPoint& p = points[i];
    p.x = static_cast<float>(get<int32_t>(r) * h.scale[0] + h.offset[0]);
    p.y = static_cast<float>(get<int32_t>(r + 4) * h.scale[1] + h.offset[1]);
    p.z = static_cast<float>(get<int32_t>(r + 8) * h.scale[2] + h.offset[2]);
    p.intensity = get<uint16_t>(r + 12) / 256.0f;
    p.quality = static_cast<uint8_t>(r[17]) / 255.0f;  // user data, in every format
    p.laser_id = extended ? get<uint16_t>(r + 20) : get<uint16_t>(r + 18);
    if (has_time) {
      const double t = get<double>(r + (extended ? 22 : 20));
      p.time = adjusted ? t + kUnixToAdjustedGps : t;
    }
    if (strength_at >= 0) p.intensity = get<float>(r + strength_at);
    if (quality_at >= 0) p.quality = get<float>(r + quality_at);
    if (laser_at >= 0) p.laser_id = get<int32_t>(r + laser_at);
  }
  return points;
}

}  // namespace scanner
