#pragma once
// Still pictures of meshes: a small z-buffer rasterizer with Lambert shading, written as PNG.
// Used for looking at phantoms and templates and for the printable pictures of the report.
#include "mesh/mesh.h"

#include <array>
#include <memory>
#include <string>
#include <vector>

namespace cleftplate {

struct Image {
  int width = 0, height = 0;
  std::vector<std::array<unsigned char, 3>> pixels;  // row-major, top row first
};

enum class View {
  Below,  // the oral view: from the tongue, looking superior (+z), anterior up, the patient's left on the right
  Side,   // from the patient's right, looking left (−x), anterior on the right, superior up
  Front,  // from anterior, looking posterior (−y), superior up, the patient's left on the right
};

struct RenderOptions {
  View view = View::Below;
  int width = 900, height = 900;
  /// Per-vertex colours (0–255); empty: by the "region" property if present, else grey.
  std::vector<std::array<unsigned char, 3>> vertex_colours;
  /// Points drawn as dots on top (landmarks).
  std::vector<Eigen::Vector3d> markers;
  /// The frame fits the meshes and this much (their units) around them.
  double margin = 0;
};

Image render(const Mesh& mesh, const RenderOptions& options = {});

/// Several meshes in one picture, each with its colour; the frame fits all of them.
Image render_overlay(const std::vector<const Mesh*>& meshes, const std::vector<std::array<unsigned char, 3>>& colours,
                     const RenderOptions& options = {});

/// A picture drawn mesh by mesh with one depth buffer for all, in a frame fitted to the meshes it
/// was made with. A copy can be drawn on apart: what two pictures share is drawn once.
class Picture {
public:
  Picture(const std::vector<const Mesh*>& framed, const RenderOptions& options);
  ~Picture();
  Picture(const Picture& other);
  Picture& operator=(const Picture& other);
  Picture(Picture&&) noexcept;
  Picture& operator=(Picture&&) noexcept;

  void draw(const Mesh& mesh, const std::vector<std::array<unsigned char, 3>>& vertex_colours);
  void draw(const Mesh& mesh, const std::array<unsigned char, 3>& colour);
  /// Whether `mesh` lies within the frame's extent, so that a frame fitted to it as well is this one.
  bool frames(const Mesh& mesh) const;
  /// The picture, with the options' markers on top.
  Image image() const;

private:
  struct State;
  std::unique_ptr<State> state_;
};

/// Encodes as PNG (8-bit RGB, stored deflate blocks: no compression library needed).
std::string encode_png(const Image& image);
void write_png(const Image& image, const std::string& path);

/// The colour of each region in every picture the project makes.
std::array<unsigned char, 3> region_colour(int region);

}  // namespace cleftplate
