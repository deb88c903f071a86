// atomic_file.h: outputs are written under a temporary name in the target's
// folder and renamed into place, so a failed or interrupted write never leaves
// a partial file under the real name.
#pragma once

#include <functional>
#include <string>

namespace ag::io {

// Creates the parent folders, checks the target can be written (throws an
// InputError naming the path otherwise), and returns the temporary name.
std::string prepare_output(const std::string& path);

// Calls write(temp) and renames temp to path; on any failure removes temp and
// rethrows.
void write_atomically(const std::string& path, const std::function<void(const std::string& temp)>& write);

// Where a PNG or EXR name is wanted: lower-case extension including the dot.
std::string extension(const std::string& path);

}  // namespace ag::io
