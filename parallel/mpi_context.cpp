// MPI calls of the project. Messages are byte buffers sent in pieces of
// 4 MiB (kChunk; MPI counts are int), by broadcast from each rank in turn
// (allgather) or point to point (gather); for the few ranks and few messages
// per run here that costs the same as MPI_Allgatherv and has no 2 GiB limit.
// MPI errors use the default handler (MPI_ERRORS_ARE_FATAL): the job aborts,
// it does not hang.
//
// Waiting ranks sleep: every collective is non-blocking, completed by
// MPI_Test, first without a pause for 1 ms, then with a sleep that backs off
// from 20 us to 1 ms. A blocking call
// spins at 100 % CPU, and on a node shared by several ranks (or with other
// jobs) the spinning rank takes the core of the rank it waits for: measured
// on 2 cores with 2 ranks and other load, the spinning version was slower
// than one rank. The cost is at most ~1 ms per collective, a few per run.
#include "parallel/mpi_context.h"

#include "core/error.h"
#include "parallel/serialize.h"

#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <thread>

namespace rve::parallel {

namespace {

const MpiContext* g_current = nullptr;

// Bytes are broadcast in pieces of this size, each completed before the next
// (see wait_for).
constexpr size_t kChunk = size_t(4) << 20;

bool launched_by_mpirun() {
  return std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr || std::getenv("PMIX_RANK") != nullptr;
}

// A non-negative integer environment variable, or -1.
int env_int(const char* name) {
  const char* v = std::getenv(name);
  if (!v || !*v) return -1;
  char* end = nullptr;
  const long x = std::strtol(v, &end, 10);
  return *end == 0 && x >= 0 && x < (1L << 30) ? static_cast<int>(x) : -1;
}

// Completes `request`: tests without a pause for the first millisecond, then
// sleeps between tests (see the top of the file). MPI moves a message only
// inside a test, so a transfer between two ranks that are both waiting runs
// at full speed in the first millisecond, and a rank waiting for a busy one
// soon sleeps. With whole large messages, the sleeps between tests stalled
// the transfer itself: ~100 MB took seconds; in 4 MiB pieces (kChunk), each
// completes within its first millisecond once both ranks are there.
void wait_for(MPI_Request& request) {
  const auto spin_until = std::chrono::steady_clock::now() + std::chrono::milliseconds(1);
  auto pause = std::chrono::microseconds(20);
  for (;;) {
    int done = 0;
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (done) return;
    if (std::chrono::steady_clock::now() < spin_until) continue;
    std::this_thread::sleep_for(pause);
    pause = std::min(pause * 2, std::chrono::microseconds(1000));
  }
}

void bcast(void* data, int count, MPI_Datatype type, int root) {
  MPI_Request request;
  MPI_Ibcast(data, count, type, root, MPI_COMM_WORLD, &request);
  wait_for(request);
}

template <class T>
T allreduce(T value, MPI_Datatype type, MPI_Op op) {
  T out = value;
  MPI_Request request;
  MPI_Iallreduce(&value, &out, 1, type, op, MPI_COMM_WORLD, &request);
  wait_for(request);
  return out;
}

void bcast_bytes(std::vector<char>& bytes, int root, int rank) {
  uint64_t n = bytes.size();
  bcast(&n, 1, MPI_UINT64_T, root);
  if (rank != root) bytes.resize(n);
  for (size_t at = 0; at < n; at += kChunk) {
    const int len = static_cast<int>(std::min(kChunk, n - at));
    bcast(bytes.data() + at, len, MPI_BYTE, root);
  }
}

void send(const void* data, int count, MPI_Datatype type, int to, int tag) {
  MPI_Request request;
  MPI_Isend(data, count, type, to, tag, MPI_COMM_WORLD, &request);
  wait_for(request);
}

void recv(void* data, int count, MPI_Datatype type, int from, int tag) {
  MPI_Request request;
  MPI_Irecv(data, count, type, from, tag, MPI_COMM_WORLD, &request);
  wait_for(request);
}

}  // namespace

MpiContext::MpiContext(int* argc, char*** argv) {
  if (g_current) throw Error("more than one MpiContext in the process");
  if (launched_by_mpirun()) {
    initialised_ = true;
    const int rank = env_int("OMPI_COMM_WORLD_RANK"), size = env_int("OMPI_COMM_WORLD_SIZE");
    if (rank >= 0 && size > rank) {
      rank_ = rank, size_ = size, started_ = false;
      // argc/argv stay with the main thread (CLI11 reads them meanwhile).
      start_ = std::thread([this] { MPI_Init_thread(nullptr, nullptr, MPI_THREAD_SERIALIZED, &provided_); });
    } else {
      MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided_);
      MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
      MPI_Comm_size(MPI_COMM_WORLD, &size_);
    }
  }
  g_current = this;
}

MpiContext::~MpiContext() {
  g_current = nullptr;
  if (!initialised_) return;
  if (start_.joinable()) start_.join();
  MPI_Finalize();
}

void MpiContext::ready() const {
  if (started_) return;
  start_.join();
  started_ = true;
  int rank = -1, size = -1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  // Started on another thread: the main thread may call MPI only with
  // SERIALIZED support; and the environment must have told the truth.
  if (provided_ < MPI_THREAD_SERIALIZED || rank != rank_ || size != size_) {
    std::fprintf(stderr, "MPI start-up: thread support %d (need %d), rank %d of %d (environment: %d of %d)\n",
                 provided_, MPI_THREAD_SERIALIZED, rank, size, rank_, size_);
    MPI_Abort(MPI_COMM_WORLD, 5);
  }
}

