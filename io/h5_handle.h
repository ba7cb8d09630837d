// RAII access to HDF5 files: identifiers that close themselves, and an H5File
// with typed helpers for groups, datasets and attributes, on which the RVE
// store (io/h5_store.h) and later writers (curves, constraints) are built.
//
// This header does not include <hdf5.h>, so any target may use it; code in io/
// that needs the raw C API gets the identifier with id() and includes <hdf5.h>
// itself. `Id` is HDF5 1.10's hid_t (int64_t; checked in h5_handle.cpp).
//
// Errors: every HDF5 call is checked; a failure throws rve::Error whose
// context names the file and whose message names the object path and the
// reason HDF5 gave ("HDF5: cannot open dataset '/tows/000003/vertices':
// object 'vertices' doesn't exist"). HDF5's own printing of its error stack is
// switched off for the whole process the first time this module is used.
//
// Determinism: a file made by H5File::create holds no time stamps (object time
// tracking is off for the root group, every group and every dataset) and is
// written with fixed library version bounds (1.8 object formats, so HDF5 >= 1.8
// and ParaView read it). Writing the same calls in the same order gives the
// same bytes.
//
// Thread safety: the serial HDF5 library is not thread-safe. Use this module
// from one thread at a time in the whole process (the MPI path gathers to one
// writer); distinct objects give no exemption.
#pragma once

#include <concepts>
#include <cstddef>
#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

namespace rve::io {

namespace h5 {

using Id = int64_t;  // hid_t

// The element types the typed helpers store; each maps to a fixed
// little-endian HDF5 type in the file (double -> H5T_IEEE_F64LE, int32_t ->
// H5T_STD_I32LE, ...), whatever the machine.
template <class T>
concept Scalar = std::same_as<T, double> || std::same_as<T, float> ||
                 std::same_as<T, int8_t> || std::same_as<T, uint8_t> ||
                 std::same_as<T, int32_t> || std::same_as<T, uint32_t> ||
                 std::same_as<T, int64_t> || std::same_as<T, uint64_t>;

// Owns one HDF5 identifier and closes it with the function of its kind.
// Move-only. The destructor closes quietly; close() reports failure.
class Handle {
 public:
  enum class Kind : uint8_t {
    kFile, kGroup, kDataset, kDataspace, kDatatype, kPropList, kAttribute, kObject
  };

  Handle() = default;
  // Takes ownership of `id` (must be a valid identifier of `kind`).
  Handle(Id id, Kind kind) : id_(id), kind_(kind) {}
  ~Handle();
  Handle(Handle&& o) noexcept : id_(o.id_), kind_(o.kind_) { o.id_ = -1; }
  Handle& operator=(Handle&& o) noexcept;
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;

  Id get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  // Closes now; throws rve::Error (context: `file`) when HDF5 reports failure.
  void close(const std::string& file = {});

 private:
  Id id_ = -1;
  Kind kind_ = Kind::kFile;
};

// What a stored dataset or attribute holds.
enum class TypeClass : uint8_t { kInteger, kFloat, kString, kOther };

struct DataInfo {
  std::vector<uint64_t> shape;  // one entry per dimension; empty for a scalar
  TypeClass type = TypeClass::kOther;
  size_t type_size = 0;  // bytes per element in the file (strings: fixed length, 0 if variable)
  uint64_t num_elements() const;
};

}  // namespace h5

// How a dataset is laid out in the file.
struct DatasetOptions {
  uint64_t chunk_rows = 65536;  // rows per chunk (clamped to [1, rows]) of a chunked dataset; > 0
  int gzip_level = 0;           // 0: no compression; 1..9: deflate level (chunked)
  bool chunk_uncompressed = false;  // chunk an uncompressed dataset too (as the first releases wrote)
};

// An open HDF5 file. Object paths are absolute ("/tows/000003/vertices").
// Move-only; the destructor closes quietly, close() reports failure (a full
// disk shows up there).
class H5File {
 public:
  enum class Mode : uint8_t { kReadOnly, kReadWrite };

  // Creates (truncates) `path` with the deterministic settings described at
  // the top of this header.
  static H5File create(const std::string& path);
  // Opens an existing file. Throws rve::Error when it is missing or not HDF5.
  static H5File open(const std::string& path, Mode mode = Mode::kReadOnly);

  H5File(H5File&&) noexcept = default;
  H5File& operator=(H5File&&) noexcept = default;
  ~H5File() = default;

  const std::string& path() const { return path_; }
  h5::Id id() const { return file_.get(); }  // raw hid_t for io-internal code
  void close() {
    group_path_.clear();
    group_.close(path_);
    file_.close(path_);
  }

  // --- writing (file from create() or opened kReadWrite) ------------------
  // Creates group `path`; its parent must exist. No time stamps.
  void create_group(const std::string& path);

