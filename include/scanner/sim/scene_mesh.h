// A scene's surfaces as one triangle mesh, and a binary STL writer: the simulator's truth as a
// reference model (tools/scene_mesh.cpp, for compare_to_reference).
#pragma once

#include <string>

#include "scanner/sim/scene.h"

namespace scanner {
namespace sim {

// Writes a binary STL (each triangle's normal from its counter-clockwise winding). Throws
// std::runtime_error naming the file when it cannot be written.
void saveStlFile(const Mesh& mesh, const std::string& path);

// The scene's surfaces as one triangle mesh, outward (a plane: towards its normal), to serve as a
// reference model (compare_to_reference). Spheres and cylinders tessellated so that no point of
// their surface lies farther than tolerance_m from a triangle; a plane as a square plane_size_m
// on a side about the point of it nearest the scene's origin; meshes as they are. Throws
// std::invalid_argument for a target (its board is not exported) or a tolerance or size that is
// not > 0.
Mesh sceneMesh(const Scene& scene, double tolerance_m, double plane_size_m);

}  // namespace sim
}  // namespace scanner
