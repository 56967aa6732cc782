// A scan's life as a user lives it, on one master kept running (as most users keep one): a
// recorded scan into a folder that does not exist yet, its replay with offline_reconstruct.launch
// on the same master, then another scan after the replay; every launch must end on its own,
// cleanly and promptly. Then the bag the scan left: the same cloud rebuilt byte for byte (both
// ways) from the settings it recorded, a rebuild with a setting overridden, and damaged,
// cut-off and mismatched bags. One scan serves every test.
//
// Not a rostest: each launch is run as a user runs it (roslaunch in a shell), against a master of
// this test's own on a free port, in a fresh folder.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <std_msgs/String.h>
#include <ros/time.h>

#include "scanner/core/calibration.h"
#include "scanner/core/cloud_files.h"
#include "scanner/core/las_file.h"
#include "scanner/core/scan_cloud.h"
#include "scanner/core/stage_settings.h"
#include "scanner/ros/recorded_scan.h"
#include "../support/bags.h"
#include "../support/cloud_agreement.h"
#include "../support/processes.h"

namespace scanner {
namespace {

using test_support::copyBagWithout;
using test_support::fileBytes;
using test_support::run;
using test_support::TimedRun;

// The whole number just before `what` in `text` ("... 12 at a standstill"), or -1.
int countBefore(const std::string& text, const std::string& what) {
  const size_t at = text.find(what);
  if (at == std::string::npos) return -1;
  size_t begin = at;
  while (begin > 0 && std::isdigit(static_cast<unsigned char>(text[begin - 1]))) --begin;
  return begin == at ? -1 : std::stoi(text.substr(begin, at - begin));
}

bool exists(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0;
}

// What must never appear when a launch ends normally: roslaunch's escalation and crash reports,
// and errors.
void expectCleanEnd(const TimedRun& r, const std::string& what) {
  EXPECT_EQ(r.status, 0) << what << "\n" << r.tail();
  for (const char* bad : {"[ERROR]", "[FATAL]", "escalating", "SIGKILL", "REQUIRED process",
                          "has died", "Shutdown errors"}) {
    EXPECT_EQ(r.timeOf(bad), -1.0) << what << ": '" << bad << "'\n" << r.tail();
  }
  EXPECT_GE(r.timeOf("all processes on machine have died, roslaunch will exit"), 0.0)
      << what << ": not every node stopped on its own\n" << r.tail();
}

// Whether a test of the suite being torn down failed (its folder is then kept).
bool suiteFailed() {
  const ::testing::TestSuite* suite = ::testing::UnitTest::GetInstance()->current_test_suite();
  return suite == nullptr || suite->Failed();
}

class ScanLifecycle : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ros::Time::init();
    dir_ = test_support::freshFolder("scanner_scan_lifecycle");
    ASSERT_FALSE(dir_.empty());
    const int port = test_support::freePort();
    ASSERT_GT(port, 0);
    env_ = "ROS_MASTER_URI=http://localhost:" + std::to_string(port) + " ";
    master_ = new test_support::Background(env_ + "roscore -p " + std::to_string(port) +
                                           " >" + dir_ + "/roscore.log 2>&1");
    for (int i = 0; i < 100 && run(env_ + "rosparam list", &master_check_) != 0; ++i) {
      ros::WallDuration(0.2).sleep();
    }
    // The scan: recorded into a folder that does not exist yet, with a setting the rebuild must
    // take from the bag (min_signal), a tenth of a revolution.
    bag_ = dir_ + "/not/yet/made/scan.bag";
    live_ = test_support::runTimed(
        env_ + kLaunch + "rotate_scan.launch rviz:=false revolutions:=0.1 min_signal:=30 record:=" +
        bag_ + " output:=" + dir_ + "/live.ply");
    live_end_ = std::filesystem::file_time_type::clock::now();
    // Its replay on the same master, whose parameter server still holds the scan's.
    replay_ = test_support::runTimed(env_ + kLaunch + "offline_reconstruct.launch bag:=" + bag_ +
                                     " output:=" + dir_ + "/replay.ply");
    // And a scan after the replay, whose parameters are still there too, saved as LAS.
    again_ = test_support::runTimed(env_ + kLaunch + "rotate_scan.launch rviz:=false "
                                    "revolutions:=0.02 output:=" + dir_ + "/again.las");
  }
  static void TearDownTestSuite() {
    delete master_;
    master_ = nullptr;
    test_support::removeUnlessFailed(dir_, suiteFailed());
  }
  std::string reconstruct(const std::string& args, int* status) {
    std::string out;
    *status = run(std::string(SCANNER_RECONSTRUCT_BAG) + " " + args, &out);
    return out;
  }
  std::string launch(const std::string& args) {
    std::string out;
    run(env_ + "timeout 120 stdbuf -oL -eL roslaunch scanner " + args, &out);
    return out;
  }

