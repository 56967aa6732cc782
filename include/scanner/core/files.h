// Where the scanner writes its files: clouds, bags, reports. ROS-free.
#pragma once

#include <string>

namespace scanner {

// Makes the folder that will hold `path` (and its parents), and checks that a file can be
// created there, before anything is written: a scan must not find out at its end, or lose its
// recording at its start. `what` names the file in the message ("the bag", "the cloud"). Throws
// std::runtime_error naming the folder and the reason (a file in the way, no permission, a
// read-only disk) and the fix.
void prepareOutputFile(const std::string& path, const std::string& what);

// Makes a folder and its parents; throws std::runtime_error as prepareOutputFile does.
void prepareOutputFolder(const std::string& folder, const std::string& what);

}  // namespace scanner
