#include "mesh/clean.h"

#include "mesh/geometry.h"
#include "mesh/topology.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <queue>

namespace cleftplate {

namespace {

std::uint64_t mix(std::uint64_t x) {  // splitmix64's finaliser
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ull;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

/// For items 0..n−1 (those `eligible`), the first item equal to each, in index order, found by open
/// addressing in one flat table: no allocation per item, which a million-vertex STL needs.
/// first[i] == i for the first of its kind; −1 for items not eligible.
template <class Hash, class Equal, class Eligible>
std::vector<int> first_of_kind(int n, Hash hash, Equal equal, Eligible eligible) {
  size_t capacity = 16;
  while (capacity < 2 * static_cast<size_t>(n)) capacity <<= 1;
  std::vector<int> table(capacity, -1), first(static_cast<size_t>(n), -1);
  for (int i = 0; i < n; ++i) {
    if (!eligible(i)) continue;
    for (size_t h = hash(i) & (capacity - 1);; h = (h + 1) & (capacity - 1)) {
      if (table[h] < 0) {
        table[h] = first[i] = i;
        break;
      }
      if (equal(table[h], i)) {
        first[i] = table[h];
        break;
      }
    }
  }
  return first;
}

std::uint64_t position_hash(const Mesh& mesh, int v) {
  std::uint64_t h = 0;
  for (int k = 0; k < 3; ++k) {
    double c = mesh.vertices(v, k);
    if (c == 0) c = 0;  // +0 and −0 are the same position
    std::uint64_t bits;
    std::memcpy(&bits, &c, sizeof bits);
    h = mix(h ^ bits);
  }
  return h;
}


void apply_vertex_map(Mesh& mesh, const std::vector<int>& new_of_old, const std::vector<int>& old_of_new) {
  Vertices vertices(static_cast<Eigen::Index>(old_of_new.size()), 3);
  for (size_t i = 0; i < old_of_new.size(); ++i) vertices.row(i) = mesh.vertices.row(old_of_new[i]);
  mesh.vertices = std::move(vertices);
  for (int t = 0; t < mesh.num_triangles(); ++t)
    for (int k = 0; k < 3; ++k) mesh.triangles(t, k) = new_of_old[mesh.triangles(t, k)];
  for (auto& p : mesh.properties) {
    std::vector<double> values(old_of_new.size());
    for (size_t i = 0; i < old_of_new.size(); ++i) values[i] = p.values[old_of_new[i]];
    p.values = std::move(values);
  }
}

void keep_triangles(Mesh& mesh, const std::vector<char>& keep) {
  int out = 0;
  for (int t = 0; t < mesh.num_triangles(); ++t)
    if (keep[t]) mesh.triangles.row(out++) = mesh.triangles.row(t);
  mesh.triangles.conservativeResize(out, 3);
}

}  // namespace

int merge_duplicate_vertices(Mesh& mesh) {
  const int n = mesh.num_vertices();
  // Equal positions compare equal with == (so +0 and −0 too; a NaN is never merged).
  const std::vector<int> first = first_of_kind(
      n, [&](int v) { return position_hash(mesh, v); },
      [&](int a, int b) { return mesh.vertices.row(a) == mesh.vertices.row(b); }, [](int) { return true; });
  std::vector<int> new_of_old(n), old_of_new;
  old_of_new.reserve(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    if (first[i] == i) {
      new_of_old[i] = static_cast<int>(old_of_new.size());
      old_of_new.push_back(i);
    } else {
      new_of_old[i] = new_of_old[first[i]];
    }
  }
  const int merged = n - static_cast<int>(old_of_new.size());
  if (merged > 0) apply_vertex_map(mesh, new_of_old, old_of_new);
  return merged;
}

int remove_degenerate_triangles(Mesh& mesh, double min_area) {
  const Eigen::VectorXd areas = triangle_areas(mesh);
  const int m = mesh.num_triangles();
  std::vector<std::array<int, 3>> keys(static_cast<size_t>(m));
  for (int t = 0; t < m; ++t) {
    keys[t] = {mesh.triangles(t, 0), mesh.triangles(t, 1), mesh.triangles(t, 2)};
    std::sort(keys[t].begin(), keys[t].end());
  }
  // A triangle is kept unless a corner repeats, its area is too small, or an earlier triangle has
  // the same corners.
  const std::vector<int> first = first_of_kind(
      m,
      [&](int t) {
        return mix((std::uint64_t(std::uint32_t(keys[t][0])) << 32 | std::uint32_t(keys[t][1])) ^ mix(std::uint32_t(keys[t][2])));
      },
      [&](int a, int b) { return keys[a] == keys[b]; },
      [&](int t) { return keys[t][0] != keys[t][1] && keys[t][1] != keys[t][2] && areas[t] > min_area; });
  std::vector<char> keep(static_cast<size_t>(m), 0);
  int removed = 0;
  for (int t = 0; t < m; ++t) {
    keep[t] = first[t] == t;
    removed += !keep[t];
  }
  if (removed) keep_triangles(mesh, keep);
  return removed;
}

int remove_unreferenced_vertices(Mesh& mesh) {
  std::vector<char> used(mesh.num_vertices(), 0);
  for (int t = 0; t < mesh.num_triangles(); ++t)
    for (int k = 0; k < 3; ++k) used[mesh.triangles(t, k)] = 1;
  std::vector<int> new_of_old(mesh.num_vertices(), -1), old_of_new;
  for (int i = 0; i < mesh.num_vertices(); ++i)
    if (used[i]) {
      new_of_old[i] = static_cast<int>(old_of_new.size());
      old_of_new.push_back(i);
    }
  const int removed = mesh.num_vertices() - static_cast<int>(old_of_new.size());
  if (removed) apply_vertex_map(mesh, new_of_old, old_of_new);
  return removed;
}

OrientationResult orient_consistently(Mesh& mesh) {
  OrientationResult result;
  const EdgeTopology topology = edge_topology(mesh);
  const Eigen::VectorXd areas = triangle_areas(mesh);
  const int m = mesh.num_triangles();
  // flip[t]: whether t must be reversed relative to the seed of its patch; -1 = unvisited.
  std::vector<int> flip(m, -1);
  std::vector<int> patch;
  // Does triangle t traverse the edge (a,b) from a to b?
  auto forward = [&](int t, int a, int b) {
    for (int k = 0; k < 3; ++k)
      if (mesh.triangles(t, k) == a && mesh.triangles(t, (k + 1) % 3) == b) return true;
    return false;
  };
  for (int seed = 0; seed < m; ++seed) {
    if (flip[seed] >= 0) continue;
    patch.clear();
    flip[seed] = 0;
    std::queue<int> queue;
    queue.push(seed);
    while (!queue.empty()) {
      const int t = queue.front();
      queue.pop();
      patch.push_back(t);
      for (int k = 0; k < 3; ++k) {
        const int e = topology.triangle_edges[t][k];
        if (topology.edge_triangles[e].size() != 2) continue;  // boundary or non-manifold: no constraint
        const int other = topology.edge_triangles[e][0] == t ? topology.edge_triangles[e][1] : topology.edge_triangles[e][0];
        const auto [a, b] = topology.edges[e];
        // Consistent neighbours traverse a shared edge in opposite directions.
        const bool same_direction = forward(t, a, b) == forward(other, a, b);
        const int wanted = flip[t] ^ (same_direction ? 1 : 0);
        if (flip[other] < 0) {
          flip[other] = wanted;
          queue.push(other);
        } else if (flip[other] != wanted) {
          result.orientable = false;
        }
      }
    }
    double flipped_area = 0, total_area = 0;
    for (int t : patch) {
      total_area += areas[t];
      if (flip[t]) flipped_area += areas[t];
    }
    const bool invert = flipped_area > 0.5 * total_area;  // keep the majority's orientation
    for (int t : patch) {
      if (invert) flip[t] ^= 1;
      if (flip[t]) {
        std::swap(mesh.triangles(t, 1), mesh.triangles(t, 2));
        ++result.flipped;
      }
    }
  }
  return result;
}

std::vector<int> connected_components(const Mesh& mesh, int* count) {
  const int n = mesh.num_vertices();
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  for (int t = 0; t < mesh.num_triangles(); ++t)
    for (int k = 1; k < 3; ++k) {
      const int a = find(mesh.triangles(t, 0)), b = find(mesh.triangles(t, k));
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  std::vector<int> label_of_root(n, -1), labels(mesh.num_triangles());
  int next = 0;
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const int root = find(mesh.triangles(t, 0));
    if (label_of_root[root] < 0) label_of_root[root] = next++;
    labels[t] = label_of_root[root];
  }
  if (count) *count = next;
  return labels;
}

int remove_nonmanifold_fans(Mesh& mesh) {
  int removed = 0;
  for (int pass = 0; pass < 10; ++pass) {
    const auto incident = vertex_triangles(mesh);
    std::vector<char> keep(mesh.num_triangles(), 1);
    int removed_now = 0;
    for (int v = 0; v < mesh.num_vertices(); ++v) {
      const auto& faces = incident[v];
      if (faces.size() < 2) continue;
      // Fans: triangles at v joined through an edge at v.
      std::vector<int> fan(faces.size(), -1);
      int fans = 0;
      for (size_t seed = 0; seed < faces.size(); ++seed) {
        if (fan[seed] >= 0) continue;
        std::vector<size_t> stack{seed};
        fan[seed] = fans;
        while (!stack.empty()) {
          const size_t i = stack.back();
          stack.pop_back();
          for (size_t j = 0; j < faces.size(); ++j) {
            if (fan[j] >= 0) continue;
            int shared = 0;
            for (int a = 0; a < 3; ++a)
              for (int b = 0; b < 3; ++b) shared += mesh.triangles(faces[i], a) == mesh.triangles(faces[j], b);
            if (shared >= 2) {
              fan[j] = fans;
              stack.push_back(j);
            }
          }
        }
        ++fans;
      }
      if (fans < 2) continue;
      std::vector<int> size(fans, 0);
      for (int f : fan) ++size[f];
      const int largest = static_cast<int>(std::max_element(size.begin(), size.end()) - size.begin());
      for (size_t i = 0; i < faces.size(); ++i)
        if (fan[i] != largest && keep[faces[i]]) {
          keep[faces[i]] = 0;
          ++removed_now;
        }
    }
    if (!removed_now) break;
    keep_triangles(mesh, keep);
    removed += removed_now;
  }
  if (removed) remove_unreferenced_vertices(mesh);
  return removed;
}

int keep_largest_component(Mesh& mesh) {
  int count = 0;
  const auto labels = connected_components(mesh, &count);
  if (count <= 1) return 0;
  std::vector<int> size(count, 0);
  for (int l : labels) ++size[l];
  const int largest = static_cast<int>(std::max_element(size.begin(), size.end()) - size.begin());
  std::vector<char> keep(mesh.num_triangles());
  int removed = 0;
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    keep[t] = labels[t] == largest;
    removed += !keep[t];
  }
  keep_triangles(mesh, keep);
  remove_unreferenced_vertices(mesh);
  return removed;
}

void order_vertices_by_first_use(Mesh& mesh) {
  std::vector<int> new_of_old(mesh.num_vertices(), -1), old_of_new;
  old_of_new.reserve(static_cast<size_t>(mesh.num_vertices()));
  for (int t = 0; t < mesh.num_triangles(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.triangles(t, k);
      if (new_of_old[v] < 0) {
        new_of_old[v] = static_cast<int>(old_of_new.size());
        old_of_new.push_back(v);
      }
    }
  for (int v = 0; v < mesh.num_vertices(); ++v)  // unreferenced ones last
    if (new_of_old[v] < 0) {
      new_of_old[v] = static_cast<int>(old_of_new.size());
      old_of_new.push_back(v);
    }
  apply_vertex_map(mesh, new_of_old, old_of_new);
}

CleanReport clean(Mesh& mesh, const CleanOptions& options) {
  CleanReport report;
  report.merged_vertices = merge_duplicate_vertices(mesh);
  report.removed_triangles = remove_degenerate_triangles(mesh, options.min_triangle_area);
  report.removed_vertices = remove_unreferenced_vertices(mesh);
  if (options.orient) {
    const OrientationResult orientation = orient_consistently(mesh);
    report.flipped_triangles = orientation.flipped;
    report.orientable = orientation.orientable;
  }
  connected_components(mesh, &report.components);
  return report;
}

}  // namespace cleftplate
