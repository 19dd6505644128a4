#pragma once
// A structural check of an OpenEXR file's headers, run before OpenEXR opens it (docs/bad-inputs.md, E12–E14).
// OpenEXR 3.1 trusts the sizes a header declares: an attribute of "1.6 GB" in a 300-byte file is allocated before
// the read fails, and a data window of gigapixels makes the caller allocate the image. This walks the attribute
// lists (single- and multi-part) and refuses, as holocl::Error naming `path`:
//   * an attribute whose declared size exceeds what remains of the file (or an unterminated name or type);
//   * more chunks (scanline blocks or tiles, each ≥ 16 bytes with its offset) than the file has room for;
//   * pixels, or one chunk's buffer (a tile or a block of scanlines, which OpenEXR allocates whatever the data
//     window), whose float32 size exceeds 4096 × the file size (and 16 MiB): no lossless EXR codec packs float data
//     tighter than zlib's ~1000:1, so such a header is damaged.
// It checks sizes only; OpenEXR still validates everything else.
#include <string>

namespace holocl::detail {

void check_exr_structure(const std::string& path);

}  // namespace holocl::detail
