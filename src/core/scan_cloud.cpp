#include "scanner/core/scan_cloud.h"

#include <cerrno>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

namespace scanner {

const std::vector<ScanPointField>& scanPointFields() {
  static const std::vector<ScanPointField> fields = {
      {"x", offsetof(ScanPoint, x), ScanPointField::kFloat32},
      {"y", offsetof(ScanPoint, y), ScanPointField::kFloat32},
      {"z", offsetof(ScanPoint, z), ScanPointField::kFloat32},
      {"intensity", offsetof(ScanPoint, intensity), ScanPointField::kFloat32},
      {"quality", offsetof(ScanPoint, quality), ScanPointField::kFloat32},
      {"laser_id", offsetof(ScanPoint, laser_id), ScanPointField::kInt32},
      {"time", offsetof(ScanPoint, time), ScanPointField::kFloat64},
  };
  return fields;
}

BlockCloud::BlockCloud(size_t block_points) : block_points_(block_points) {
  if (block_points_ == 0) throw std::invalid_argument("BlockCloud: block_points must be > 0");
}

void BlockCloud::append(const ScanPoint& point) {
  if (blocks_.empty() || blocks_.back()->size() == block_points_) {
    blocks_.push_back(std::make_shared<Block>());
    // Reserved once, so a reader's view of the block never moves.
    blocks_.back()->reserve(block_points_);
  }
  blocks_.back()->push_back(point);
  ++size_;
}

BlockCloud::Snapshot BlockCloud::snapshot() const {
  Snapshot s;
  s.blocks.assign(blocks_.begin(), blocks_.end());
  s.size = size_;
  return s;
}

std::vector<ScanPoint> BlockCloud::Snapshot::flatten() const {
  std::vector<ScanPoint> out;
  out.reserve(size);
  forEach([&out](const ScanPoint& p) { out.push_back(p); });
  return out;
}

void BlockCloud::clear() {
  blocks_.clear();
  size_ = 0;
}

namespace {

// Writes to path + ".part" and renames, so an interrupted save never leaves half a file under
// the final name (an older complete file stays until the new one is whole).
class AtomicFile {
 public:
  explicit AtomicFile(const std::string& path) : path_(path), part_(path + ".part") {
    out_.open(part_, std::ios::binary | std::ios::trunc);
    if (!out_) {
      throw std::runtime_error("cannot write '" + part_ + "': " + std::strerror(errno) +
                               "; check that the folder exists and is writable");
    }
  }
  std::ofstream& stream() { return out_; }
  void commit() {
    out_.close();
    if (!out_ || std::rename(part_.c_str(), path_.c_str()) != 0) {
      throw std::runtime_error("cannot write '" + path_ + "': " + std::strerror(errno));
    }
  }

