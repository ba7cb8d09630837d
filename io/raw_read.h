// Parallel reads of byte ranges of one file (pread on one descriptor, the
// ranges as TBB tasks). The HDF5 reader uses it for the raw data of the
// uncompressed datasets whose place in the file HDF5 reports
// (H5File::raw_extents), so the copy from the page cache, the page faults of
// the fresh arrays and the validation run on every thread instead of inside
// the serial HDF5 library.
#pragma once

#include <cstdint>
#include <span>
#include <string>

namespace rve::io {

struct RawRange {
  uint64_t file_offset = 0;
  uint64_t bytes = 0;
  void* dest = nullptr;  // `bytes` writable bytes
};

// Copies every range of file `path` into its destination; the ranges must not
// overlap in memory. Throws rve::Error naming the file when it cannot be
// opened or a range lies past its end.
void read_ranges(const std::string& path, std::span<const RawRange> ranges);

}  // namespace rve::io
