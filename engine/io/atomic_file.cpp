#include "io/atomic_file.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "util/error.h"

namespace fs = std::filesystem;

namespace ag::io {

std::string extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext;
}

std::string prepare_output(const std::string& path) {
  fs::path target(path);
  if (target.filename().empty()) throw InputError(path + ": output path names a folder, not a file");
  std::error_code ec;
  fs::path parent = target.parent_path();
  if (!parent.empty()) {
    fs::create_directories(parent, ec);
    if (ec) throw InputError(path + ": cannot create the output folder: " + ec.message());
  }
  if (fs::is_directory(target, ec)) throw InputError(path + ": output path is a folder");
  std::string temp = path + ".tmp-" + std::to_string(getpid());
  // Probe that the folder takes a new file now, before any rendering.
  {
    std::ofstream probe(temp, std::ios::binary);
    if (!probe) throw InputError(path + ": output path is not writable");
  }
  std::remove(temp.c_str());
  return temp;
}

void write_atomically(const std::string& path, const std::function<void(const std::string& temp)>& write) {
  std::string temp = prepare_output(path);
  try {
    write(temp);
    std::error_code ec;
    fs::rename(temp, path, ec);
    if (ec) throw InputError(path + ": cannot rename the finished file into place: " + ec.message());
  } catch (...) {
    std::remove(temp.c_str());
    throw;
  }
}

}  // namespace ag::io
