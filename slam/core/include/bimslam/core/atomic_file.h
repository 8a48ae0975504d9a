// Output files are written whole or not at all: the bytes go to a temporary file beside the
// target, which is renamed over it only once complete. A failure leaves any earlier file intact.
#pragma once

#include <functional>
#include <iosfwd>
#include <string>

namespace bimslam {

// Throws InputError naming the path when the file cannot be written.
void WriteFileAtomically(const std::string& path, const std::string& bytes);
// As above, with the content produced by a writer; if the writer throws, nothing is written.
void WriteFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& writer);

// Whole file as bytes; throws InputError naming the path when it cannot be read.
std::string ReadFileBytes(const std::string& path);

}  // namespace bimslam
