// Wavefront OBJ: v / vt / vn / f / o / g, line by line.
#include "io/mesh_codecs.h"

#include <cmath>
#include <string>
#include <unordered_map>

namespace rve::io::detail {

namespace {

class ObjParser {
 public:
  ObjParser(std::string_view b, const Source& src) : lines_(b, '#'), src_(src) {
    // Typical OBJ: ~30 bytes per vertex line, twice as many faces as vertices.
    m_.vertices.reserve(b.size() / 90 + 16);
    m_.triangles.reserve(b.size() / 45 + 16);
    m_.group.reserve(b.size() / 45 + 16);
    group_of(std::string());  // group 0: faces before any o/g
  }

  ParsedMesh parse() {
    std::string_view line;
    while (lines_.next(line)) {
      if (!line.empty() && line.back() == '\\') {
        fail_here("OBJ line continuation ('\\') is not supported");
      }
      std::string_view rest = line;
      std::string_view key = next_token(rest);
      if (key.empty()) continue;
      if (key == "v") {
        vertex(rest);
      } else if (key == "f") {
        face(rest);
      } else if (key == "vt") {
        ++num_vt_;
      } else if (key == "vn") {
        ++num_vn_;
      } else if (key == "o" || key == "g") {
        current_ = group_of(std::string(trim(rest)));
      } else if (key == "curv" || key == "curv2" || key == "surf" || key == "cstype" ||
                 key == "bmat" || key == "step" || key == "deg") {
        fail_here("unsupported OBJ statement " + quote(key) + " (free-form geometry)");
      }
      // Everything else (vp, l, p, s, usemtl, mtllib, ...) carries nothing
      // a tow surface needs.
    }
    if (m_.triangles.empty()) {
      fail(src_, "OBJ file has no faces (" + std::to_string(m_.vertices.size()) + " vertices)");
    }
    if (m_.group_names.size() == 1) {  // no o/g statement: no groups
      m_.group.clear();
      m_.group_names.clear();
    } else {
      drop_unused_groups();
    }
    return std::move(m_);
  }

 private:
  [[noreturn]] void fail_here(const std::string& why) {
    fail_at_line(src_, lines_.line_number(), why);
  }

  int32_t group_of(const std::string& name) {
    auto [it, added] = group_ids_.try_emplace(name, static_cast<int32_t>(m_.group_names.size()));
    if (added) m_.group_names.push_back(name);
    return it->second;
  }

  void vertex(std::string_view rest) {
    if (static_cast<int64_t>(m_.vertices.size()) >= kMaxVertices) {
      fail_here("more than 2^31-1 vertices");
    }
    double xyz[3];
    for (int k = 0; k < 3; ++k) {
      std::string_view tok = next_token(rest);
      if (tok.empty()) fail_here("vertex with " + std::to_string(k) + " coordinates (expected 3)");
      if (!parse_double(tok, xyz[k])) fail_here("bad vertex coordinate " + quote(tok));
      if (!std::isfinite(xyz[k])) fail_here("non-finite vertex coordinate " + quote(tok));
    }
    // Up to four more numbers (w, or r g b [a]) are allowed and ignored.
    m_.vertices.emplace_back(xyz[0], xyz[1], xyz[2]);
  }

  // Resolves one index of a face corner: 1-based, or negative relative to the
  // `count` items defined so far.
  int64_t resolve(std::string_view tok, int64_t count, const char* what, const char* plural) {
    int64_t i = 0;
    if (!parse_int64(tok, i)) fail_here(std::string("bad ") + what + " index " + quote(tok));
    int64_t r = i > 0 ? i - 1 : count + i;
    if (i == 0 || r < 0 || r >= count) {
      fail_here(std::string(what) + " index " + std::string(tok) + " out of range (" +
                std::to_string(count) + " " + plural + " defined so far)");
    }
    return r;
  }

  void face(std::string_view rest) {
    poly_.clear();
    const int64_t nv = static_cast<int64_t>(m_.vertices.size());
    for (std::string_view tok = next_token(rest); !tok.empty(); tok = next_token(rest)) {
      // v, v/vt, v//vn or v/vt/vn
      size_t s1 = tok.find('/');
      poly_.push_back(static_cast<int32_t>(resolve(tok.substr(0, s1), nv, "vertex", "vertices")));
      if (s1 == std::string_view::npos) continue;
      std::string_view more = tok.substr(s1 + 1);
      size_t s2 = more.find('/');
      std::string_view vt = more.substr(0, s2);
      if (!vt.empty()) resolve(vt, num_vt_, "texture coordinate", "texture coordinates");
      if (s2 != std::string_view::npos) {
        std::string_view vn = more.substr(s2 + 1);
        if (vn.empty() || vn.find('/') != std::string_view::npos) {
          fail_here("bad face corner " + quote(tok));
        }
        resolve(vn, num_vn_, "normal", "normals");
      } else if (vt.empty()) {
        fail_here("bad face corner " + quote(tok));
      }
    }
    if (poly_.size() < 3) {
      fail_here("face with " + std::to_string(poly_.size()) + " vertices (at least 3 needed)");
    }
    for (size_t i = 1; i + 1 < poly_.size(); ++i) {
      m_.triangles.push_back({poly_[0], poly_[i], poly_[i + 1]});
      m_.group.push_back(current_);
    }
  }

  // Groups that received no face (e.g. a `g` before another `o`) are no tows.
  void drop_unused_groups() {
    std::vector<int32_t> remap(m_.group_names.size(), -1);
    std::vector<std::string> names;
    for (int32_t& g : m_.group) {
      if (remap[g] < 0) {
        remap[g] = static_cast<int32_t>(names.size());
        names.push_back(m_.group_names[g]);
      }
      g = remap[g];
    }
    m_.group_names = std::move(names);
  }

  LineReader lines_;
  const Source& src_;
  ParsedMesh m_;
  std::unordered_map<std::string, int32_t> group_ids_;
  int32_t current_ = 0;
  int64_t num_vt_ = 0;
  int64_t num_vn_ = 0;
  std::vector<int32_t> poly_;
};

// OBJ names run to the end of the line; '#' would start a comment, and a
// line ending in '\\' continues on the next (which the reader refuses).
std::string object_name(const std::string& name) {
  std::string s = name;
  for (char& c : s) {
    if (c == '\n' || c == '\r' || c == '#') c = '_';
  }
  s = std::string(trim(s));
  if (!s.empty() && s.back() == '\\') s.back() = '_';
  return s;
}

}  // namespace

ParsedMesh parse_obj(std::string_view bytes, const Source& src) {
  if (bytes.empty()) fail(src, "empty file");
  return ObjParser(bytes, src).parse();
}

std::string encode_obj(const Tow& tow) {
  std::string out;
  out.reserve(tow.vertices.size() * 64 + tow.triangles.size() * 30 + 128);
  out += "# rverepair " RVE_VERSION "\n";
  const std::string name = object_name(tow.name);
  if (!name.empty()) out += "o " + name + "\n";
  for (const Vec3& p : tow.vertices) {
    out += 'v';
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      append_shortest(out, p[k]);
    }
    out += '\n';
  }
  for (const Tri& t : tow.triangles) {
    out += 'f';
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      append_int(out, int64_t{t[k]} + 1);
    }
    out += '\n';
  }
  return out;
}

}  // namespace rve::io::detail