  // Every node's output line by line as it comes (a pipe would hold it back in blocks).
  static constexpr const char* kLaunch = "timeout 300 stdbuf -oL -eL roslaunch scanner ";
  static std::string dir_, env_, bag_, master_check_;
  static test_support::Background* master_;
  static TimedRun live_, replay_, again_;
  static std::filesystem::file_time_type live_end_;
};
std::filesystem::file_time_type ScanLifecycle::live_end_;
std::string ScanLifecycle::dir_, ScanLifecycle::env_, ScanLifecycle::bag_,
    ScanLifecycle::master_check_;
test_support::Background* ScanLifecycle::master_ = nullptr;
TimedRun ScanLifecycle::live_, ScanLifecycle::replay_, ScanLifecycle::again_;

TEST_F(ScanLifecycle, AFinishedScanEndsCleanlyAndPromptly) {
  expectCleanEnd(live_, "rotate_scan.launch");
  ASSERT_GE(live_.timeOf("accumulator: saved"), 0.0) << live_.tail();
  // From the cloud file's last write to the launch's end.
  const double after_save_s = std::chrono::duration<double>(
                                  live_end_ - std::filesystem::last_write_time(dir_ + "/live.ply"))
                                  .count();
  std::printf("rotate_scan.launch: every node stopped %.2f s after the cloud was saved\n",
              after_save_s);
  // Measured here: about half a second. The bound leaves room for a loaded machine; roslaunch's
  // own escalation would take 15 s.
  EXPECT_LT(after_save_s, 5.0) << live_.tail();
  // On the way out every device node left its device safe, while the simulator still answered.
  for (const char* done : {"lasers disarmed", "trigger stopped", "joint stopped"}) {
    EXPECT_GE(live_.timeOf(done), 0.0) << done << "\n" << live_.tail();
  }
}

TEST_F(ScanLifecycle, TheRecorderMakesItsFolderBeforeTheScan) {
  ASSERT_TRUE(exists(bag_)) << live_.tail();
  EXPECT_FALSE(exists(bag_ + ".active"));
  rosbag::Bag bag(bag_);
  std::set<std::string> topics;
  for (const auto* c : rosbag::View(bag).getConnections()) topics.insert(c->topic);
  for (const char* t : {"/camera/image_raw", "/trigger_events", "/joint_states", "/calibration",
                        "/line_extractor_settings", "/triangulator_settings", "/scan_settings",
                        "/scan_end"}) {
    EXPECT_TRUE(topics.count(t)) << t;
  }
}

TEST_F(ScanLifecycle, EverySettingIsRecordedWithTheBuild) {
  const RecordedScan r = readRecordedScan(bag_);
  ASSERT_TRUE(r.line_extractor && r.triangulator && r.accumulator && r.calibration);
  const LineExtractionSettings extraction = readLineExtractionSettings(
      r.line_extractor->yaml, r.line_extractor->source, LineExtractionSettings());
  EXPECT_EQ(extraction.extractor.segmentation.min_signal, 30.0);
  const AccumulatorSettings accumulation =
      readAccumulatorSettings(r.accumulator->yaml, r.accumulator->source, AccumulatorSettings());
  EXPECT_DOUBLE_EQ(accumulation.accumulator.revolutions, 0.1);
  const BuildInfo build = recordedBuild(r.line_extractor->yaml);
  EXPECT_EQ(build.version, thisBuild().version);
  EXPECT_EQ(build.commit, thisBuild().commit);
}

