// Finds the laser lines in image files and writes their sub-pixel centres to a CSV file, for
// users debugging their images and for tuning config/line_extractor*.yaml:
//   extract_lines [--config FILE] [--color green|red|blue|white] [--laser-id N] [--overlay DIR]
//                 --csv OUT.csv IMAGE...
// One row per centre: image,laser_id,u,v,strength,width (pixels in the OpenCV convention,
// docs/design.md). A per-image summary goes to stderr. Exit status: 0 when every image was read and
// searched, 1 when some image could not be read or its overlay not written (the others are
// still processed), 2 for bad options (nothing is processed).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "scanner/core/detection_drawing.h"
#include "scanner/core/line_extraction.h"
#include "scanner/core/line_extraction_config.h"
#include "tool_args.h"

namespace {

using scanner::LaserColor;

constexpr const char* kUsage =
    "usage: extract_lines [--config FILE] [--color green|red|blue|white] [--laser-id N]\n"
    "                     [--overlay DIR] --csv OUT.csv|- IMAGE...\n"
    "  --config FILE   line extractor options (config/line_extractor*.yaml); default: built-in\n"
    "  --color C       the laser's colour; overrides the config's segmentation.color\n"
    "  --laser-id N    written in the laser_id column (default -1: image files carry no\n"
    "                  trigger, so the laser is unknown)\n"
    "  --overlay DIR   writes DIR/<image name>.png with the found lines drawn (and the searched\n"
    "                  regions faintly)\n"
    "  --csv OUT.csv   the centres, one row each: image,laser_id,u,v,strength,width\n"
    "                  (- writes them to stdout)\n";

struct Arguments {
  std::string config, color, overlay_dir, csv;
  int laser_id = -1;
  std::vector<std::string> images;
};

Arguments parseArguments(int argc, char** argv) {
  const scanner::tools::ToolArgs args(argc, argv, kUsage, {},
                                      {"config", "color", "laser-id", "overlay", "csv"},
                                      {{"--colour", "color"}});
  Arguments a;
  a.config = args.get("config", "");
  a.color = args.get("color", "");
  if (!a.color.empty()) {
    try {
      scanner::laserColorFromName(a.color);
    } catch (const std::invalid_argument& e) {
      args.fail("--color: " + std::string(e.what()));
    }
  }
  a.laser_id = args.integer("laser-id", -1, -1, 1 << 30);
  a.overlay_dir = args.get("overlay", "");
  a.csv = args.get("csv");
  a.images = args.positional();
  if (a.images.empty()) args.fail("no IMAGE given");
  return a;
}

// RFC 4180 quoting, for paths that hold a comma or a quote.
std::string csvField(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string out = "\"";
  for (char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

// An overlay file name from the image's, made unique when two images share a name.
std::string overlayPath(const std::string& dir, const std::string& image,
                        std::set<std::string>* taken) {
  const std::string stem = std::filesystem::path(image).stem().string();
  std::string name = stem + ".png";
  for (int n = 2; !taken->insert(name).second; ++n) name = stem + "_" + std::to_string(n) + ".png";
  return (std::filesystem::path(dir) / name).string();
}

// The tool: arguments in, CSV to a file or `stdout_csv`, messages to `err`, the exit status back.
int run(const Arguments& a, std::ostream& stdout_csv, std::ostream& err) {
  scanner::LineExtractorOptions options;
  try {
    if (!a.config.empty()) options = scanner::loadLineExtractorOptions(a.config);
    if (!a.color.empty()) options.segmentation.color = scanner::laserColorFromName(a.color);
  } catch (const std::exception& e) {
    err << "extract_lines: --config: " << e.what() << "\n";
    return 2;
  }
  std::unique_ptr<scanner::LineExtractor> extractor;
  try {
    extractor = std::make_unique<scanner::LineExtractor>(options);
  } catch (const std::exception& e) {
    err << "extract_lines: impossible options: " << e.what() << "\n";
    return 2;
  }
  if (!a.overlay_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(a.overlay_dir, ec);
    if (ec || !std::filesystem::is_directory(a.overlay_dir)) {
      err << "extract_lines: --overlay: cannot create directory '" << a.overlay_dir
          << "': " << ec.message() << "\n";
      return 2;
    }
  }
  std::ofstream file;
  if (a.csv != "-") {
    file.open(a.csv);
    if (!file) {
      err << "extract_lines: --csv: cannot write '" << a.csv
          << "'; check that its directory exists and is writable\n";
      return 2;
    }
  }
  std::ostream& csv = a.csv == "-" ? stdout_csv : file;
  csv << "image,laser_id,u,v,strength,width\n";
  const std::string color = scanner::laserColorName(options.segmentation.color);

  int failed = 0;
  std::set<std::string> overlay_names;
  char row[160];
  for (const std::string& path : a.images) {
    // Checked first, so that OpenCV's own warning does not bury the message.
    if (!std::filesystem::is_regular_file(path)) {
      err << "extract_lines: " << path << ": cannot read it: "
          << (std::filesystem::exists(path) ? "not a file" : "no such file")
          << "; check the path\n";
      ++failed;
      continue;
    }
    cv::Mat image = cv::imread(path, cv::IMREAD_UNCHANGED);
    if (image.empty()) {
      err << "extract_lines: " << path
          << ": cannot read it: not an image OpenCV can decode (use PNG or JPEG)\n";
      ++failed;
      continue;
    }
    std::string note, encoding;
    scanner::LineDetections d;
    try {
      encoding = scanner::fileImageEncoding(&image, &note);
      if (note.empty() && image.channels() == 1 && !a.color.empty() && a.color != "white") {
        note = "grey image: brightness used, --color does not apply";
      }
      d = extractor->extract(image, encoding);
    } catch (const std::exception& e) {
      err << "extract_lines: " << path << ": " << e.what() << "\n";
      ++failed;
      continue;
    }
    const std::string name = csvField(path);
    for (const auto& line : d.lines) {
      for (const auto& p : line.points) {
        std::snprintf(row, sizeof(row), ",%d,%.3f,%.3f,%.3f,%.3f\n", a.laser_id, p.u, p.v,
                      p.strength, p.width);
        csv << name << row;
      }
    }
    err << path << ": " << d.points() << " points in " << d.lines.size() << " lines ("
        << encoding << (image.channels() > 1 ? ", " + color : std::string()) << ", "
        << d.regions.size() << " regions searched)";
    if (!note.empty()) err << "; " << note;
    if (d.lines.empty()) {
      err << "; none found: check --color, or lower segmentation.min_signal and "
             "steger.min_strength in the --config file";
    }
    err << "\n";
    if (!a.overlay_dir.empty()) {
      const std::string out = overlayPath(a.overlay_dir, path, &overlay_names);
      bool written = false;
      try {
        cv::Mat overlay = scanner::drawableImage(image, encoding);
        scanner::drawDetections(&overlay, d, scanner::inkFor(options.segmentation.color));
        written = cv::imwrite(out, overlay);
      } catch (const cv::Exception&) {
      }
      if (!written) {
        err << "extract_lines: " << path << ": cannot write its overlay '" << out << "'\n";
        ++failed;
      }
    }
  }
  csv.flush();
  if (!csv) {
    err << "extract_lines: --csv: writing '" << a.csv << "' failed (disk full?)\n";
    return 1;
  }
  if (failed) {
    err << "extract_lines: " << failed << " of " << a.images.size()
        << " images failed; their errors are above\n";
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return run(parseArguments(argc, argv), std::cout, std::cerr); }
