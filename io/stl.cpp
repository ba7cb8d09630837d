// STL: binary (80-byte header, uint32 count, 50 bytes per triangle) and ASCII
// (solid / facet normal / outer loop / vertex / endloop / endfacet / endsolid).
#include "io/mesh_codecs.h"
#include "io/vertex_weld.h"

#include <cmath>
#include <limits>
#include <string>

namespace rve::io::detail {

namespace {

constexpr size_t kHeaderBytes = 84;
constexpr size_t kTriangleBytes = 50;

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    char x = a[i] >= 'A' && a[i] <= 'Z' ? static_cast<char>(a[i] - 'A' + 'a') : a[i];
    if (x != b[i]) return false;
  }
  return true;
}

bool binary_size_matches(std::string_view b) {
  if (b.size() < kHeaderBytes) return false;
  uint64_t n = load<uint32_t>(b.data() + 80, false);
  return kHeaderBytes + kTriangleBytes * n == b.size();
}

// "solid" followed by "facet" or "endsolid": text, not a binary header that
// happens to start with "solid".
bool looks_ascii(std::string_view b) {
  TokenStream ts(b);
  if (!iequals(ts.next(), "solid")) return false;
  ts.rest_of_line();
  std::string_view t = ts.next();
  return iequals(t, "facet") || iequals(t, "endsolid");
}

template <class Scalar>
void finish_vertices(const VertexWelder<Scalar>& welder, ParsedMesh& m) {
  using W = VertexWelder<Scalar>;
  m.vertices.resize(welder.size());
  const auto& keys = welder.keys();
  for (size_t i = 0; i < keys.size(); ++i) {
    m.vertices[i] = Vec3(W::value(keys[i][0]), W::value(keys[i][1]), W::value(keys[i][2]));
  }
}

ParsedMesh parse_binary(std::string_view b, const Source& src) {
  if (b.size() < kHeaderBytes) {
    fail_at_byte(src, static_cast<int64_t>(b.size()),
                 "truncated binary STL: " + std::to_string(b.size()) +
                     " bytes, the header alone needs 84");
  }
  const uint64_t n = load<uint32_t>(b.data() + 80, false);
  const uint64_t need = kHeaderBytes + kTriangleBytes * n;
  const std::string claim = "binary STL header claims " + std::to_string(n) + " triangles (" +
                            std::to_string(need) + " bytes) but the file has " +
                            std::to_string(b.size()) + " bytes";
  if (need > b.size()) {
    const uint64_t complete = (b.size() - kHeaderBytes) / kTriangleBytes;
    fail_at_byte(src, static_cast<int64_t>(kHeaderBytes + kTriangleBytes * complete),
                 claim + ": truncated in triangle " + std::to_string(complete), "triangle",
                 static_cast<int64_t>(complete));
  }
  if (need < b.size()) {
    fail_at_byte(src, static_cast<int64_t>(need),
                 claim + ": " + std::to_string(b.size() - need) +
                     " bytes of unexpected data after the last triangle");
  }
  if (n == 0) fail_at_byte(src, 80, "binary STL has no triangles");

  ParsedMesh m;
  m.triangles.resize(n);
  // A closed surface has about half as many vertices as triangles.
  FloatVertexWelder welder(n / 2 + 16);
  const char* base = b.data() + kHeaderBytes;
  for (uint64_t f = 0; f < n; ++f) {
    const char* p = base + kTriangleBytes * f + 12;  // skip the normal
    uint32_t bits[9];
    std::memcpy(bits, p, sizeof(bits));
    if constexpr (std::endian::native == std::endian::big) {
      for (uint32_t& x : bits) x = byte_swap(x);
    }
    for (int k = 0; k < 9; ++k) {
      if ((bits[k] & 0x7f800000u) == 0x7f800000u) {
        fail_at_byte(src, static_cast<int64_t>(p - b.data()) + 4 * k,
                     std::string("non-finite coordinate (") +
                         (bits[k] & 0x007fffffu ? "NaN" : "Inf") + ")",
                     "triangle", static_cast<int64_t>(f));
      }
    }
    if (static_cast<int64_t>(welder.size()) > kMaxVertices - 3) {
      fail_at_byte(src, static_cast<int64_t>(p - b.data()), "more than 2^31-1 distinct vertices",
                   "triangle", static_cast<int64_t>(f));
    }
    Tri& t = m.triangles[f];
    for (int c = 0; c < 3; ++c) t[c] = welder.insert({bits[3 * c], bits[3 * c + 1], bits[3 * c + 2]});
  }
  finish_vertices(welder, m);
  return m;
}

// ASCII STL: the text's coordinates as doubles, welded by exact equality
// (binary STL is float32 by its layout; text can hold more: a model far from
// the origin written with 17 digits lost whole tows to float32 rounding,
// non-manifold after welding, and distorted others without a word, until
// 0.4.12). Coordinates beyond float32's range are refused here as in binary
// STL, whose layout cannot hold them (the broad phase's float boxes could not
// either).
class AsciiParser {
 public:
  AsciiParser(std::string_view b, const Source& src)
      : ts_(b), src_(src), welder_(b.size() / 500 + 16) {}

  ParsedMesh parse() {
    while (true) {
      std::string_view t = ts_.next();
      if (t.empty()) break;
      if (!iequals(t, "solid")) fail_here("expected 'solid', found " + quote(t));
      m_.group_names.emplace_back(ts_.rest_of_line());
      parse_solid(static_cast<int32_t>(m_.group_names.size() - 1));
    }
    if (m_.triangles.empty()) fail_here("ASCII STL has no triangles");
    finish_vertices(welder_, m_);
    return std::move(m_);
  }

