#include "navenv/protocol/wait.hpp"

#include <linux/futex.h>
#include <signal.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>

namespace navenv::protocol {

namespace {

// Reads /proc/<pid>/stat: state (field 3) and starttime (field 22). False if unreadable.
bool read_stat(int pid, char* state, std::uint64_t* start) {
  char path[64];
  std::snprintf(path, sizeof path, "/proc/%d/stat", pid);
  std::FILE* f = std::fopen(path, "re");
  if (!f) return false;
  char buf[1024];
  const std::size_t n = std::fread(buf, 1, sizeof buf - 1, f);
  std::fclose(f);
  buf[n] = '\0';
  // comm (field 2) may hold spaces and parentheses: fields resume after the last ')'.
  const char* p = std::strrchr(buf, ')');
  if (!p) return false;
  ++p;
  int field = 2;
  while (*p && field < 22) {
    while (*p == ' ') ++p;
    ++field;
    if (field == 3) *state = *p;
    if (field == 22) {
      *start = std::strtoull(p, nullptr, 10);
      return true;
    }
    while (*p && *p != ' ') ++p;
  }
  return false;
}

}  // namespace

std::uint64_t process_start_time(int pid) {
  char state = 0;
  std::uint64_t start = 0;
  if (pid <= 0 || !read_stat(pid, &state, &start)) return 0;
  return start;
}

bool process_alive(int pid, std::uint64_t start_time) {
  if (pid <= 0) return false;
  if (::kill(pid, 0) != 0 && errno != EPERM) return false;
  char state = 0;
  std::uint64_t start = 0;
  if (!read_stat(pid, &state, &start)) return false;
  if (state == 'Z' || state == 'X' || state == 'x') return false;  // killed, not yet reaped
  return start_time == 0 || start == start_time;
}

void futex_wait(std::atomic<std::uint32_t>& word, std::uint32_t expected,
                std::chrono::nanoseconds timeout) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(timeout.count() / 1000000000);
  ts.tv_nsec = static_cast<long>(timeout.count() % 1000000000);
  // Shared futex (no FUTEX_PRIVATE_FLAG): the kernel keys it on the physical page, so the
  // server and the client sleep and wake on the same word at different mapping addresses.
  ::syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&word), FUTEX_WAIT, expected, &ts, nullptr,
            0);
}

void futex_wake_all(std::atomic<std::uint32_t>& word) {
  ::syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&word), FUTEX_WAKE, INT_MAX, nullptr,
            nullptr, 0);
}

}  // namespace navenv::protocol
