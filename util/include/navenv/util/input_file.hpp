#pragma once
/// @file input_file.hpp
/// Reading an input file whole, with bounded time and memory whatever the path names. Every
/// file the tools read (datasets, configs, checkpoints, policies, POLAMP tables, trajectories,
/// action CSVs) goes through read_input_file.

#include <cstddef>
#include <string>

namespace navenv {

/// The largest input file read: 256 MiB, about 700 times the largest shipped dataset
/// (datasets/polamp12.json, 0.36 MB) and 1000 times the largest shipped policy.
inline constexpr std::size_t kMaxInputFileBytes = std::size_t{256} << 20;

/// The contents of the regular file `path`. Opening never blocks (a FIFO is refused, not waited
/// on) and at most max_bytes + 1 bytes are read, so a file that grows while read is caught too.
/// Throws std::runtime_error "empty path for <what>", or naming `path`: "<path>: cannot open[
/// <what>]", "<path>: is a directory, not a <what>" (also "a FIFO", "a character device", "a block
/// device", "a socket"),
/// "<path>: <what> of N bytes is over the limit of M bytes" or "<path>: cannot read <what>: ...";
/// `what` says what the file was meant to be ("dataset"; "file" when empty).
std::string read_input_file(const std::string& path, const std::string& what = "",
                            std::size_t max_bytes = kMaxInputFileBytes);

}  // namespace navenv