TEST_F(ScanLifecycle, TheReplayOnTheSameMasterGivesTheLiveCloud) {
  expectCleanEnd(replay_, "offline_reconstruct.launch");
  ASSERT_TRUE(exists(dir_ + "/replay.ply")) << replay_.tail();
  EXPECT_GT(loadPly(dir_ + "/live.ply").size(), 10000u);
  EXPECT_TRUE(fileBytes(dir_ + "/live.ply") == fileBytes(dir_ + "/replay.ply"))
      << "the clouds differ";
  // Each stage said it started from the recording.
  for (const char* stage : {"line_extractor: settings as recorded in",
                            "triangulator: settings as recorded in",
                            "accumulator: settings as recorded in"}) {
    EXPECT_GE(replay_.timeOf(stage), 0.0) << stage << "\n" << replay_.tail();
  }
}

// output:=scan.las writes LAS 1.4 (and the PCD beside it), the same points to its 0.1 mm.
TEST_F(ScanLifecycle, AScanAfterTheReplayOnTheSameMasterRuns) {
  expectCleanEnd(again_, "rotate_scan.launch after offline_reconstruct.launch");
  const LasHeader h = readLasHeader(dir_ + "/again.las");
  EXPECT_EQ(h.version_minor, 4);
  EXPECT_EQ(h.point_format, 6);
  const std::vector<ScanPoint> las = loadCloud(dir_ + "/again.las");
  const std::vector<ScanPoint> pcd = loadCloud(dir_ + "/again.pcd");
  EXPECT_GT(las.size(), 1000u) << again_.tail();
  EXPECT_EQ(h.points, las.size());
  ASSERT_EQ(las.size(), pcd.size());
  for (size_t i = 0; i < las.size(); i += 97) {
    EXPECT_NEAR(las[i].x, pcd[i].x, 0.5e-4 + 1e-6) << i;
    EXPECT_NEAR(las[i].z, pcd[i].z, 0.5e-4 + 1e-6) << i;
    EXPECT_EQ(las[i].time, pcd[i].time) << i;
    EXPECT_EQ(las[i].laser_id, pcd[i].laser_id) << i;
  }
}

// A cloud name the tools cannot write stops the scan at start-up, naming the ones they can; so
// does reconstruct_bag, before it reads the bag. -o scan.las gives the live cloud's points.
TEST_F(ScanLifecycle, ACloudNameOfNoFormatStopsTheScanAndTheRebuildAtOnce) {
  const std::string out = launch("rotate_scan.launch rviz:=false output:=" + dir_ + "/scan.xyz");
  EXPECT_NE(out.find("'.xyz' is not a format the scanner writes; end the name with .ply"),
            std::string::npos)
      << out.substr(out.size() > 3000 ? out.size() - 3000 : 0);
  EXPECT_NE(out.find("all processes on machine have died"), std::string::npos)
      << out.substr(out.size() > 3000 ? out.size() - 3000 : 0);
  EXPECT_FALSE(exists(dir_ + "/scan.xyz"));
  int status = 0;
  std::string said = reconstruct(bag_ + " -o " + dir_ + "/offline.xyz", &status);
  EXPECT_EQ(status, 2) << said;
  EXPECT_NE(said.find(".las (LAS 1.4)"), std::string::npos) << said;
  EXPECT_EQ(said.find("points from"), std::string::npos) << said;  // the bag was not read
  said = reconstruct(bag_ + " -o " + dir_ + "/offline.las", &status);
  ASSERT_EQ(status, 0) << said;
  const std::vector<ScanPoint> las = loadCloud(dir_ + "/offline.las"),
                               live = loadPly(dir_ + "/live.ply");
  ASSERT_EQ(las.size(), live.size());
  EXPECT_LE(test_support::largestCoordinateDifference(las, live), 0.5e-4 + 1e-6);
  for (size_t i = 0; i < las.size(); ++i) ASSERT_EQ(las[i].time, live[i].time) << i;
}

