// The only translation unit that instantiates CGAL's box intersection and exact triangle tests.
#include "mesh/intersections.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/box_intersection_d.h>
#include <CGAL/intersections.h>
#include <CGAL/Random.h>
#include <CGAL/algorithm.h>

#include <algorithm>
#include <mutex>

namespace cleftplate {

namespace {
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Triangle = Kernel::Triangle_3;
using Segment = Kernel::Segment_3;
using Box = CGAL::Box_intersection_d::Box_with_info_d<double, 3, int>;
}  // namespace

SelfIntersections find_self_intersections(const Mesh& mesh) {
  SelfIntersections result;
  const int m = mesh.num_triangles();
  std::vector<Point> points(mesh.num_vertices());
  for (int i = 0; i < mesh.num_vertices(); ++i) points[i] = Point(mesh.vertices(i, 0), mesh.vertices(i, 1), mesh.vertices(i, 2));
  std::vector<Box> boxes;
  boxes.reserve(static_cast<size_t>(m));
  for (int t = 0; t < m; ++t) {
    const Point& a = points[mesh.triangles(t, 0)];
    const Point& b = points[mesh.triangles(t, 1)];
    const Point& c = points[mesh.triangles(t, 2)];
    if (CGAL::collinear(a, b, c)) {
      ++result.degenerate_triangles;
      continue;
    }
    boxes.emplace_back(a.bbox() + b.bbox() + c.bbox(), t);
  }

  auto corner = [&](int t, int k) { return mesh.triangles(t, k); };
  auto intersect = [&](int f, int g) {
    // Shared corners: (index in f, index in g).
    int shared_f[3], shared_g[3], shared = 0;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        if (corner(f, i) == corner(g, j)) {
          shared_f[shared] = i;
          shared_g[shared] = j;
          ++shared;
        }
    const Triangle tf(points[corner(f, 0)], points[corner(f, 1)], points[corner(f, 2)]);
    const Triangle tg(points[corner(g, 0)], points[corner(g, 1)], points[corner(g, 2)]);
    if (shared >= 3) return true;  // the same triangle twice
    if (shared == 2) {
      const Point& p = points[corner(f, shared_f[0])];
      const Point& q = points[corner(f, shared_f[1])];
      const Point& r = points[corner(f, 3 - shared_f[0] - shared_f[1])];
      const Point& s = points[corner(g, 3 - shared_g[0] - shared_g[1])];
      // Across a shared edge, only coplanar triangles on the same side of it overlap.
      return CGAL::coplanar(p, q, r, s) && CGAL::coplanar_orientation(p, q, r, s) == CGAL::POSITIVE;
    }
    if (shared == 1) {
      const int i = shared_f[0], j = shared_g[0];
      const Segment opposite_f(points[corner(f, (i + 1) % 3)], points[corner(f, (i + 2) % 3)]);
      const Segment opposite_g(points[corner(g, (j + 1) % 3)], points[corner(g, (j + 2) % 3)]);
      return CGAL::do_intersect(tf, opposite_g) || CGAL::do_intersect(tg, opposite_f);
    }
    return CGAL::do_intersect(tf, tg);
  };

  // The boxes are split among threads; the pairs are sorted below, so the result does not
  // depend on the order in which the threads find them.
  //
  // The search moves the boxes about (it partitions and sorts them, and the parallel search copies
  // them): it moves pointers to them instead, shuffled once (with a fixed seed) so that the
  // threads' parts hold trees of about one size. Below kCutoff boxes it compares all pairs.
  constexpr std::ptrdiff_t kCutoff = 2000;
  std::vector<const Box*> handles;
  handles.reserve(boxes.size());
  for (const Box& b : boxes) handles.push_back(&b);
  CGAL::Random random(0);
  CGAL::cpp98::random_shuffle(handles.begin(), handles.end(), random);
  std::mutex found;
  CGAL::box_self_intersection_d<CGAL::Parallel_tag>(
      handles.begin(), handles.end(),
      [&](const Box* a, const Box* b) {
        if (!intersect(a->info(), b->info())) return;
        const std::lock_guard<std::mutex> lock(found);
        result.pairs.emplace_back(std::min(a->info(), b->info()), std::max(a->info(), b->info()));
      },
      kCutoff);
  std::sort(result.pairs.begin(), result.pairs.end());
  result.pairs.erase(std::unique(result.pairs.begin(), result.pairs.end()), result.pairs.end());
  return result;
}

}  // namespace cleftplate
