// PLY 1.0 (ascii, binary_little_endian, binary_big_endian). The header is
// parsed first, its counts checked against the size of the data, then the
// elements are read in header order; only vertex x/y/z and the face index
// list are kept, every other property is skipped by its declared type.
#include "io/mesh_codecs.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>

namespace rve::io::detail {

namespace {

enum class PlyType : uint8_t { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

std::optional<PlyType> type_from_name(std::string_view s) {
  if (s == "char" || s == "int8") return PlyType::kInt8;
  if (s == "uchar" || s == "uint8") return PlyType::kUint8;
  if (s == "short" || s == "int16") return PlyType::kInt16;
  if (s == "ushort" || s == "uint16") return PlyType::kUint16;
  if (s == "int" || s == "int32") return PlyType::kInt32;
  if (s == "uint" || s == "uint32") return PlyType::kUint32;
  if (s == "float" || s == "float32") return PlyType::kFloat32;
  if (s == "double" || s == "float64") return PlyType::kFloat64;
  return std::nullopt;
}

size_t type_size(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUint8: return 1;
    case PlyType::kInt16:
    case PlyType::kUint16: return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32: return 4;
    case PlyType::kFloat64: return 8;
  }
  return 0;
}

bool is_integer(PlyType t) { return t != PlyType::kFloat32 && t != PlyType::kFloat64; }

// Binary value at p as double / int64 (integers exactly, floats widened).
double load_real(const char* p, PlyType t, bool be) {
  switch (t) {
    case PlyType::kInt8: return load<int8_t>(p, be);
    case PlyType::kUint8: return load<uint8_t>(p, be);
    case PlyType::kInt16: return load<int16_t>(p, be);
    case PlyType::kUint16: return load<uint16_t>(p, be);
    case PlyType::kInt32: return load<int32_t>(p, be);
    case PlyType::kUint32: return load<uint32_t>(p, be);
    case PlyType::kFloat32: return load<float>(p, be);
    case PlyType::kFloat64: return load<double>(p, be);
  }
  return 0;
}

int64_t load_integer(const char* p, PlyType t, bool be) {
  switch (t) {
    case PlyType::kInt8: return load<int8_t>(p, be);
    case PlyType::kUint8: return load<uint8_t>(p, be);
    case PlyType::kInt16: return load<int16_t>(p, be);
    case PlyType::kUint16: return load<uint16_t>(p, be);
    case PlyType::kInt32: return load<int32_t>(p, be);
    case PlyType::kUint32: return load<uint32_t>(p, be);
    default: return 0;  // excluded by the header check
  }
}

struct Property {
  std::string name;
  PlyType type = PlyType::kFloat32;  // the items' type for a list
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
};

struct Element {
  std::string name;
  uint64_t count = 0;
  std::vector<Property> props;
  int64_t line = 0;  // of its header declaration
  // The roles the reader gives its properties (-1: none).
  int xyz[3] = {-1, -1, -1};
  int indices = -1;
};

enum class Encoding { kAscii, kLittle, kBig };

struct Header {
  Encoding encoding = Encoding::kAscii;
  std::vector<Element> elements;
  int vertex = -1;  // index into elements
  int face = -1;
  size_t data_offset = 0;
  int64_t data_line = 1;  // line of the first data byte (ascii)
};

Header parse_header(std::string_view b, const Source& src) {
  Header h;
  LineReader lines(b);
  std::string_view line;
  auto bad = [&](const std::string& why) { fail_at_line(src, lines.line_number(), why); };
  if (!lines.next(line) || trim(line) != "ply") bad("not a PLY file (the first line must be 'ply')");
  bool have_format = false;
  while (true) {
    if (!lines.next(line)) bad("PLY header has no 'end_header' line");
    std::string_view rest = line;
    std::string_view key = next_token(rest);
    if (key == "end_header") break;
    if (key.empty() || key == "comment" || key == "obj_info") continue;
    if (key == "format") {
      std::string_view enc = next_token(rest), version = next_token(rest);
      if (enc == "ascii") {
        h.encoding = Encoding::kAscii;
      } else if (enc == "binary_little_endian") {
        h.encoding = Encoding::kLittle;
      } else if (enc == "binary_big_endian") {
        h.encoding = Encoding::kBig;
      } else {
        bad("unsupported PLY format " + quote(enc));
      }
      if (version != "1.0" && version != "1") bad("unsupported PLY version " + quote(version));
      have_format = true;
    } else if (key == "element") {
      Element e;
      e.name = std::string(next_token(rest));
      std::string_view count = next_token(rest);
      if (e.name.empty() || !parse_uint64(count, e.count)) {
        bad("bad PLY element declaration (expected 'element <name> <count>')");
      }
      if (e.name == "tristrips") bad("PLY triangle strips ('tristrips') are not supported");
      e.line = lines.line_number();
      h.elements.push_back(std::move(e));
    } else if (key == "property") {
      if (h.elements.empty()) bad("PLY property before any element");
      Property p;
      std::string_view t = next_token(rest);
      if (t == "list") {
        p.is_list = true;
        std::string_view ct = next_token(rest), it = next_token(rest);
        auto c = type_from_name(ct), i = type_from_name(it);
        if (!c) bad("unknown PLY list count type " + quote(ct));
        if (!i) bad("unknown PLY property type " + quote(it));
        if (!is_integer(*c)) bad("PLY list count type " + quote(ct) + " is not an integer type");
        p.count_type = *c;
        p.type = *i;
      } else {
        auto s = type_from_name(t);
        if (!s) bad("unknown PLY property type " + quote(t));
        p.type = *s;
      }
      p.name = std::string(next_token(rest));
      if (p.name.empty()) bad("PLY property without a name");
      Element& e = h.elements.back();
      const int index = static_cast<int>(e.props.size());
      if (e.name == "vertex") {
        for (int k = 0; k < 3; ++k) {
          if (p.name == std::string(1, static_cast<char>('x' + k))) {
            if (p.is_list) bad("PLY vertex property '" + p.name + "' is a list");
            e.xyz[k] = index;
          }
        }
      } else if (e.name == "face" && (p.name == "vertex_indices" || p.name == "vertex_index")) {
        if (!p.is_list) bad("PLY face property '" + p.name + "' is not a list");
        if (!is_integer(p.type)) bad("PLY face property '" + p.name + "' has a non-integer type");
        e.indices = index;
      }
      e.props.push_back(std::move(p));
    } else {
      bad("unknown PLY header line " + quote(line));
    }
  }
  if (!have_format) fail_at_line(src, lines.line_number(), "PLY header has no 'format' line");
  h.data_offset = lines.offset();
  h.data_line = lines.line_number() + 1;

  for (size_t i = 0; i < h.elements.size(); ++i) {
    const Element& e = h.elements[i];
    int* role = e.name == "vertex" ? &h.vertex : e.name == "face" ? &h.face : nullptr;
    if (role == nullptr) continue;
    if (*role >= 0) fail_at_line(src, e.line, "duplicate PLY element '" + e.name + "'");
    *role = static_cast<int>(i);
  }
  if (h.vertex < 0) fail(src, "PLY file has no 'vertex' element");
  if (h.face < 0) fail(src, "PLY file has no 'face' element (no triangles)");
  const Element& v = h.elements[h.vertex];
  for (int k = 0; k < 3; ++k) {
    if (v.xyz[k] < 0) {
      fail_at_line(src, v.line,
                   std::string("PLY vertex element has no '") + static_cast<char>('x' + k) +
                       "' property");
    }
  }
  if (v.count > static_cast<uint64_t>(kMaxVertices)) {
    fail_at_line(src, v.line, "PLY header claims " + std::to_string(v.count) +
                                  " vertices, more than a tow can index (2^31-1)");
  }
  const Element& f = h.elements[h.face];
  if (f.indices < 0) fail_at_line(src, f.line, "PLY face element has no 'vertex_indices' list");
  if (f.count == 0) fail_at_line(src, f.line, "PLY file has no faces");
  return h;
}

// The smallest size of one record: binary bytes, or ascii tokens.
uint64_t min_record(const Element& e, bool ascii) {
  uint64_t n = 0;
  for (const Property& p : e.props) {
    n += ascii ? 1 : type_size(p.is_list ? p.count_type : p.type);
  }
  return n;
}

// The header's counts must fit in the data that follows it: a file that
// claims billions of faces fails here, before anything is allocated.
void check_claims(const Header& h, size_t data_bytes, const Source& src) {
  const bool ascii = h.encoding == Encoding::kAscii;
  unsigned __int128 need = 0;  // bytes (binary) or tokens (ascii)
  for (const Element& e : h.elements) {
    need += static_cast<unsigned __int128>(e.count) * min_record(e, ascii);
    // An ascii token takes at least one character and a separator.
    unsigned __int128 bytes = ascii ? (need > 0 ? 2 * need - 1 : 0) : need;
    if (bytes > data_bytes) {
      fail_at_line(src, e.line,
                   "PLY header claims " + std::to_string(e.count) + " '" + e.name +
                       "' elements, but the " + std::to_string(data_bytes) +
                       " bytes after the header cannot hold them");
    }
  }
}

class BinaryReader {
 public:
  BinaryReader(std::string_view b, const Header& h, const Source& src)
      : b_(b), h_(h), src_(src), be_(h.encoding == Encoding::kBig), pos_(h.data_offset) {}