TEST_F(ScanLifecycle, ReconstructBagGivesTheLiveCloudBitForBit) {
  int status = 0;
  const std::string out = reconstruct(bag_ + " -o " + dir_ + "/offline.ply", &status);
  ASSERT_EQ(status, 0) << out;
  EXPECT_NE(out.find("times faster than real time"), std::string::npos) << out;
  EXPECT_NE(out.find("line extractor settings: as recorded in"), std::string::npos) << out;
  const std::string live = fileBytes(dir_ + "/live.ply");
  EXPECT_TRUE(live == fileBytes(dir_ + "/offline.ply")) << "the clouds differ";
  EXPECT_TRUE(fileBytes(dir_ + "/live.pcd") == fileBytes(dir_ + "/offline.pcd"));
  // One extraction thread or several: the same.
  reconstruct(bag_ + " -o " + dir_ + "/offline1.ply --threads 1", &status);
  EXPECT_TRUE(live == fileBytes(dir_ + "/offline1.ply"));
}

TEST_F(ScanLifecycle, AnOverriddenSettingIsUsedAndSaidSo) {
  int status = 0;
  const std::string out = reconstruct(
      bag_ + " -o " + dir_ + "/lower.ply --set line_extractor.min_signal=12", &status);
  ASSERT_EQ(status, 0) << out;
  EXPECT_NE(out.find("min_signal: 30 -> 12 (--set line_extractor.min_signal=12)"),
            std::string::npos)
      << out;
  // A lower threshold finds more of the line's flanks: more points than the recording's 30.
  EXPECT_GT(loadPly(dir_ + "/lower.ply").size(), loadPly(dir_ + "/live.ply").size());
  // Bad overrides are refused, naming the key.
  std::string bad = reconstruct(bag_ + " -o " + dir_ + "/x.ply --set line_extractor.min_signl=12",
                                &status);
  EXPECT_EQ(status, 2) << bad;
  EXPECT_NE(bad.find("min_signl"), std::string::npos) << bad;
  bad = reconstruct(bag_ + " -o " + dir_ + "/x.ply --set line_extractor.min_points=2.5", &status);
  EXPECT_EQ(status, 2) << bad;
  EXPECT_NE(bad.find("whole number"), std::string::npos) << bad;
  bad = reconstruct(bag_ + " -o " + dir_ + "/x.ply --set lines.min_signal=12", &status);
  EXPECT_EQ(status, 2) << bad;
  EXPECT_NE(bad.find("unknown stage 'lines'"), std::string::npos) << bad;
}

