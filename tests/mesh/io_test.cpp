#include "mesh/io.h"

#include "mesh/clean.h"
#include "mesh/error.h"
#include "support/shapes.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace cleftplate {
namespace {

Mesh sample_mesh() {
  Mesh mesh = testing::icosphere(12.5, 2, {1.25, -3.5, 40.0});
  std::vector<double> region(mesh.num_vertices()), weight(mesh.num_vertices());
  for (int i = 0; i < mesh.num_vertices(); ++i) {
    region[i] = i % 6;
    weight[i] = 0.25 * i;
  }
  mesh.set_property("region", PropertyType::Int32, region);
  mesh.set_property("weight", PropertyType::Float64, weight);
  return mesh;
}

void expect_same_geometry(const Mesh& a, const Mesh& b, double tolerance) {
  ASSERT_EQ(a.num_vertices(), b.num_vertices());
  ASSERT_EQ(a.num_triangles(), b.num_triangles());
  EXPECT_LE((a.vertices - b.vertices).cwiseAbs().maxCoeff(), tolerance);
  EXPECT_EQ(a.triangles, b.triangles);
}

TEST(MeshIo, PlyRoundTripKeepsPropertiesAsciiAndBinary) {
  const Mesh mesh = sample_mesh();
  for (bool binary : {false, true}) {
    const std::string bytes = serialize_mesh(mesh, MeshFormat::Ply, {binary});
    const Mesh back = parse_mesh(bytes, MeshFormat::Ply);
    expect_same_geometry(mesh, back, 0.0);
    ASSERT_EQ(back.properties.size(), 2u);
    EXPECT_EQ(back.property("region")->type, PropertyType::Int32);
    EXPECT_EQ(back.property("region")->values, mesh.property("region")->values);
    EXPECT_EQ(back.property("weight")->values, mesh.property("weight")->values);
  }
}

TEST(MeshIo, PlyBigEndianIsRead) {
  // Two triangles, float coordinates and an int property, written big endian by hand.
  std::string bytes =
      "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\nproperty int label\nelement face 2\nproperty list uchar uint vertex_indices\nend_header\n";
  auto put_be = [&](auto value) {
    char raw[sizeof(value)];
    std::memcpy(raw, &value, sizeof(value));
    std::reverse(raw, raw + sizeof(value));
    bytes.append(raw, sizeof(value));
  };
  const float xyz[4][3] = {{0, 0, 0}, {10, 0, 0}, {10, 10, 0}, {0, 10, 0.5f}};
  for (int i = 0; i < 4; ++i) {
    for (float c : xyz[i]) put_be(c);
    put_be(std::int32_t(7 + i));
  }
  for (auto face : {std::array<std::uint32_t, 3>{0, 1, 2}, std::array<std::uint32_t, 3>{0, 2, 3}}) {
    bytes.push_back(3);
    for (auto index : face) put_be(index);
  }
  const Mesh mesh = parse_mesh(bytes, MeshFormat::Ply);
  ASSERT_EQ(mesh.num_vertices(), 4);
  ASSERT_EQ(mesh.num_triangles(), 2);
  EXPECT_DOUBLE_EQ(mesh.vertices(3, 2), 0.5);
  EXPECT_DOUBLE_EQ(mesh.vertices(2, 0), 10.0);
  EXPECT_EQ(mesh.property("label")->values, (std::vector<double>{7, 8, 9, 10}));
  EXPECT_EQ(mesh.triangles(1, 2), 3);
}

TEST(MeshIo, StlRoundTripAsciiAndBinaryMergesCorners) {
  const Mesh mesh = testing::icosphere(20.0, 2);
  for (bool binary : {false, true}) {
    const std::string bytes = serialize_mesh(mesh, MeshFormat::Stl, {binary});
    Mesh back = parse_mesh(bytes, MeshFormat::Stl);
    EXPECT_EQ(back.num_vertices(), 3 * mesh.num_triangles());  // a soup before merging
    merge_duplicate_vertices(back);
    ASSERT_EQ(back.num_vertices(), mesh.num_vertices());
    ASSERT_EQ(back.num_triangles(), mesh.num_triangles());
    // Corner positions agree triangle by triangle (float precision for binary).
    double worst = 0;
    for (int t = 0; t < mesh.num_triangles(); ++t)
      for (int k = 0; k < 3; ++k)
        worst = std::max(worst, (mesh.vertex(mesh.triangles(t, k)) - back.vertex(back.triangles(t, k))).norm());
    EXPECT_LT(worst, binary ? 1e-5 : 1e-12);
  }
}

TEST(MeshIo, BinaryStlBeginningWithSolidIsReadAsBinary) {
  std::string bytes = serialize_mesh(testing::box({0, 0, 0}, {20, 30, 10}), MeshFormat::Stl, {true});
  std::memcpy(bytes.data(), "solid box exported by a CAD tool", 32);
  const Mesh mesh = parse_mesh(bytes, MeshFormat::Stl);
  EXPECT_EQ(mesh.num_triangles(), 12);
}

TEST(MeshIo, ObjTriangulatesPolygonsAndResolvesNegativeIndices) {
  const std::string text =
      "# a quad and a triangle\nv 0 0 0\nv 10 0 0\nv 10 10 0\nv 0 10 0\nvt 0 0\nvn 0 0 1\n"
      "f 1/1/1 2/1/1 3/1/1 4/1/1\nv 5 5 8\nf -1 -4 -3\n";
  const Mesh mesh = parse_mesh(text, MeshFormat::Obj);
  ASSERT_EQ(mesh.num_vertices(), 5);
  ASSERT_EQ(mesh.num_triangles(), 3);
  EXPECT_EQ(mesh.triangles.row(2), Eigen::RowVector3i(4, 1, 2));
  const Mesh sphere = testing::icosphere(10, 1);
  expect_same_geometry(sphere, parse_mesh(serialize_mesh(sphere, MeshFormat::Obj), MeshFormat::Obj), 0.0);
}

TEST(MeshIo, OffRoundTripAndPolygons) {
  const Mesh sphere = testing::icosphere(10, 1);
  expect_same_geometry(sphere, parse_mesh(serialize_mesh(sphere, MeshFormat::Off), MeshFormat::Off), 0.0);
  const Mesh quad = parse_mesh("OFF\n# comment\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3 255 0 0\n", MeshFormat::Off);
  EXPECT_EQ(quad.num_triangles(), 2);
}

TEST(MeshIo, WriteIsAtomicAndReadBackFromDisk) {
  const auto dir = std::filesystem::temp_directory_path() / "cleftplate_io_test";
  std::filesystem::create_directories(dir);
  const Mesh mesh = sample_mesh();
  for (const char* name : {"m.stl", "m.ply", "m.obj", "m.off"}) {
    const std::string path = (dir / name).string();
    write_mesh(mesh, path);
    EXPECT_FALSE(std::filesystem::exists(path + ".partial"));
    const Mesh back = read_mesh(path);
    EXPECT_EQ(back.num_vertices(), mesh.num_vertices()) << name;
    EXPECT_EQ(back.num_triangles(), mesh.num_triangles()) << name;
  }
  EXPECT_THROW(write_mesh(mesh, (dir / "missing-folder" / "m.stl").string()), InputError);
  std::filesystem::remove_all(dir);
}

TEST(MeshIo, BadInputsThrowInputError) {
  const std::string box = serialize_mesh(testing::box({0, 0, 0}, {20, 20, 20}), MeshFormat::Stl, {true});
  EXPECT_THROW(parse_mesh("", MeshFormat::Stl), InputError);
  EXPECT_THROW(parse_mesh(box.substr(0, box.size() - 7), MeshFormat::Stl), InputError);  // truncated
  EXPECT_THROW(parse_mesh("random words, not a mesh", MeshFormat::Stl), InputError);
  EXPECT_THROW(parse_mesh("solid x\nendsolid x\n", MeshFormat::Stl), InputError);  // no triangles
  EXPECT_THROW(parse_mesh("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", MeshFormat::Obj), InputError);
  EXPECT_THROW(parse_mesh("v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", MeshFormat::Obj), InputError);
  EXPECT_THROW(parse_mesh("v 0 0 inf\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", MeshFormat::Obj), InputError);
  EXPECT_THROW(parse_mesh("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", MeshFormat::Off), InputError);
  // A header that announces a billion vertices must not allocate for them.
  EXPECT_THROW(parse_mesh("ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\nproperty float x\n"
                          "property float y\nproperty float z\nend_header\n",
                          MeshFormat::Ply),
               InputError);
  EXPECT_THROW(parse_mesh("OFF\n1000000000 1000000000 0\n", MeshFormat::Off), InputError);
  EXPECT_THROW(read_mesh("/nonexistent/scan.stl"), InputError);
  EXPECT_THROW(format_from_path("scan.xyz"), InputError);
}

}  // namespace
}  // namespace cleftplate