  ParsedMesh read() {
    for (size_t i = 0; i < h_.elements.size(); ++i) {
      const Element& e = h_.elements[i];
      if (static_cast<int>(i) == h_.vertex) {
        read_vertices(e);
      } else {
        read_generic(e, static_cast<int>(i) == h_.face);
      }
    }
    if (pos_ != b_.size()) {
      fail_at_byte(src_, static_cast<int64_t>(pos_),
                   std::to_string(b_.size() - pos_) +
                       " bytes of unexpected data after the last PLY element");
    }
    return std::move(m_);
  }

 private:
  [[noreturn]] void truncated(const Element& e, uint64_t r, size_t at) {
    fail_at_byte(src_, static_cast<int64_t>(at),
                 "truncated PLY data (the header claims " + std::to_string(e.count) + " '" +
                     e.name + "' elements)",
                 e.name.c_str(), static_cast<int64_t>(r));
  }

  void read_vertices(const Element& e) {
    m_.vertices.resize(e.count);
    bool fixed = true;
    size_t offs[3] = {0, 0, 0}, stride = 0;
    for (size_t k = 0; k < e.props.size(); ++k) {
      for (int c = 0; c < 3; ++c) {
        if (e.xyz[c] == static_cast<int>(k)) offs[c] = stride;
      }
      fixed = fixed && !e.props[k].is_list;
      stride += type_size(e.props[k].is_list ? e.props[k].count_type : e.props[k].type);
    }
    const PlyType types[3] = {e.props[e.xyz[0]].type, e.props[e.xyz[1]].type,
                              e.props[e.xyz[2]].type};
    for (uint64_t r = 0; r < e.count; ++r) {
      const size_t start = pos_;
      if (fixed) {
        if (b_.size() - pos_ < stride) truncated(e, r, pos_);
        pos_ += stride;
      } else {
        walk_record(e, r, nullptr);  // lists in a vertex element: find the offsets per record
        offs_of_record(e, start, offs);
      }
      Vec3& v = m_.vertices[r];
      for (int c = 0; c < 3; ++c) {
        v[c] = load_real(b_.data() + start + offs[c], types[c], be_);
        if (!std::isfinite(v[c])) {
          fail_at_byte(src_, static_cast<int64_t>(start + offs[c]), "non-finite coordinate",
                       "vertex", static_cast<int64_t>(r));
        }
      }
    }
  }

