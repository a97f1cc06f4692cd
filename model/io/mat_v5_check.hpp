// Structural check of a MATLAB Level 5 MAT file, run before matio reads it: every size the
// file declares is compared with the bytes it actually holds. matio itself fills missing
// samples of a truncated file with zeros, crashes on a file cut inside a variable's header,
// and allocates whatever a dimensions header claims.
#pragma once

#include <string>

namespace gradcomp {

// Throws InputError (model/common.hpp), its message starting with `path`, when `path` cannot
// be read, is not a Level 5 MAT file, or is one whose structure does not fit in its bytes:
// an element running past the end of the file or of its parent, array data that does not
// match the array's dimensions, a damaged or short compressed (zlib) variable. Returns
// without checking anything for a v7.3 file (HDF5-based, header version 0x0200), which
// HDF5 checks itself. Memory stays bounded (about 200 KiB) whatever the file declares;
// compressed variables are inflated through fixed-size buffers, never whole.
void CheckMatV5Structure(const std::string& path);

}  // namespace gradcomp
