#include "bimslam/core/atomic_file.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

#include "bimslam/core/input_error.h"

namespace bimslam {

void WriteFileAtomically(const std::string& path, const std::string& bytes) {
  WriteFileAtomically(path, [&bytes](std::ostream& os) { os.write(bytes.data(), bytes.size()); });
}

void WriteFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& writer) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  if (fs::is_directory(target)) throw InputError(path, "is a directory, not a file");
  const fs::path temporary = target.string() + ".partial";
  try {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) {
      throw InputError(path, std::string("cannot be written: ") + std::strerror(errno));
    }
    writer(out);
    out.flush();
    if (!out) throw InputError(path, "writing failed (disk full?)");
    out.close();
    std::error_code ec;
    fs::rename(temporary, target, ec);
    if (ec) throw InputError(path, "cannot be replaced: " + ec.message());
  } catch (...) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw;
  }
}

std::string ReadFileBytes(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path, "no such file");
  if (fs::is_directory(path, ec)) throw InputError(path, "is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, std::string("cannot be read: ") + std::strerror(errno));
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (in.bad()) throw InputError(path, "reading failed");
  return bytes.str();
}

}  // namespace bimslam