  // Offsets of x, y, z within the record at `start` (records with lists).
  void offs_of_record(const Element& e, size_t start, size_t offs[3]) {
    size_t p = start;
    for (size_t k = 0; k < e.props.size(); ++k) {
      for (int c = 0; c < 3; ++c) {
        if (e.xyz[c] == static_cast<int>(k)) offs[c] = p - start;
      }
      const Property& q = e.props[k];
      if (q.is_list) {
        int64_t n = load_integer(b_.data() + p, q.count_type, be_);
        p += type_size(q.count_type) + static_cast<size_t>(n) * type_size(q.type);
      } else {
        p += type_size(q.type);
      }
    }
  }

  // Moves pos_ over one record, checking every length; for the face element
  // (`poly` set) collects the vertex indices of the index list.
  void walk_record(const Element& e, uint64_t r, std::vector<int32_t>* poly) {
    for (size_t k = 0; k < e.props.size(); ++k) {
      const Property& q = e.props[k];
      if (!q.is_list) {
        if (b_.size() - pos_ < type_size(q.type)) truncated(e, r, pos_);
        pos_ += type_size(q.type);
        continue;
      }
      const size_t cs = type_size(q.count_type);
      if (b_.size() - pos_ < cs) truncated(e, r, pos_);
      const int64_t n = load_integer(b_.data() + pos_, q.count_type, be_);
      if (n < 0) {
        fail_at_byte(src_, static_cast<int64_t>(pos_), "negative list length " + std::to_string(n),
                     e.name.c_str(), static_cast<int64_t>(r));
      }
      const size_t is = type_size(q.type);
      if ((b_.size() - pos_ - cs) / is < static_cast<uint64_t>(n)) truncated(e, r, pos_);
      pos_ += cs;
      if (poly != nullptr && static_cast<int>(k) == e.indices) {
        const int64_t nv = static_cast<int64_t>(h_.elements[h_.vertex].count);
        poly->clear();
        for (int64_t j = 0; j < n; ++j) {
          const int64_t i = load_integer(b_.data() + pos_ + j * is, q.type, be_);
          if (i < 0 || i >= nv) {
            fail_at_byte(src_, static_cast<int64_t>(pos_ + j * is),
                         "vertex index " + std::to_string(i) + " out of range (" +
                             std::to_string(nv) + " vertices)",
                         "face", static_cast<int64_t>(r));
          }
          poly->push_back(static_cast<int32_t>(i));
        }
        if (n < 3) {
          fail_at_byte(src_, static_cast<int64_t>(pos_ - cs),
                       "face with " + std::to_string(n) + " vertices (at least 3 needed)", "face",
                       static_cast<int64_t>(r));
        }
      }
      pos_ += static_cast<size_t>(n) * is;
    }
  }

