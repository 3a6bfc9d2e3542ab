#include "mesh/topology.h"

#include "support/shapes.h"

#include <gtest/gtest.h>

namespace cleftplate {
namespace {

TEST(Topology, ClosedSphereHasEulerCharacteristicTwo) {
  const Mesh sphere = testing::icosphere(5, 2);
  const EdgeTopology topology = edge_topology(sphere);
  EXPECT_EQ(sphere.num_vertices() - topology.num_edges() + sphere.num_triangles(), 2);
  const ManifoldReport report = manifold_report(sphere, topology);
  EXPECT_EQ(report.boundary_edges, 0);
  EXPECT_EQ(report.nonmanifold_edges, 0);
  EXPECT_EQ(report.nonmanifold_vertices, 0);
  EXPECT_EQ(report.inconsistent_edges, 0);
  EXPECT_TRUE(boundary_loops(sphere).empty());
}

TEST(Topology, GridBoundaryLoopFollowsOrientation) {
  const int n = 5;
  const Mesh grid = testing::grid(n, 2.0);
  const auto loops = boundary_loops(grid);
  ASSERT_EQ(loops.size(), 1u);
  EXPECT_EQ(static_cast<int>(loops[0].size()), 4 * n);
  // The grid faces +z; its boundary runs counter-clockwise seen from above: signed area > 0.
  double twice_area = 0;
  for (size_t i = 0; i < loops[0].size(); ++i) {
    const auto a = grid.vertex(loops[0][i]), b = grid.vertex(loops[0][(i + 1) % loops[0].size()]);
    twice_area += a.x() * b.y() - b.x() * a.y();
  }
  EXPECT_NEAR(twice_area / 2, (n * 2.0) * (n * 2.0), 1e-9);
  const auto on_boundary = boundary_vertices(grid);
  EXPECT_EQ(std::count(on_boundary.begin(), on_boundary.end(), 1), 4 * n);
}

TEST(Topology, DetectsNonManifoldEdgeAndVertex) {
  // Three triangles on one edge.
  Mesh fin;
  fin.vertices.resize(5, 3);
  fin.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1;
  fin.triangles.resize(3, 3);
  fin.triangles << 0, 1, 2, 1, 0, 3, 0, 1, 4;
  EXPECT_EQ(manifold_report(fin, edge_topology(fin)).nonmanifold_edges, 1);
  // Two cones touching at one vertex (bow tie).
  Mesh bowtie;
  bowtie.vertices.resize(5, 3);
  bowtie.vertices << 0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0;
  bowtie.triangles.resize(2, 3);
  bowtie.triangles << 0, 1, 2, 0, 3, 4;
  const ManifoldReport report = manifold_report(bowtie, edge_topology(bowtie));
  EXPECT_EQ(report.nonmanifold_vertices, 1);
  EXPECT_EQ(report.nonmanifold_edges, 0);
}

TEST(Topology, NeighboursOfGridCorner) {
  const Mesh grid = testing::grid(3, 1.0);
  const auto neighbours = vertex_neighbours(grid);
  EXPECT_EQ(neighbours[0], (std::vector<int>{1, 4, 5}));
  EXPECT_EQ(neighbours[5].size(), 6u);
}

}  // namespace
}  // namespace cleftplate
