// The extract_lines tool end to end: the built binary (SCANNER_EXTRACT_LINES) run on image files
// written here, checking its CSV, its messages and its exit status.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

namespace scanner {
namespace {

namespace fs = std::filesystem;

struct ToolRun {
  int status = -1;
  std::string out, err;
};

std::string slurp(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> linesOf(const std::string& text) {
  std::vector<std::string> lines;
  std::stringstream s(text);
  for (std::string line; std::getline(s, line);) lines.push_back(line);
  return lines;
}

// A Gaussian stripe of sigma 2 px down column u0, in the given colour (BGR weights), on a dark
// background; 8-bit, `channels` 1, 3 or 4.
cv::Mat stripe(double u0, cv::Vec3d bgr, int channels) {
  cv::Mat image(120, 160, CV_8UC(channels));
  for (int v = 0; v < image.rows; ++v) {
    for (int u = 0; u < image.cols; ++u) {
      const double g = 200.0 * std::exp(-0.5 * (u - u0) * (u - u0) / 4.0);
      for (int c = 0; c < channels; ++c) {
        const double w = channels == 1 ? 1.0 : c < 3 ? bgr[c] : 0.0;
        image.ptr<uint8_t>(v)[u * channels + c] =
            cv::saturate_cast<uint8_t>(c == 3 ? 255.0 : 20.0 + w * g);
      }
    }
  }
  return image;
}

class ExtractLinesTool : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("extract_lines_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    cv::imwrite(path("green.png"), stripe(60.3, {0.1, 1.0, 0.2}, 3));
    cv::imwrite(path("red.png"), stripe(100.6, {0.1, 0.2, 1.0}, 4));
    cv::imwrite(path("grey.png"), stripe(80.0, {}, 1));
    std::ofstream(path("broken.png")) << "not a PNG";
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  ToolRun run(const std::string& args) const {
    const fs::path out = dir_ / "stdout.txt", err = dir_ / "stderr.txt";
    const std::string command = std::string(SCANNER_EXTRACT_LINES) + " " + args + " >" +
                                out.string() + " 2>" + err.string();
    const int raw = std::system(command.c_str());
    ToolRun r;
    r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
  }

  // Rows per image name and their mean u, from the CSV at `csv`.
  std::map<std::string, std::pair<int, double>> rowsByImage(const std::string& csv) const {
    std::map<std::string, std::pair<int, double>> rows;
    const auto lines = linesOf(slurp(csv));
    for (size_t i = 1; i < lines.size(); ++i) {
      std::stringstream s(lines[i]);
      std::string image, laser, u;
      std::getline(s, image, ',');
      std::getline(s, laser, ',');
      std::getline(s, u, ',');
      auto& entry = rows[fs::path(image).filename().string()];
      ++entry.first;
      entry.second += std::stod(u);
    }
    for (auto& r : rows) r.second.second /= r.second.first;
    return rows;
  }

  fs::path dir_;
};

TEST_F(ExtractLinesTool, WritesOneRowPerCentreWithTheDocumentedHeader) {
  const std::string csv = path("out.csv");
  const ToolRun r =
      run("--overlay " + path("overlays") + " --csv " + csv + " " + path("green.png"));
  EXPECT_EQ(r.status, 0) << r.err;
  const auto lines = linesOf(slurp(csv));
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines[0], "image,laser_id,u,v,strength,width");
  const auto rows = rowsByImage(csv);
  ASSERT_EQ(rows.count("green.png"), 1u);
  // One centre a row, away from the top and bottom border, on the stripe.
  EXPECT_GE(rows.at("green.png").first, 100);
  EXPECT_NEAR(rows.at("green.png").second, 60.3, 0.05);
  // Every row: the image as given, laser -1 (unknown), and four numbers.
  std::stringstream first(lines[1]);
  std::string image, laser;
  std::getline(first, image, ',');
  std::getline(first, laser, ',');
  EXPECT_EQ(image, path("green.png"));
  EXPECT_EQ(laser, "-1");
  // The summary names the image and its counts.
  EXPECT_NE(r.err.find("green.png: " + std::to_string(rows.at("green.png").first) + " points"),
            std::string::npos)
      << r.err;
  EXPECT_TRUE(fs::exists(dir_ / "overlays" / "green.png"));
}

TEST_F(ExtractLinesTool, ColorOverridesTheConfigAndLaserIdIsWritten) {
  std::ofstream(path("green.yaml")) << "segmentation: {color: green}\n";
  const std::string csv = path("out.csv");
  // The red stripe is invisible to a green detector...
  ToolRun r = run("--config " + path("green.yaml") + " --csv " + csv + " " + path("red.png"));
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(rowsByImage(csv).count("red.png"), 0u);
  EXPECT_NE(r.err.find("none found"), std::string::npos) << r.err;
  // ...and found when --color says red; the 4-channel PNG is read as bgra.
  r = run("--config " + path("green.yaml") + " --color red --laser-id 3 --csv " + csv + " " +
          path("red.png"));
  EXPECT_EQ(r.status, 0) << r.err;
  const auto rows = rowsByImage(csv);
  ASSERT_EQ(rows.count("red.png"), 1u);
  EXPECT_NEAR(rows.at("red.png").second, 100.6, 0.05);
  EXPECT_NE(linesOf(slurp(csv))[1].find(",3,"), std::string::npos);
}

TEST_F(ExtractLinesTool, GreyImagesUseBrightness) {
  const std::string csv = path("out.csv");
  const ToolRun r = run("--color red --csv " + csv + " " + path("grey.png"));
  EXPECT_EQ(r.status, 0) << r.err;
  const auto rows = rowsByImage(csv);
  ASSERT_EQ(rows.count("grey.png"), 1u);
  EXPECT_NEAR(rows.at("grey.png").second, 80.0, 0.05);
  EXPECT_NE(r.err.find("mono8"), std::string::npos) << r.err;
}

TEST_F(ExtractLinesTool, AnUnreadableImageFailsAloneAndTheOthersAreWritten) {
  const std::string csv = path("out.csv");
  const ToolRun r = run("--csv " + csv + " " + path("green.png") + " " + path("broken.png") + " " +
                    path("missing.png") + " " + path("grey.png"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find(path("broken.png") + ": cannot read it"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(path("missing.png") + ": cannot read it: no such file"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("2 of 4 images failed"), std::string::npos) << r.err;
  const auto rows = rowsByImage(csv);
  EXPECT_EQ(rows.count("green.png"), 1u);
  EXPECT_EQ(rows.count("grey.png"), 1u);
  EXPECT_EQ(rows.size(), 2u);
}

TEST_F(ExtractLinesTool, BadOptionsStopItWithAMessageNamingThem) {
  const std::string csv = path("out.csv");
  const std::string image = path("green.png");
  struct Case {
    std::string args, expected;
  };
  std::ofstream(path("typo.yaml")) << "steger: {sigma: 2}\n";
  std::ofstream(path("bad.yaml")) << "steger: {sigma_px: 0.1}\n";
  const Case cases[] = {
      {"--color purple --csv " + csv + " " + image, "--color"},
      {"--csv " + csv + " --frobnicate " + image, "--frobnicate"},
      {image, "--csv"},
      {"--csv " + csv, "no IMAGE"},
      {"--laser-id x --csv " + csv + " " + image, "--laser-id"},
      {"--laser-id -2 --csv " + csv + " " + image, "--laser-id"},
      {"--csv " + csv + " " + image + " --config", "--config needs a value"},
      {"--config " + path("missing.yaml") + " --csv " + csv + " " + image, "missing.yaml"},
      {"--config " + path("typo.yaml") + " --csv " + csv + " " + image, "steger.sigma"},
      {"--config " + path("bad.yaml") + " --csv " + csv + " " + image, "steger.sigma_px"},
      {"--csv " + path("no_such_dir/out.csv") + " " + image, "--csv"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.args);
    const ToolRun r = run(c.args);
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << r.err;
  }
  EXPECT_EQ(run("--help").status, 0);
}

}  // namespace
}  // namespace scanner
