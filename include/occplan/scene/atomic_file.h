// Writing files so that a reader never sees a partial one and a failure loses nothing.
#pragma once

#include <string>

namespace occplan {

/// Writes `contents` to a temporary file beside `path`, flushes it, then renames it over `path`.
/// Throws std::runtime_error naming the path and the system's reason on any failure; the old
/// file (if any) is then untouched and no temporary file is left behind.
void WriteFileAtomically(const std::string& path, const std::string& contents);

/// Reads a whole file; throws std::runtime_error naming the path when it cannot be read.
std::string ReadWholeFile(const std::string& path);

}  // namespace occplan