TEST_F(ScanLifecycle, ABagWithoutRecordedSettingsRebuildsWithTheDefaults) {
  // As a bag recorded before the stages' settings were: the same scan without them.
  copyBagWithout(bag_, dir_ + "/old.bag", {"/line_extractor_settings", "/triangulator_settings"});
  int status = 0;
  const std::string out = reconstruct(dir_ + "/old.bag -o " + dir_ + "/old.ply", &status);
  ASSERT_EQ(status, 0) << out;
  EXPECT_NE(out.find("holds no /line_extractor_settings (it was recorded before the stages' "
                     "settings were): the defaults are used"),
            std::string::npos)
      << out;
  // The default threshold (25) is not the scan's (30): the cloud differs, and says why.
  EXPECT_FALSE(fileBytes(dir_ + "/old.ply") == fileBytes(dir_ + "/live.ply"));

  // A bag from before builds were recorded: the accumulator's settings as they were written then,
  // with no standstill_deg (every frame was kept).
  copyBagWithout(bag_, dir_ + "/older.bag",
                 {"/line_extractor_settings", "/triangulator_settings", "/scan_settings"});
  {
    rosbag::Bag older(dir_ + "/older.bag", rosbag::bagmode::Append);
    std_msgs::String text;
    text.data = "# scanner accumulator settings (reconstruct_bag reads them back)\n"
                "revolutions: 0.10000000000000001\nvoxel_m: 0\nencoder_latency_s: 0.002\n"
                "encoder_smoothing_s: 0.040000000000000001\nencoder_max_gap_s: 0.050000000000000003\n"
                "joint_name: \"scanner_joint\"\n";
    older.write("/scan_settings", ros::Time(1.0), text);
  }
  const std::string older =
      reconstruct(dir_ + "/older.bag -o " + dir_ + "/older.ply", &status);
  ASSERT_EQ(status, 0) << older;
  EXPECT_NE(older.find("accumulator settings: as recorded in " + dir_ +
                       "/older.bag (/scan_settings) by an unrecorded build"),
            std::string::npos)
      << older;
  // Every frame at a standstill kept. Whether the scan began with any depends on when the joint
  // started against the camera, so the count is taken from the rebuild that left them out.
  const int still = countBefore(out, " at a standstill");
  ASSERT_GE(still, 0) << out;
  EXPECT_NE(older.find(", 0 at a standstill"), std::string::npos) << older;
  if (still > 0) {
    EXPECT_GT(loadPly(dir_ + "/older.ply").size(), loadPly(dir_ + "/old.ply").size()) << older;
  } else {
    EXPECT_EQ(loadPly(dir_ + "/older.ply").size(), loadPly(dir_ + "/old.ply").size()) << older;
  }
}

