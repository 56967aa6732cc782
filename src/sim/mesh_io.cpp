// PLY and STL readers for Mesh. Only what triangle meshes need is read; every other PLY element
// and property is skipped by its declared type, so files from any exporter load.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "scanner/core/yaml_strict.h"
#include "scanner/sim/scene.h"
#include "scanner/sim/scene_mesh.h"

namespace scanner {
namespace sim {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& message) {
  throw ConfigError(path + ": " + message);
}

std::string readWholeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    fail(path, "cannot open the mesh file; check the path (a scene resolves it against the scene "
               "file's folder)");
  }
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

bool isSpace(char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v';
}

// Little-endian by construction, so the readers do not depend on the host's byte order.
template <typename T>
T readLittleEndian(const char* p) {
  static_assert(sizeof(T) <= 8, "scalar types only");
  uint64_t bits = 0;
  for (size_t i = 0; i < sizeof(T); ++i) {
    bits |= static_cast<uint64_t>(static_cast<unsigned char>(p[i])) << (8 * i);
  }
  T value;
  if constexpr (sizeof(T) == 1) {
    const uint8_t b = static_cast<uint8_t>(bits);
    std::memcpy(&value, &b, 1);
  } else if constexpr (sizeof(T) == 2) {
    const uint16_t b = static_cast<uint16_t>(bits);
    std::memcpy(&value, &b, 2);
  } else if constexpr (sizeof(T) == 4) {
    const uint32_t b = static_cast<uint32_t>(bits);
    std::memcpy(&value, &b, 4);
  } else {
    std::memcpy(&value, &bits, 8);
  }
  return value;
}

// Parses a whole token as a number, independent of the C locale (a German locale would otherwise
// read "0.5" as 0).
bool parseNumber(const char* begin, const char* end, double* value) {
  if (begin != end && *begin == '+') ++begin;
  const auto result = std::from_chars(begin, end, *value);
  return result.ec == std::errc() && result.ptr == end;
}

int lineAt(const std::string& data, size_t pos) {
  return 1 + static_cast<int>(std::count(data.begin(), data.begin() + std::min(pos, data.size()),
                                         '\n'));
}

void checkMesh(const std::string& path, const Mesh& mesh) {
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    if (!mesh.vertices[i].allFinite()) {
      fail(path, "vertex " + std::to_string(i) + " has a coordinate that is not a finite number");
    }
  }
  if (mesh.triangles.empty()) fail(path, "contains no triangles");
}

// ------------------------------------------------------------------------------------------------
// PLY

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

