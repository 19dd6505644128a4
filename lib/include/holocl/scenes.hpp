#pragma once
// Built-in procedural scenes: fronto-parallel textured layers at SLM-space depths, rendered as exact light fields
// in the coherent model's geometry (docs/lightfields.md, docs/physics.md §10.2). No download.
//
// Depth: z in mm of SLM-space propagation, 0 … 20 mm; the zero-disparity plane is z = 0. "Near" is the positive-z
// side (z > 0 propagates from the SLM toward the viewer, pupil.hpp), so layers are composited far to near in
// ascending z, each over the ones behind it. A layer at z appears in the view at (x, y) mm as its texture shifted by
// −z·(x, y)/(f1·pitch) pixels: L(p) = tex(p + z·(x, y)/(f1·pitch)), alpha shifted with it.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "holocl/lightfield.hpp"

namespace holocl {

/// One plane: premultiplied colour and coverage on a box of the scene's grid (the frame extended by
/// `Scene::margin` pixels on every side, so that shifted views never read past a texture). Outside its box a layer
/// is transparent; a box edge inside the grid must be a transparent 1-pixel ring. Between grid points the layer is
/// bilinear.
struct SceneLayer {
  std::string name;
  double z_mm = 0;
  std::size_t row0 = 0, col0 = 0;  ///< box origin in grid pixels (grid pixel (margin, margin) = frame pixel (0, 0))
  std::size_t rows = 0, cols = 0;  ///< box size
  std::vector<float> color;        ///< premultiplied by alpha, [channel][box row][box col], in [0, 1]
  std::vector<float> alpha;        ///< coverage in [0, 1], [box row][box col]
};

struct Scene {
  std::string name;
  std::size_t rows = 0, cols = 0;  ///< the frame: light-field pixels
  std::size_t margin = 0;          ///< texture pixels beyond the frame on each side
  std::vector<std::string> channels = {"R", "G", "B"};
  std::vector<SceneLayer> layers;  ///< any order; rendering sorts far to near

  std::size_t grid_rows() const { return rows + 2 * margin; }
  std::size_t grid_cols() const { return cols + 2 * margin; }
  /// The margin rendering `geometry` needs: the largest |shift| of any layer in any view, plus the bilinear tap.
  std::size_t margin_needed(const LightFieldGeometry& geometry) const;
  /// holocl::Error naming the scene and layer on wrong sizes or values outside [0, 1].
  void validate() const;
};

struct SceneOptions {
  std::size_t rows = 0, cols = 0;  ///< frame size (light-field pixels)
  std::uint64_t seed = 1;
  double plane_z_mm = 5;     ///< depth of the single-plane scene "plane"
  std::size_t channels = 3;  ///< 3: R, G, B; 1: a grey scene ("Y", the mean of R, G, B)
};

/// Names of the built-in scenes: "layers" (the default: background at 0 mm and three partly overlapping textured
/// shapes at about 6, 12 and 18 mm), "cards" (a background and ten overlapping cards at random depths in
/// 2 … 20 mm), "targets" (resolution targets — Siemens stars, bar groups, checkerboards — at 0 … 20 mm over a
/// textured ground), and "plane" (one full-frame textured plane at plane_z_mm, for tests).
std::vector<std::string> builtin_scenes();

/// Generates the named scene (seeded: the same seed gives the same scene) with the margin `geometry` needs.
/// Textures: dead-leaves occlusion patterns with 1/f-noise shading (natural-image statistics: edges at every
/// scale, a 1/f amplitude spectrum, detail down to the pixel), plus resolution patterns; values in [0, 1] with a
/// mean near 0.4. Unknown names and bad sizes are holocl::Error naming the input.
Scene make_scene(const std::string& name, const SceneOptions& options, const LightFieldGeometry& geometry);

/// Renders every view exactly: each layer bilinearly shifted by its own disparity, composited far to near with
/// its shifted alpha. Multi-threaded on the host. holocl::Error when the scene's margin is too small for
/// `geometry`.
LightField render_scene(const Scene& scene, const LightFieldGeometry& geometry);

}  // namespace holocl
