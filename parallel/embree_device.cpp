#include "parallel/embree_device.h"

#include <string>

namespace rve::parallel::embree {
namespace {

// Embree calls the error function on the thread whose API call failed, just
// before it sets that thread's error code; check() on the same thread picks
// the message up. A thread-local string, so concurrent failures on different
// threads do not mix their messages.
thread_local std::string t_last_message;

void on_error(void* /*user*/, RTCError /*code*/, const char* message) noexcept {
  try {
    t_last_message = message ? message : "";
  } catch (...) {
    // Out of memory while copying the message: the error code still gets
    // through check(), only the text is lost.
    t_last_message.clear();
  }
}

[[noreturn]] void throw_error(RTCError code, const char* what, const ErrorContext& where) {
  std::string msg = std::string("Embree ") + what + " failed (" + error_name(code) + ")";
  if (!t_last_message.empty()) msg += ": " + t_last_message;
  t_last_message.clear();
  throw Error(msg, where);
}

RTCDevice create_device() {
  // No configuration string: in particular no "threads=N" (see the header).
  RTCDevice device = rtcNewDevice(nullptr);
  if (!device) {
    // A failed rtcNewDevice sets the error code of the null device.
    throw_error(rtcGetDeviceError(nullptr), "rtcNewDevice", {});
  }
  rtcSetDeviceErrorFunction(device, on_error, nullptr);
  return device;
}

}  // namespace

const char* error_name(RTCError code) noexcept {
  switch (code) {
    case RTC_ERROR_NONE:
      return "RTC_ERROR_NONE";
    case RTC_ERROR_UNKNOWN:
      return "RTC_ERROR_UNKNOWN";
    case RTC_ERROR_INVALID_ARGUMENT:
      return "RTC_ERROR_INVALID_ARGUMENT";
    case RTC_ERROR_INVALID_OPERATION:
      return "RTC_ERROR_INVALID_OPERATION";
    case RTC_ERROR_OUT_OF_MEMORY:
      return "RTC_ERROR_OUT_OF_MEMORY";
    case RTC_ERROR_UNSUPPORTED_CPU:
      return "RTC_ERROR_UNSUPPORTED_CPU";
    case RTC_ERROR_CANCELLED:
      return "RTC_ERROR_CANCELLED";
  }
  return "unknown RTCError";
}

RTCDevice shared_device() {
  // Magic static: initialised once, thread-safe. The device is never released:
  // releasing it during static destruction would call into TBB after TBB may
  // have shut down, and the process is ending anyway. If creation throws, the
  // next call tries again.
  static const RTCDevice device = create_device();
  return device;
}

void check(RTCDevice device, const char* what, const ErrorContext& where) {
  const RTCError code = rtcGetDeviceError(device);
  if (code != RTC_ERROR_NONE) throw_error(code, what, where);
}

SceneHandle new_scene(RTCDevice device, const ErrorContext& where) {
  SceneHandle scene(rtcNewScene(device));
  check(device, "rtcNewScene", where);
  if (!scene) throw Error("Embree rtcNewScene returned no scene", where);
  return scene;
}

GeometryHandle new_geometry(RTCDevice device, RTCGeometryType type, const ErrorContext& where) {
  GeometryHandle geometry(rtcNewGeometry(device, type));
  check(device, "rtcNewGeometry", where);
  if (!geometry) throw Error("Embree rtcNewGeometry returned no geometry", where);
  return geometry;
}

BvhHandle new_bvh(RTCDevice device, const ErrorContext& where) {
  BvhHandle bvh(rtcNewBVH(device));
  check(device, "rtcNewBVH", where);
  if (!bvh) throw Error("Embree rtcNewBVH returned no BVH", where);
  return bvh;
}

}  // namespace rve::parallel::embree
