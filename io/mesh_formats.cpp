// Dispatch by format, the split of a file into tows (groups, shells), and
// the helpers the encoders share.
#include "io/mesh_formats.h"

#include "io/atomic_file.h"
#include "io/mesh_codecs.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <limits>

namespace rve::io {

using detail::ParsedMesh;

namespace {

// The file name's extension after its last dot, lower case ("" for none).
std::string lower_extension(std::string_view path) {
  const size_t slash = path.find_last_of('/');
  const size_t dot = path.find_last_of('.');
  if (dot == std::string_view::npos || (slash != std::string_view::npos && dot < slash)) return "";
  std::string ext(path.substr(dot + 1));
  for (char& c : ext) c = (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c;
  return ext;
}

}  // namespace

bool is_multiblock(std::string_view path) { return lower_extension(path) == "vtm"; }

bool is_parallel_vtk(std::string_view path) {
  const std::string ext = lower_extension(path);
  return ext == "pvtp" || ext == "pvtu";
}

std::optional<MeshFormat> format_from_extension(std::string_view path) {
  const std::string ext = lower_extension(path);
  if (ext == "stl") return MeshFormat::kStl;
  if (ext == "obj") return MeshFormat::kObj;
  if (ext == "ply") return MeshFormat::kPly;
  if (ext == "off") return MeshFormat::kOff;
  if (ext == "vtk") return MeshFormat::kVtk;
  if (ext == "vtp" || ext == "pvtp") return MeshFormat::kVtp;  // (a parallel file reads its piece files)
  if (ext == "vtu" || ext == "pvtu") return MeshFormat::kVtu;
  return std::nullopt;
}

std::string_view format_name(MeshFormat format) {
  switch (format) {
    case MeshFormat::kStl: return "STL";
    case MeshFormat::kObj: return "OBJ";
    case MeshFormat::kPly: return "PLY";
    case MeshFormat::kOff: return "OFF";
    case MeshFormat::kVtk: return "VTK";
    case MeshFormat::kVtp: return "VTP";
    case MeshFormat::kVtu: return "VTU";
  }
  return "?";
}

namespace {

// The tow made of `faces` (ascending triangle indices) of m: the vertices
// they use, in the file's order, renumbered.
Tow extract(const ParsedMesh& m, const std::vector<int32_t>& faces, std::string name,
            std::vector<int32_t>& new_index) {
  Tow t;
  t.name = std::move(name);
  std::vector<int32_t> used;
  used.reserve(faces.size());
  for (int32_t f : faces) {
    for (int32_t v : m.triangles[f]) {
      if (new_index[v] < 0) {
        new_index[v] = 0;
        used.push_back(v);
      }
    }
  }
  std::sort(used.begin(), used.end());  // keep the file's vertex order (determinism)
  t.vertices.reserve(used.size());
  for (int32_t v : used) {
    new_index[v] = static_cast<int32_t>(t.vertices.size());
    t.vertices.push_back(m.vertices[v]);
  }
  t.triangles.reserve(faces.size());
  for (int32_t f : faces) {
    const Tri& tri = m.triangles[f];
    t.triangles.push_back({new_index[tri[0]], new_index[tri[1]], new_index[tri[2]]});
  }
  for (int32_t v : used) new_index[v] = -1;  // reset for the next part
  return t;
}

// Splits m by a part id per triangle (ids 0..count-1, every id used), in id order.
std::vector<Tow> split_by(const ParsedMesh& m, const std::vector<int32_t>& part, int32_t count,
                          const std::vector<std::string>& names) {
  std::vector<std::vector<int32_t>> faces(static_cast<size_t>(count));
  for (size_t f = 0; f < part.size(); ++f) faces[part[f]].push_back(static_cast<int32_t>(f));
  std::vector<int32_t> new_index(m.vertices.size(), -1);
  std::vector<Tow> tows;
  tows.reserve(faces.size());
  for (int32_t p = 0; p < count; ++p) tows.push_back(extract(m, faces[p], names[p], new_index));
  return tows;
}

std::vector<Tow> split_shells(Tow tow) {
  const Shells s = compute_shells(tow);
  ParsedMesh m;
  m.vertices = std::move(tow.vertices);
  m.triangles = std::move(tow.triangles);
  std::vector<std::string> names;
  for (int32_t k = 0; k < s.count; ++k) names.push_back(tow.name + "." + std::to_string(k));
  return split_by(m, s.shell, s.count, names);
}

ParsedMesh parse(std::string_view bytes, MeshFormat format, const detail::Source& src) {
  switch (format) {
    case MeshFormat::kStl: return detail::parse_stl(bytes, src);
    case MeshFormat::kObj: return detail::parse_obj(bytes, src);
    case MeshFormat::kPly: return detail::parse_ply(bytes, src);
    case MeshFormat::kOff: return detail::parse_off(bytes, src);
    case MeshFormat::kVtk: return detail::parse_vtk(bytes, src);
    case MeshFormat::kVtp:
    case MeshFormat::kVtu: return detail::parse_vtk_xml(bytes, src);
  }
  detail::fail(src, "unknown mesh format");
}

}  // namespace

std::vector<Tow> read_mesh_bytes(std::string_view bytes, MeshFormat format, const std::string& name,
                                 const ReadOptions& options, const std::string& source) {
  const detail::Source src{source, name};
  ParsedMesh m = parse(bytes, format, src);
  std::vector<Tow> tows;
  if (options.split_groups && !m.group_names.empty()) {
    std::vector<std::string> names = m.group_names;
    for (std::string& n : names) {
      if (n.empty()) n = name;
    }
    tows = split_by(m, m.group, static_cast<int32_t>(names.size()), names);
  } else {
    Tow t;
    t.name = name;
    t.vertices = std::move(m.vertices);
    t.triangles = std::move(m.triangles);
    tows.push_back(std::move(t));
  }
  if (!options.split_shells) return tows;
  std::vector<Tow> shells;
  for (Tow& t : tows) {
    for (Tow& s : split_shells(std::move(t))) shells.push_back(std::move(s));
  }
  return shells;
}

std::vector<Tow> read_mesh_file(const std::string& path, const ReadOptions& options) {
  std::optional<MeshFormat> format = options.format ? options.format : format_from_extension(path);
  if (!format) {
    throw Error("unknown mesh format (expected a .stl, .obj, .ply, .off, .vtk, .vtp, .vtu, .pvtp or .pvtu file)", {.file = path});
  }
  const detail::FileBytes bytes = detail::FileBytes::read(path);
  return read_mesh_bytes(bytes.view(), *format, std::filesystem::path(path).stem().string(),
                         options, path);
}

namespace {

std::string encode_valid(const Tow& tow, MeshFormat format, const WriteOptions& options) {
  switch (format) {
    case MeshFormat::kStl: return detail::encode_stl(tow, options.ascii);
    case MeshFormat::kObj: return detail::encode_obj(tow);
    case MeshFormat::kPly: return detail::encode_ply(tow, options.ascii);
    case MeshFormat::kOff: return detail::encode_off(tow);
    case MeshFormat::kVtk: return detail::encode_vtk(tow);
    case MeshFormat::kVtp: return detail::encode_vtp(tow);
    case MeshFormat::kVtu: return detail::encode_vtu(tow);
  }
  throw Error("unknown mesh format", {.tow = tow.name});
}

}  // namespace

std::string encode_mesh(const Tow& tow, MeshFormat format, const WriteOptions& options) {
  detail::validate_for_write(tow, format, "");
  return encode_valid(tow, format, options);
}

void write_mesh_file(const std::string& path, const Tow& tow, MeshFormat format,
                     const std::vector<std::string>& protected_inputs,
                     const WriteOptions& options) {
  for (const std::string& in : protected_inputs) {
    if (same_file(path, in)) {
      throw Error("refusing to overwrite an input file", {.file = path, .tow = tow.name});
    }
  }
  detail::validate_for_write(tow, format, path);
  write_file_atomic(path, encode_valid(tow, format, options), protected_inputs);
}

namespace detail {

namespace {
// The length of the valid UTF-8 sequence starting at s[i], 0 when none.
size_t utf8_length(std::string_view s, size_t i) {
  const auto b = [&](size_t k) { return static_cast<unsigned char>(s[k]); };
  const auto cont = [&](size_t k, unsigned lo = 0x80, unsigned hi = 0xBF) {
    return k < s.size() && b(k) >= lo && b(k) <= hi;
  };
  const unsigned c = b(i);
  if (c < 0x80) return 1;
  if (c >= 0xC2 && c <= 0xDF) return cont(i + 1) ? 2 : 0;
  if (c >= 0xE0 && c <= 0xEF) {
    const unsigned lo = c == 0xE0 ? 0xA0 : 0x80, hi = c == 0xED ? 0x9F : 0xBF;
    return cont(i + 1, lo, hi) && cont(i + 2) ? 3 : 0;
  }
  if (c >= 0xF0 && c <= 0xF4) {
    const unsigned lo = c == 0xF0 ? 0x90 : 0x80, hi = c == 0xF4 ? 0x8F : 0xBF;
    return cont(i + 1, lo, hi) && cont(i + 2) && cont(i + 3) ? 4 : 0;
  }
  return 0;
}
}  // namespace

bool is_valid_utf8(std::string_view s) {
  for (size_t i = 0; i < s.size();) {
    const size_t n = utf8_length(s, i);
    if (n == 0) return false;
    i += n;
  }
  return true;
}

std::string valid_utf8(std::string_view s, char control) {
  std::string out;
  out.reserve(s.size());
  for (size_t i = 0; i < s.size();) {
    const size_t n = utf8_length(s, i);
    if (n == 0) {
      out += "\xEF\xBF\xBD";  // U+FFFD
      ++i;
      continue;
    }
    const auto c = static_cast<unsigned char>(s[i]);
    if (control != 0 && n == 1 && (c < 0x20 || c == 0x7F)) {
      out += control;
    } else {
      out.append(s.substr(i, n));
    }
    i += n;
  }
  return out;
}

void append_shortest(std::string& out, double v) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof(buf), v);
  out.append(buf, r.ptr);
}

void append_shortest(std::string& out, float v) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof(buf), v);
  out.append(buf, r.ptr);
}