TEST_F(ScanLifecycle, ADamagedBagKeepsWhatCameBeforeTheDamage) {
  const std::string bytes = fileBytes(bag_);
  const size_t full = loadPly(dir_ + "/live.ply").size();
  // Bytes overwritten two thirds of the way in: a chunk that no longer decompresses.
  std::string damaged = bytes;
  for (size_t i = damaged.size() * 2 / 3; i < damaged.size() * 2 / 3 + 4096; ++i) damaged[i] = 'x';
  std::ofstream(dir_ + "/damaged.bag", std::ios::binary) << damaged;
  int status = 0;
  std::string out = reconstruct(dir_ + "/damaged.bag -o " + dir_ + "/damaged.ply", &status);
  EXPECT_EQ(status, 1) << out;
  EXPECT_NE(out.find("damaged in chunk"), std::string::npos) << out;
  const size_t kept = loadPly(dir_ + "/damaged.ply").size();
  EXPECT_GT(kept, full / 3) << out;
  EXPECT_LT(kept, full) << out;

  // Cut off (the recorder killed): no index. Read as far as it goes, nothing written beside it.
  std::ofstream(dir_ + "/cut.bag", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  out = reconstruct(dir_ + "/cut.bag -o " + dir_ + "/cut.ply", &status);
  EXPECT_EQ(status, 1) << out;
  EXPECT_NE(out.find("cut off"), std::string::npos) << out;
  ASSERT_TRUE(exists(dir_ + "/cut.ply")) << out;
  const size_t cut = loadPly(dir_ + "/cut.ply").size();
  EXPECT_GT(cut, 0u) << out;
  EXPECT_LT(cut, full) << out;

  // Not a bag at all.
  std::ofstream(dir_ + "/not.bag") << "hello";
  out = reconstruct(dir_ + "/not.bag -o " + dir_ + "/not.ply", &status);
  EXPECT_EQ(status, 2) << out;
  EXPECT_NE(out.find("not.bag"), std::string::npos) << out;
}

TEST_F(ScanLifecycle, MissingTopicsAndAMismatchedCalibrationAreNamed) {
  // Without the encoder.
  copyBagWithout(bag_, dir_ + "/no_joints.bag", {"/joint_states"});
  int status = 0;
  std::string out = reconstruct(dir_ + "/no_joints.bag -o " + dir_ + "/x.ply", &status);
  EXPECT_EQ(status, 2) << out;
  EXPECT_NE(out.find("/joint_states"), std::string::npos) << out;

  // A calibration that lacks laser 1.
  Calibration one = loadCalibrationSource("bag:" + bag_);
  one.lasers.resize(1);
  saveCalibration(one, dir_ + "/one_laser.yaml");
  out = reconstruct(bag_ + " -o " + dir_ + "/one.ply --calibration " + dir_ + "/one_laser.yaml",
                    &status);
  EXPECT_EQ(status, 1) << out;
  EXPECT_NE(out.find("laser 1"), std::string::npos) << out;
  EXPECT_TRUE(exists(dir_ + "/one.ply"));

  // A calibration for another image size.
  Calibration small = loadCalibrationSource("bag:" + bag_);
  small.camera.width = 640;
  small.camera.height = 480;
  small.camera.cx = 319.5;
  small.camera.cy = 239.5;
  saveCalibration(small, dir_ + "/small.yaml");
  out = reconstruct(bag_ + " -o " + dir_ + "/small.ply --calibration " + dir_ + "/small.yaml",
                    &status);
  EXPECT_EQ(status, 1) << out;
  EXPECT_NE(out.find("1920x1200"), std::string::npos) << out;
}

// A nodelet that refuses to start ends the scan, saying why, and its manager survives it.
TEST_F(ScanLifecycle, ANodeletThatRefusesToStartEndsTheScanSayingWhy) {
  const std::string out =
      launch("rotate_scan.launch rviz:=false rig:=no/such_rig.yaml output:=" + dir_ + "/never.ply");
  EXPECT_NE(out.find("scanner_sim: no/such_rig.yaml: cannot open the rig file; check the path"),
            std::string::npos)
      << out.substr(out.size() > 3000 ? out.size() - 3000 : 0);
  EXPECT_EQ(out.find("scanner_manager-1] process has died"), std::string::npos) << out;
  EXPECT_NE(out.find("all processes on machine have died"), std::string::npos)
      << out.substr(out.size() > 3000 ? out.size() - 3000 : 0);
  // The accumulator still saves what it had on the way out: nothing.
  if (exists(dir_ + "/never.ply")) {
    EXPECT_EQ(loadPly(dir_ + "/never.ply").size(), 0u);
  }
}

// A recording that cannot be made stops the scan before it starts, saying why.
TEST_F(ScanLifecycle, ARecordingThatCannotBeMadeStopsTheScan) {
  const std::string out = launch("rotate_scan.launch rviz:=false record:=/proc/scanner/scan.bag "
                                 "output:=" + dir_ + "/unrecorded.ply");
  EXPECT_NE(out.find("recorder: cannot make the folder '/proc/scanner' for the bag"),
            std::string::npos)
      << out.substr(out.size() > 3000 ? out.size() - 3000 : 0);
  EXPECT_NE(out.find("ended early by recorder"), std::string::npos)
      << out.substr(out.size() > 3000 ? out.size() - 3000 : 0);
  EXPECT_NE(out.find("all processes on machine have died"), std::string::npos);
}

// With no master running, roslaunch starts its own, as `roslaunch scanner rotate_scan.launch`
// does on a fresh machine (the README's main job): its core would keep it waiting after the
// nodes, so the scan's end tells it to stop too.
TEST(ScanOwnMaster, ALaunchThatStartsItsOwnMasterEndsToo) {
  const std::string dir = test_support::freshFolder("scanner_own_master");
  const std::string port = std::to_string(test_support::freePort());
  const TimedRun r = test_support::runTimed(
      "ROS_MASTER_URI=http://localhost:" + port + " timeout 200 stdbuf -oL -eL roslaunch -p " +
      port + " scanner rotate_scan.launch rviz:=false revolutions:=0.02 output:=" + dir +
      "/own.ply");
  EXPECT_EQ(r.status, 0) << r.tail();
  for (const char* bad : {"[ERROR]", "[FATAL]", "escalating", "SIGKILL", "REQUIRED process",
                          "has died", "Shutdown errors"}) {
    EXPECT_EQ(r.timeOf(bad), -1.0) << bad << "\n" << r.tail();
  }
  EXPECT_GE(r.timeOf("lasers disarmed"), 0.0) << r.tail();
  EXPECT_GE(r.timeOf("shutting down processing monitor"), 0.0) << r.tail();
  EXPECT_GT(loadPly(dir + "/own.ply").size(), 1000u);
  test_support::removeUnlessFailed(dir, HasFailure());
}

// The paths a scan may end by, with the simulator slowed on purpose (each frame at least
// sim_min_frame_wall_s of the wall clock, simulated time standing still meanwhile, as on a loaded
// machine rendering the coded projector's 54 sheets): none may crash a node or need roslaunch's
// escalation.
class SlowScan : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = test_support::freshFolder("scanner_slow_scan");
    const int port = test_support::freePort();
    env_ = "ROS_MASTER_URI=http://localhost:" + std::to_string(port) + " ";
    master_ = new test_support::Background(env_ + "roscore -p " + std::to_string(port) + " >" +
                                           dir_ + "/roscore.log 2>&1");
    std::string out;
    for (int i = 0; i < 100 && run(env_ + "rosparam list", &out) != 0; ++i) {
      ros::WallDuration(0.2).sleep();
    }
  }
  static void TearDownTestSuite() {
    delete master_;
    master_ = nullptr;
    test_support::removeUnlessFailed(dir_, suiteFailed());
  }
  static std::string dir_, env_;
  static test_support::Background* master_;
};
std::string SlowScan::dir_, SlowScan::env_;
test_support::Background* SlowScan::master_ = nullptr;