  void read_generic(const Element& e, bool is_face) {
    if (is_face) {
      // A valid face needs its count and three indices: bound the reservation
      // by what the rest of the file can hold.
      const Property& q = e.props[e.indices];
      const uint64_t min_face = type_size(q.count_type) + 3 * type_size(q.type);
      m_.triangles.reserve(std::min<uint64_t>(e.count, (b_.size() - pos_) / min_face));
    }
    for (uint64_t r = 0; r < e.count; ++r) {
      walk_record(e, r, is_face ? &poly_ : nullptr);
      if (!is_face) continue;
      for (size_t i = 1; i + 1 < poly_.size(); ++i) {
        m_.triangles.push_back({poly_[0], poly_[i], poly_[i + 1]});
      }
    }
  }

  std::string_view b_;
  const Header& h_;
  const Source& src_;
  bool be_;
  size_t pos_;
  ParsedMesh m_;
  std::vector<int32_t> poly_;
};

class AsciiReader {
 public:
  AsciiReader(std::string_view b, const Header& h, const Source& src)
      : ts_(b.substr(h.data_offset), h.data_line), h_(h), src_(src) {}

  ParsedMesh read() {
    for (size_t i = 0; i < h_.elements.size(); ++i) {
      const Element& e = h_.elements[i];
      const int role = static_cast<int>(i) == h_.vertex ? 1 : static_cast<int>(i) == h_.face ? 2 : 0;
      if (role == 1) m_.vertices.resize(e.count);
      // A valid face is at least four tokens ("3 0 1 2"), eight bytes.
      if (role == 2) m_.triangles.reserve(std::min<uint64_t>(e.count, ts_.remaining() / 8));
      for (uint64_t r = 0; r < e.count; ++r) read_record(e, r, role);
    }
    if (std::string_view t = ts_.next(); !t.empty()) {
      fail_at_line(src_, ts_.line(), "unexpected data after the last PLY element: " + quote(t));
    }
    return std::move(m_);
  }

 private:
  [[noreturn]] void bad(const Element& e, uint64_t r, const std::string& why) {
    fail(src_, why, {.element = static_cast<int64_t>(r), .element_kind = e.name, .line = ts_.line()});
  }

  std::string_view token(const Element& e, uint64_t r) {
    std::string_view t = ts_.next();
    if (t.empty()) {
      bad(e, r, "unexpected end of file (the header claims " + std::to_string(e.count) + " '" +
                    e.name + "' elements)");
    }
    return t;
  }

