#include "app/render.h"

#include "mesh/geometry.h"
#include "mesh/io.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace cleftplate {

namespace {

struct Camera {
  Eigen::Vector3d right, up, forward;  // forward: from the eye into the scene
};

Camera camera(View view) {
  switch (view) {
    case View::Below: return {{-1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    case View::Side: return {{0, 1, 0}, {0, 0, 1}, {-1, 0, 0}};
    case View::Front: return {{-1, 0, 0}, {0, 0, 1}, {0, -1, 0}};
  }
  return {{-1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
}

struct Canvas {
  Image image;
  std::vector<double> depth;
  Canvas(int w, int h) {
    image.width = w;
    image.height = h;
    image.pixels.assign(static_cast<size_t>(w) * h, {255, 255, 255});
    depth.assign(static_cast<size_t>(w) * h, std::numeric_limits<double>::infinity());
  }
};

struct Frame {
  Camera cam;
  double scale = 1, cx = 0, cy = 0;
  int width = 0, height = 0;
  double lo_x = 1e300, hi_x = -1e300, lo_y = 1e300, hi_y = -1e300;  // the fitted meshes' extent
  Eigen::Vector3d project(const Eigen::Vector3d& p) const {  // pixel x, pixel y, depth
    return {width / 2.0 + scale * (p.dot(cam.right) - cx), height / 2.0 - scale * (p.dot(cam.up) - cy), p.dot(cam.forward)};
  }
};

Frame fit(const std::vector<const Mesh*>& meshes, const RenderOptions& options) {
  Frame frame;
  frame.cam = camera(options.view);
  frame.width = options.width;
  frame.height = options.height;
  double &lo_x = frame.lo_x, &hi_x = frame.hi_x, &lo_y = frame.lo_y, &hi_y = frame.hi_y;
  for (const Mesh* mesh : meshes)
    for (int i = 0; i < mesh->num_vertices(); ++i) {
      const Eigen::Vector3d p = mesh->vertex(i);
      lo_x = std::min(lo_x, p.dot(frame.cam.right));
      hi_x = std::max(hi_x, p.dot(frame.cam.right));
      lo_y = std::min(lo_y, p.dot(frame.cam.up));
      hi_y = std::max(hi_y, p.dot(frame.cam.up));
    }
  lo_x -= options.margin;
  hi_x += options.margin;
  lo_y -= options.margin;
  hi_y += options.margin;
  frame.cx = 0.5 * (lo_x + hi_x);
  frame.cy = 0.5 * (lo_y + hi_y);
  frame.scale = 0.92 * std::min(options.width / std::max(hi_x - lo_x, 1e-9), options.height / std::max(hi_y - lo_y, 1e-9));
  return frame;
}

void draw_mesh(Canvas& canvas, const Frame& frame, const Mesh& mesh,
               const std::vector<std::array<unsigned char, 3>>& colours) {
  const Vertices normals = vertex_normals(mesh, NormalWeighting::Area);
  std::vector<Eigen::Vector3d> screen(mesh.num_vertices());
  for (int i = 0; i < mesh.num_vertices(); ++i) screen[i] = frame.project(mesh.vertex(i));
  const Eigen::Vector3d light = (-frame.cam.forward + 0.35 * frame.cam.up + 0.25 * frame.cam.right).normalized();
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const int ia = mesh.triangles(t, 0), ib = mesh.triangles(t, 1), ic = mesh.triangles(t, 2);
    const Eigen::Vector3d &a = screen[ia], &b = screen[ib], &c = screen[ic];
    const double area = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
    if (std::abs(area) < 1e-12) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
    const int x1 = std::min(canvas.image.width - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
    const int y1 = std::min(canvas.image.height - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        const double wa = ((b.x() - px) * (c.y() - py) - (c.x() - px) * (b.y() - py)) / area;
        const double wb = ((c.x() - px) * (a.y() - py) - (a.x() - px) * (c.y() - py)) / area;
        const double wc = 1 - wa - wb;
        if (wa < 0 || wb < 0 || wc < 0) continue;
        const double z = wa * a.z() + wb * b.z() + wc * c.z();
        const size_t k = static_cast<size_t>(y) * canvas.image.width + x;
        if (z >= canvas.depth[k]) continue;
        canvas.depth[k] = z;
        const Eigen::Vector3d n =
            (wa * normals.row(ia) + wb * normals.row(ib) + wc * normals.row(ic)).transpose().normalized();
        const double shade = 0.28 + 0.72 * std::abs(n.dot(light));
        std::array<unsigned char, 3> colour;
        for (int ch = 0; ch < 3; ++ch) {
          const double base = wa * colours[ia][ch] + wb * colours[ib][ch] + wc * colours[ic][ch];
          colour[ch] = static_cast<unsigned char>(std::clamp(base * shade, 0.0, 255.0));
        }
        canvas.image.pixels[k] = colour;
      }
  }
}

void draw_markers(Image& image, const Frame& frame, const std::vector<Eigen::Vector3d>& markers) {
  for (const auto& m : markers) {
    const Eigen::Vector3d s = frame.project(m);
    for (int dy = -6; dy <= 6; ++dy)
      for (int dx = -6; dx <= 6; ++dx) {
        const int x = static_cast<int>(s.x()) + dx, y = static_cast<int>(s.y()) + dy;
        if (x < 0 || y < 0 || x >= image.width || y >= image.height) continue;
        const int r2 = dx * dx + dy * dy;
        if (r2 > 36) continue;
        image.pixels[static_cast<size_t>(y) * image.width + x] =
            r2 > 16 ? std::array<unsigned char, 3>{20, 20, 20} : std::array<unsigned char, 3>{230, 30, 40};
      }
  }
}

std::uint32_t crc32(const unsigned char* data, size_t n, std::uint32_t crc = 0) {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  crc = ~crc;
  for (size_t i = 0; i < n; ++i) crc = table[(crc ^ data[i]) & 0xff] ^ (crc >> 8);
  return ~crc;
}

void put_be32(std::string& out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<char>((v >> s) & 0xff));
}

void chunk(std::string& out, const char* type, const std::string& data) {
  put_be32(out, static_cast<std::uint32_t>(data.size()));
  std::string body = std::string(type, 4) + data;
  out += body;
  put_be32(out, crc32(reinterpret_cast<const unsigned char*>(body.data()), body.size()));
}

}  // namespace

std::array<unsigned char, 3> region_colour(int region) {
  switch (region) {
    case 1: return {226, 170, 120};  // ridge
    case 2: return {236, 206, 180};  // palate
    case 3: return {120, 150, 215};  // cleft
    case 4: return {150, 200, 140};  // buccal
    case 5: return {205, 130, 185};  // premaxilla
    default: return {190, 190, 190};  // outside
  }
}

struct Picture::State {
  Frame frame;
  Canvas canvas;
  std::vector<Eigen::Vector3d> markers;
  State(const std::vector<const Mesh*>& framed, const RenderOptions& options)
      : frame(fit(framed, options)), canvas(options.width, options.height), markers(options.markers) {}
};

Picture::Picture(const std::vector<const Mesh*>& framed, const RenderOptions& options)
    : state_(std::make_unique<State>(framed, options)) {}
Picture::~Picture() = default;
Picture::Picture(const Picture& other) : state_(std::make_unique<State>(*other.state_)) {}
Picture& Picture::operator=(const Picture& other) {
  if (this != &other) state_ = std::make_unique<State>(*other.state_);
  return *this;
}
Picture::Picture(Picture&&) noexcept = default;
Picture& Picture::operator=(Picture&&) noexcept = default;

void Picture::draw(const Mesh& mesh, const std::vector<std::array<unsigned char, 3>>& vertex_colours) {
  draw_mesh(state_->canvas, state_->frame, mesh, vertex_colours);
}

void Picture::draw(const Mesh& mesh, const std::array<unsigned char, 3>& colour) {
  draw(mesh, std::vector<std::array<unsigned char, 3>>(mesh.num_vertices(), colour));
}

bool Picture::frames(const Mesh& mesh) const {
  const Frame& f = state_->frame;
  for (int i = 0; i < mesh.num_vertices(); ++i) {
    const Eigen::Vector3d p = mesh.vertex(i);
    const double x = p.dot(f.cam.right), y = p.dot(f.cam.up);
    if (x < f.lo_x || x > f.hi_x || y < f.lo_y || y > f.hi_y) return false;
  }
  return true;
}

Image Picture::image() const {
  Image image = state_->canvas.image;
  draw_markers(image, state_->frame, state_->markers);
  return image;
}

Image render_overlay(const std::vector<const Mesh*>& meshes, const std::vector<std::array<unsigned char, 3>>& colours,
                     const RenderOptions& options) {
  Picture picture(meshes, options);
  for (size_t m = 0; m < meshes.size(); ++m) picture.draw(*meshes[m], colours[m]);
  return picture.image();
}

Image render(const Mesh& mesh, const RenderOptions& options) {
  std::vector<std::array<unsigned char, 3>> colours = options.vertex_colours;
  if (colours.empty()) {
    colours.assign(mesh.num_vertices(), {200, 200, 200});
    if (const auto* region = mesh.property("region"))
      for (int i = 0; i < mesh.num_vertices(); ++i) colours[i] = region_colour(static_cast<int>(region->values[i]));
  }
  Picture picture({&mesh}, options);
  picture.draw(mesh, colours);
  return picture.image();
}

std::string encode_png(const Image& image) {
  std::string raw;
  raw.reserve(static_cast<size_t>(image.height) * (1 + 3 * image.width));
  for (int y = 0; y < image.height; ++y) {
    raw.push_back(0);  // filter: none
    for (int x = 0; x < image.width; ++x)
      for (unsigned char c : image.pixels[static_cast<size_t>(y) * image.width + x]) raw.push_back(static_cast<char>(c));
  }
  // zlib stream of stored (uncompressed) deflate blocks.
  std::string z = {char(0x78), char(0x01)};
  for (size_t at = 0; at < raw.size() || at == 0;) {
    const size_t n = std::min<size_t>(65535, raw.size() - at);
    const bool last = at + n >= raw.size();
    z.push_back(last ? 1 : 0);
    z.push_back(static_cast<char>(n & 0xff));
    z.push_back(static_cast<char>(n >> 8));
    z.push_back(static_cast<char>(~n & 0xff));
    z.push_back(static_cast<char>((~n >> 8) & 0xff));
    z.append(raw, at, n);
    at += n;
    if (last) break;
  }
  std::uint32_t s1 = 1, s2 = 0;
  for (unsigned char c : raw) {
    s1 = (s1 + c) % 65521;
    s2 = (s2 + s1) % 65521;
  }
  put_be32(z, (s2 << 16) | s1);
  std::string png = "\x89PNG\r\n\x1a\n";
  std::string header;
  put_be32(header, static_cast<std::uint32_t>(image.width));
  put_be32(header, static_cast<std::uint32_t>(image.height));
  header += std::string{char(8), char(2), char(0), char(0), char(0)};  // 8-bit RGB
  chunk(png, "IHDR", header);
  chunk(png, "IDAT", z);
  chunk(png, "IEND", "");
  return png;
}

void write_png(const Image& image, const std::string& path) { write_file_atomically(path, encode_png(image)); }

}  // namespace cleftplate
