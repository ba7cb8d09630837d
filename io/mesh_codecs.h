// Internal: the per-format parsers and encoders behind io/mesh_formats.h.
//
// A parser turns a file's bytes into a ParsedMesh or throws rve::Error naming
// src.path, src.tow and the line (text) or byte offset (binary); every index it
// returns is in range and every coordinate is finite, and it never returns an
// empty mesh. An encoder turns a tow into the file's bytes; the caller has
// validated the tow (validate_for_write).
// Thread-safety: reentrant.
#pragma once

#include "core/rve.h"
#include "io/mesh_formats.h"
#include "io/text_scan.h"

#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace rve::io::detail {

// Largest vertex count a Tow can index (Tri holds int32).
inline constexpr int64_t kMaxVertices = std::numeric_limits<int32_t>::max();

struct ParsedMesh {
  std::vector<Vec3> vertices;   // #V
  std::vector<Tri> triangles;   // #F
  // Named groups (OBJ `o`/`g`, ASCII STL `solid`): group[f] indexes
  // group_names. Both are empty for files that have no groups.
  std::vector<int32_t> group;   // #F or empty
  std::vector<std::string> group_names;
};

ParsedMesh parse_stl(std::string_view bytes, const Source& src);
ParsedMesh parse_obj(std::string_view bytes, const Source& src);
ParsedMesh parse_ply(std::string_view bytes, const Source& src);
ParsedMesh parse_off(std::string_view bytes, const Source& src);
ParsedMesh parse_vtk(std::string_view bytes, const Source& src);
ParsedMesh parse_vtk_xml(std::string_view bytes, const Source& src);  // .vtp, .vtu

std::string encode_stl(const Tow& tow, bool ascii);
std::string encode_obj(const Tow& tow);
std::string encode_ply(const Tow& tow, bool ascii);
std::string encode_off(const Tow& tow);
std::string encode_vtk(const Tow& tow);
std::string encode_vtp(const Tow& tow);
std::string encode_vtu(const Tow& tow);

// `s` as valid UTF-8: each byte of an invalid sequence becomes U+FFFD, and,
// when `control` is not 0, each C0 control character and DEL becomes
// `control`. Tow names pass through it when read (io/read_inputs.h), so that
// the JSON reports, the XDMF and the HDF5 @name (UTF-8) can hold them; a
// Latin-1 file name crashed the report's JSON until 0.4.14.
std::string valid_utf8(std::string_view s, char control = 0);
bool is_valid_utf8(std::string_view s);

// Appends the shortest decimal form of v that parses back to the same bits.
void append_shortest(std::string& out, double v);
void append_shortest(std::string& out, float v);
void append_int(std::string& out, int64_t v);

// Throws when the tow cannot be written in `format` so that it reads back: no
// triangles, an index out of range, a non-finite coordinate, a coordinate out
// of float range (STL), more triangles than a binary STL can count.
void validate_for_write(const Tow& tow, MeshFormat format, const std::string& path);

// Byte order of binary data.
template <class T>
T byte_swap(T v) {
  static_assert(std::is_trivially_copyable_v<T>);
  if constexpr (sizeof(T) == 1) {
    return v;
  } else {
    using U = std::conditional_t<sizeof(T) == 2, uint16_t,
                                 std::conditional_t<sizeof(T) == 4, uint32_t, uint64_t>>;
    U u = std::bit_cast<U>(v);
    if constexpr (sizeof(T) == 2) u = __builtin_bswap16(u);
    if constexpr (sizeof(T) == 4) u = __builtin_bswap32(u);
    if constexpr (sizeof(T) == 8) u = __builtin_bswap64(u);
    return std::bit_cast<T>(u);
  }
}

// Reads a T stored at p in little (big_endian false) or big endian order.
template <class T>
T load(const char* p, bool big_endian) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  if (big_endian != (std::endian::native == std::endian::big)) v = byte_swap(v);
  return v;
}

// Appends v in little endian order.
template <class T>
void append_le(std::string& out, T v) {
  if constexpr (std::endian::native == std::endian::big) v = byte_swap(v);
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

}  // namespace rve::io::detail
