#include "parallel/serialize.h"

#include <exception>
#include <new>
#include <optional>
#include <stdexcept>

namespace rve::parallel {

namespace {

// Structs copied as raw bytes must have no padding (padding bytes would be
// uninitialised in the message; the values would still round-trip).
static_assert(sizeof(CurveSegment) == 4 * sizeof(int32_t));
static_assert(sizeof(Tri) == 3 * sizeof(int32_t));

void write_simplex(ByteWriter& w, const Simplex& s) {
  w.pod(s.dim);
  w.pod(s.a);
  w.pod(s.b);
}

Simplex read_simplex(ByteReader& r) {
  Simplex s;
  s.dim = r.pod<int8_t>();
  s.a = r.pod<int32_t>();
  s.b = r.pod<int32_t>();
  return s;
}

void write_box(ByteWriter& w, const Box3& b) {
  for (int i = 0; i < 3; ++i) w.pod(b.min[i]);
  for (int i = 0; i < 3; ++i) w.pod(b.max[i]);
}

Box3 read_box(ByteReader& r) {
  Box3 b;
  for (int i = 0; i < 3; ++i) b.min[i] = r.pod<double>();
  for (int i = 0; i < 3; ++i) b.max[i] = r.pod<double>();
  return b;
}

void write_curve(ByteWriter& w, const Curve& c) {
  w.pods(c.points);
  w.pods(c.segments);
  w.pod(static_cast<int8_t>(c.closed));
  w.str(c.open_reason);
  w.pod(c.length);
  write_box(w, c.box);
  w.pods(c.crossed_a);
  w.pods(c.crossed_b);
}

Curve read_curve(ByteReader& r) {
  Curve c;
  r.pods(c.points);
  r.pods(c.segments);
  c.closed = r.pod<int8_t>() != 0;
  c.open_reason = r.str();
  c.length = r.pod<double>();
  c.box = read_box(r);
  r.pods(c.crossed_a);
  r.pods(c.crossed_b);
  return c;
}

template <class T>
void write_optional(ByteWriter& w, const std::optional<T>& v) {
  w.pod(static_cast<int8_t>(v.has_value()));
  if (v) w.pod(*v);
}

template <class T>
std::optional<T> read_optional(ByteReader& r) {
  if (r.pod<int8_t>() == 0) return std::nullopt;
  return r.pod<T>();
}

}  // namespace

void ByteWriter::append(const void* p, size_t n) {
  if (n == 0) return;
  const char* c = static_cast<const char*>(p);
  bytes_.insert(bytes_.end(), c, c + n);  // (no zero fill before the copy, unlike resize)
}

void ByteWriter::str(const std::string& s) {
  pod(static_cast<uint64_t>(s.size()));
  append(s.data(), s.size());
}

void ByteWriter::vec3s(const std::vector<Vec3>& v) {
  pod(static_cast<uint64_t>(v.size()));
  const size_t at = bytes_.size();
  bytes_.resize(at + v.size() * 3 * sizeof(double));
  char* out = bytes_.data() + at;
  for (const Vec3& p : v) {
    std::memcpy(out, p.data(), 3 * sizeof(double));
    out += 3 * sizeof(double);
  }
}

uint64_t ByteReader::count(size_t element_size) {
  const uint64_t n = pod<uint64_t>();
  const auto left = static_cast<uint64_t>(end_ - p_);
  if (element_size > 0 && n > left / element_size) {
    throw Error("truncated message: a count of " + std::to_string(n) + " with " +
                std::to_string(left) + " bytes left");
  }
  return n;
}

void ByteReader::take(void* out, size_t n) {
  if (n > static_cast<size_t>(end_ - p_)) throw Error("truncated message");
  if (n > 0) std::memcpy(out, p_, n);
  p_ += n;
}

std::string ByteReader::str() {
  const uint64_t n = count(1);
  std::string s(p_, p_ + n);
  p_ += n;
  return s;
}

void ByteReader::vec3s(std::vector<Vec3>& v) {
  const uint64_t n = count(3 * sizeof(double));
  v.resize(n);
  for (Vec3& p : v) {
    double d[3];
    take(d, sizeof(d));
    p = Vec3(d[0], d[1], d[2]);
  }
}

void write_pair_curves(ByteWriter& w, const PairCurves& p) {
  w.pod(p.tow_a);
  w.pod(p.tow_b);
  w.pod(static_cast<uint64_t>(p.points.size()));
  for (const SymPoint& s : p.points) write_simplex(w, s.on_a), write_simplex(w, s.on_b);
  w.vec3s(p.positions);
  w.pods(p.segments);
  w.pod(static_cast<uint64_t>(p.curves.size()));
  for (const Curve& c : p.curves) write_curve(w, c);
  w.pod(p.contacts);
  w.pod(p.point_contacts);
  w.pod(p.degenerate);
  w.pod(p.touching_edge_segments);
  w.pod(static_cast<int32_t>(p.status));
  w.pods(p.crossed_a);
  w.pods(p.crossed_b);
  w.pod(p.max_depth);
}

PairCurves read_pair_curves(ByteReader& r) {
  PairCurves p;
  p.tow_a = r.pod<int32_t>();
  p.tow_b = r.pod<int32_t>();
  p.points.resize(r.count(2 * 9));
  for (SymPoint& s : p.points) s.on_a = read_simplex(r), s.on_b = read_simplex(r);
  r.vec3s(p.positions);
  r.pods(p.segments);
  p.curves.resize(r.count(1));
  for (Curve& c : p.curves) c = read_curve(r);
  p.contacts = r.pod<int64_t>();
  p.point_contacts = r.pod<int64_t>();
  p.degenerate = r.pod<int64_t>();
  p.touching_edge_segments = r.pod<int64_t>();
  p.status = static_cast<PairStatus>(r.pod<int32_t>());
  r.pods(p.crossed_a);
  r.pods(p.crossed_b);
  p.max_depth = r.pod<double>();
  return p;
}

void write_self_intersection(ByteWriter& w, const SelfIntersection& s) {
  w.pod(s.tow);
  w.pod(s.triangle_pairs);
  w.pod(static_cast<uint64_t>(s.examples.size()));
  for (const auto& [a, b] : s.examples) w.pod(a), w.pod(b);
  w.pod(s.contact_pairs);
}

SelfIntersection read_self_intersection(ByteReader& r) {
  SelfIntersection s;
  s.tow = r.pod<int32_t>();
  s.triangle_pairs = r.pod<int64_t>();
  s.examples.resize(r.count(2 * sizeof(int32_t)));
  for (auto& [a, b] : s.examples) a = r.pod<int32_t>(), b = r.pod<int32_t>();
  s.contact_pairs = r.pod<int64_t>();
  return s;
}

void write_tow(ByteWriter& w, const Tow& t) {
  w.str(t.name);
  w.vec3s(t.vertices);
  w.pods(t.triangles);
}

Tow read_tow(ByteReader& r) {
  Tow t;
  t.name = r.str();
  r.vec3s(t.vertices);
  r.pods(t.triangles);
  return t;
}

void write_improve_result(ByteWriter& w, const ImproveResult& x) {
  write_tow(w, x.mesh);
  w.pods(x.parent_triangle);
  w.pods(x.vertex_map);
  w.pods(x.source_vertex);
  w.pods(x.changed);
  w.pod(x.stats);
}

ImproveResult read_improve_result(ByteReader& r) {
  ImproveResult x;
  x.mesh = read_tow(r);
  r.pods(x.parent_triangle);
  r.pods(x.vertex_map);
  r.pods(x.source_vertex);
  r.pods(x.changed);
  x.stats = r.pod<ImproveStats>();
  return x;
}

namespace {

// Every field of a TowEmbedding but the mesh and its parents: shared by the
// whole form and the delta forms below.
void write_embedding_fields(ByteWriter& w, const TowEmbedding& e) {
  const TowRepair& t = e.repair;
  w.pod(e.tow);
  w.pod(static_cast<int32_t>(t.status));
  w.str(t.message);
  w.pod(t.points);
  w.pod(t.segments);
  w.pod(t.inserted_vertices);
  w.pod(t.crossing_vertices);
  w.pod(t.retriangulated_triangles);
  w.pod(t.min_angle_deg);
  w.pod(t.max_aspect_ratio);
  w.pods(e.point_vertex);
  w.pods(e.segment_chain_offsets);
  w.pods(e.segment_chain_vertices);
}

void read_embedding_fields(ByteReader& r, TowEmbedding& e) {
  TowRepair& t = e.repair;
  e.tow = r.pod<int32_t>();
  t.status = static_cast<TowRepairStatus>(r.pod<int32_t>());
  t.message = r.str();
  t.points = r.pod<int64_t>();
  t.segments = r.pod<int64_t>();
  t.inserted_vertices = r.pod<int64_t>();
  t.crossing_vertices = r.pod<int64_t>();
  t.retriangulated_triangles = r.pod<int64_t>();
  t.min_angle_deg = r.pod<double>();
  t.max_aspect_ratio = r.pod<double>();
  r.pods(e.point_vertex);
  r.pods(e.segment_chain_offsets);
  r.pods(e.segment_chain_vertices);
}

}  // namespace

void write_tow_embedding(ByteWriter& w, const TowEmbedding& e) {
  write_embedding_fields(w, e);
  write_tow(w, e.repair.mesh);
  w.pods(e.repair.parent_triangle);
}

TowEmbedding read_tow_embedding(ByteReader& r) {
  TowEmbedding e;
  read_embedding_fields(r, e);
  e.repair.mesh = read_tow(r);
  r.pods(e.repair.parent_triangle);
  return e;
}

namespace {

enum class MeshForm : int8_t { kWhole = 0, kInput = 1, kDelta = 2 };

bool same_vertices(const std::vector<Vec3>& mesh, const std::vector<Vec3>& input) {
  return mesh.size() >= input.size() &&
         (input.empty() || std::memcmp(mesh.data(), input.data(), input.size() * sizeof(Vec3)) == 0);
}

// The number of leading untouched input triangles of a repaired mesh, or -1
// when the mesh does not have the form of core/embed.h.
int64_t untouched_prefix(const TowRepair& t, const Tow& input) {
  const int64_t fin = static_cast<int64_t>(input.triangles.size());
  const int64_t u = fin - t.retriangulated_triangles;
  if (u < 0 || u > static_cast<int64_t>(t.mesh.triangles.size()) ||
      t.parent_triangle.size() != t.mesh.triangles.size()) {
    return -1;
  }
  int32_t last = -1;
  for (int64_t i = 0; i < u; ++i) {
    const int32_t p = t.parent_triangle[i];
    if (p <= last || p >= fin || t.mesh.triangles[i] != input.triangles[p]) return -1;
    last = p;
  }
  return u;
}

}  // namespace

void write_tow_embedding_delta(ByteWriter& w, const TowEmbedding& e, const Tow& input) {
  const TowRepair& t = e.repair;
  bool is_input = t.mesh.name == input.name && t.mesh.vertices.size() == input.vertices.size() &&
                  same_vertices(t.mesh.vertices, input.vertices) && t.mesh.triangles == input.triangles &&
                  t.parent_triangle.size() == input.triangles.size();
  for (size_t f = 0; is_input && f < t.parent_triangle.size(); ++f) is_input = t.parent_triangle[f] == static_cast<int32_t>(f);
  const int64_t u = is_input || t.mesh.name != input.name || !same_vertices(t.mesh.vertices, input.vertices)
                        ? -1
                        : untouched_prefix(t, input);
  const MeshForm form = is_input ? MeshForm::kInput : u >= 0 ? MeshForm::kDelta : MeshForm::kWhole;
  w.pod(form);
  if (form == MeshForm::kWhole) {
    write_tow_embedding(w, e);
    return;
  }
  write_embedding_fields(w, e);
  if (form == MeshForm::kInput) return;
  w.vec3s(std::vector<Vec3>(t.mesh.vertices.begin() + static_cast<std::ptrdiff_t>(input.vertices.size()),
                            t.mesh.vertices.end()));
  std::vector<int32_t> replaced;  // input triangles not in the untouched prefix, ascending
  for (int64_t i = 0, f = 0; f < static_cast<int64_t>(input.triangles.size()); ++f) {
    if (i < u && t.parent_triangle[i] == f) {
      ++i;
    } else {
      replaced.push_back(static_cast<int32_t>(f));
    }
  }
  w.pods(replaced);
  w.pods(std::vector<Tri>(t.mesh.triangles.begin() + u, t.mesh.triangles.end()));
  w.pods(std::vector<int32_t>(t.parent_triangle.begin() + u, t.parent_triangle.end()));
}

TowEmbedding read_tow_embedding_delta(ByteReader& r, const std::vector<Tow>& tows) {
  const auto form = r.pod<MeshForm>();
  if (form == MeshForm::kWhole) return read_tow_embedding(r);
  if (form != MeshForm::kInput && form != MeshForm::kDelta) throw Error("tow embedding: unknown mesh form");
  TowEmbedding e;
  TowRepair& t = e.repair;
  read_embedding_fields(r, e);
  if (e.tow < 0 || e.tow >= static_cast<int32_t>(tows.size())) throw Error("tow embedding: tow out of range");
  const Tow& input = tows[e.tow];
  t.mesh.name = input.name;
  if (form == MeshForm::kInput) {
    t.mesh.vertices = input.vertices;
    t.mesh.triangles = input.triangles;
    t.parent_triangle.resize(input.triangles.size());
    for (size_t f = 0; f < input.triangles.size(); ++f) t.parent_triangle[f] = static_cast<int32_t>(f);
    return e;
  }
  std::vector<Vec3> added;
  std::vector<int32_t> replaced, sub_parent;
  std::vector<Tri> sub;
  r.vec3s(added);
  r.pods(replaced);
  r.pods(sub);
  r.pods(sub_parent);
  if (sub.size() != sub_parent.size()) throw Error("tow embedding: sub-triangles and parents differ in count");
  t.mesh.vertices.reserve(input.vertices.size() + added.size());
  t.mesh.vertices = input.vertices;
  t.mesh.vertices.insert(t.mesh.vertices.end(), added.begin(), added.end());
  const size_t kept = input.triangles.size() - std::min(replaced.size(), input.triangles.size());
  t.mesh.triangles.reserve(kept + sub.size());
  t.parent_triangle.reserve(kept + sub.size());
  size_t j = 0;
  for (size_t f = 0; f < input.triangles.size(); ++f) {
    if (j < replaced.size() && replaced[j] == static_cast<int32_t>(f)) {
      ++j;
      continue;
    }
    t.mesh.triangles.push_back(input.triangles[f]);
    t.parent_triangle.push_back(static_cast<int32_t>(f));
  }
  if (j != replaced.size()) throw Error("tow embedding: replaced triangles not ascending or out of range");
  t.mesh.triangles.insert(t.mesh.triangles.end(), sub.begin(), sub.end());
  t.parent_triangle.insert(t.parent_triangle.end(), sub_parent.begin(), sub_parent.end());
  return e;
}

std::vector<char> serialize_exception(std::exception_ptr e) {
  ByteWriter w;
  try {
    std::rethrow_exception(e);
  } catch (const Error& x) {
    const ErrorContext& c = x.where();
    w.pod(ErrorKind::kError);
    w.str(x.message());
    w.str(c.file);
    w.str(c.tow);
    write_optional(w, c.element);
    w.str(c.element_kind);
    write_optional(w, c.line);
    write_optional(w, c.offset);
  } catch (const std::bad_alloc&) {
    w.pod(ErrorKind::kBadAlloc);
  } catch (const std::exception& x) {
    w.pod(ErrorKind::kInternal);
    w.str(x.what());
  } catch (...) {
    w.pod(ErrorKind::kInternal);
    w.str("unknown exception");
  }
  return w.take();
}

void throw_serialized_exception(const std::vector<char>& bytes) {
  ByteReader r(bytes);
  const auto kind = r.pod<ErrorKind>();
  if (kind == ErrorKind::kBadAlloc) throw std::bad_alloc();
  if (kind == ErrorKind::kInternal) throw std::runtime_error(r.str());
  const std::string message = r.str();
  ErrorContext c;
  c.file = r.str();
  c.tow = r.str();
  c.element = read_optional<int64_t>(r);
  c.element_kind = r.str();
  c.line = read_optional<int64_t>(r);
  c.offset = read_optional<int64_t>(r);
  throw Error(message, std::move(c));
}

}  // namespace rve::parallel
