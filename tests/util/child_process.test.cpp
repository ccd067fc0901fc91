// ChildProcess with real processes. The only time bounds are generous waits that turn a hang
// into a failure; nothing asserts how long something took.
#include <catch2/catch.hpp>

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "navenv/util/child_process.hpp"

using navenv::ChildProcess;
using navenv::ExitStatus;
using navenv::SpawnOptions;
using namespace std::chrono_literals;

namespace {

std::string temp_log(const std::string& what) {
  return "/tmp/navenv-util-test-" + std::to_string(::getpid()) + "-" + what + ".log";
}

std::string read_file(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

bool wait_for_text(const std::string& path, const std::string& needle) {
  for (int i = 0; i < 2000; ++i) {  // up to about 10 s
    if (read_file(path).find(needle) != std::string::npos) return true;
    std::this_thread::sleep_for(5ms);
  }
  return false;
}

// True once no process `pid` exists any more (ESRCH): it ended and was reaped.
bool gone(pid_t pid) { return ::kill(pid, 0) != 0 && errno == ESRCH; }

}  // namespace

TEST_CASE("a child's exit status and its text", "[util][process]") {
  ChildProcess c = ChildProcess::spawn("/bin/sh", {"-c", "exit 3"});
  CHECK(c.pid() > 0);
  const ExitStatus s = c.wait();
  CHECK(s.exited());
  CHECK_FALSE(s.signaled());
  CHECK(s.exit_status() == 3);
  CHECK(s.code() == 3);
  CHECK(s.text() == "exited with status 3");
  CHECK_FALSE(c.running());
  REQUIRE(c.try_wait());
  CHECK(c.try_wait()->exit_status() == 3);  // the status is kept once reaped
  CHECK(c.stop().exit_status() == 3);       // stopping an ended child only reports it
}

TEST_CASE("stop() ends a running child with SIGTERM", "[util][process]") {
  ChildProcess c = ChildProcess::spawn("/bin/sleep", {"100"});
  CHECK(c.running());
  CHECK_FALSE(c.try_wait());
  CHECK_FALSE(c.wait_for(20ms));
  const ExitStatus s = c.stop();
  CHECK(s.signaled());
  CHECK(s.signal() == SIGTERM);
  CHECK(s.code() == 128 + SIGTERM);
  CHECK(s.text() == "was killed by signal Terminated");
  CHECK_FALSE(c.running());
  CHECK(gone(c.pid()));
}

TEST_CASE("stop() SIGKILLs a child that ignores SIGTERM after the timeout", "[util][process]") {
  const std::string log = temp_log("ignore-term");
  SpawnOptions o;
  o.log_file = log;
  o.truncate_log = true;
  ChildProcess c =
      ChildProcess::spawn("/bin/sh", {"-c", "trap '' TERM; echo ready; while :; do :; done"}, o);
  REQUIRE(wait_for_text(log, "ready"));  // the trap is in place
  const ExitStatus s = c.stop(100ms);
  CHECK(s.signaled());
  CHECK(s.signal() == SIGKILL);
  CHECK(s.text() == "was killed by signal Killed");
  std::remove(log.c_str());
}

TEST_CASE("stdout and stderr go to the log file, truncated or appended", "[util][process]") {
  const std::string log = temp_log("output");
  SpawnOptions o;
  o.log_file = log;
  o.truncate_log = true;
  CHECK(ChildProcess::spawn("/bin/sh", {"-c", "echo out; echo err >&2"}, o).wait().code() == 0);
  CHECK(read_file(log) == "out\nerr\n");
  o.truncate_log = false;
  CHECK(ChildProcess::spawn("/bin/sh", {"-c", "echo more"}, o).wait().code() == 0);
  CHECK(read_file(log) == "out\nerr\nmore\n");
  o.truncate_log = true;
  CHECK(ChildProcess::spawn("/bin/sh", {"-c", "echo new"}, o).wait().code() == 0);
  CHECK(read_file(log) == "new\n");
  std::remove(log.c_str());
  o.log_file = "/nonexistent-dir/x.log";
  CHECK_THROWS_WITH(ChildProcess::spawn("/bin/true", {}, o),
                    Catch::Matchers::Contains("/nonexistent-dir/x.log: cannot open"));
}

TEST_CASE("a binary that cannot be run is refused, naming it and the reason", "[util][process]") {
  CHECK_THROWS_WITH(ChildProcess::spawn("/nonexistent/binary", {"x"}),
                    "cannot start /nonexistent/binary: No such file or directory");
  const std::string not_executable = temp_log("not-executable");
  std::ofstream(not_executable) << "text\n";
  CHECK_THROWS_WITH(ChildProcess::spawn(not_executable, {}),
                    "cannot start " + not_executable + ": Permission denied");
  std::remove(not_executable.c_str());
}

TEST_CASE("the destructor stops the child; a move hands it over", "[util][process]") {
  pid_t pid = -1;
  {
    ChildProcess a = ChildProcess::spawn("/bin/sleep", {"100"});
    pid = a.pid();
    ChildProcess b = std::move(a);
    CHECK(a.pid() == -1);
    CHECK_FALSE(a.running());
    CHECK(b.pid() == pid);
    CHECK(b.running());
    ChildProcess c;
    CHECK_THROWS_AS(c.stop(), std::logic_error);
    c = std::move(b);
    CHECK(c.running());
  }
  CHECK(gone(pid));
  // Assigning over a running child stops it first.
  ChildProcess d = ChildProcess::spawn("/bin/sleep", {"100"});
  pid = d.pid();
  d = ChildProcess::spawn("/bin/sh", {"-c", "exit 0"});
  CHECK(gone(pid));
  CHECK(d.wait().code() == 0);
}

TEST_CASE("own_process_group puts the child in a group of its own", "[util][process]") {
  SpawnOptions o;
  o.own_process_group = true;
  ChildProcess c = ChildProcess::spawn("/bin/sleep", {"100"}, o);
  CHECK(::getpgid(c.pid()) == c.pid());
  ChildProcess same = ChildProcess::spawn("/bin/sleep", {"100"});
  CHECK(::getpgid(same.pid()) == ::getpgrp());
}

TEST_CASE("a child does not outlive a parent that is SIGKILLed", "[util][process]") {
  // This process adopts the orphaned grandchild (subreaper), so it can reap it and see how it
  // ended instead of leaving it to init.
  REQUIRE(::prctl(PR_SET_CHILD_SUBREAPER, 1) == 0);
  int fds[2];
  REQUIRE(::pipe(fds) == 0);
  const pid_t middle = ::fork();
  REQUIRE(middle >= 0);
  if (middle == 0) {
    ::close(fds[0]);
    ChildProcess grandchild = ChildProcess::spawn("/bin/sleep", {"100"});
    const pid_t pid = grandchild.pid();
    if (::write(fds[1], &pid, sizeof pid) != sizeof pid) ::_exit(1);
    while (true) ::pause();  // until SIGKILLed: the grandchild is never stopped by us
  }
  ::close(fds[1]);
  pid_t grandchild = -1;
  REQUIRE(::read(fds[0], &grandchild, sizeof grandchild) == sizeof grandchild);
  ::close(fds[0]);
  REQUIRE(::kill(grandchild, 0) == 0);
  ::kill(middle, SIGKILL);
  int status = 0;
  REQUIRE(::waitpid(middle, &status, 0) == middle);
  CHECK(WIFSIGNALED(status));
  bool reaped = false;
  for (int i = 0; i < 2000 && !reaped; ++i) {  // up to about 10 s
    reaped = ::waitpid(grandchild, &status, WNOHANG) == grandchild;
    if (!reaped) std::this_thread::sleep_for(5ms);
  }
  if (!reaped) {  // do not leave it behind when failing
    ::kill(grandchild, SIGKILL);
    ::waitpid(grandchild, nullptr, 0);
  }
  ::prctl(PR_SET_CHILD_SUBREAPER, 0);
  REQUIRE(reaped);
  CHECK(WIFSIGNALED(status));
  CHECK(WTERMSIG(status) == SIGTERM);
}

TEST_CASE("a forked copy of the spawning process leaves the child alone", "[util][process][fork]") {
  ChildProcess c = ChildProcess::spawn("/bin/sleep", {"100"});
  CHECK(c.owned());
  const pid_t copy = ::fork();
  REQUIRE(copy >= 0);
  if (copy == 0) {
    // No Catch2 here: the exit status says what the copy saw (bit per failed check).
    int failed = 0;
    if (c.owned()) failed |= 1;
    try {
      c.signal(SIGTERM);
      failed |= 2;
    } catch (const std::logic_error& e) {
      const std::string m = e.what();
      if (m.find("child process " + std::to_string(c.pid()) + " was made by pid " +
                 std::to_string(::getppid()) + "; a forked child (pid " +
                 std::to_string(::getpid()) + ") cannot use it") == std::string::npos)
        failed |= 4;
    }
    try {
      c.stop(10ms);
      failed |= 8;
    } catch (const std::logic_error&) {
    }
    {
      ChildProcess moved = std::move(c);  // its destructor runs here, in the copy
    }
    ::_exit(failed);
  }
  int status = 0;
  REQUIRE(::waitpid(copy, &status, 0) == copy);
  CHECK(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  CHECK(c.running());  // not signalled, not reaped by the copy
  CHECK(c.stop().signal() == SIGTERM);
}

TEST_CASE("an interrupt during stop() kills and reaps the child, then goes on", "[util][process]") {
  const std::string log = temp_log("interrupt");
  SpawnOptions o;
  o.log_file = log;
  o.truncate_log = true;
  ChildProcess c =
      ChildProcess::spawn("/bin/sh", {"-c", "trap '' TERM; echo ready; while :; do :; done"}, o);
  REQUIRE(wait_for_text(log, "ready"));
  int calls = 0;
  CHECK_THROWS_WITH(c.stop(std::chrono::hours(1),
                           [&] {
                             if (++calls == 3) throw std::runtime_error("interrupted");
                           }),
                    "interrupted");
  CHECK(calls == 3);
  CHECK_FALSE(c.running());
  REQUIRE(c.try_wait());
  CHECK(c.try_wait()->signal() == SIGKILL);
  CHECK(gone(c.pid()));
  std::remove(log.c_str());
}
