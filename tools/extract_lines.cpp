// Finds the laser lines in image files and writes their sub-pixel centres to a CSV file, for
// users debugging their images and for tuning config/line_extractor*.yaml:
//   extract_lines [--config FILE] [--color green|red|blue|white] [--laser-id N] [--overlay DIR]
//                 --csv OUT.csv IMAGE...
// One row per centre: image,laser_id,u,v,strength,width (pixels in the OpenCV convention,
// DESIGN.md). A per-image summary goes to stderr. Exit status: 0 when every image was read and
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

#include "scanner/core/line_extraction.h"
#include "scanner/core/line_extraction_config.h"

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

// Thrown for a bad command line: the message names the option and the fix.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Arguments {
  std::string config, color, overlay_dir, csv;
  int laser_id = -1;
  std::vector<std::string> images;
};

Arguments parseArguments(const std::vector<std::string>& args) {
  Arguments a;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= args.size()) throw UsageError(arg + " needs a value");
      return args[++i];
    };
    if (arg == "--config") {
      a.config = value();
    } else if (arg == "--color" || arg == "--colour") {
      a.color = value();
      try {
        scanner::laserColorFromName(a.color);
      } catch (const std::invalid_argument& e) {
        throw UsageError("--color: " + std::string(e.what()));
      }
    } else if (arg == "--laser-id") {
      const std::string text = value();
      size_t used = 0;
      try {
        a.laser_id = std::stoi(text, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != text.size() || a.laser_id < -1) {
        throw UsageError("--laser-id must be an integer >= -1 (-1: unknown), not '" + text + "'");
      }
    } else if (arg == "--overlay") {
      a.overlay_dir = value();
    } else if (arg == "--csv") {
      a.csv = value();
    } else if (arg.size() > 1 && arg[0] == '-' && arg != "-") {
      throw UsageError("unknown option '" + arg + "'");
    } else {
      a.images.push_back(arg);
    }
  }
  if (a.csv.empty()) throw UsageError("--csv OUT.csv is required (- writes to stdout)");
  if (a.images.empty()) throw UsageError("no IMAGE given");
  return a;
}

// True when every pixel's colour channels are equal: a grey picture saved as colour, which has
// no laser colour to segment by.
bool isGrey(const cv::Mat& image) {
  std::vector<cv::Mat> ch;
  cv::split(image, ch);
  return cv::countNonZero(ch[0] != ch[1]) == 0 && cv::countNonZero(ch[1] != ch[2]) == 0;
}

// The sensor_msgs encoding of a decoded file, converting what the extractor does not take
// (alpha, grey stored as colour). Throws std::runtime_error for other layouts.
std::string encodingOf(cv::Mat* image, std::string* note) {
  const int depth = image->depth(), channels = image->channels();
  if (depth != CV_8U && depth != CV_16U) {
    throw std::runtime_error("has " + std::to_string(image->elemSize1() * 8) +
                             "-bit samples of a kind the extractor does not read; save it as "
                             "8- or 16-bit PNG");
  }
  const bool wide = depth == CV_16U;
  if (channels == 4) {
    cv::cvtColor(*image, *image, cv::COLOR_BGRA2BGR);  // alpha holds no laser light
  } else if (channels != 1 && channels != 3) {
    throw std::runtime_error("has " + std::to_string(channels) + " channels; use 1, 3 or 4");
  }
  if (image->channels() == 3 && isGrey(*image)) {
    *note = "grey image stored as colour: brightness used";
    cv::cvtColor(*image, *image, cv::COLOR_BGR2GRAY);
  }
  if (image->channels() == 1) return wide ? "mono16" : "mono8";
  return wide ? "bgr16" : "bgr8";
}

// RFC 4180 quoting, for paths that hold a comma or a quote.
std::string csvField(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string out = "\"";
  for (char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

// The image as 8-bit colour with the searched regions shaded faintly and every polyline drawn
// through its sub-pixel centres, in a colour that stands out from the laser's.
cv::Mat overlayOf(const cv::Mat& image, const scanner::LineDetections& d, LaserColor color) {
  cv::Mat shown;
  image.convertTo(shown, CV_8U, image.depth() == CV_16U ? 1.0 / 257.0 : 1.0);
  if (shown.channels() == 1) cv::cvtColor(shown, shown, cv::COLOR_GRAY2BGR);
  cv::Mat regions = shown.clone();
  for (const cv::Rect& r : d.regions) cv::rectangle(regions, r, cv::Scalar(255, 160, 0), 1);
  cv::addWeighted(shown, 0.65, regions, 0.35, 0.0, shown);
  const cv::Scalar ink = color == LaserColor::kGreen  ? cv::Scalar(255, 0, 255)
                         : color == LaserColor::kRed ? cv::Scalar(255, 255, 0)
                                                     : cv::Scalar(0, 255, 255);
  constexpr int kShift = 4;  // sub-pixel drawing: coordinates in 1/16 px
  for (const auto& line : d.lines) {
    std::vector<cv::Point> pts;
    pts.reserve(line.points.size());
    // Shifted integer coordinates address pixel centres, as the detector's u, v do.
    for (const auto& p : line.points) {
      pts.emplace_back(cvRound(p.u * (1 << kShift)), cvRound(p.v * (1 << kShift)));
    }
    cv::polylines(shown, pts, false, ink, 1, cv::LINE_8, kShift);
  }
  return shown;
}

// An overlay file name from the image's, made unique when two images share a name.
std::string overlayPath(const std::string& dir, const std::string& image,
                        std::set<std::string>* taken) {
  const std::string stem = std::filesystem::path(image).stem().string();
  std::string name = stem + ".png";
  for (int n = 2; !taken->insert(name).second; ++n) name = stem + "_" + std::to_string(n) + ".png";
  return (std::filesystem::path(dir) / name).string();
}

// The tool without its process: arguments in, CSV to a file or `stdout_csv`, messages to `err`,
// the exit status back.
int run(const std::vector<std::string>& args, std::ostream& stdout_csv, std::ostream& err) {
  Arguments a;
  scanner::LineExtractorOptions options;
  try {
    a = parseArguments(args);
    if (!a.config.empty()) options = scanner::loadLineExtractorOptions(a.config);
    if (!a.color.empty()) options.segmentation.color = scanner::laserColorFromName(a.color);
  } catch (const UsageError& e) {
    err << "extract_lines: " << e.what() << "\n" << kUsage;
    return 2;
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
      encoding = encodingOf(&image, &note);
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
        written = cv::imwrite(out, overlayOf(image, d, options.segmentation.color));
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

int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  for (const std::string& a : args) {
    if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      return 0;
    }
  }
  return run(args, std::cout, std::cerr);
}
