// A cloud from one of the formats the scanner reads into one it writes, chosen by the names'
// extensions: PLY, PCD and LAS 1.4 (las_file.h says which LAS field holds what). The scanner's
// fields (intensity, quality, laser id, time) go across where the input has them.
//   rosrun scanner convert_cloud IN.{ply,pcd,las} OUT.{ply,pcd,las}
#include <cstdio>
#include <iostream>
#include <string>

#include "scanner/core/cloud_files.h"
#include "tool_args.h"

int main(int argc, char** argv) {
  using namespace scanner;
  const tools::ToolArgs args(
      argc, argv,
      "usage: convert_cloud IN.{ply,pcd,las} OUT.{ply,pcd,las}\n"
      "  Writes the cloud IN in the format OUT's extension names (binary PLY, binary PCD or\n"
      "  LAS 1.4 point format 6 at 0.1 mm), with intensity, quality, laser id and time where IN\n"
      "  has them. Exit status 0: written; 2: IN unreadable or OUT not writable.\n",
      {}, {});
  if (args.positional().size() != 2) args.fail("give the cloud to read and the file to write");
  const std::string in = args.positional()[0], out = args.positional()[1];
  try {
    prepareCloudOutput(out, "the converted cloud");
    const std::vector<ScanPoint> points = loadCloud(in);
    saveCloud(out, points);
    std::printf("convert_cloud: %zu points from %s (%s) to %s (%s)\n", points.size(), in.c_str(),
                cloudFormatName(cloudFormatFor(in)), out.c_str(),
                cloudFormatName(cloudFormatFor(out)));
  } catch (const std::exception& e) {
    std::cerr << "convert_cloud: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
