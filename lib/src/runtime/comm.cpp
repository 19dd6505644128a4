#include "holocl/comm.hpp"

#include <algorithm>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "holocl/error.hpp"

#ifdef HOLOCL_MPI
// The C API only: Open MPI's deprecated C++ bindings would need libmpi_cxx.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace holocl {

namespace {
const char* env(const char* name) {
  const char* v = std::getenv(name);
  return v && *v ? v : nullptr;
}
bool launched_by_mpi() { return env("OMPI_COMM_WORLD_SIZE") || env("PMI_SIZE") || env("PMIX_RANK") || env("PMI_RANK"); }
}  // namespace

int launcher_local_rank() noexcept {
  for (const char* name : {"OMPI_COMM_WORLD_LOCAL_RANK", "MPI_LOCALRANKID", "SLURM_LOCALID"})
    if (const char* v = env(name)) return std::max(0, std::atoi(v));
  return 0;
}

bool Comm::mpi_available() noexcept {
#ifdef HOLOCL_MPI
  return true;
#else
  return false;
#endif
}

#ifdef HOLOCL_MPI
struct Comm::Native {
  MPI_Comm comm;
};

namespace {
void finalize_at_exit() {
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (!finalized) MPI_Finalize();
}
// Element counts of one MPI call are ints: longer vectors go through in chunks of this many elements.
constexpr std::size_t kChunk = std::size_t(1) << 26;

template <class T>
void allreduce_chunk(MPI_Comm comm, int P, int r, T* data, std::size_t m, MPI_Datatype type) {
  std::vector<int> counts(P), displs(P);
  for (int j = 0; j < P; ++j) {
    const std::size_t lo = m * std::size_t(j) / std::size_t(P), hi = m * std::size_t(j + 1) / std::size_t(P);
    displs[j] = int(lo);
    counts[j] = int(hi - lo);
  }
  const std::size_t s = std::size_t(counts[r]);
  std::vector<T> recv(s * std::size_t(P));
  std::vector<int> rcounts(P, int(s)), rdispls(P);
  for (int j = 0; j < P; ++j) rdispls[j] = int(s * std::size_t(j));
  MPI_Alltoallv(data, counts.data(), displs.data(), type, recv.data(), rcounts.data(), rdispls.data(), type, comm);
  T* mine = data + displs[r];
  for (std::size_t i = 0; i < s; ++i) {
    T acc = recv[i];
    for (int j = 1; j < P; ++j) acc += recv[s * std::size_t(j) + i];
    mine[i] = acc;
  }
  MPI_Allgatherv(MPI_IN_PLACE, 0, type, data, counts.data(), displs.data(), type, comm);
}

template <class T>
void allreduce(const Comm::Native* n, int P, int r, T* data, std::size_t count, MPI_Datatype type) {
  if (!n || P == 1) return;
  for (std::size_t off = 0; off < count; off += kChunk)
    allreduce_chunk(n->comm, P, r, data + off, std::min(kChunk, count - off), type);
}
}  // namespace

Comm Comm::world() {
  int init = 0, finalized = 0;
  MPI_Initialized(&init);
  MPI_Finalized(&finalized);
  if (finalized || (!init && !launched_by_mpi())) return self();
  // Built once: wrapping is collective (the node-local rank), and every caller must see the same ranks.
  static Comm world;
  static bool made = false;
  if (made) return world;
  if (!init) {
    int provided = 0;
    // Only the thread that calls holocl talks to MPI; the OpenCL runtime's threads never do.
    if (MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
      throw Error("MPI_Init_thread", "cannot initialize MPI under the launcher");
    std::atexit(finalize_at_exit);
  }
  MPI_Comm w = MPI_COMM_WORLD;
  world = from_native(&w, sizeof w);
  made = true;
  return world;
}

Comm Comm::from_native(const void* handle, std::size_t bytes) {
  if (bytes != sizeof(MPI_Comm))
    throw Error("Comm::from_native", "the handle has " + std::to_string(bytes) + " bytes, this MPI's MPI_Comm " +
                                         std::to_string(sizeof(MPI_Comm)) + ": another MPI library than holocl's?");
  int init = 0;
  MPI_Initialized(&init);
  if (!init) throw Error("Comm::from_native", "MPI is not initialized (call MPI_Init first)");
  Comm c;
  c.native_ = std::make_shared<Native>();
  std::memcpy(&c.native_->comm, handle, bytes);
  MPI_Comm_rank(c.native_->comm, &c.rank_);
  MPI_Comm_size(c.native_->comm, &c.size_);
  MPI_Comm node;
  MPI_Comm_split_type(c.native_->comm, MPI_COMM_TYPE_SHARED, c.rank_, MPI_INFO_NULL, &node);
  MPI_Comm_rank(node, &c.local_rank_);
  MPI_Comm_free(&node);
  return c;
}

void Comm::allreduce_sum(float* data, std::size_t n) const {
  allreduce(native_.get(), size_, rank_, data, n, MPI_FLOAT);
}
void Comm::allreduce_sum(double* data, std::size_t n) const {
  allreduce(native_.get(), size_, rank_, data, n, MPI_DOUBLE);
}

void Comm::broadcast(void* data, std::size_t bytes, int root) const {
  if (!native_ || size_ == 1) return;
  auto* p = static_cast<char*>(data);
  for (std::size_t off = 0; off < bytes; off += kChunk)
    MPI_Bcast(p + off, int(std::min(kChunk, bytes - off)), MPI_BYTE, root, native_->comm);
}

void Comm::barrier() const {
  if (native_ && size_ > 1) MPI_Barrier(native_->comm);
}

void Comm::abort(int code, const std::string& message) const {
  std::fprintf(stderr, "holocl: rank %d of %d: %s\n", rank_, size_, message.c_str());
  std::fflush(stderr);
  if (native_) MPI_Abort(native_->comm, code);
  std::exit(code);
}

#else  // one rank without MPI

struct Comm::Native {};

Comm Comm::world() { return self(); }

Comm Comm::from_native(const void*, std::size_t) {
  throw Error("Comm::from_native", "holocl was built without MPI (HOLOCL_MPI=OFF); rebuild with Open MPI installed");
}

void Comm::allreduce_sum(float*, std::size_t) const {}
void Comm::allreduce_sum(double*, std::size_t) const {}
void Comm::broadcast(void*, std::size_t, int) const {}
void Comm::barrier() const {}

void Comm::abort(int code, const std::string& message) const {
  std::fprintf(stderr, "holocl: rank %d of %d: %s\n", rank_, size_, message.c_str());
  std::fflush(stderr);
  std::exit(code);
}
#endif

Comm::Comm() = default;
Comm Comm::self() { return Comm(); }

void Comm::broadcast(std::string& s, int root) const {
  if (size_ == 1) return;
  std::uint64_t n = s.size();
  broadcast(&n, sizeof n, root);
  s.resize(std::size_t(n));
  broadcast(s.data(), s.size(), root);
}

}  // namespace holocl