 private:
  std::string path_, part_;
  std::ofstream out_;
};

}  // namespace

void savePly(const std::string& path, const std::vector<ScanPoint>& points) {
  AtomicFile file(path);
  auto& out = file.stream();
  out << "ply\nformat binary_little_endian 1.0\n"
      << "comment scanner point cloud; time: middle of the exposure, ROS time, s\n"
      << "element vertex " << points.size() << "\n"
      << "property float x\nproperty float y\nproperty float z\n"
      << "property float intensity\nproperty float quality\nproperty int laser_id\n"
      << "property double time\nend_header\n";
  // ScanPoint is packed exactly as the header declares (x86 and ARM are little-endian).
  out.write(reinterpret_cast<const char*>(points.data()),
            static_cast<std::streamsize>(points.size() * sizeof(ScanPoint)));
  file.commit();
}

void savePcd(const std::string& path, const std::vector<ScanPoint>& points) {
  AtomicFile file(path);
  auto& out = file.stream();
  out << "# .PCD v0.7 - scanner point cloud\nVERSION 0.7\n"
      << "FIELDS x y z intensity quality laser_id time\n"
      << "SIZE 4 4 4 4 4 4 8\nTYPE F F F F F I F\nCOUNT 1 1 1 1 1 1 1\n"
      << "WIDTH " << points.size() << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
      << "POINTS " << points.size() << "\nDATA binary\n";
  out.write(reinterpret_cast<const char*>(points.data()),
            static_cast<std::streamsize>(points.size() * sizeof(ScanPoint)));
  file.commit();
}

namespace {

struct PlyProperty {
  std::string name;
  std::string type;
  size_t size = 0;
};

size_t plyTypeSize(const std::string& type) {
  static const std::map<std::string, size_t> sizes = {
      {"char", 1},  {"uchar", 1},  {"int8", 1},   {"uint8", 1},  {"short", 2},
      {"ushort", 2}, {"int16", 2}, {"uint16", 2}, {"int", 4},    {"uint", 4},
      {"int32", 4}, {"uint32", 4}, {"float", 4},  {"float32", 4}, {"double", 8},
      {"float64", 8}};
  auto it = sizes.find(type);
  return it == sizes.end() ? 0 : it->second;
}

double plyValue(const char* data, const std::string& type) {
  auto get = [data](auto v) {
    std::memcpy(&v, data, sizeof(v));
    return static_cast<double>(v);
  };
  if (type == "float" || type == "float32") return get(float{});
  if (type == "double" || type == "float64") return get(double{});
  if (type == "int" || type == "int32") return get(int32_t{});
  if (type == "uint" || type == "uint32") return get(uint32_t{});
  if (type == "short" || type == "int16") return get(int16_t{});
  if (type == "ushort" || type == "uint16") return get(uint16_t{});
  if (type == "char" || type == "int8") return get(int8_t{});
  return get(uint8_t{});
}

void setField(ScanPoint* p, const std::string& name, double value) {
  if (name == "x") p->x = static_cast<float>(value);
  else if (name == "y") p->y = static_cast<float>(value);
  else if (name == "z") p->z = static_cast<float>(value);
  else if (name == "intensity") p->intensity = static_cast<float>(value);
  else if (name == "quality") p->quality = static_cast<float>(value);
  else if (name == "laser_id") p->laser_id = static_cast<int32_t>(value);
  else if (name == "time") p->time = value;
}

}  // namespace

std::vector<ScanPoint> loadPly(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open cloud '" + path + "': " + std::strerror(errno));
  auto fail = [&path](const std::string& what) {
    return std::runtime_error("cloud '" + path + "' is not a readable PLY: " + what);
  };
  std::string line;
  if (!std::getline(in, line) || line.rfind("ply", 0) != 0) throw fail("no 'ply' magic line");
  std::string format;
  size_t vertices = 0;
  bool in_vertex = false, seen_vertex = false;
  std::vector<PlyProperty> props;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "format") {
      ls >> format;
    } else if (key == "element") {
      std::string name;
      size_t count = 0;
      ls >> name >> count;
      if (seen_vertex && name != "vertex") break;  // later elements (faces) are not read
      in_vertex = name == "vertex";
      if (in_vertex) {
        if (seen_vertex) throw fail("two vertex elements");
        seen_vertex = true;
        vertices = count;
      } else if (!seen_vertex && count > 0) {
        throw fail("an element '" + name + "' before the vertices is not supported");
      }
    } else if (key == "property" && in_vertex) {
      PlyProperty p;
      ls >> p.type;
      if (p.type == "list") throw fail("list properties on vertices are not supported");
      ls >> p.name;
      p.size = plyTypeSize(p.type);
      if (p.size == 0) throw fail("unknown property type '" + p.type + "'");
      props.push_back(p);
    } else if (key == "end_header") {
      break;
    }
  }
  if (!seen_vertex) throw fail("no vertex element");
  // The header may continue past a later element; skip to its end.
  while (line != "end_header" && std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
  }
  if (line != "end_header") throw fail("no end_header");
  bool has_x = false, has_y = false, has_z = false;
  for (const auto& p : props) {
    has_x |= p.name == "x";
    has_y |= p.name == "y";
    has_z |= p.name == "z";
  }
  if (!has_x || !has_y || !has_z) throw fail("the vertices lack x, y or z");

  std::vector<ScanPoint> points(vertices);
  if (format == "ascii") {
    for (size_t i = 0; i < vertices; ++i) {
      for (const auto& p : props) {
        // Word by word through strtod, which reads nan and inf as writers print them
        // (a stream's >> does not): such a point is the caller's to refuse or drop.
        std::string word;
        if (!(in >> word)) {
          throw fail("the file ends after " + std::to_string(i) + " of " +
                     std::to_string(vertices) + " vertices");
        }
        char* end = nullptr;
        const double v = std::strtod(word.c_str(), &end);
        if (end == word.c_str() || *end != '\0') {
          throw fail("vertex " + std::to_string(i) + " has '" + word + "' for " + p.name +
                     ", which is not a number");
        }
        setField(&points[i], p.name, v);
      }
    }
    return points;
  }
  if (format != "binary_little_endian") throw fail("format '" + format + "' is not supported");
  size_t stride = 0;
  for (const auto& p : props) stride += p.size;
  std::vector<char> row(stride);
  for (size_t i = 0; i < vertices; ++i) {
    if (!in.read(row.data(), static_cast<std::streamsize>(stride))) {
      throw fail("the file ends after " + std::to_string(i) + " of " + std::to_string(vertices) +
                 " vertices (truncated?)");
    }
    size_t off = 0;
    for (const auto& p : props) {
      setField(&points[i], p.name, plyValue(row.data() + off, p.type));
      off += p.size;
    }
  }
  return points;
}

}  // namespace scanner