void append_int(std::string& out, int64_t v) {
  char buf[24];
  auto r = std::to_chars(buf, buf + sizeof(buf), v);
  out.append(buf, r.ptr);
}

void validate_for_write(const Tow& tow, MeshFormat format, const std::string& path) {
  auto bad = [&](const std::string& why, const char* kind = nullptr, size_t element = 0) {
    ErrorContext w{.file = path, .tow = tow.name};
    if (kind != nullptr) {
      w.element = static_cast<int64_t>(element);
      w.element_kind = kind;
    }
    throw Error("cannot write " + std::string(format_name(format)) + ": " + why, std::move(w));
  };
  if (tow.triangles.empty()) bad("the tow has no triangles");
  if (static_cast<int64_t>(tow.vertices.size()) > kMaxVertices) bad("more than 2^31-1 vertices");
  if (format == MeshFormat::kStl && tow.triangles.size() > std::numeric_limits<uint32_t>::max()) {
    bad("more than 2^32-1 triangles do not fit a binary STL");
  }
  for (size_t i = 0; i < tow.vertices.size(); ++i) {
    const Vec3& p = tow.vertices[i];
    if (!p.allFinite()) bad("non-finite coordinate", "vertex", i);
    // Doubles below FLT_MAX + half an ulp round to a finite float; from there
    // on they would become Inf (and the cast would be undefined).
    constexpr double kFloatLimit = 0x1.ffffffp+127;
    if (format == MeshFormat::kStl && p.cwiseAbs().maxCoeff() >= kFloatLimit) {
      bad("coordinate beyond float range (|x| > 3.4e38)", "vertex", i);
    }
  }
  const int64_t nv = static_cast<int64_t>(tow.vertices.size());
  for (size_t f = 0; f < tow.triangles.size(); ++f) {
    for (int32_t v : tow.triangles[f]) {
      if (v < 0 || v >= nv) {
        bad("vertex index " + std::to_string(v) + " out of range (" + std::to_string(nv) +
                " vertices)",
            "triangle", f);
      }
    }
  }
}

}  // namespace detail
}  // namespace rve::io
