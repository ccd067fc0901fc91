#pragma once
/// @file atomic_file.hpp
/// Writing a file so that a reader sees either the old or the new contents, never a half.

#include <string>

namespace navenv {

/// Writes `text` to `path` through a temporary file beside it (`path`.tmp.<pid>) renamed over
/// `path`. On failure the temporary is removed, `path` keeps its old contents and
/// std::runtime_error names `path`. No fsync: the rename is atomic against other processes,
/// not against a power cut. Every file the tools write goes through here.
/// A symbolic link is followed: its target is replaced (or created). A character device or a
/// FIFO is written through, never replaced (a FIFO without a reader is an error, not a wait).
/// A directory, a block device or a socket is refused with an error naming `path`; an empty
/// `path` with "empty path for the file to write". A failed write names the reason
/// ("PATH: write failed: No space left on device").
void write_file_atomic(const std::string& path, const std::string& text);

}  // namespace navenv
