// A simulator scene's surfaces as one triangle mesh (sim/scene.h's sceneMesh), a reference model
// for compare_to_reference: a simulated scan scored against it as scan_eval scores it.
//   rosrun scanner scene_mesh SCENE.yaml -o MESH.stl [--tolerance-mm 0.02] [--plane-size-m 20]
// Exit status 0: written; 2: bad input (a scene that does not parse, a target in it), nothing
// written.
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>

#include "scanner/sim/scene_mesh.h"
#include "tool_args.h"

namespace {

const char* kUsage =
    "usage: scene_mesh SCENE.yaml -o MESH.stl [--tolerance-mm MM] [--plane-size-m M]\n"
    "  SCENE.yaml          a simulator scene (config/scenes/*.yaml)\n"
    "  -o, --output FILE   the mesh, binary STL, in the scene's frame (scanner_base), metres;\n"
    "                      each triangle counter-clockwise seen from outside (a plane: from\n"
    "                      its normal's side)\n"
    "  --tolerance-mm MM   no point of a sphere or cylinder farther than this from a\n"
    "                      triangle (0.02)\n"
    "  --plane-size-m M    each plane as a square this wide about its point nearest the\n"
    "                      scene's origin (20)\n";

}  // namespace

int main(int argc, char** argv) {
  using namespace scanner;
  const tools::ToolArgs args(argc, argv, kUsage, {}, {"output", "tolerance-mm", "plane-size-m"},
                             {{"-o", "output"}});
  if (args.positional().size() != 1) {
    std::cerr << "scene_mesh: give one scene file\n" << kUsage;
    return 2;
  }
  const std::string output = args.get("output");
  const double tolerance = 1e-3 * args.number("tolerance-mm", 0.02, 1e-4, 100.0);
  const double plane_size = args.number("plane-size-m", 20.0, 1e-3, 1e4);
  sim::Mesh mesh;
  try {
    mesh = sim::sceneMesh(sim::loadScene(args.positional()[0]), tolerance, plane_size);
  } catch (const std::exception& e) {
    std::cerr << "scene_mesh: " << e.what() << "\n";
    return 2;
  }
  try {
    sim::saveStlFile(mesh, output);
  } catch (const std::exception& e) {
    std::cerr << "scene_mesh: " << e.what() << "\n";
    return 2;
  }
  std::printf("scene_mesh: %zu triangles of %s to %s (tolerance %.3f mm)\n", mesh.triangles.size(),
              args.positional()[0].c_str(), output.c_str(), 1e3 * tolerance);
  return 0;
}
