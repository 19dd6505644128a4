#pragma once
// A communicator between the processes of one run (docs/scaling.md): MPI's when holocl is built with HOLOCL_MPI
// and the process was started by an MPI launcher (mpirun), else a single rank that reduces and broadcasts to
// itself. The header does not need mpi.h; an application that includes <mpi.h> before it can wrap its own
// MPI_Comm (Comm(MPI_Comm)).
//
// Reductions are deterministic and identical on every rank: allreduce_sum splits the vector into P slices, rank j
// receives every rank's slice j and sums them in rank order (0 + 1 + ... + P−1) in the vector's own precision,
// then every rank gathers the summed slices (MPI_Alltoallv + MPI_Allgatherv: the 2·(P−1)/P·n elements per rank of
// a ring all-reduce, independent of the algorithm the MPI library would pick for MPI_Allreduce).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace holocl {

class Comm {
 public:
  /// One rank (Comm::self()).
  Comm();
  /// One rank, no MPI involved: every collective is a no-op.
  static Comm self();
  /// MPI_COMM_WORLD when built with MPI and either MPI is already initialized (by the application) or the process
  /// was started by an MPI launcher (OMPI_COMM_WORLD_SIZE, PMI_SIZE or PMIX_RANK set), in which case MPI is
  /// initialized here and finalized at exit; else self(). The first call is collective over the launched ranks.
  static Comm world();
  /// True when this library was built with MPI (HOLOCL_MPI).
  static bool mpi_available() noexcept;
  /// Wraps an application's MPI communicator, given as the bytes of its handle (Comm(MPI_Comm) below passes
  /// them); collective over that communicator (it computes the node-local rank). Throws holocl::Error when
  /// built without MPI or when MPI is not initialized.
  static Comm from_native(const void* handle, std::size_t handle_bytes);
#if defined(MPI_VERSION)
  explicit Comm(MPI_Comm comm) : Comm(from_native(&comm, sizeof comm)) {}
#endif

  int rank() const noexcept { return rank_; }
  int size() const noexcept { return size_; }
  /// The rank among the ranks of this node (the device index a rank takes; Device::select).
  int local_rank() const noexcept { return local_rank_; }
  bool is_root() const noexcept { return rank_ == 0; }

  /// In place: every rank ends with Σ_r data_r, summed in rank order (see above), bitwise equal on every rank.
  void allreduce_sum(float* data, std::size_t n) const;
  void allreduce_sum(double* data, std::size_t n) const;
  void allreduce_sum(std::vector<float>& v) const { allreduce_sum(v.data(), v.size()); }
  void allreduce_sum(std::vector<double>& v) const { allreduce_sum(v.data(), v.size()); }
  /// `bytes` bytes from `root` to every rank.
  void broadcast(void* data, std::size_t bytes, int root = 0) const;
  /// A string (of any length) from `root`; the others' strings are replaced.
  void broadcast(std::string& s, int root = 0) const;
  void barrier() const;
  /// Prints "holocl: rank R of P: message" to stderr and ends every rank of the communicator with `code`
  /// (MPI_Abort; std::exit on one rank without MPI).
  [[noreturn]] void abort(int code, const std::string& message) const;

  /// The MPI communicator behind it (defined in runtime/comm.cpp only).
  struct Native;

 private:
  std::shared_ptr<Native> native_;  ///< the MPI_Comm; empty for self()
  int rank_ = 0, size_ = 1, local_rank_ = 0;
};

/// The node-local rank an MPI launcher announces (OMPI_COMM_WORLD_LOCAL_RANK, MPI_LOCALRANKID, SLURM_LOCALID),
/// 0 without one; read from the environment alone, so that it works before and without MPI_Init.
int launcher_local_rank() noexcept;

}  // namespace holocl
