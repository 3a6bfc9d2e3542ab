// Regenerates the built-in demo meshes under assets/demo: a closed 2 mm shell, and the same
// shell with a hole (not printable).
#include "mesh/io.h"
#include "support/shapes.h"

#include <cstdio>
#include <string>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_demo_assets OUTDIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  using namespace cleftplate;
  Mesh shell = testing::hollow_sphere(14.0, 12.0, 3);
  write_mesh(shell, dir + "/shell.stl");
  shell.triangles.conservativeResize(shell.num_triangles() - 1, 3);  // one inner triangle missing
  write_mesh(shell, dir + "/open-shell.stl");
  return 0;
}