  // Writes `data` (rows by cols, row-major) as a new dataset at `path`; its
  // group must exist. cols == 0 makes a 1-D dataset of `rows` elements. With
  // gzip_level > 0 (or chunk_uncompressed) a dataset with rows > 0 is chunked
  // (chunk = min(chunk_rows, rows) rows) and deflated if gzip_level > 0;
  // otherwise one of up to 16 KiB is compact (kept in its object header) and
  // a larger one contiguous; an empty one is contiguous. `data` may be null
  // when rows == 0.
  template <h5::Scalar T>
  void write_dataset(const std::string& path, const T* data, uint64_t rows, uint64_t cols,
                     const DatasetOptions& options = {});

  // Attributes on the object at `object` ("/" for the root group). The name
  // must not exist yet. Strings are stored fixed-length, NUL-terminated,
  // UTF-8; they must not contain '\0'. A zero-length array is allowed.
  template <h5::Scalar T>
  void write_attribute(const std::string& object, const std::string& name, const T* values,
                       size_t count);
  template <h5::Scalar T>
  void write_attribute(const std::string& object, const std::string& name, T value);  // scalar
  void write_attribute(const std::string& object, const std::string& name,
                       const std::string& value);  // scalar string
  void write_attribute(const std::string& object, const std::string& name,
                       const std::vector<std::string>& values);  // 1-D string array

  // A scalar fixed-length string dataset (UTF-8, NUL-terminated, contiguous)
  // for text too long for an attribute (HDF5 1.8 attributes hold < 64 KiB),
  // e.g. a JSON report. `text` must not contain '\0'.
  void write_string_dataset(const std::string& path, const std::string& text);

  // Removes a link (group or dataset) or an attribute; throws if absent.
  void remove(const std::string& path);
  void remove_attribute(const std::string& object, const std::string& name);

  // --- reading -------------------------------------------------------------
  // True when every component of `path` exists (no error if a parent is missing).
  bool exists(const std::string& path) const;
  bool is_group(const std::string& path) const;    // exists and is a group
  bool is_dataset(const std::string& path) const;  // exists and is a dataset
  bool has_attribute(const std::string& object, const std::string& name) const;
  // Names of the links in group `path`, in ascending name order.
  std::vector<std::string> list_group(const std::string& path) const;

  h5::DataInfo dataset_info(const std::string& path) const;
  h5::DataInfo attribute_info(const std::string& object, const std::string& name) const;

  // Reads the whole dataset into `out`, which holds `count` elements; throws
  // unless the dataset has exactly `count` elements of a matching class
  // (integer for integer T, float for floating T). HDF5 converts sizes.
  template <h5::Scalar T>
  void read_dataset(const std::string& path, T* out, uint64_t count) const;

  // Where the `count` elements of dataset `path` lie in the file when they
  // can be read without HDF5: stored as T's native type, unfiltered, and
  // contiguous or chunked (whole rows per chunk) with all storage allocated.
  // One extent per block, in element order; empty when that does not hold
  // (compact, filtered, converted, or not allocated): read_dataset then.
  struct RawExtent {
    uint64_t file_offset = 0;  // bytes from the start of the file
    uint64_t first = 0;        // first element
    uint64_t count = 0;        // elements
  };
  template <h5::Scalar T>
  std::vector<RawExtent> raw_extents(const std::string& path, uint64_t count) const;

  // Reads a numeric attribute (scalar or any shape, flattened); throws unless
  // its class matches T.
  template <h5::Scalar T>
  std::vector<T> read_attribute(const std::string& object, const std::string& name) const;
  // A scalar (or one-element) string attribute, fixed or variable length.
  std::string read_string_attribute(const std::string& object, const std::string& name) const;
  // A scalar string dataset (as write_string_dataset writes it; variable-length
  // strings are accepted too).
  std::string read_string_dataset(const std::string& path) const;
  // A 1-D string attribute, fixed or variable length.
  std::vector<std::string> read_string_array_attribute(const std::string& object,
                                                       const std::string& name) const;

 private:
  H5File(std::string path, h5::Handle file) : path_(std::move(path)), file_(std::move(file)) {}

  // The group that writes go to: the last one created (or opened for a
  // write), kept open so that its datasets and attributes are created by a
  // name relative to it instead of a lookup from the root each (a repaired
  // RVE has thousands of small groups). Returns it and the leaf name of
  // `path`, or the file and `path` when `path` lies in the root group.
  std::pair<h5::Id, std::string> parent_of(const std::string& path);
  h5::Id object_for_write(const std::string& object);  // `object` itself, via the cache when it is the group

  // Property lists shared by the writes (creating and closing a list per
  // object was a fifth of the time of a repaired RVE's thousands of small
  // groups and datasets); made on first use.
  h5::Id untimed_group_plist();
  h5::Id unchunked_plist(bool compact);  // untimed, compact or contiguous, never filled
  h5::Id uncached_plist();               // dataset access without a chunk cache

  std::string path_;
  h5::Handle file_;
  std::string group_path_;  // of group_; empty when none is open
  h5::Handle group_;
  h5::Handle gcpl_, dcpl_compact_, dcpl_contiguous_, dapl_;
};

}  // namespace rve::io
