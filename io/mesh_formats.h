// Tow mesh files: STL, OBJ, PLY and OFF readers and writers.
//
// Reading
//   read_mesh_file(path) returns one tow per file (named after the file's
//   stem), or, on request, one tow per connected shell or per named group.
//   - STL, binary or ASCII (told apart by the binary size rule, then by the
//     `solid ... facet` keywords). Binary STL holds float32; ASCII values are
//     read as doubles (text can hold more than float32: a model far from the
//     origin written with 17 digits), so float data written either way read
//     equal. Corners are welded by exact coordinate equality (-0.0 and 0.0
//     weld), vertices numbered in order of first appearance. Each `solid` of
//     an ASCII file is a group. Coordinates beyond float32's range are refused
//     in both (the broad phase's float boxes cannot hold them).
//   - OBJ: `v` (a fourth weight or colour values are ignored), `f` with the
//     forms v, v/vt, v//vn, v/vt/vn and negative (relative) indices; polygons
//     become fans (v0, vi, vi+1). `o` and `g` start a group named by the rest
//     of the line. vt/vn indices are checked, their data ignored; `l`, `p`,
//     `s`, `usemtl`, `mtllib` and unknown statements are ignored; free-form
//     geometry (`curv`, `surf`, ...) and line continuations are refused.
//   - PLY 1.0: ascii, binary_little_endian and binary_big_endian; x, y, z of
//     any scalar type; a face list `vertex_indices` (or `vertex_index`) with
//     any integer count and index type, polygons as fans; every other
//     property and element is skipped by its declared type.
//   - OFF (also COFF, NOFF, CNOFF, STOFF): extra values after a vertex's
//     three coordinates and after a face's indices (colours) are ignored.
//   Indexed formats (OBJ, PLY, OFF) keep the file's vertices and their order,
//   unreferenced ones included; nothing is welded. Degenerate triangles
//   (repeated or collinear vertices) are kept as they are: repair is not the
//   reader's business.
//
//   Bad input throws rve::Error whose context names the file, the tow and the
//   line (text) or byte offset (binary) and element: truncated data, counts
//   that disagree with the file, indices out of range, NaN/Inf coordinates,
//   unsupported PLY types or formats, meshes without triangles. Counts in a
//   header are checked against the file size before anything is allocated.
//   A reader never returns a partial mesh.
//
// Writing
//   OBJ, OFF and ASCII PLY write doubles in the shortest form that parses back
//   to the same bits; binary PLY writes double properties; so these read back
//   bit for bit (vertex order and triangles included). Binary STL (the
//   default) writes float32 and reads back equal to the float-rounded mesh,
//   welded; ASCII STL (on request) writes the doubles as above and reads back
//   equal to the mesh welded. Files are written atomically (io/atomic_file.h)
//   and an output that names one of `protected_inputs` is refused.
//
// Thread-safety: every function is reentrant; distinct files may be read and
// written from many threads at once.
#pragma once

#include "core/rve.h"

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace rve::io {

enum class MeshFormat { kStl, kObj, kPly, kOff, kVtk, kVtp, kVtu };

// Format named by the path's extension (case-insensitive: .stl .obj .ply
// .off .vtk, the legacy VTK format, .vtp and .vtu, VTK XML PolyData and
// UnstructuredGrid, and their parallel files .pvtp and .pvtu, read as those);
// nullopt for any other.
std::optional<MeshFormat> format_from_extension(std::string_view path);

// "STL", "OBJ", "PLY", "OFF", "VTK", "VTP", "VTU".
std::string_view format_name(MeshFormat format);

// A VTK multiblock file (.vtm, case-insensitive): an index of data set files,
// not a mesh.
bool is_multiblock(std::string_view path);

// A parallel VTK XML file (.pvtp, .pvtu, case-insensitive): an index of the
// piece files of one data set, read as one mesh (the pieces joined at their
// seams), its piece files recorded as inputs.
bool is_parallel_vtk(std::string_view path);

// The piece files a .pvtp or .pvtu names (<Piece Source=...>, relative ones
// taken from its folder), in its order. Throws rve::Error naming the file and
// the line for a piece file that is missing, not a regular file, not .vtp or
// .vtu, an index of files itself (.vtm, .pvtp, .pvtu) or named twice (by any
// path, or a hard link), when it names none or more than a million. check false: the files are listed as named, whether
// they exist or not, and none when the parallel file does not exist yet
// (what a batch job will read once other jobs have made them). A file whose
// content is no parallel data set names none.
std::vector<std::string> parallel_piece_files(const std::string& path, bool check = true);

// The data set files a .vtm names (its DataSet elements' `file`, relative
// ones taken from the .vtm's folder), in its order; a .vtm named in it is
// listed, then expanded in place. Throws rve::Error naming the .vtm and the
// line for a file that is missing, not a regular file or not a mesh format
// (.vti, .vts: no surface), when it names none, when they nest more than 8
// deep or name more than a million files.
// check false: the files are listed as named, whether they exist or not
// (what a batch job will read once other jobs have made them).
std::vector<std::string> multiblock_files(const std::string& path, bool check = true);

// The same with each DataSet's `name` (empty when it has none): the block
// names ParaView writes, which read_inputs gives the tows.
struct MultiblockEntry {
  std::string file, name;
};
std::vector<MultiblockEntry> multiblock_entries(const std::string& path, bool check = true);

struct ReadOptions {
  bool split_shells = false;  // one tow per connected shell (see rve::compute_shells)
  bool split_groups = false;  // one tow per OBJ o/g group, ASCII STL solid or VTK XML Piece
  std::optional<MeshFormat> format;  // overrides the extension when set
};

// Reads one mesh file into >= 1 tows.
//   Default: one tow named after the file's stem ("dir/yarn_0.stl" -> "yarn_0"),
//   holding every vertex and triangle of the file.
//   split_groups: one tow per group, in order of first appearance, named after
//   the group ("" or no group: the stem); files without groups give one tow.
//   split_shells: one tow per shell, named "<name>.<k>" with k the shell
//   number of compute_shells (so by smallest triangle index), even when there
//   is a single shell. With both, groups are split first, then shells.
//   Split tows hold only the vertices their triangles use, in the file's
//   order, and their triangles in the file's order.
// Throws rve::Error (see above); the error's tow is the file's stem.
std::vector<Tow> read_mesh_file(const std::string& path, const ReadOptions& options = {});

// The same from bytes in memory; `name` plays the stem's part and `source`
// the file name in error messages.
std::vector<Tow> read_mesh_bytes(std::string_view bytes, MeshFormat format,
                                 const std::string& name, const ReadOptions& options = {},
                                 const std::string& source = "");

struct WriteOptions {
  bool ascii = false;  // STL and PLY: ASCII instead of binary (OBJ and OFF are text)
};

// The bytes of `tow` in `format`. Throws rve::Error (with the tow's name and
// the offending vertex or triangle) when the tow has no triangles, an index
// out of range, a non-finite coordinate, or (STL) a coordinate beyond float
// range or more than 2^32-1 triangles.
std::string encode_mesh(const Tow& tow, MeshFormat format, const WriteOptions& options = {});

// Writes encode_mesh(tow, format, options) to `path` atomically. Throws
// rve::Error when `path` is one of `protected_inputs` (same file, by inode),
// its directory does not exist, or the write fails; the old file is then left
// as it was.
void write_mesh_file(const std::string& path, const Tow& tow, MeshFormat format,
                     const std::vector<std::string>& protected_inputs = {},
                     const WriteOptions& options = {});

}  // namespace rve::io
