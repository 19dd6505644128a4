#pragma once
// Display graphics drawn into PNG rasters (png.hpp): a small line-plot renderer (convergence.png) and an image-grid
// composer (views.png), both drawing their text with an embedded bitmap font (printable ASCII plus µ, ², °;
// anything else is drawn as a box).
#include <cstddef>
#include <string>
#include <vector>

#include "holocl/image.hpp"
#include "holocl/png.hpp"

namespace holocl {

// --- line plots --------------------------------------------------------------------------------------------

struct Series {
  std::string name;
  std::vector<double> x, y;
};

struct LinePlot {
  std::string title, x_label, left_label, right_label;
  std::vector<Series> left;   ///< drawn against the left axis
  std::vector<Series> right;  ///< drawn against the right axis (no right axis when empty)
  bool log_left = false;      ///< logarithmic left axis (every left y must be > 0)
  bool log_right = false;
  std::size_t width = 960, height = 540;  ///< pixels; at least 320 × 200
};

/// Renders the plot (RGB). Axes, ticks with numeric labels (decades on log axes), grid lines, title, axis
/// labels and a legend. Non-finite values, x/y length mismatches, non-positive values on a log axis, a
/// plot with no points at all or a size below the minimum → holocl::Error naming `what`, before drawing.
Raster render_line_plot(const LinePlot& plot, const std::string& what = "line plot");
/// Renders and writes the plot; errors name the path.
void write_line_plot(const std::string& path, const LinePlot& plot);
/// Shorthand: one or two groups of series against x, left axis optionally logarithmic.
void write_line_plot(const std::string& path, const std::string& title, const std::string& x_label,
                     const std::vector<Series>& left, const std::vector<Series>& right = {}, bool log_left = false);

// --- image grids -------------------------------------------------------------------------------------------

struct Tile {
  Image image;        ///< linear intensity, 1 (gray) or 3 (RGB) channels, planar
  std::string label;  ///< drawn above the tile (cut with "..." to the tile's width)
  /// Display normalization: pixels are divided by this, clipped to [0, 1] and sRGB-encoded. Give the row's
  /// target peak to every tile of a row so that target and simulation share one exposure. 0: the tile's own
  /// maximum over all channels (1 for a black tile).
  double peak = 0;
};

struct TileGridStyle {
  /// Tiles larger than this are box-filtered (in linear intensity, before tone mapping) by the smallest integer
  /// factor that fits both limits; 0 = no limit.
  std::size_t max_tile_rows = 540, max_tile_cols = 960;
  std::size_t gap = 6;  ///< pixels between cells and around the grid
};

/// Composes rows of tiles into one RGB raster: cell widths are the widest tile of each column, row heights the
/// tallest tile of each row plus a label strip. Empty grids or rows, channel counts other than 1 or 3,
/// size mismatches, non-finite pixels and a negative or non-finite peak → holocl::Error naming `what` and the
/// tile, before drawing.
Raster render_tile_grid(const std::vector<std::vector<Tile>>& rows, const TileGridStyle& style = {},
                        const std::string& what = "tile grid");
void write_tile_grid(const std::string& path, const std::vector<std::vector<Tile>>& rows,
                     const TileGridStyle& style = {});

}  // namespace holocl
