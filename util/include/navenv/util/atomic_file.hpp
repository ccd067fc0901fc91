#pragma once
/// @file atomic_file.hpp
/// Writing a file so that a reader sees either the old or the new contents, never a half.

#include <string>

namespace navenv {

/// Writes `text` to `path` through a temporary file beside it (`path`.tmp.<pid>) renamed over
/// `path`. On failure the temporary is removed, `path` keeps its old contents and
/// std::runtime_error names `path`. No fsync: the rename is atomic against other processes,
/// not against a power cut. Every file the tools write goes through here.
void write_file_atomic(const std::string& path, const std::string& text);

}  // namespace navenv