  int64_t integer(const Element& e, uint64_t r, const char* what) {
    std::string_view t = token(e, r);
    int64_t v;
    if (!parse_int64(t, v)) bad(e, r, std::string("bad ") + what + " " + quote(t));
    return v;
  }

  void read_record(const Element& e, uint64_t r, int role) {
    for (size_t k = 0; k < e.props.size(); ++k) {
      const Property& q = e.props[k];
      const int ki = static_cast<int>(k);
      if (!q.is_list) {
        std::string_view t = token(e, r);
        if (role != 1) continue;
        for (int c = 0; c < 3; ++c) {
          if (e.xyz[c] != ki) continue;
          double x;
          if (!parse_double(t, x)) bad(e, r, "bad coordinate " + quote(t));
          if (!std::isfinite(x)) bad(e, r, "non-finite coordinate " + quote(t));
          m_.vertices[r][c] = x;
        }
        continue;
      }
      const int64_t n = integer(e, r, "list length");
      if (n < 0) bad(e, r, "negative list length " + std::to_string(n));
      if (role != 2 || ki != e.indices) {
        for (int64_t j = 0; j < n; ++j) token(e, r);
        continue;
      }
      const int64_t nv = static_cast<int64_t>(h_.elements[h_.vertex].count);
      poly_.clear();
      for (int64_t j = 0; j < n; ++j) {
        const int64_t i = integer(e, r, "vertex index");
        if (i < 0 || i >= nv) {
          bad(e, r, "vertex index " + std::to_string(i) + " out of range (" + std::to_string(nv) +
                        " vertices)");
        }
        poly_.push_back(static_cast<int32_t>(i));
      }
      if (n < 3) bad(e, r, "face with " + std::to_string(n) + " vertices (at least 3 needed)");
      for (size_t i = 1; i + 1 < poly_.size(); ++i) {
        m_.triangles.push_back({poly_[0], poly_[i], poly_[i + 1]});
      }
    }
  }

  TokenStream ts_;
  const Header& h_;
  const Source& src_;
  ParsedMesh m_;
  std::vector<int32_t> poly_;
};

}  // namespace

ParsedMesh parse_ply(std::string_view bytes, const Source& src) {
  if (bytes.empty()) fail(src, "empty file");
  const Header h = parse_header(bytes, src);
  check_claims(h, bytes.size() - h.data_offset, src);
  if (h.encoding == Encoding::kAscii) return AsciiReader(bytes, h, src).read();
  return BinaryReader(bytes, h, src).read();
}

std::string encode_ply(const Tow& tow, bool ascii) {
  std::string name = tow.name;
  for (char& c : name) {
    if (c == '\n' || c == '\r') c = '_';
  }
  std::string out = std::string("ply\nformat ") + (ascii ? "ascii" : "binary_little_endian") +
                    " 1.0\ncomment rverepair " RVE_VERSION "\n";
  if (!name.empty()) out += "comment tow " + name + "\n";
  out += "element vertex " + std::to_string(tow.vertices.size()) +
         "\nproperty double x\nproperty double y\nproperty double z\n";
  out += "element face " + std::to_string(tow.triangles.size()) +
         "\nproperty list uchar int vertex_indices\nend_header\n";
  if (ascii) {
    out.reserve(out.size() + tow.vertices.size() * 64 + tow.triangles.size() * 30);
    for (const Vec3& p : tow.vertices) {
      for (int k = 0; k < 3; ++k) {
        append_shortest(out, p[k]);
        out += k < 2 ? ' ' : '\n';
      }
    }
    for (const Tri& t : tow.triangles) {
      out += '3';
      for (int k = 0; k < 3; ++k) {
        out += ' ';
        append_int(out, t[k]);
      }
      out += '\n';
    }
    return out;
  }
  out.reserve(out.size() + tow.vertices.size() * 24 + tow.triangles.size() * 13);
  for (const Vec3& p : tow.vertices) {
    for (int k = 0; k < 3; ++k) append_le(out, p[k]);
  }
  for (const Tri& t : tow.triangles) {
    append_le(out, uint8_t{3});
    for (int k = 0; k < 3; ++k) append_le(out, t[k]);
  }
  return out;
}

}  // namespace rve::io::detail