const MpiContext* MpiContext::current() { return g_current; }

int MpiContext::local_size() const {
  const int n = env_int("OMPI_COMM_WORLD_LOCAL_SIZE");
  return n > 0 ? n : 1;
}

int MpiContext::threads_for(int requested) const {
  if (requested > 0 || !distributed()) return requested;
  const int cores = static_cast<int>(std::thread::hardware_concurrency());
  return std::max(1, cores / local_size());
}

void MpiContext::check(std::exception_ptr local) const {
  if (!distributed()) {
    if (local) std::rethrow_exception(local);
    return;
  }
  if (deferred_) {  // the earlier failure comes first (later stages were skipped)
    local = deferred_;
    deferred_ = nullptr;
  }
  ready();
  const int first = allreduce(local ? rank_ : size_, MPI_INT, MPI_MIN);
  if (first == size_) return;
  std::vector<char> bytes;
  if (rank_ == first) bytes = serialize_exception(local);
  bcast_bytes(bytes, first, rank_);
  if (rank_ == first) std::rethrow_exception(local);
  throw_serialized_exception(bytes);
}

void MpiContext::defer(std::exception_ptr local) const {
  if (!deferred_) deferred_ = local;
}

void MpiContext::no_deferred(const char* what) const {
  // A bug (a deferred stage not followed by a checked one): only this rank
  // knows, and the others wait in the collective, so the job ends here.
  if (!deferred_) return;
  std::fprintf(stderr, "internal error: MPI %s with a deferred stage's error unchecked\n", what);
  ready();  // (MPI_Abort needs MPI started)
  MPI_Abort(MPI_COMM_WORLD, 5);
}

std::vector<std::vector<char>> MpiContext::allgather(std::vector<char> mine) const {
  std::vector<std::vector<char>> all = allgather_others({{mine.data(), mine.size()}});
  all[rank_] = std::move(mine);
  return all;
}

std::vector<std::vector<char>> MpiContext::allgather_others(const std::vector<std::span<const char>>& parts) const {
  no_deferred("allgather_others");
  std::vector<std::vector<char>> all(size_);
  if (!distributed()) return all;
  ready();
  std::vector<char> stage;
  for (int r = 0; r < size_; ++r) {
    if (r != rank_) {
      bcast_bytes(all[r], r, rank_);
      continue;
    }
    // As bcast_bytes, the pieces taken from the parts in order.
    uint64_t n = 0;
    for (const std::span<const char>& p : parts) n += p.size();
    bcast(&n, 1, MPI_UINT64_T, r);
    size_t part = 0, in_part = 0;  // the next byte to send: parts[part][in_part]
    for (size_t at = 0; at < n; at += kChunk) {
      const size_t len = std::min(kChunk, static_cast<size_t>(n - at));
      while (in_part == parts[part].size()) ++part, in_part = 0;  // (skips empty parts)
      if (parts[part].size() - in_part >= len) {  // within one part: sent from it
        bcast(const_cast<char*>(parts[part].data() + in_part), static_cast<int>(len), MPI_BYTE, r);
        in_part += len;
        continue;
      }
      stage.resize(kChunk);
      for (size_t filled = 0; filled < len;) {
        while (in_part == parts[part].size()) ++part, in_part = 0;
        const size_t k = std::min(len - filled, parts[part].size() - in_part);
        std::copy_n(parts[part].data() + in_part, k, stage.data() + filled);
        filled += k, in_part += k;
      }
      bcast(stage.data(), static_cast<int>(len), MPI_BYTE, r);
    }
  }
  return all;
}

std::vector<std::vector<char>> MpiContext::gather(const std::vector<char>& mine, int root) const {
  no_deferred("gather");
  std::vector<std::vector<char>> all;
  if (!distributed()) {
    all.push_back(mine);
    return all;
  }
  ready();
  const int tag = 7;
  if (rank_ != root) {
    uint64_t n = mine.size();
    send(&n, 1, MPI_UINT64_T, root, tag);
    for (size_t at = 0; at < n; at += kChunk) {
      const int len = static_cast<int>(std::min(kChunk, n - at));
      send(mine.data() + at, len, MPI_BYTE, root, tag);
    }
    return all;
  }
  all.resize(size_);
  for (int r = 0; r < size_; ++r) {
    if (r == root) {
      all[r] = mine;
      continue;
    }
    uint64_t n = 0;
    recv(&n, 1, MPI_UINT64_T, r, tag);
    all[r].resize(n);
    for (size_t at = 0; at < n; at += kChunk) {
      const int len = static_cast<int>(std::min(kChunk, n - at));
      recv(all[r].data() + at, len, MPI_BYTE, r, tag);
    }
  }
  return all;
}

int MpiContext::max(int value) const {
  if (!distributed()) return value;
  no_deferred("max");
  ready();
  return allreduce(value, MPI_INT, MPI_MAX);
}

double MpiContext::max(double value) const {
  if (!distributed()) return value;
  no_deferred("max");
  ready();
  return allreduce(value, MPI_DOUBLE, MPI_MAX);
}

}  // namespace rve::parallel