// Frames 1.5 s of the wall clock apart, an idle timeout of 1 s: the scan waits for the simulator
// (simulated time stands still while it renders) and completes.
TEST_F(SlowScan, ASlowSimulatorIsWaitedForAndTheScanCompletes) {
  const TimedRun r = test_support::runTimed(
      env_ + "timeout 200 stdbuf -oL -eL roslaunch scanner rotate_scan.launch rviz:=false "
             "sim_min_frame_wall_s:=1.5 idle_timeout_s:=1 frame_rate_hz:=5 revolutions:=0.005 "
             "output:=" + dir_ + "/slow.ply");
  expectCleanEnd(r, "a slow scan");
  EXPECT_GE(r.timeOf("accumulator: scan complete"), 0.0) << r.tail();
  EXPECT_EQ(r.timeOf("(idle_timeout_s); the scan ends"), -1.0) << r.tail();
  EXPECT_GE(r.timeOf("simulated time stands still"), 0.0) << r.tail();
  EXPECT_GT(loadPly(dir_ + "/slow.ply").size(), 1000u);
}

// Ctrl-C while the simulator renders: every node stops at once (the frame being rendered is
// given up), and the cloud keeps what the scan had.
TEST_F(SlowScan, CtrlCWhileRenderingEndsPromptlyAndKeepsTheCloud) {
  const std::string log = dir_ + "/interrupted.log";
  test_support::Background launch(
      env_ + "exec stdbuf -oL -eL roslaunch scanner rotate_scan.launch rviz:=false "
             "frame_rate_hz:=5 sim_min_frame_wall_s:=2 output:=" + dir_ + "/interrupted.ply >" +
      log + " 2>&1");
  // A few 2 s frames after the trigger starts and the joint turns (a loaded machine can take
  // seconds to bring the joint up, and frames before it are left out), then in the middle of one.
  bool triggering = false;
  for (int i = 0; i < 600 && !triggering; ++i) {
    ros::WallDuration(0.1).sleep();
    const std::string text = fileBytes(log);
    triggering = text.find("trigger_sync: triggering at") != std::string::npos &&
                 text.find("joint_driver: sweeping") != std::string::npos;
  }
  ASSERT_TRUE(triggering) << fileBytes(log);
  ros::WallDuration(9.0).sleep();
  const auto t0 = std::chrono::steady_clock::now();
  const int status = launch.stop(30.0);
  const double stop_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::string out = fileBytes(log);
  std::printf("rotate_scan.launch: stopped %.2f s after Ctrl-C\n", stop_s);
  // On a failure: the tail, and every line of the accumulator and of a node's end (a CI log
  // keeps only the end of a failure's text).
  std::string said;
  for (size_t at = 0, end; at < out.size(); at = end + 1) {
    end = std::min(out.find('\n', at), out.size());
    const std::string line = out.substr(at, end - at);
    for (const char* what : {"accumulator:", "escalating", "SIGKILL", "has died", "ERROR", "FATAL"}) {
      if (line.find(what) != std::string::npos) {
        said += line + "\n";
        break;
      }
    }
  }
  const std::string why = "stopped " + std::to_string(stop_s) + " s after Ctrl-C, exit status " +
                          std::to_string(status) + "; the log's end:\n" +
                          out.substr(out.size() > 3000 ? out.size() - 3000 : 0) +
                          "\nits lines of the accumulator and of failures:\n" + said;
  EXPECT_EQ(status, 0) << why;
  EXPECT_LT(stop_s, 10.0) << why;
  for (const char* bad : {"escalating", "SIGKILL", "has died", "[ERROR]", "[FATAL]"}) {
    EXPECT_EQ(out.find(bad), std::string::npos) << bad << "\n" << why;
  }
  EXPECT_NE(out.find("saving what it has"), std::string::npos) << why;
  EXPECT_GT(loadPly(dir_ + "/interrupted.ply").size(), 0u) << why;
}

