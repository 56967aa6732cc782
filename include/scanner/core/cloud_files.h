// The cloud files the scanner writes and reads, in the format each name's extension says: PLY
// (binary, scan_cloud.h), PCD (binary) and LAS 1.4 (las_file.h). ROS-free, PCL-free header.
#pragma once

#include <string>
#include <vector>

#include "scanner/core/scan_cloud.h"

namespace scanner {

enum class CloudFormat { kPly, kPcd, kLas };

// The format an output name asks for, by its extension (any case). Throws std::invalid_argument
// naming the path and the extensions that can be written (.ply, .pcd, .las).
CloudFormat cloudFormatFor(const std::string& path);
const char* cloudFormatName(CloudFormat format);  // "PLY", "PCD", "LAS"

// An output name checked before a scan starts, so that it never finds out at its end where it
// cannot save: its extension (cloudFormatFor) and its folder (prepareOutputFile, files.h).
void prepareCloudOutput(const std::string& path, const std::string& what);

// Writes the points in the name's format. Throws as cloudFormatFor does, or std::runtime_error
// naming the path when it cannot be written.
void saveCloud(const std::string& path, const std::vector<ScanPoint>& points);

// Reads a PLY, PCD or LAS cloud with the scanner's fields where the file has them (any other
// PLY, PCD or LAS: x y z, and what of the rest it has). Throws std::runtime_error naming the path
// and the problem.
std::vector<ScanPoint> loadCloud(const std::string& path);

// A PCD file's points with the fields of ScanPoint it has (PCL's reader, pcd_reading.cpp).
std::vector<ScanPoint> loadPcdScanPoints(const std::string& path);

}  // namespace scanner