 private:
  [[noreturn]] void fail_here(const std::string& why) { fail_at_line(src_, ts_.line(), why); }

  std::string_view expect_token(const char* what) {
    std::string_view t = ts_.next();
    if (t.empty()) fail_here(std::string("unexpected end of file, expected ") + what);
    return t;
  }

  void expect(const char* keyword) {
    std::string_view t = expect_token(keyword);
    if (!iequals(t, keyword)) fail_here(std::string("expected '") + keyword + "', found " + quote(t));
  }

  void parse_solid(int32_t group) {
    while (true) {
      std::string_view t = expect_token("'facet' or 'endsolid'");
      if (iequals(t, "endsolid")) {
        ts_.rest_of_line();  // the name, if any, is not checked
        return;
      }
      if (!iequals(t, "facet")) fail_here("expected 'facet' or 'endsolid', found " + quote(t));
      parse_facet(group);
    }
  }

  void parse_facet(int32_t group) {
    expect("normal");
    for (int k = 0; k < 3; ++k) expect_token("a normal component");  // not used
    expect("outer");
    expect("loop");
    Tri tri;
    for (int c = 0; c < 3; ++c) {
      std::string_view t = expect_token("'vertex'");
      if (!iequals(t, "vertex")) {
        fail_here("facet with " + std::to_string(c) + " vertices (expected 3), found " + quote(t));
      }
      DoubleVertexWelder::Key key;
      for (int k = 0; k < 3; ++k) {
        std::string_view v = expect_token("a coordinate");
        double x;
        if (!parse_double(v, x)) fail_here("bad coordinate " + quote(v) + " (not a number)");
        if (!std::isfinite(x)) fail_here("non-finite coordinate " + quote(v));
        if (!(std::abs(x) <= std::numeric_limits<float>::max())) {
          fail_here("bad coordinate " + quote(v) + " (beyond float32 range)");
        }
        key[k] = std::bit_cast<uint64_t>(x);
      }
      if (static_cast<int64_t>(welder_.size()) >= kMaxVertices) {
        fail_here("more than 2^31-1 distinct vertices");
      }
      tri[c] = welder_.insert(key);
    }
    std::string_view t = expect_token("'endloop'");
    if (iequals(t, "vertex")) fail_here("facet with more than 3 vertices");
    if (!iequals(t, "endloop")) fail_here("expected 'endloop', found " + quote(t));
    expect("endfacet");
    m_.triangles.push_back(tri);
    m_.group.push_back(group);
  }

  TokenStream ts_;
  const Source& src_;
  DoubleVertexWelder welder_;
  ParsedMesh m_;
};

template <class Scalar>
void append_vec(std::string& out, const char* keyword, Scalar x, Scalar y, Scalar z) {
  out += keyword;
  for (Scalar v : {x, y, z}) {
    out += ' ';
    append_shortest(out, v);
  }
  out += '\n';
}

// The unit normal of the triangle as written (float-rounded corners in
// binary STL, `as_float`; the doubles in ASCII), zero when degenerate.
Eigen::Vector3f facet_normal(const Tow& tow, const Tri& t, bool as_float) {
  auto corner = [&](int k) { return as_float ? round_to_float(tow.vertices[t[k]]) : tow.vertices[t[k]]; };
  const Vec3 a = corner(0), b = corner(1), c = corner(2);
  Vec3 n = (b - a).cross(c - a);
  double len = n.norm();
  if (!(len > 0) || !std::isfinite(len)) return Eigen::Vector3f::Zero();
  return (n / len).cast<float>();
}

// Single-line solid name: newlines would end it early.
std::string solid_name(const std::string& name) {
  std::string s = name;
  for (char& c : s) {
    if (c == '\n' || c == '\r') c = '_';
  }
  return s;
}

}  // namespace

ParsedMesh parse_stl(std::string_view bytes, const Source& src) {
  if (bytes.empty()) fail(src, "empty file");
  if (!binary_size_matches(bytes) && looks_ascii(bytes)) return AsciiParser(bytes, src).parse();
  return parse_binary(bytes, src);
}

std::string encode_stl(const Tow& tow, bool ascii) {
  std::string out;
  if (ascii) {
    const std::string name = solid_name(tow.name);
    out.reserve(tow.triangles.size() * 260 + 64);
    out += "solid " + name + "\n";
    for (const Tri& t : tow.triangles) {
      Eigen::Vector3f n = facet_normal(tow, t, false);
      append_vec(out, "facet normal", n.x(), n.y(), n.z());
      out += "outer loop\n";
      for (int c = 0; c < 3; ++c) {
        const Vec3& p = tow.vertices[t[c]];
        append_vec(out, "vertex", p.x(), p.y(), p.z());  // exact doubles: they read back bit for bit
      }
      out += "endloop\nendfacet\n";
    }
    out += "endsolid " + name + "\n";
    return out;
  }
  out.reserve(kHeaderBytes + kTriangleBytes * tow.triangles.size());
  // The header must not start with "solid" (readers would take it for text).
  std::string header = "rverepair " RVE_VERSION " binary STL: " + tow.name;
  header.resize(80, '\0');
  out += header;
  append_le(out, static_cast<uint32_t>(tow.triangles.size()));
  for (const Tri& t : tow.triangles) {
    Eigen::Vector3f n = facet_normal(tow, t, true);
    for (int k = 0; k < 3; ++k) append_le(out, n[k]);
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < 3; ++k) append_le(out, static_cast<float>(tow.vertices[t[c]][k]));
    }
    append_le(out, uint16_t{0});
  }
  return out;
}

}  // namespace rve::io::detail
