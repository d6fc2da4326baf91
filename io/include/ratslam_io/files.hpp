// File helpers: whole-file reading, atomic writing, directory creation.
#pragma once

#include <string>
#include <string_view>

namespace ratslam::io {

// Reads the whole file into `out`. On failure returns false and sets `error`
// to "PATH: reason".
bool read_file(const std::string& path, std::string& out, std::string& error);

// Replaces `path` atomically with `contents`: writes a temporary file in the
// same directory, fsyncs it, renames it over `path` and fsyncs the directory.
// Readers see either the old file or the complete new one; after a crash, at
// worst a stray ".NAME.tmp.*" file remains. An existing file's permission
// bits are kept; a new file gets 0666 less the umask, as with any file
// creation. Safe to call from several threads (on different paths). On failure the
// temporary file is removed, `path` is untouched and `error` names the path.
bool write_file_atomic(const std::string& path, std::string_view contents, std::string& error);

// For outputs written by other code (a library that writes a file, or a whole
// directory): a fresh name next to `path` (".NAME.tmp.PID.N"), to write to
// first and then move into place with commit_temp().
std::string temp_path_beside(const std::string& path);

// Moves a finished temporary file or directory `tmp` to `path`: syncs it (a
// directory: everything in it), renames it (a directory only onto a
// missing or empty one) and syncs the parent directory. On failure `tmp` is
// removed, `path` is untouched and `error` names the path.
bool commit_temp(const std::string& tmp, const std::string& path, std::string& error);

// Creates the directory and any missing parents (mkdir -p). Succeeds if it
// already exists as a directory.
bool make_directories(const std::string& path, std::string& error);

}  // namespace ratslam::io
