// RAII handles for Embree 3 objects and the process-wide Embree device.
//
// Embree reports failures through a per-thread error code (rtcGetDeviceError)
// and an optional error callback. The shared device's callback stores the
// message in a thread-local slot; check() reads the calling thread's pending
// code and throws rve::Error with that message and the caller's context. So:
// call an Embree function, then check() on the same thread.
//
// Internal to the parallel module: only parallel/*.cpp (and their tests)
// include this header, because it pulls in <embree3/rtcore.h>.
#pragma once

#include "core/error.h"

#include <embree3/rtcore.h>
#include <embree3/rtcore_builder.h>

#include <utility>

namespace rve::parallel::embree {

// A reference-counted Embree handle. Construction from a raw handle adopts the
// one reference rtcNew* returns; copying retains, destruction releases.
template <typename H, void (*Retain)(H), void (*Release)(H)>
class Handle {
 public:
  Handle() = default;
  explicit Handle(H h) noexcept : h_(h) {}
  Handle(const Handle& o) noexcept : h_(o.h_) {
    if (h_) Retain(h_);
  }
  Handle(Handle&& o) noexcept : h_(std::exchange(o.h_, nullptr)) {}
  Handle& operator=(Handle o) noexcept {
    std::swap(h_, o.h_);
    return *this;
  }
  ~Handle() {
    if (h_) Release(h_);
  }

  H get() const noexcept { return h_; }
  explicit operator bool() const noexcept { return h_ != nullptr; }

 private:
  H h_ = nullptr;
};

using DeviceHandle = Handle<RTCDevice, rtcRetainDevice, rtcReleaseDevice>;
using SceneHandle = Handle<RTCScene, rtcRetainScene, rtcReleaseScene>;
using GeometryHandle = Handle<RTCGeometry, rtcRetainGeometry, rtcReleaseGeometry>;
using BvhHandle = Handle<RTCBVH, rtcRetainBVH, rtcReleaseBVH>;

// The process-wide device, created on the first call (thread-safe) and kept
// until the process ends. It is created without a "threads=" setting, so
// Embree does not install a tbb::global_control of its own: its builds and
// rtcCollide run on the calling thread's TBB arena and obey the caller's
// tbb::global_control. Embree devices are thread-safe: scenes may be created,
// committed and collided from many threads at once.
// Throws rve::Error if Embree cannot create the device (e.g. unsupported CPU).
RTCDevice shared_device();

// Throws rve::Error if the calling thread has a pending error on `device`
// (clearing it); the message names `what` (the Embree call), the error code
// and Embree's own message. No-op when there is no pending error.
void check(RTCDevice device, const char* what, const ErrorContext& where = {});

// rtcNewScene / rtcNewGeometry / rtcNewBVH on `device`, followed by check():
// never return a null handle.
SceneHandle new_scene(RTCDevice device, const ErrorContext& where = {});
GeometryHandle new_geometry(RTCDevice device, RTCGeometryType type, const ErrorContext& where = {});
BvhHandle new_bvh(RTCDevice device, const ErrorContext& where = {});

// "RTC_ERROR_OUT_OF_MEMORY" etc.
const char* error_name(RTCError code) noexcept;

}  // namespace rve::parallel::embree