// A real timeout: the trigger stopped while the simulator runs on, so no frame comes for the
// idle timeout (in simulated time): the scan ends incomplete, and every node stops cleanly.
TEST_F(SlowScan, AnIdleTimeoutEndsTheScanCleanly) {
  const std::string log = dir_ + "/idle.log";
  test_support::Background launch(
      env_ + "exec stdbuf -oL -eL roslaunch scanner rotate_scan.launch rviz:=false "
             "idle_timeout_s:=1 output:=" + dir_ + "/idle.ply >" + log + " 2>&1");
  bool placed = false;
  for (int i = 0; i < 600 && !placed; ++i) {
    ros::WallDuration(0.1).sleep();
    placed = fileBytes(log).find("points from") != std::string::npos;
  }
  ASSERT_TRUE(placed) << fileBytes(log);
  std::string out;
  EXPECT_EQ(run(env_ + "rosservice call /trigger_sync/stop", &out), 0) << out;
  bool ended = false;
  for (int i = 0; i < 600 && !ended; ++i) {
    ros::WallDuration(0.1).sleep();
    ended = fileBytes(log).find("all processes on machine have died") != std::string::npos;
  }
  const int status = launch.stop(30.0);
  out = fileBytes(log);
  const std::string tail = out.substr(out.size() > 4000 ? out.size() - 4000 : 0);
  EXPECT_TRUE(ended) << tail;
  EXPECT_EQ(status, 0) << tail;
  EXPECT_NE(out.find("no frame for 1 s (idle_timeout_s); the scan ends incomplete"),
            std::string::npos)
      << tail;
  for (const char* bad : {"escalating", "SIGKILL", "has died", "[ERROR]", "[FATAL]"}) {
    EXPECT_EQ(out.find(bad), std::string::npos) << bad << "\n" << tail;
  }
  EXPECT_GT(loadPly(dir_ + "/idle.ply").size(), 0u);
}

}  // namespace
}  // namespace scanner
