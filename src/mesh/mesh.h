#pragma once
// The one mesh type of cleftplate: an indexed triangle mesh with optional per-vertex properties.
#include <Eigen/Dense>

#include <string>
#include <vector>

namespace cleftplate {

using Vertices = Eigen::Matrix<double, Eigen::Dynamic, 3>;
using Triangles = Eigen::Matrix<int, Eigen::Dynamic, 3>;

/// Storage type of a per-vertex property as it appears in a file (PLY names). Values are held as
/// double in memory, which represents every 32-bit integer and float exactly.
enum class PropertyType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

/// A named scalar per vertex, such as a region label or a confidence.
struct VertexProperty {
  std::string name;
  PropertyType type = PropertyType::Float32;
  std::vector<double> values;  // one per vertex
};

/// Triangle mesh. Triangles index rows of `vertices`; orientation is counter-clockwise seen from
/// outside (the side the normal points to).
struct Mesh {
  Vertices vertices;    // n × 3, millimetres
  Triangles triangles;  // m × 3, 0-based vertex indices
  std::vector<VertexProperty> properties;

  int num_vertices() const { return static_cast<int>(vertices.rows()); }
  int num_triangles() const { return static_cast<int>(triangles.rows()); }
  Eigen::Vector3d vertex(int i) const { return vertices.row(i).transpose(); }

  /// The property with this name, or nullptr.
  const VertexProperty* property(const std::string& name) const;
  VertexProperty* property(const std::string& name);
  /// Adds or replaces a property; `values` must have one entry per vertex.
  void set_property(const std::string& name, PropertyType type, std::vector<double> values);
};

/// Axis-aligned bounding box.
struct BoundingBox {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
  Eigen::Vector3d extent() const { return max - min; }
  double diagonal() const { return extent().norm(); }
};

BoundingBox bounding_box(const Mesh& mesh);

/// Keeps only the listed vertices (in the given order) and the triangles all of whose corners are
/// kept, remapped. Properties follow their vertices.
Mesh submesh_by_vertices(const Mesh& mesh, const std::vector<int>& kept_vertices);

/// Keeps only the listed triangles and the vertices they use (in increasing original order).
/// `vertex_map_out`, if given, receives for each new vertex its original index.
Mesh submesh_by_triangles(const Mesh& mesh, const std::vector<int>& kept_triangles,
                          std::vector<int>* vertex_map_out = nullptr);

/// Applies a 4×4 rigid or similarity transform to the vertices. A reflection reverses the
/// triangle orientation so that the surface keeps facing the same side.
void transform(Mesh& mesh, const Eigen::Matrix4d& pose);

}  // namespace cleftplate
