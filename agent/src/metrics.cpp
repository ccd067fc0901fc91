#include "navenv/agent/metrics.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <utility>

#include "navenv/util/atomic_file.hpp"
#include "navenv/util/input_file.hpp"

namespace navenv::agent {

std::string metrics_csv_header() {
  std::string s;
  for (const MetricsColumn& c : kMetricsColumns) {
    if (!s.empty()) s += ',';
    s += c.name;
  }
  return s;
}

std::string metrics_csv_row(const MetricsRow& row) {
  std::string s;
  char buf[512];  // the longest %.6f of a double is about 320 characters
  for (const MetricsColumn& c : kMetricsColumns) {
    if (&c != kMetricsColumns) s += ',';
    // Each column printed on its own gives the bytes of one snprintf over the whole row.
    const int n =
        c.real ? std::snprintf(buf, sizeof buf, c.format, row.*c.real)
               : std::snprintf(buf, sizeof buf, c.format, static_cast<long long>(row.*c.integer));
    s.append(buf, static_cast<std::size_t>(n));
  }
  return s;
}

namespace {

[[noreturn]] void fail_errno(const std::string& path, const std::string& what) {
  throw std::runtime_error(path + ": " + what + ": " + std::strerror(errno));
}

// The header and the rows of iterations up to `last` of metrics.csv text; "" if it has none.
// A row is counted by its first column (iteration); a line cut off by a crash has no newline
// and goes too.
std::string rows_up_to(const std::string& text, std::int64_t last) {
  std::string kept;
  std::size_t at = 0;
  for (bool header = true; at < text.size(); header = false) {
    const std::size_t nl = text.find('\n', at);
    if (nl == std::string::npos) break;
    const std::string line = text.substr(at, nl + 1 - at);
    at = nl + 1;
    if (!header) {
      char* end = nullptr;
      const long long it = std::strtoll(line.c_str(), &end, 10);
      if (end == line.c_str() || *end != ',' || it > last) continue;
    }
    kept += line;
  }
  return kept;
}

}  // namespace

MetricsFile::MetricsFile(std::string path, std::optional<std::int64_t> resume_iteration)
    : path_(std::move(path)) {
  std::string text = metrics_csv_header() + "\n";
  if (resume_iteration) {
    // A run folder without metrics.csv (removed by hand) starts a new one.
    if (::access(path_.c_str(), F_OK) == 0) {
      if (const std::string kept =
              rows_up_to(read_input_file(path_, "metrics.csv"), *resume_iteration);
          !kept.empty())
        text = kept;
    }
  }
  write_file_atomic(path_, text);
  fd_ = ::open(path_.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC | O_NOCTTY);
  if (fd_ < 0) fail_errno(path_, "cannot open for writing");
  size_ = static_cast<long long>(text.size());
}

MetricsFile::MetricsFile(MetricsFile&& o) noexcept
    : path_(std::move(o.path_)),
      fd_(std::exchange(o.fd_, -1)),
      size_(o.size_),
      last_row_(std::exchange(o.last_row_, -1)) {}

MetricsFile& MetricsFile::operator=(MetricsFile&& o) noexcept {
  if (this != &o) {
    MetricsFile old(std::move(*this));
    path_ = std::move(o.path_);
    fd_ = std::exchange(o.fd_, -1);
    size_ = o.size_;
    last_row_ = std::exchange(o.last_row_, -1);
  }
  return *this;
}

MetricsFile::~MetricsFile() {
  if (fd_ >= 0) ::close(fd_);
}

void MetricsFile::append(const std::string& line) {
  if (fd_ < 0) throw std::logic_error("MetricsFile::append on a moved-from file");
  const std::string text = line + "\n";
  std::size_t done = 0;
  while (done < text.size()) {
    errno = 0;
    const ssize_t n = ::write(fd_, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = errno ? errno : ENOSPC;
      // No half row: the file keeps the rows it had (a shrink needs no space).
      const bool cut = ::ftruncate(fd_, size_) == 0;
      errno = err;
      fail_errno(path_, cut ? "cannot append a row" : "cannot append a row (a part of it stays)");
    }
    done += static_cast<std::size_t>(n);
  }
  last_row_ = size_;
  size_ += static_cast<long long>(text.size());
}

void MetricsFile::retract() {
  if (fd_ < 0 || last_row_ < 0) return;
  if (::ftruncate(fd_, last_row_) != 0) fail_errno(path_, "cannot take back the last row");
  size_ = last_row_;
  last_row_ = -1;
}

}  // namespace navenv::agent
