// The RVE store: an Rve in one HDF5 file, plus its XDMF companion (io/xdmf.h).
//
// ===========================================================================
// RVE HDF5 format, version 1
// ===========================================================================
// All numbers little-endian; all strings fixed-length, NUL-terminated, UTF-8
// (readers also accept variable-length strings). "[k]" is a 1-D array of k.
// Files hold no time stamps and use HDF5 1.8 object formats (library version
// bounds fixed to 1.8), so the same Rve gives the same bytes.
//
// /rve                      group: the cell and where the data came from
//   @format_version         int32 scalar, 1
//   @units                  string scalar, e.g. "mm"
//   @domain_min             float64 [3], the cell's lower corner (x, y, z)
//   @domain_max             float64 [3], the cell's upper corner; an empty
//                           (unknown) box is stored as +inf / -inf
//   @periodic               int8 [3], 1 where the cell is periodic along x, y, z, else 0
//   @tool_version           string scalar, the version of the writing tool
//   @input_paths            string [n_inputs], the input files, in the given order
//   @input_sha256           string [n_inputs], hex SHA-256 of each input's bytes
//   @input_bytes            uint64 [n_inputs], size of each input in bytes
//   @parameter_keys         string [n_params], parameter names, in the given order
//   @parameter_values       string [n_params], parameter values, same order
//                           (n_inputs and n_params may be 0: zero-length arrays)
// /tows                     group
//   @num_tows               int64 scalar, n
//   /tows/<i>               group for tow i = 0 .. n-1, named by i in decimal,
//                           zero-padded to w = max(6, digits(n - 1)) characters
//                           ("000012"), so name order (h5ls) is tow order;
//                           /tows holds exactly these n groups
//     @name                 string scalar, the tow's name (may contain spaces)
//     vertices              float64 dataset, N x 3 (x, y, z per row)
//     triangles             int32 dataset, M x 3, 0-based rows of `vertices`,
//                           counter-clockwise seen from outside
//   Uncompressed (the default), both datasets are contiguous (compact up to
//   16 KiB); deflated, they are chunked by rows (chunk = min(chunk_rows,
//   rows) x 3, default 65536 rows); when empty (0 rows) they are contiguous. Every coordinate is finite and every index is in [0, N).
// ===========================================================================
//
// Thread safety: see io/h5_handle.h (one thread at a time in the process).
#pragma once

#include "core/rve.h"
#include "io/h5_handle.h"
#include "io/xdmf.h"

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace rve::io {

inline constexpr int32_t kRveFormatVersion = 1;

struct H5WriteOptions {
  int gzip_level = 0;           // 0: uncompressed (~1.5 GB/s); 1..9: deflate (level 1 ~0.2 GB/s)
  uint64_t chunk_rows = 65536;  // rows per chunk of each deflated vertices / triangles dataset; > 0
  bool chunk_uncompressed = false;  // chunk the uncompressed datasets too (the layout of the first releases)
  bool write_xdmf = true;       // also write <stem>.xmf beside the .h5
};

// Adds objects to the file after /rve and /tows are written (curves,
// constraints, ...) and returns the XDMF grids for them (may be empty).
using H5Extension = std::function<std::vector<XdmfGrid>(H5File& file)>;

// Writes `rve` to `path` in format version 1, atomically: the data goes to a
// temporary file beside `path` that replaces `path` only when complete, so a
// failure leaves the old file (or none). With options.write_xdmf the XDMF
// document goes to xdmf_path_for(path) the same way (committed right after the
// .h5). `extension`, if set, runs before the file is closed.
// Throws rve::Error (nothing written) when `path` or its .xmf is one of
// `protected_inputs`, the directory is missing, the options are invalid, or a
// tow has a non-finite coordinate, an index out of range or more than 2^31-1
// vertices; throws rve::Error (old file kept) when writing fails.
void write_rve_hdf5(const std::string& path, const Rve& rve, const H5WriteOptions& options = {},
                    const std::vector<std::string>& protected_inputs = {},
                    const H5Extension& extension = {});

// Reads a file written by write_rve_hdf5 (format version 1). Every value comes
// back bit for bit. Throws rve::Error naming the file, the tow and the object
// when the file is missing, not HDF5, of another format_version, or misses or
// misshapes any object of the format, or holds a non-finite coordinate or an
// index out of range.
Rve read_rve_hdf5(const std::string& path);

// --- building blocks for writers and readers of later versions ------------

// "000012": the group name of tow `index` in a file of `num_tows` tows.
std::string tow_group_name(size_t index, size_t num_tows);
// "/tows/000012".
std::string tow_group_path(size_t index, size_t num_tows);
// `h5_path` with its extension replaced by ".xmf" ("out/a.h5" -> "out/a.xmf").
std::string xdmf_path_for(const std::string& h5_path);

// Throws rve::Error (context: `file`, the tow, the element) unless every
// coordinate of `tow` is finite, every index is in [0, #V) and #V < 2^31.
void validate_tow(const Tow& tow, size_t index, const std::string& file);

// Writes /rve and /tows into `file` (fresh, open for writing). Does not
// validate; write_rve_hdf5 does.
void write_rve_groups(H5File& file, const Rve& rve, const H5WriteOptions& options);
// The same with another @format_version (later versions that extend /rve and
// /tows, io/repair_store.h); the overload above writes kRveFormatVersion.
void write_rve_groups(H5File& file, const Rve& rve, const H5WriteOptions& options,
                      int32_t format_version);
// Reads and validates /rve and /tows of `file`; accepts exactly
// `format_version` (what @format_version must be).
Rve read_rve_groups(const H5File& file, int32_t format_version = kRveFormatVersion);

}  // namespace rve::io
