#include "io/raw_read.h"

#include "core/error.h"

#include <tbb/parallel_for.h>

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <unistd.h>

namespace rve::io {

namespace {

// Closes the descriptor on every path out.
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

constexpr uint64_t kPiece = uint64_t{4} << 20;  // ranges are read in pieces of at most 4 MiB

}  // namespace

void read_ranges(const std::string& path, std::span<const RawRange> ranges) {
  if (ranges.empty()) return;
  Fd f;
  f.fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (f.fd < 0) throw Error(std::string("cannot open for reading: ") + std::strerror(errno), {.file = path});
  // Pieces, so that one large dataset is read by several threads too.
  struct Piece {
    uint64_t offset, bytes;
    char* dest;
  };
  std::vector<Piece> pieces;
  for (const RawRange& r : ranges) {
    for (uint64_t done = 0; done < r.bytes; done += kPiece) {
      pieces.push_back({r.file_offset + done, std::min(kPiece, r.bytes - done), static_cast<char*>(r.dest) + done});
    }
  }
  std::vector<int> failure(pieces.size(), 0);  // errno, or -1 for end of file
  tbb::parallel_for(size_t(0), pieces.size(), [&](size_t i) {
    const Piece& p = pieces[i];
    uint64_t got = 0;
    while (got < p.bytes) {
      const ssize_t n = ::pread(f.fd, p.dest + got, p.bytes - got, static_cast<off_t>(p.offset + got));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        failure[i] = n < 0 ? errno : -1;
        return;
      }
      got += static_cast<uint64_t>(n);
    }
  });
  for (size_t i = 0; i < pieces.size(); ++i) {  // the first failure in file order of the ranges
    if (failure[i] == 0) continue;
    const std::string why = failure[i] < 0 ? "the file ends early" : std::strerror(failure[i]);
    throw Error("cannot read " + std::to_string(pieces[i].bytes) + " bytes at offset " +
                    std::to_string(pieces[i].offset) + ": " + why,
                {.file = path});
  }
}

}  // namespace rve::io