bool plyTypeFromName(const std::string& name, PlyType* type) {
  static const std::pair<const char*, PlyType> kNames[] = {
      {"char", PlyType::kInt8},     {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},   {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16}, {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},   {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32}, {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  for (const auto& entry : kNames) {
    if (name == entry.first) {
      *type = entry.second;
      return true;
    }
  }
  return false;
}

size_t plyTypeSize(PlyType type) {
  switch (type) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 0;
}

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // the item type of a list
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
};

struct PlyElement {
  std::string name;
  size_t count = 0;
  std::vector<PlyProperty> properties;
};

struct PlyHeader {
  bool binary = false;
  std::vector<PlyElement> elements;
  size_t body_offset = 0;
};

PlyHeader parsePlyHeader(const std::string& data, const std::string& path) {
  PlyHeader header;
  bool have_format = false;
  size_t pos = 0;
  int line_number = 0;
  while (true) {
    if (pos >= data.size()) {
      fail(path, "the PLY header has no 'end_header' line; the file is truncated or not PLY");
    }
    size_t eol = data.find('\n', pos);
    if (eol == std::string::npos) eol = data.size();
    std::string line = data.substr(pos, eol - pos);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    pos = eol + 1;
    ++line_number;
    const std::string where = "PLY header line " + std::to_string(line_number);

    std::istringstream tokens(line);
    std::string keyword;
    tokens >> keyword;
    if (line_number == 1) {
      if (keyword != "ply") fail(path, "does not start with 'ply'; it is not a PLY file");
      continue;
    }
    if (keyword.empty() || keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "end_header") break;
    if (keyword == "format") {
      std::string format;
      tokens >> format;
      if (format == "ascii") {
        header.binary = false;
      } else if (format == "binary_little_endian") {
        header.binary = true;
      } else {
        fail(path, where + ": format '" + format +
                       "' is not supported; save the mesh as ascii or binary_little_endian PLY");
      }
      have_format = true;
    } else if (keyword == "element") {
      PlyElement element;
      long long count = -1;
      if (!(tokens >> element.name >> count) || count < 0) {
        fail(path, where + ": expected 'element <name> <count>'");
      }
      element.count = static_cast<size_t>(count);
      header.elements.push_back(element);
    } else if (keyword == "property") {
      if (header.elements.empty()) fail(path, where + ": a property comes before any element");
      PlyProperty property;
      std::string first;
      tokens >> first;
      if (first == "list") {
        std::string count_type;
        std::string item_type;
        tokens >> count_type >> item_type >> property.name;
        property.is_list = true;
        if (!plyTypeFromName(count_type, &property.count_type) ||
            !plyTypeFromName(item_type, &property.type) || property.name.empty()) {
          fail(path, where + ": expected 'property list <count type> <item type> <name>'");
        }
      } else {
        tokens >> property.name;
        if (!plyTypeFromName(first, &property.type) || property.name.empty()) {
          fail(path, where + ": expected 'property <type> <name>' with a PLY type such as "
                             "float, double, uchar or int, not '" + line + "'");
        }
      }
      header.elements.back().properties.push_back(property);
    } else {
      fail(path, where + ": unknown header keyword '" + keyword + "'");
    }
  }
  if (!have_format) fail(path, "the PLY header has no 'format' line");
  header.body_offset = pos;
  return header;
}

// The element data after the header, read one value at a time in either encoding; the position
// (element and index) is kept for the error messages.
class PlyBody {
 public:
  PlyBody(const std::string& data, const PlyHeader& header, const std::string& path)
      : data_(data), pos_(header.body_offset), binary_(header.binary), path_(path) {}

  void setPosition(const std::string& element, size_t index) {
    element_ = &element;
    index_ = index;
  }

  double read(PlyType type) {
    if (binary_) return readBinary(type);
    skipSpace();
    if (pos_ >= data_.size()) truncated();
    const size_t begin = pos_;
    while (pos_ < data_.size() && !isSpace(data_[pos_])) ++pos_;
    double value = 0.0;
    if (!parseNumber(data_.data() + begin, data_.data() + pos_, &value)) {
      fail(path_, "'" + data_.substr(begin, pos_ - begin) + "' at line " +
                      std::to_string(lineAt(data_, begin)) + " (" + where() +
                      ") is not a number");
    }
    return value;
  }

  // A list count or a vertex index: a whole number that fits an int.
  int readIndex(PlyType type, const char* what) {
    const double value = read(type);
    if (!(value >= 0.0 && value <= static_cast<double>(INT_MAX)) || value != std::floor(value)) {
      std::ostringstream msg;
      msg << what << " " << value << " in " << where() << " is not a valid non-negative integer";
      fail(path_, msg.str());
    }
    return static_cast<int>(value);
  }

  void skip(PlyType type, size_t count) {
    if (!binary_) {
      for (size_t i = 0; i < count; ++i) read(type);
      return;
    }
    const size_t bytes = plyTypeSize(type) * count;
    if (bytes > data_.size() - std::min(pos_, data_.size())) truncated();
    pos_ += bytes;
  }

 private:
  double readBinary(PlyType type) {
    const size_t size = plyTypeSize(type);
    if (pos_ + size > data_.size()) truncated();
    const char* p = data_.data() + pos_;
    pos_ += size;
    switch (type) {
      case PlyType::kInt8:
        return readLittleEndian<int8_t>(p);
      case PlyType::kUint8:
        return readLittleEndian<uint8_t>(p);
      case PlyType::kInt16:
        return readLittleEndian<int16_t>(p);
      case PlyType::kUint16:
        return readLittleEndian<uint16_t>(p);
      case PlyType::kInt32:
        return readLittleEndian<int32_t>(p);
      case PlyType::kUint32:
        return readLittleEndian<uint32_t>(p);
      case PlyType::kFloat32:
        return readLittleEndian<float>(p);
      case PlyType::kFloat64:
        return readLittleEndian<double>(p);
    }
    return 0.0;
  }

  void skipSpace() {
    while (pos_ < data_.size() && isSpace(data_[pos_])) ++pos_;
  }

  std::string where() const {
    return element_ ? "element '" + *element_ + "' " + std::to_string(index_) : "the data";
  }

  [[noreturn]] void truncated() const {
    fail(path_, "the file is truncated: its data ends in " + where() +
                    ", before all the elements its header declares");
  }

  const std::string& data_;
  size_t pos_;
  bool binary_;
  const std::string& path_;
  const std::string* element_ = nullptr;
  size_t index_ = 0;
};

int findProperty(const PlyElement& element, const std::string& name, bool is_list) {
  for (size_t i = 0; i < element.properties.size(); ++i) {
    if (element.properties[i].name == name && element.properties[i].is_list == is_list) {
      return static_cast<int>(i);
    }
  }
  return -1;
}

Mesh loadPly(const std::string& data, const std::string& path) {
  const PlyHeader header = parsePlyHeader(data, path);
  const PlyElement* vertex = nullptr;
  const PlyElement* face = nullptr;
  for (const PlyElement& element : header.elements) {
    if (element.name == "vertex") vertex = &element;
    if (element.name == "face") face = &element;
  }
  if (!vertex) fail(path, "the PLY header declares no 'vertex' element");
  if (!face) fail(path, "the PLY header declares no 'face' element; a point cloud is not a mesh");
  int xyz[3];
  for (int axis = 0; axis < 3; ++axis) {
    const std::string name(1, static_cast<char>('x' + axis));
    xyz[axis] = findProperty(*vertex, name, false);
    if (xyz[axis] < 0) fail(path, "the PLY 'vertex' element has no '" + name + "' property");
  }
  int indices = findProperty(*face, "vertex_indices", true);
  if (indices < 0) indices = findProperty(*face, "vertex_index", true);
  if (indices < 0) {
    fail(path, "the PLY 'face' element has no list property 'vertex_indices' (or 'vertex_index')");
  }
  if (vertex->count > static_cast<size_t>(INT_MAX)) fail(path, "has too many vertices");

  Mesh mesh;
  // Counts come from the file, so reserve no more than its size could possibly hold.
  mesh.vertices.reserve(std::min(vertex->count, data.size()));
  mesh.triangles.reserve(std::min(face->count, data.size()));
  PlyBody body(data, header, path);
  std::vector<int> polygon;
  for (const PlyElement& element : header.elements) {
    const bool is_vertex = &element == vertex;
    const bool is_face = &element == face;
    for (size_t i = 0; i < element.count; ++i) {
      body.setPosition(element.name, i);
      Eigen::Vector3f p = Eigen::Vector3f::Zero();
      for (size_t k = 0; k < element.properties.size(); ++k) {
        const PlyProperty& property = element.properties[k];
        if (!property.is_list) {
          const double value = body.read(property.type);
          if (is_vertex) {
            for (int axis = 0; axis < 3; ++axis) {
              if (static_cast<int>(k) == xyz[axis]) p[axis] = static_cast<float>(value);
            }
          }
          continue;
        }
        const int n = body.readIndex(property.count_type, "the list length");
        if (!(is_face && static_cast<int>(k) == indices)) {
          body.skip(property.type, static_cast<size_t>(n));
          continue;
        }
        polygon.resize(static_cast<size_t>(n));
        for (int j = 0; j < n; ++j) polygon[j] = body.readIndex(property.type, "the vertex index");
        if (n < 3) {
          fail(path, "face " + std::to_string(i) + " has " + std::to_string(n) +
                         " vertices; a face needs at least 3");
        }
        for (int j = 0; j < n; ++j) {
          if (static_cast<size_t>(polygon[j]) >= vertex->count) {
            fail(path, "face " + std::to_string(i) + " uses vertex index " +
                           std::to_string(polygon[j]) + ", but there are only " +
                           std::to_string(vertex->count) + " vertices");
          }
        }
        // Polygons are assumed convex, as PLY exporters write them; a fan keeps their winding.
        for (int j = 1; j + 1 < n; ++j) {
          mesh.triangles.emplace_back(polygon[0], polygon[j], polygon[j + 1]);
        }
      }
      if (is_vertex) mesh.vertices.push_back(p);
    }
  }
  return mesh;
}

// ------------------------------------------------------------------------------------------------
// STL

Mesh loadBinaryStl(const std::string& data, uint32_t count) {
  Mesh mesh;
  mesh.vertices.reserve(3 * static_cast<size_t>(count));
  mesh.triangles.reserve(count);
  for (uint32_t i = 0; i < count; ++i) {
    // Per triangle: the normal (ignored: the winding defines it), three vertices, two attribute
    // bytes.
    const char* p = data.data() + 84 + 50 * static_cast<size_t>(i) + 12;
    const int first = static_cast<int>(mesh.vertices.size());
    for (int v = 0; v < 3; ++v) {
      mesh.vertices.emplace_back(readLittleEndian<float>(p + 12 * v),
                                 readLittleEndian<float>(p + 12 * v + 4),
                                 readLittleEndian<float>(p + 12 * v + 8));
    }
    mesh.triangles.emplace_back(first, first + 1, first + 2);
  }
  return mesh;
}

class StlTokens {
 public:
  StlTokens(const std::string& data, const std::string& path) : data_(data), path_(path) {}

  bool atEnd() {
    skipSpace();
    return pos_ >= data_.size();
  }

  std::string next(const std::string& context) {
    if (atEnd()) {
      fail(path_, "the file is truncated: it ends " + context + " without 'endsolid'");
    }
    start_ = pos_;
    while (pos_ < data_.size() && !isSpace(data_[pos_])) ++pos_;
    return data_.substr(start_, pos_ - start_);
  }

  void expect(const std::string& keyword, const std::string& context) {
    const std::string token = next(context);
    if (token != keyword) unexpected(token, "'" + keyword + "'");
  }

  float number(const std::string& context) {
    const std::string token = next(context);
    double value = 0.0;
    if (!parseNumber(token.data(), token.data() + token.size(), &value)) {
      unexpected(token, "a number");
    }
    return static_cast<float>(value);
  }

  // The name after 'solid' or 'endsolid' may hold spaces, so the rest of the line is skipped.
  void skipLine() {
    while (pos_ < data_.size() && data_[pos_] != '\n') ++pos_;
  }

  [[noreturn]] void unexpected(const std::string& token, const std::string& wanted) const {
    fail(path_, "line " + std::to_string(lineAt(data_, start_)) + ": expected " + wanted +
                    " but found '" + token + "'");
  }

 private:
  void skipSpace() {
    while (pos_ < data_.size() && isSpace(data_[pos_])) ++pos_;
  }

  const std::string& data_;
  const std::string& path_;
  size_t pos_ = 0;
  size_t start_ = 0;
};

Mesh loadAsciiStl(const std::string& data, const std::string& path) {
  Mesh mesh;
  StlTokens tokens(data, path);
  tokens.expect("solid", "at its start");
  tokens.skipLine();
  while (true) {
    const std::string context = "after " + std::to_string(mesh.triangles.size()) + " facets";
    const std::string token = tokens.next(context);
    if (token == "endsolid") {
      tokens.skipLine();
      if (tokens.atEnd()) break;
      // Some exporters write one solid per part into the same file.
      tokens.expect("solid", "after 'endsolid'");
      tokens.skipLine();
      continue;
    }
    if (token != "facet") tokens.unexpected(token, "'facet' or 'endsolid'");
    const std::string inside = "inside facet " + std::to_string(mesh.triangles.size());
    tokens.expect("normal", inside);
    for (int i = 0; i < 3; ++i) tokens.number(inside);
    tokens.expect("outer", inside);
    tokens.expect("loop", inside);
    const int first = static_cast<int>(mesh.vertices.size());
    for (int v = 0; v < 3; ++v) {
      tokens.expect("vertex", inside);
      Eigen::Vector3f p;
      for (int i = 0; i < 3; ++i) p[i] = tokens.number(inside);
      mesh.vertices.push_back(p);
    }
    tokens.expect("endloop", inside);
    tokens.expect("endfacet", inside);
    mesh.triangles.emplace_back(first, first + 1, first + 2);
  }
  return mesh;
}

Mesh loadStl(const std::string& data, const std::string& path) {
  // Binary files often begin with "solid" too, so the size rule decides first.
  if (data.size() >= 84) {
    const uint32_t count = readLittleEndian<uint32_t>(data.data() + 80);
    if (static_cast<uint64_t>(data.size()) == 84 + 50 * static_cast<uint64_t>(count)) {
      return loadBinaryStl(data, count);
    }
  }
  size_t first = 0;
  while (first < data.size() && isSpace(data[first])) ++first;
  const bool looks_ascii = data.compare(first, 5, "solid") == 0 &&
                           std::memchr(data.data(), '\0', data.size()) == nullptr;
  if (looks_ascii) return loadAsciiStl(data, path);
  if (data.size() >= 84) {
    const uint64_t count = readLittleEndian<uint32_t>(data.data() + 80);
    fail(path, "is a binary STL whose header declares " + std::to_string(count) +
                   " triangles, which take " + std::to_string(84 + 50 * count) +
                   " bytes, but the file has " + std::to_string(data.size()) +
                   " bytes; it is truncated or not an STL file");
  }
  fail(path, "is too short for a binary STL (" + std::to_string(data.size()) +
                 " bytes) and does not start with 'solid'; it is truncated or not an STL file");
}

std::string lowerExtension(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  const size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string ext = path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

}  // namespace

Mesh loadMeshFile(const std::string& path) {
  const std::string ext = lowerExtension(path);
  if (ext.empty()) fail(path, "has no file extension; name the mesh file *.ply or *.stl");
  if (ext != "ply" && ext != "stl") {
    fail(path, "unsupported mesh format '." + ext + "'; convert the mesh to PLY or STL");
  }
  const std::string data = readWholeFile(path);
  Mesh mesh = ext == "ply" ? loadPly(data, path) : loadStl(data, path);
  checkMesh(path, mesh);
  return mesh;
}

}  // namespace sim
}  // namespace scanner

namespace scanner {
namespace sim {

void saveStlFile(const Mesh& mesh, const std::string& path) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error("cannot write " + path);
  char header[80] = {};
  std::snprintf(header, sizeof(header), "binary STL written by scanner");
  out.write(header, sizeof(header));
  const uint32_t count = static_cast<uint32_t>(mesh.triangles.size());
  out.write(reinterpret_cast<const char*>(&count), 4);
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3f& a = mesh.vertices[static_cast<size_t>(t[0])];
    const Eigen::Vector3f& b = mesh.vertices[static_cast<size_t>(t[1])];
    const Eigen::Vector3f& c = mesh.vertices[static_cast<size_t>(t[2])];
    const Eigen::Vector3f n = (b - a).cross(c - a).normalized();
    float record[12] = {n.x(), n.y(), n.z(), a.x(), a.y(), a.z(),
                        b.x(), b.y(), b.z(), c.x(), c.y(), c.z()};
    out.write(reinterpret_cast<const char*>(record), sizeof(record));
    const uint16_t attributes = 0;
    out.write(reinterpret_cast<const char*>(&attributes), 2);
  }
  if (!out) throw std::runtime_error("cannot write " + path + " (disk full?)");
}

}  // namespace sim
}  // namespace scanner
