#include "defect_meshes.h"

#include "test_common.h"

#include <utility>

namespace rve::test {
namespace {

// Appends tetrahedron (a, b, c, d) of existing vertices with outward faces.
void append_tet(Tow& t, int32_t a, int32_t b, int32_t c, int32_t d) {
  const Vec3& pa = t.vertices[a];
  const double vol = (t.vertices[b] - pa).cross(t.vertices[c] - pa).dot(t.vertices[d] - pa);
  if (vol < 0) std::swap(b, c);
  // With det[b - a, c - a, d - a] > 0 these four faces point outward.
  t.triangles.push_back({a, c, b});
  t.triangles.push_back({a, b, d});
  t.triangles.push_back({a, d, c});
  t.triangles.push_back({b, c, d});
}

}  // namespace

Tow make_tetrahedron(const Vec3& offset, const std::string& name) {
  Tow t;
  t.name = name;
  t.vertices = {offset, offset + Vec3(1, 0, 0), offset + Vec3(0, 1, 0), offset + Vec3(0, 0, 1)};
  append_tet(t, 0, 1, 2, 3);
  return t;
}

Tow make_tets_sharing_vertex() {
  Tow t;
  t.name = "bowtie";
  t.vertices = {Vec3(0, 0, 0),  Vec3(1, 0, 0),  Vec3(0, 1, 0), Vec3(0, 0, 1),
                Vec3(-1, 0, 0), Vec3(0, -1, 0), Vec3(0, 0, -1)};
  append_tet(t, 0, 1, 2, 3);
  append_tet(t, 0, 4, 5, 6);
  return t;
}

Tow make_tets_sharing_edge() {
  Tow t;
  t.name = "shared_edge";
  t.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0),  Vec3(0, 1, 0),
                Vec3(0, 0, 1), Vec3(0, -1, 0), Vec3(0, 0, -1)};
  append_tet(t, 0, 1, 2, 3);
  append_tet(t, 0, 1, 4, 5);
  return t;
}

Tow make_open_cube() {
  Tow t = make_cube(Vec3::Zero(), 1.0, "open_cube");
  t.triangles.resize(10);
  return t;
}

Tow make_cube_with_flipped_triangle(int f) {
  Tow t = make_cube(Vec3::Zero(), 1.0, "flipped_cube");
  std::swap(t.triangles[f][1], t.triangles[f][2]);
  return t;
}

Tow make_inverted_cube() {
  Tow t = make_cube(Vec3::Zero(), 1.0, "inverted_cube");
  for (Tri& f : t.triangles) std::swap(f[1], f[2]);
  return t;
}

Tow make_cube_with_duplicate(int f, bool reversed) {
  Tow t = make_cube(Vec3::Zero(), 1.0, "duplicate_cube");
  Tri d = t.triangles[f];
  if (reversed) std::swap(d[1], d[2]);
  t.triangles.push_back(d);
  return t;
}

Tow make_cube_with_collinear_sliver() {
  Tow t = make_cube(Vec3::Zero(), 1.0, "sliver_cube");
  // make_cube's triangle 4 is (0, 1, 5) (the y = 0 face).
  t.vertices.emplace_back(0.5, 0, 0);
  const Tri old = t.triangles[4];
  t.triangles[4] = {old[0], 8, old[2]};
  t.triangles.insert(t.triangles.begin() + 5, {8, old[1], old[2]});
  t.triangles.push_back({old[0], old[1], 8});
  return t;
}

}  // namespace rve::test
