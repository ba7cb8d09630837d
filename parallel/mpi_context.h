// The MPI environment of one rverepair process, and the few collectives the
// distributed pipeline needs (parallel/distributed.h). mpi.h stays in the
// .cpp: nothing else in the project sees MPI types.
//
// MPI is initialised only when the process was started by mpirun (OpenMPI
// sets OMPI_COMM_WORLD_SIZE, PMIx launchers PMIX_RANK), so the plain binary
// runs without an MPI runtime and with no MPI start-up cost.
//
// Start-up: under OpenMPI's mpirun the rank and size are in the environment
// (OMPI_COMM_WORLD_RANK / _SIZE), so MPI_Init_thread runs on a helper thread
// while the command line is parsed and the input read; the first collective
// waits for it (and checks the rank and size). MPI_Init takes ~0.45 s of wall
// time here, mostly waiting, about as long as reading the default RVE. Other
// launchers: MPI_Init in the constructor.
//
// Threads: TBB workers never call MPI; after start-up only the thread that
// made the context calls MPI (MPI_THREAD_SERIALIZED, since the start-up
// thread is another one).
//
// Every collective must be called by every rank in the same order. Errors:
// each distributed stage catches what it throws and calls check(), so a
// failure on one rank is raised on every rank at the same point and the job
// ends with one exit code instead of hanging in the next collective.
//
// Thread-safety: call from the thread that created the context.
#pragma once

#include <exception>
#include <span>
#include <thread>
#include <vector>

namespace rve::parallel {

class MpiContext {
 public:
  // Initialises MPI when launched by mpirun; otherwise a 1-rank context that
  // touches no MPI function. At most one context per process.
  MpiContext(int* argc, char*** argv);
  ~MpiContext();  // MPI_Finalize when it initialised MPI
  MpiContext(const MpiContext&) = delete;
  MpiContext& operator=(const MpiContext&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool is_root() const { return rank_ == 0; }
  bool distributed() const { return size_ > 1; }

  // Ranks on this node (OMPI_COMM_WORLD_LOCAL_SIZE; 1 when not known).
  int local_size() const;

  // Worker threads for `requested` (0: all cores): under mpirun with several
  // ranks, 0 becomes the cores divided by the ranks on this node (at least
  // 1), so the ranks of one node do not oversubscribe it.
  int threads_for(int requested) const;

  // Waits until MPI is initialised (see start-up above). Code that calls MPI
  // itself (MPI_Initialized and the like) must call this first; the
  // collectives here do.
  void wait_started() const { ready(); }

  // The live context of the process (null when none was created).
  static const MpiContext* current();

  // Collective. When any rank passes a non-null `local` (the exception it
  // caught in this stage), every rank throws: the lowest such rank rethrows
  // its own exception; the others throw a copy (parallel/serialize.h: an
  // rve::Error with the same message and context, std::bad_alloc, or
  // std::runtime_error). Returns normally when no rank failed.
  void check(std::exception_ptr local) const;

  // Keeps the exception of a stage whose check is deferred to the next
  // check() (deferred_stage below); the first one kept wins.
  void defer(std::exception_ptr local) const;
  bool has_deferred() const { return static_cast<bool>(deferred_); }

  // Collective: every rank's bytes, indexed by rank, on every rank (`mine`
  // is moved into its own slot: pass an rvalue to save a copy).
  std::vector<std::vector<char>> allgather(std::vector<char> mine) const;

  // Collective: every other rank's bytes, indexed by rank; this rank's slot
  // is left empty. This rank sends the concatenation of `parts` straight
  // from where they lie (through one 4 MiB staging buffer where a piece
  // spans parts), so a large message is not first copied into one buffer:
  // on this VM every fresh page costs as much as a pass over it. Each
  // received buffer is operator new's storage (aligned for max_align_t), so
  // a receiver may read trivially copyable records of at most that alignment
  // in place.
  std::vector<std::vector<char>> allgather_others(const std::vector<std::span<const char>>& parts) const;

  // Collective: every rank's bytes on rank `root` (others get an empty list).
  std::vector<std::vector<char>> gather(const std::vector<char>& mine, int root) const;

  // Collective: the largest of the ranks' values, on every rank.
  int max(int value) const;
  double max(double value) const;

 private:
  void ready() const;  // waits for the start-up thread; checks its outcome

  int rank_ = 0;
  int size_ = 1;
  bool initialised_ = false;
  mutable std::thread start_;  // MPI_Init_thread, while the input is read
  mutable bool started_ = true;
  mutable int provided_ = 0;
  mutable std::exception_ptr deferred_;  // a deferred stage's error, until the next check
  void no_deferred(const char* what) const;  // a collective other than check() with one pending: a bug (MPI_Abort)
};

// Runs `stage` and, when `mpi` is distributed, checks it on every rank (see
// MpiContext::check); otherwise lets its exception through unchanged. When a
// deferred stage of this rank failed (deferred_stage below), `stage` is
// skipped and the check raises that error on every rank.
template <class F>
void checked_stage(const MpiContext* mpi, F&& stage) {
  if (!mpi || !mpi->distributed()) {
    stage();
    return;
  }
  std::exception_ptr error;
  if (!mpi->has_deferred()) {  // else a deferred stage failed: its error is checked instead
    try {
      stage();
    } catch (...) {
      error = std::current_exception();
    }
  }
  mpi->check(error);
}

// Runs `stage` with its check deferred to the next checked_stage: local
// stages that need no other rank (reading the input, planning the split,
// a rank's own share of the work) run back to back while MPI is still
// starting (the first collective waits for MPI_Init, ~0.3 s here). Once one
// has failed, the following deferred and checked stages of this rank are
// skipped and that check raises its error on every rank. Rule: every
// deferred stage is followed by a checked_stage before any other collective
// (every rank follows the same sequence of stages).
template <class F>
void deferred_stage(const MpiContext* mpi, F&& stage) {
  if (!mpi || !mpi->distributed()) {
    stage();
    return;
  }
  if (mpi->has_deferred()) return;
  try {
    stage();
  } catch (...) {
    mpi->defer(std::current_exception());
  }
}

}  // namespace rve::parallel
