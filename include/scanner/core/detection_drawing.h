// Pictures of what the line extractors found, drawn one way for every place that shows them (the
// line extractor node's debug image, extract_lines --overlay, reconstruct_turntable --overlays),
// and the encoding of an image read from a file, for the tools. ROS-free.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "scanner/core/coded_decoding.h"
#include "scanner/core/line_extraction.h"

namespace scanner {

// The sensor_msgs encoding of an image decoded from a file (cv::imread: BGR order), converting
// in place what the extractors do not take: alpha is dropped (it holds no laser light), a grey
// picture stored as colour becomes mono (*note says so; may be null). Throws std::runtime_error
// naming the layout for other depths or channel counts.
std::string fileImageEncoding(cv::Mat* image, std::string* note = nullptr);

// A colour that stands out from a laser's line of that colour.
cv::Scalar inkFor(LaserColor color);

// Draws the detections on an 8-bit BGR picture (drawableImage): the searched regions faintly,
// and every polyline through its sub-pixel centres in `ink`, or for a coded projector each line
// in the colour of the sheet it was decoded as, with the sheet's index beside its top (undecoded
// lines white). `label` goes in the corner when not empty.
void drawDetections(cv::Mat* bgr, const LineDetections& detections, const cv::Scalar& ink,
                    const CodedProjector* coded = nullptr, const std::string& label = "");

}  // namespace scanner
