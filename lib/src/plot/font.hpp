#pragma once
// The embedded bitmap font of the PNG renderers: 5 × 9 cells (rows 0–6 cap height with the baseline under row 6,
// rows 7–8 descenders), one pixel of spacing. Covers printable ASCII plus µ, ² and °.
#include <array>
#include <cstdint>
#include <string>

namespace holocl::font {

inline constexpr int glyph_cols = 5, glyph_rows = 9;
inline constexpr int advance = glyph_cols + 1;  ///< horizontal distance between glyph origins, unscaled

/// Row bit masks, bit 4 = leftmost column.
using Glyph = std::array<std::uint8_t, glyph_rows>;

/// The glyph of a code point, or nullptr when the font has none.
const Glyph* find(char32_t code_point);
/// The glyph drawn for code points the font lacks: a hollow box.
const Glyph& missing();
/// Code points of a UTF-8 string; invalid bytes decode to U+FFFD each.
std::u32string decode_utf8(const std::string& text);
/// Width in pixels of `text` drawn at integer `scale` (no trailing spacing).
int text_width(const std::string& text, int scale);

}  // namespace holocl::font
