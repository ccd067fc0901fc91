#pragma once
// The Collective of navenv-train under mpirun: Open MPI over MPI_COMM_WORLD. Only the thread that
// constructed MpiSession calls MPI (MPI_THREAD_FUNNELED: the learner's update helper never
// does). Every call times itself, per call site size, for the end-of-run report.
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "navenv/agent/collective.hpp"

namespace navenv::agent {

/// True when this process was started by mpirun / mpiexec (Open MPI's or a PMIx launcher's
/// variables are set), so it should initialise MPI; a plain run never touches MPI.
bool launched_by_mpi();

/// MPI_Init_thread(MPI_THREAD_FUNNELED) .. MPI_Finalize. Throws std::runtime_error naming the
/// thread level MPI granted when it is less than funneled.
class MpiSession {
 public:
  MpiSession(int& argc, char**& argv);
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  ~MpiSession();
  /// Ends every rank of the job (MPI_Abort) with `code`; does not return.
  [[noreturn]] static void abort(int code);
};

/// MPI_COMM_WORLD as the learner's Collective. A watchdog thread (which never calls MPI) ends
/// this rank when one collective call has waited longer than `timeout_s` for the others (a rank
/// that is stopped, stuck or unreachable; a killed one is caught by mpirun itself): it names the
/// rank and the call on stderr and exits, and mpirun then ends every rank of the job. 0: no limit.
class MpiCollective final : public Collective {
 public:
  explicit MpiCollective(double timeout_s = 0);
  ~MpiCollective() override;
  MpiCollective(const MpiCollective&) = delete;
  MpiCollective& operator=(const MpiCollective&) = delete;
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  void average(float* data, std::size_t n) override;
  void sum(double* data, std::size_t n) override;
  std::vector<double> allgather(const double* data, std::size_t n) override;
  std::vector<std::uint64_t> allgather(std::uint64_t value) override;
  void broadcast(std::string& bytes) override;
  std::string where() const override { return where_; }

  /// Calls and seconds of the float allreduces, by element count (one count per network).
  struct Timing {
    long long calls = 0;
    double seconds = 0;
  };
  const std::map<std::size_t, Timing>& average_timings() const { return timings_; }

 private:
  // Marks one collective call for the watchdog from its start to its return.
  class Watched {
   public:
    Watched(MpiCollective& c, const char* call);
    ~Watched();

   private:
    MpiCollective& c_;
  };
  void watch();

  int rank_ = 0, size_ = 1;
  std::string where_;
  std::map<std::size_t, Timing> timings_;
  double timeout_s_ = 0;
  std::atomic<std::int64_t> since_ns_{0};  // steady-clock start of the call in flight, or 0
  std::atomic<const char*> call_{nullptr};
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  std::thread watchdog_;
};

}  // namespace navenv::agent
