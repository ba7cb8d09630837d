#include "io/versions.h"

#include <expat.h>
#include <hdf5.h>
#include <lz4.h>
#include <lzma.h>
#include <zlib.h>

namespace rve::io {

std::string library_versions() {
  unsigned major = 0, minor = 0, release = 0;
  std::string s = H5get_libversion(&major, &minor, &release) < 0
                      ? "HDF5 (unknown version)"
                      : "HDF5 " + std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(release);
  const XML_Expat_Version e = XML_ExpatVersionInfo();
  s += ", expat " + std::to_string(e.major) + "." + std::to_string(e.minor) + "." + std::to_string(e.micro);
  return s + ", zlib " + zlibVersion() + ", LZ4 " + LZ4_versionString() + ", xz " + lzma_version_string();
}

}  // namespace rve::io
