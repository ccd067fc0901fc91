#include "mpi_collective.hpp"

#include <mpi.h>
#include <unistd.h>

#include <chrono>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace navenv::agent {

namespace {
const char* thread_level_name(int level) {
  switch (level) {
    case MPI_THREAD_SINGLE: return "MPI_THREAD_SINGLE";
    case MPI_THREAD_FUNNELED: return "MPI_THREAD_FUNNELED";
    case MPI_THREAD_SERIALIZED: return "MPI_THREAD_SERIALIZED";
    case MPI_THREAD_MULTIPLE: return "MPI_THREAD_MULTIPLE";
    default: return "an unknown thread level";
  }
}

int count_of(std::size_t n, const char* what) {
  if (n > static_cast<std::size_t>(INT_MAX))
    throw std::runtime_error(std::string("MPI: ") + what + " of " + std::to_string(n) +
                             " elements is more than one call can carry");
  return static_cast<int>(n);
}

void check(int rc, const char* call) {
  // MPI_COMM_WORLD's handler is MPI_ERRORS_ARE_FATAL, so this is reached only if a user changed it.
  if (rc != MPI_SUCCESS) {
    char msg[MPI_MAX_ERROR_STRING];
    int len = 0;
    MPI_Error_string(rc, msg, &len);
    throw std::runtime_error(std::string(call) + " failed: " + std::string(msg, len));
  }
}
}  // namespace

bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK"})
    if (std::getenv(v) != nullptr) return true;
  return false;
}

MpiSession::MpiSession(int& argc, char**& argv) {
  int provided = MPI_THREAD_SINGLE;
  check(MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
  if (provided < MPI_THREAD_FUNNELED) {
    MPI_Finalize();
    throw std::runtime_error(std::string("MPI granted ") + thread_level_name(provided) +
                             "; navenv-train needs MPI_THREAD_FUNNELED (its update helper "
                             "thread runs beside the thread that calls MPI)");
  }
}

MpiSession::~MpiSession() {
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (!finalized) MPI_Finalize();
}

void MpiSession::abort(int code) {
  std::fflush(stdout);
  std::fflush(stderr);
  MPI_Abort(MPI_COMM_WORLD, code);
  std::_Exit(code);  // MPI_Abort does not return; this is for the compiler
}

MpiCollective::MpiCollective(double timeout_s) : timeout_s_(timeout_s) {
  check(MPI_Comm_rank(MPI_COMM_WORLD, &rank_), "MPI_Comm_rank");
  check(MPI_Comm_size(MPI_COMM_WORLD, &size_), "MPI_Comm_size");
  char host[MPI_MAX_PROCESSOR_NAME];
  int len = 0;
  check(MPI_Get_processor_name(host, &len), "MPI_Get_processor_name");
  where_ = std::string(host, static_cast<std::size_t>(len)) + " rank " + std::to_string(rank_);
  if (timeout_s_ > 0 && size_ > 1) watchdog_ = std::thread([this] { watch(); });
}

MpiCollective::~MpiCollective() {
  if (!watchdog_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  watchdog_.join();
}

namespace {
std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
}  // namespace

MpiCollective::Watched::Watched(MpiCollective& c, const char* call) : c_(c) {
  c_.call_.store(call, std::memory_order_relaxed);
  c_.since_ns_.store(now_ns(), std::memory_order_release);
}

MpiCollective::Watched::~Watched() { c_.since_ns_.store(0, std::memory_order_release); }

// Blocking collectives cannot be cancelled, and MPI_Abort may not be called from this thread
// (MPI_THREAD_FUNNELED), so a call that waits too long ends the process: mpirun sees a rank exit
// without MPI_Finalize and ends the others; the spawned servers follow their parents
// (PR_SET_PDEATHSIG) and remove their segments.
void MpiCollective::watch() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (!wake_.wait_for(lock, std::chrono::milliseconds(250), [this] { return stop_; })) {
    const std::int64_t since = since_ns_.load(std::memory_order_acquire);
    if (since == 0) continue;
    const double waited = static_cast<double>(now_ns() - since) * 1e-9;
    if (waited <= timeout_s_) continue;
    std::fprintf(stderr,
                 "navenv-train: error: %s: %s has waited %.0f s for the other ranks (--mpi-timeout "
                 "%g): one is stopped, stuck or unreachable; ending this rank, and mpirun ends "
                 "the job\n",
                 where_.c_str(), call_.load(std::memory_order_relaxed), waited, timeout_s_);
    std::fflush(stderr);
    std::_Exit(1);
  }
}

void MpiCollective::average(float* data, std::size_t n) {
  const Watched w(*this, "MPI_Allreduce of a gradient");
  const auto t0 = std::chrono::steady_clock::now();
  check(MPI_Allreduce(MPI_IN_PLACE, data, count_of(n, "allreduce"), MPI_FLOAT, MPI_SUM,
                      MPI_COMM_WORLD),
        "MPI_Allreduce");
  Timing& t = timings_[n];
  ++t.calls;
  t.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (size_ == 1) return;
  const auto r = static_cast<float>(size_);
  for (std::size_t i = 0; i < n; ++i) data[i] /= r;
}

void MpiCollective::sum(double* data, std::size_t n) {
  const Watched w(*this, "MPI_Allreduce");
  check(MPI_Allreduce(MPI_IN_PLACE, data, count_of(n, "allreduce"), MPI_DOUBLE, MPI_SUM,
                      MPI_COMM_WORLD),
        "MPI_Allreduce");
}

std::vector<double> MpiCollective::allgather(const double* data, std::size_t n) {
  const Watched w(*this, "MPI_Allgather");
  std::vector<double> all(n * static_cast<std::size_t>(size_));
  const int c = count_of(n, "allgather");
  check(MPI_Allgather(data, c, MPI_DOUBLE, all.data(), c, MPI_DOUBLE, MPI_COMM_WORLD),
        "MPI_Allgather");
  return all;
}

std::vector<std::uint64_t> MpiCollective::allgather(std::uint64_t value) {
  const Watched w(*this, "MPI_Allgather");
  std::vector<std::uint64_t> all(static_cast<std::size_t>(size_));
  check(MPI_Allgather(&value, 1, MPI_UINT64_T, all.data(), 1, MPI_UINT64_T, MPI_COMM_WORLD),
        "MPI_Allgather");
  return all;
}

void MpiCollective::broadcast(std::string& bytes) {
  const Watched w(*this, "MPI_Bcast");
  std::uint64_t n = bytes.size();
  check(MPI_Bcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD), "MPI_Bcast");
  bytes.resize(n);
  check(MPI_Bcast(bytes.data(), count_of(n, "broadcast"), MPI_CHAR, 0, MPI_COMM_WORLD),
        "MPI_Bcast");
}

}  // namespace navenv::agent
