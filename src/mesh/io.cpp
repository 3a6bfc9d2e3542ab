#include "mesh/io.h"

#include "mesh/clean.h"
#include "mesh/error.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <system_error>

namespace cleftplate {

namespace {

// Largest mesh file accepted: well above the 400k-triangle scans the product is built for.
constexpr std::uintmax_t kMaxFileBytes = 2ull << 30;

[[noreturn]] void fail(const std::string& source, const std::string& what) {
  throw InputError(source + ": " + what);
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// ---------------------------------------------------------------------------------------------
// Text scanning shared by the ASCII formats.

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }

/// Splits text into lines and lines into whitespace-separated tokens, without copying.
class LineReader {
public:
  explicit LineReader(std::string_view text) : text_(text) {}

  /// The next line (without its end), or nullopt at the end of the text.
  std::optional<std::string_view> next_line() {
    if (pos_ >= text_.size()) return std::nullopt;
    size_t end = text_.find('\n', pos_);
    if (end == std::string_view::npos) end = text_.size();
    std::string_view line = text_.substr(pos_, end - pos_);
    pos_ = end + 1;
    ++line_number_;
    return line;
  }
  int line_number() const { return line_number_; }
  size_t position() const { return pos_; }

private:
  std::string_view text_;
  size_t pos_ = 0;
  int line_number_ = 0;
};

/// Tokens of one line.
class Tokens {
public:
  explicit Tokens(std::string_view line) : line_(line) {}
  std::optional<std::string_view> next() {
    while (pos_ < line_.size() && is_space(line_[pos_])) ++pos_;
    if (pos_ >= line_.size()) return std::nullopt;
    size_t start = pos_;
    while (pos_ < line_.size() && !is_space(line_[pos_])) ++pos_;
    return line_.substr(start, pos_ - start);
  }

private:
  std::string_view line_;
  size_t pos_ = 0;
};

std::optional<double> to_double(std::string_view token) {
  double value = 0;
  const char* first = token.data();
  const char* last = token.data() + token.size();
  if (first != last && *first == '+') ++first;
  auto [ptr, ec] = std::from_chars(first, last, value);
  if (ec == std::errc::result_out_of_range) return std::numeric_limits<double>::infinity();
  if (ec != std::errc() || ptr != last) return std::nullopt;
  return value;
}

std::optional<long long> to_integer(std::string_view token) {
  long long value = 0;
  const char* first = token.data();
  const char* last = token.data() + token.size();
  if (first != last && *first == '+') ++first;
  auto [ptr, ec] = std::from_chars(first, last, value);
  if (ec != std::errc() || ptr != last) return std::nullopt;
  return value;
}

std::string where(const std::string& source, int line) {
  return source + ", line " + std::to_string(line);
}

// ---------------------------------------------------------------------------------------------
// Collecting vertices and triangles while parsing.

struct MeshBuilder {
  std::vector<double> xyz;
  std::vector<int> corners;

  void add_vertex(double x, double y, double z) {
    xyz.push_back(x);
    xyz.push_back(y);
    xyz.push_back(z);
  }
  long long vertex_count() const { return static_cast<long long>(xyz.size() / 3); }

  /// Fan-triangulates a polygon (indices already 0-based and checked).
  void add_polygon(const std::vector<int>& polygon) {
    for (size_t k = 1; k + 1 < polygon.size(); ++k) {
      corners.push_back(polygon[0]);
      corners.push_back(polygon[k]);
      corners.push_back(polygon[k + 1]);
    }
  }

  Mesh build() const {
    Mesh mesh;
    const auto n = static_cast<Eigen::Index>(xyz.size() / 3);
    const auto m = static_cast<Eigen::Index>(corners.size() / 3);
    mesh.vertices.resize(n, 3);
    for (Eigen::Index i = 0; i < n; ++i)
      mesh.vertices.row(i) << xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2];
    mesh.triangles.resize(m, 3);
    for (Eigen::Index t = 0; t < m; ++t)
      mesh.triangles.row(t) << corners[3 * t], corners[3 * t + 1], corners[3 * t + 2];
    return mesh;
  }
};

/// Checks what every reader promises: some triangles, finite coordinates, indices in range.
void validate(const Mesh& mesh, const std::string& source) {
  if (mesh.num_triangles() == 0) fail(source, "the file contains no triangles");
  for (int i = 0; i < mesh.num_vertices(); ++i)
    if (!mesh.vertices.row(i).allFinite())
      fail(source, "vertex " + std::to_string(i) + " has a non-finite coordinate (NaN or infinity)");
  const int n = mesh.num_vertices();
  for (int t = 0; t < mesh.num_triangles(); ++t)
    for (int k = 0; k < 3; ++k)
      if (mesh.triangles(t, k) < 0 || mesh.triangles(t, k) >= n)
        fail(source, "triangle " + std::to_string(t) + " refers to vertex " +
                         std::to_string(mesh.triangles(t, k)) + ", but there are only " +
                         std::to_string(n) + " vertices");
}

// ---------------------------------------------------------------------------------------------
// Binary scanning.

class ByteReader {
public:
  ByteReader(std::string_view bytes, size_t pos, bool big_endian, const std::string& source)
      : bytes_(bytes), pos_(pos), big_endian_(big_endian), source_(source) {}

  size_t remaining() const { return bytes_.size() - pos_; }

  template <typename T>
  T read() {
    if (remaining() < sizeof(T))
      fail(source_, "the binary data end early (truncated file at byte " + std::to_string(pos_) + ")");
    std::array<char, sizeof(T)> raw;
    std::memcpy(raw.data(), bytes_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    if (big_endian_ != (std::endian::native == std::endian::big)) std::reverse(raw.begin(), raw.end());
    T value;
    std::memcpy(&value, raw.data(), sizeof(T));
    return value;
  }

  void skip(size_t n) {
    if (remaining() < n)
      fail(source_, "the binary data end early (truncated file at byte " + std::to_string(pos_) + ")");
    pos_ += n;
  }

private:
  std::string_view bytes_;
  size_t pos_;
  bool big_endian_;
  const std::string& source_;
};

// ---------------------------------------------------------------------------------------------
// STL

bool starts_with_solid(std::string_view bytes) {
  size_t i = 0;
  while (i < bytes.size() && is_space(bytes[i])) ++i;
  return bytes.substr(i, 5) == "solid";
}

Mesh parse_stl_binary(std::string_view bytes, const std::string& source) {
  ByteReader in(bytes, 80, false, source);
  const std::uint32_t count = in.read<std::uint32_t>();
  MeshBuilder builder;
  builder.xyz.reserve(size_t(count) * 9);
  builder.corners.reserve(size_t(count) * 3);
  for (std::uint32_t t = 0; t < count; ++t) {
    in.skip(12);  // facet normal: recomputed from the vertices, never trusted
    for (int k = 0; k < 3; ++k) {
      const double x = in.read<float>(), y = in.read<float>(), z = in.read<float>();
      builder.add_vertex(x, y, z);
      builder.corners.push_back(static_cast<int>(3 * t + k));
    }
    in.skip(2);  // attribute byte count
  }
  return builder.build();
}

Mesh parse_stl_ascii(std::string_view bytes, const std::string& source) {
  LineReader lines(bytes);
  MeshBuilder builder;
  std::vector<int> loop;
  bool in_loop = false;
  while (auto line = lines.next_line()) {
    Tokens tokens(*line);
    auto keyword = tokens.next();
    if (!keyword) continue;
    if (*keyword == "vertex") {
      if (!in_loop) fail(where(source, lines.line_number()), "'vertex' outside an 'outer loop'");
      double c[3];
      for (double& v : c) {
        auto token = tokens.next();
        auto value = token ? to_double(*token) : std::nullopt;
        if (!value) fail(where(source, lines.line_number()), "a vertex needs three numbers");
        v = *value;
      }
      loop.push_back(static_cast<int>(builder.vertex_count()));
      builder.add_vertex(c[0], c[1], c[2]);
    } else if (*keyword == "outer") {
      in_loop = true;
      loop.clear();
    } else if (*keyword == "endloop") {
      if (!in_loop) fail(where(source, lines.line_number()), "'endloop' without 'outer loop'");
      if (loop.size() < 3) fail(where(source, lines.line_number()), "a facet has fewer than three vertices");
      builder.add_polygon(loop);
      in_loop = false;
    } else if (*keyword == "solid" || *keyword == "facet" || *keyword == "endfacet" ||
               *keyword == "endsolid") {
      continue;
    } else {
      fail(where(source, lines.line_number()),
           "unexpected '" + std::string(keyword->substr(0, 40)) + "' in an ASCII STL file");
    }
  }
  if (in_loop) fail(source, "the file ends inside a facet (truncated ASCII STL)");
  return builder.build();
}

Mesh parse_stl(std::string_view bytes, const std::string& source) {
  if (bytes.size() >= 84) {
    const std::string unused;
    ByteReader header(bytes, 80, false, unused);
    const std::uint32_t count = header.read<std::uint32_t>();
    const std::uint64_t expected = 84 + 50ull * count;
    // A binary STL may begin with "solid" too; the size formula decides.
    if (bytes.size() == expected) return parse_stl_binary(bytes, source);
    if (!starts_with_solid(bytes)) {
      if (bytes.size() > expected) return parse_stl_binary(bytes, source);  // trailing padding
      fail(source, "not a valid binary STL (truncated or corrupt): its header announces " +
                       std::to_string(count) + " triangles (" + std::to_string(expected) +
                       " bytes), but the file has " + std::to_string(bytes.size()) + " bytes");
    }
  } else if (!starts_with_solid(bytes)) {
    fail(source, "not an STL file: too short for binary STL (" + std::to_string(bytes.size()) +
                     " bytes) and no 'solid' header");
  }
  return parse_stl_ascii(bytes, source);
}

// ---------------------------------------------------------------------------------------------
// PLY

struct PlyProperty {
  std::string name;
  PropertyType type = PropertyType::Float32;
  bool is_list = false;
  PropertyType count_type = PropertyType::UInt8;
};

struct PlyElement {
  std::string name;
  long long count = 0;
  std::vector<PlyProperty> properties;
};

std::optional<PropertyType> ply_type(std::string_view name) {
  if (name == "char" || name == "int8") return PropertyType::Int8;
  if (name == "uchar" || name == "uint8") return PropertyType::UInt8;
  if (name == "short" || name == "int16") return PropertyType::Int16;
  if (name == "ushort" || name == "uint16") return PropertyType::UInt16;
  if (name == "int" || name == "int32") return PropertyType::Int32;
  if (name == "uint" || name == "uint32") return PropertyType::UInt32;
  if (name == "float" || name == "float32") return PropertyType::Float32;
  if (name == "double" || name == "float64") return PropertyType::Float64;
  return std::nullopt;
}

const char* ply_type_name(PropertyType type) {
  switch (type) {
    case PropertyType::Int8: return "char";
    case PropertyType::UInt8: return "uchar";
    case PropertyType::Int16: return "short";
    case PropertyType::UInt16: return "ushort";
    case PropertyType::Int32: return "int";
    case PropertyType::UInt32: return "uint";
    case PropertyType::Float32: return "float";
    case PropertyType::Float64: return "double";
  }
  return "float";
}

size_t type_size(PropertyType type) {
  switch (type) {
    case PropertyType::Int8:
    case PropertyType::UInt8: return 1;
    case PropertyType::Int16:
    case PropertyType::UInt16: return 2;
    case PropertyType::Int32:
    case PropertyType::UInt32:
    case PropertyType::Float32: return 4;
    case PropertyType::Float64: return 8;
  }
  return 4;
}

double read_binary_value(ByteReader& in, PropertyType type) {
  switch (type) {
    case PropertyType::Int8: return in.read<std::int8_t>();
    case PropertyType::UInt8: return in.read<std::uint8_t>();
    case PropertyType::Int16: return in.read<std::int16_t>();
    case PropertyType::UInt16: return in.read<std::uint16_t>();
    case PropertyType::Int32: return in.read<std::int32_t>();
    case PropertyType::UInt32: return in.read<std::uint32_t>();
    case PropertyType::Float32: return in.read<float>();
    case PropertyType::Float64: return in.read<double>();
  }
  return 0;
}

enum class PlyEncoding { Ascii, BinaryLittle, BinaryBig };

struct PlyHeader {
  PlyEncoding encoding = PlyEncoding::Ascii;
  std::vector<PlyElement> elements;
  size_t data_start = 0;
};

PlyHeader parse_ply_header(std::string_view bytes, const std::string& source) {
  if (bytes.substr(0, 3) != "ply" || bytes.size() < 4 || (bytes[3] != '\n' && bytes[3] != '\r'))
    fail(source, "not a PLY file: it does not begin with 'ply'");
  const size_t end = bytes.find("end_header");
  if (end == std::string_view::npos) fail(source, "the PLY header has no 'end_header'");
  size_t data_start = bytes.find('\n', end);
  if (data_start == std::string_view::npos) fail(source, "the PLY file ends after its header");
  PlyHeader header;
  header.data_start = data_start + 1;
  LineReader lines(bytes.substr(0, end));
  lines.next_line();  // "ply"
  bool have_format = false;
  while (auto line = lines.next_line()) {
    Tokens tokens(*line);
    auto keyword = tokens.next();
    if (!keyword || *keyword == "comment" || *keyword == "obj_info") continue;
    const std::string at = where(source, lines.line_number());
    if (*keyword == "format") {
      auto encoding = tokens.next();
      if (encoding == "ascii") header.encoding = PlyEncoding::Ascii;
      else if (encoding == "binary_little_endian") header.encoding = PlyEncoding::BinaryLittle;
      else if (encoding == "binary_big_endian") header.encoding = PlyEncoding::BinaryBig;
      else fail(at, "unknown PLY format");
      have_format = true;
    } else if (*keyword == "element") {
      auto name = tokens.next();
      auto count_token = tokens.next();
      auto count = count_token ? to_integer(*count_token) : std::nullopt;
      if (!name || !count || *count < 0) fail(at, "an element needs a name and a count");
      // Each item takes at least one byte: a count beyond the file's size is a lie.
      if (static_cast<unsigned long long>(*count) > bytes.size())
        fail(at, "element '" + std::string(*name) + "' announces " + std::to_string(*count) +
                     " items, more than the file can hold");
      header.elements.push_back({std::string(*name), *count, {}});
    } else if (*keyword == "property") {
      if (header.elements.empty()) fail(at, "a property before any element");
      PlyProperty property;
      auto type = tokens.next();
      if (type == "list") {
        auto count_type = tokens.next();
        auto item_type = tokens.next();
        auto ct = count_type ? ply_type(*count_type) : std::nullopt;
        auto it = item_type ? ply_type(*item_type) : std::nullopt;
        if (!ct || !it) fail(at, "a list property needs two known types");
        property.is_list = true;
        property.count_type = *ct;
        property.type = *it;
      } else {
        auto t = type ? ply_type(*type) : std::nullopt;
        if (!t) fail(at, "unknown property type");
        property.type = *t;
      }
      auto name = tokens.next();
      if (!name) fail(at, "a property needs a name");
      property.name = std::string(*name);
      for (const auto& other : header.elements.back().properties)
        if (other.name == property.name) fail(at, "property '" + property.name + "' is declared twice");
      header.elements.back().properties.push_back(property);
    } else {
      fail(at, "unexpected '" + std::string(keyword->substr(0, 40)) + "' in the PLY header");
    }
  }
  if (!have_format) fail(source, "the PLY header has no 'format' line");
  return header;
}

Mesh parse_ply(std::string_view bytes, const std::string& source) {
  const PlyHeader header = parse_ply_header(bytes, source);
  MeshBuilder builder;
  std::vector<VertexProperty> extra;
  bool have_vertices = false;

  // ASCII data are read token by token across lines; binary data value by value.
  std::string_view body = bytes.substr(header.data_start);
  LineReader lines(body);
  std::optional<Tokens> tokens;
  auto next_ascii = [&]() -> double {
    while (true) {
      if (tokens)
        if (auto token = tokens->next()) {
          auto value = to_double(*token);
          if (!value) fail(source, "a PLY value is not a number: '" + std::string(token->substr(0, 40)) + "'");
          return *value;
        }
      auto line = lines.next_line();
      if (!line) fail(source, "the PLY data end early (truncated file)");
      tokens.emplace(*line);
    }
  };
  ByteReader in(bytes, header.data_start, header.encoding == PlyEncoding::BinaryBig, source);
  auto next_value = [&](PropertyType type) -> double {
    return header.encoding == PlyEncoding::Ascii ? next_ascii() : read_binary_value(in, type);
  };

  std::vector<int> polygon;
  for (const PlyElement& element : header.elements) {
    const bool is_vertex = element.name == "vertex";
    const bool is_face = element.name == "face";
    if (header.encoding != PlyEncoding::Ascii) {
      size_t min_record = 0;
      for (const auto& p : element.properties) min_record += p.is_list ? type_size(p.count_type) : type_size(p.type);
      if (min_record > 0 && static_cast<unsigned long long>(element.count) > in.remaining() / min_record)
        fail(source, "the PLY data are shorter than the header announces for '" + element.name + "' (truncated file)");
    }
    int ix = -1, iy = -1, iz = -1, indices = -1;
    std::vector<int> extra_of_property(element.properties.size(), -1);
    for (size_t p = 0; p < element.properties.size(); ++p) {
      const auto& property = element.properties[p];
      if (is_vertex && !property.is_list) {
        if (property.name == "x") ix = static_cast<int>(p);
        else if (property.name == "y") iy = static_cast<int>(p);
        else if (property.name == "z") iz = static_cast<int>(p);
        else {
          extra_of_property[p] = static_cast<int>(extra.size());
          extra.push_back({property.name, property.type, {}});
        }
      }
      if (is_face && property.is_list && (property.name == "vertex_indices" || property.name == "vertex_index"))
        indices = static_cast<int>(p);
    }
    if (is_vertex) {
      if (ix < 0 || iy < 0 || iz < 0) fail(source, "the PLY vertices have no x, y and z");
      have_vertices = true;
      builder.xyz.reserve(size_t(element.count) * 3);
      for (auto& e : extra) e.values.reserve(size_t(element.count));
    }
    if (is_face && indices < 0) fail(source, "the PLY faces have no 'vertex_indices' list");
    for (long long item = 0; item < element.count; ++item) {
      double xyz[3] = {0, 0, 0};
      for (size_t p = 0; p < element.properties.size(); ++p) {
        const auto& property = element.properties[p];
        if (property.is_list) {
          const double n = next_value(property.count_type);
          if (!(n >= 0) || n > 1e6) fail(source, "a PLY list has an invalid length");
          const bool keep = is_face && static_cast<int>(p) == indices;
          if (keep) polygon.clear();
          for (int k = 0; k < static_cast<int>(n); ++k) {
            const double index = next_value(property.type);
            if (keep) {
              if (!(index >= 0) || index >= static_cast<double>(builder.vertex_count()))
                fail(source, "face " + std::to_string(item) + " refers to vertex " +
                                 std::to_string(static_cast<long long>(index)) + ", but there are only " +
                                 std::to_string(builder.vertex_count()) + " vertices");
              polygon.push_back(static_cast<int>(index));
            }
          }
          if (keep) {
            if (polygon.size() < 3) fail(source, "face " + std::to_string(item) + " has fewer than three corners");
            builder.add_polygon(polygon);
          }
        } else {
          const double value = next_value(property.type);
          if (is_vertex) {
            if (static_cast<int>(p) == ix) xyz[0] = value;
            else if (static_cast<int>(p) == iy) xyz[1] = value;
            else if (static_cast<int>(p) == iz) xyz[2] = value;
            else if (extra_of_property[p] >= 0) extra[extra_of_property[p]].values.push_back(value);
          }
        }
      }
      if (is_vertex) builder.add_vertex(xyz[0], xyz[1], xyz[2]);
    }
  }
  if (!have_vertices) fail(source, "the PLY file has no 'vertex' element");
  Mesh mesh = builder.build();
  mesh.properties = std::move(extra);
  return mesh;
}

// ---------------------------------------------------------------------------------------------
// OBJ

Mesh parse_obj(std::string_view bytes, const std::string& source) {
  LineReader lines(bytes);
  MeshBuilder builder;
  std::vector<int> polygon;
  while (auto line = lines.next_line()) {
    Tokens tokens(*line);
    auto keyword = tokens.next();
    if (!keyword || keyword->front() == '#') continue;
    if (*keyword == "v") {
      double c[3];
      for (double& v : c) {
        auto token = tokens.next();
        auto value = token ? to_double(*token) : std::nullopt;
        if (!value) fail(where(source, lines.line_number()), "a vertex needs three numbers");
        v = *value;
      }
      builder.add_vertex(c[0], c[1], c[2]);
    } else if (*keyword == "f") {
      polygon.clear();
      while (auto token = tokens.next()) {
        // "i", "i/t", "i//n" or "i/t/n": only the position index matters here.
        const std::string_view position = token->substr(0, token->find('/'));
        auto index = to_integer(position);
        if (!index || *index == 0)
          fail(where(source, lines.line_number()), "invalid face index '" + std::string(token->substr(0, 40)) + "'");
        const long long resolved = *index > 0 ? *index - 1 : builder.vertex_count() + *index;
        if (resolved < 0 || resolved >= builder.vertex_count())
          fail(where(source, lines.line_number()),
               "face index " + std::to_string(*index) + " is out of range (" +
                   std::to_string(builder.vertex_count()) + " vertices so far)");
        polygon.push_back(static_cast<int>(resolved));
      }
      if (polygon.size() < 3) fail(where(source, lines.line_number()), "a face has fewer than three corners");
      builder.add_polygon(polygon);
    }
    // Texture coordinates, normals, groups, materials and lines carry nothing the plate needs.
  }
  return builder.build();
}

// ---------------------------------------------------------------------------------------------
// OFF

Mesh parse_off(std::string_view bytes, const std::string& source) {
  LineReader lines(bytes);
  // Significant lines: without comments and blank lines.
  auto next_content = [&]() -> std::optional<std::string_view> {
    while (auto line = lines.next_line()) {
      std::string_view content = line->substr(0, line->find('#'));
      Tokens probe(content);
      if (probe.next()) return content;
    }
    return std::nullopt;
  };
  auto first = next_content();
  if (!first) fail(source, "not an OFF file: it is empty");
  Tokens head(*first);
  auto magic = head.next();
  if (!magic || magic->size() < 3 || magic->substr(magic->size() - 3) != "OFF")
    fail(source, "not an OFF file: it does not begin with 'OFF'");
  std::optional<std::string_view> counts_line;
  Tokens rest = head;
  auto probe = rest.next();
  if (probe) counts_line = first->substr(first->find(*magic) + magic->size());
  else counts_line = next_content();
  if (!counts_line) fail(source, "the OFF file has no vertex and face counts");
  Tokens counts(*counts_line);
  auto nv_token = counts.next();
  auto nf_token = counts.next();
  auto nv = nv_token ? to_integer(*nv_token) : std::nullopt;
  auto nf = nf_token ? to_integer(*nf_token) : std::nullopt;
  if (!nv || !nf || *nv < 0 || *nf < 0) fail(source, "the OFF counts are not two non-negative integers");
  // A vertex line takes at least six bytes ("0 0 0\n"), a face line at least eight.
  if (static_cast<unsigned long long>(*nv) > bytes.size() / 6 || static_cast<unsigned long long>(*nf) > bytes.size() / 8)
    fail(source, "the OFF header announces more vertices or faces than the file can hold (truncated file?)");
  MeshBuilder builder;
  builder.xyz.reserve(size_t(*nv) * 3);
  for (long long i = 0; i < *nv; ++i) {
    auto line = next_content();
    if (!line) fail(source, "the OFF file ends after " + std::to_string(i) + " of " + std::to_string(*nv) + " vertices");
    Tokens tokens(*line);
    double c[3];
    for (double& v : c) {
      auto token = tokens.next();
      auto value = token ? to_double(*token) : std::nullopt;
      if (!value) fail(where(source, lines.line_number()), "a vertex needs three numbers");
      v = *value;
    }
    builder.add_vertex(c[0], c[1], c[2]);
  }
  std::vector<int> polygon;
  for (long long f = 0; f < *nf; ++f) {
    auto line = next_content();
    if (!line) fail(source, "the OFF file ends after " + std::to_string(f) + " of " + std::to_string(*nf) + " faces");
    Tokens tokens(*line);
    auto n_token = tokens.next();
    auto n = n_token ? to_integer(*n_token) : std::nullopt;
    if (!n || *n < 3 || *n > 1000000) fail(where(source, lines.line_number()), "a face needs a corner count of at least 3");
    polygon.clear();
    for (long long k = 0; k < *n; ++k) {
      auto token = tokens.next();
      auto index = token ? to_integer(*token) : std::nullopt;
      if (!index) fail(where(source, lines.line_number()), "a face has fewer indices than its count");
      if (*index < 0 || *index >= *nv)
        fail(where(source, lines.line_number()),
             "face index " + std::to_string(*index) + " is out of range (" + std::to_string(*nv) + " vertices)");
      polygon.push_back(static_cast<int>(*index));
    }
    builder.add_polygon(polygon);  // any colour after the indices is ignored
  }
  return builder.build();
}

// ---------------------------------------------------------------------------------------------
// Writers

template <typename T>
void put(std::string& out, T value) {
  char raw[sizeof(T)];
  std::memcpy(raw, &value, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(raw, raw + sizeof(T));
  out.append(raw, sizeof(T));
}

void put_typed(std::string& out, PropertyType type, double value) {
  switch (type) {
    case PropertyType::Int8: put(out, static_cast<std::int8_t>(value)); break;
    case PropertyType::UInt8: put(out, static_cast<std::uint8_t>(value)); break;
    case PropertyType::Int16: put(out, static_cast<std::int16_t>(value)); break;
    case PropertyType::UInt16: put(out, static_cast<std::uint16_t>(value)); break;
    case PropertyType::Int32: put(out, static_cast<std::int32_t>(value)); break;
    case PropertyType::UInt32: put(out, static_cast<std::uint32_t>(value)); break;
    case PropertyType::Float32: put(out, static_cast<float>(value)); break;
    case PropertyType::Float64: put(out, value); break;
  }
}

/// Shortest text that reads back to the same double.
void put_number(std::string& out, double value) {
  char buffer[32];
  auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out.append(buffer, ptr);
}

void put_vertex_line(std::string& out, const char* prefix, const Mesh& mesh, int i) {
  out += prefix;
  for (int k = 0; k < 3; ++k) {
    if (k) out += ' ';
    put_number(out, mesh.vertices(i, k));
  }
}

Eigen::Vector3d face_normal(const Mesh& mesh, int t) {
  const Eigen::Vector3d a = mesh.vertex(mesh.triangles(t, 0));
  const Eigen::Vector3d n = (mesh.vertex(mesh.triangles(t, 1)) - a).cross(mesh.vertex(mesh.triangles(t, 2)) - a);
  const double length = n.norm();
  return length > 0 ? Eigen::Vector3d(n / length) : Eigen::Vector3d::Zero();
}

std::string write_stl(const Mesh& mesh, bool binary) {
  std::string out;
  if (binary) {
    out.reserve(84 + 50 * size_t(mesh.num_triangles()));
    std::string header = "cleftplate binary STL, millimetres";
    header.resize(80, ' ');
    out += header;
    put(out, static_cast<std::uint32_t>(mesh.num_triangles()));
    for (int t = 0; t < mesh.num_triangles(); ++t) {
      const Eigen::Vector3d n = face_normal(mesh, t);
      for (int k = 0; k < 3; ++k) put(out, static_cast<float>(n[k]));
      for (int c = 0; c < 3; ++c)
        for (int k = 0; k < 3; ++k) put(out, static_cast<float>(mesh.vertices(mesh.triangles(t, c), k)));
      put(out, std::uint16_t{0});
    }
    return out;
  }
  out += "solid cleftplate\n";
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const Eigen::Vector3d n = face_normal(mesh, t);
    out += "facet normal ";
    for (int k = 0; k < 3; ++k) {
      if (k) out += ' ';
      put_number(out, n[k]);
    }
    out += "\n outer loop\n";
    for (int c = 0; c < 3; ++c) {
      put_vertex_line(out, "  vertex ", mesh, mesh.triangles(t, c));
      out += '\n';
    }
    out += " endloop\nendfacet\n";
  }
  out += "endsolid cleftplate\n";
  return out;
}

std::string write_ply(const Mesh& mesh, bool binary) {
  std::string out = "ply\nformat ";
  out += binary ? "binary_little_endian 1.0\n" : "ascii 1.0\n";
  out += "comment cleftplate, millimetres\n";
  out += "element vertex " + std::to_string(mesh.num_vertices()) + "\n";
  out += "property double x\nproperty double y\nproperty double z\n";
  for (const auto& p : mesh.properties)
    out += std::string("property ") + ply_type_name(p.type) + " " + p.name + "\n";
  out += "element face " + std::to_string(mesh.num_triangles()) + "\n";
  out += "property list uchar int vertex_indices\nend_header\n";
  for (int i = 0; i < mesh.num_vertices(); ++i) {
    if (binary) {
      for (int k = 0; k < 3; ++k) put(out, mesh.vertices(i, k));
      for (const auto& p : mesh.properties) put_typed(out, p.type, p.values[i]);
    } else {
      put_vertex_line(out, "", mesh, i);
      for (const auto& p : mesh.properties) {
        out += ' ';
        put_number(out, p.values[i]);
      }
      out += '\n';
    }
  }
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    if (binary) {
      put(out, std::uint8_t{3});
      for (int k = 0; k < 3; ++k) put(out, static_cast<std::int32_t>(mesh.triangles(t, k)));
    } else {
      out += "3 " + std::to_string(mesh.triangles(t, 0)) + " " + std::to_string(mesh.triangles(t, 1)) + " " +
             std::to_string(mesh.triangles(t, 2)) + "\n";
    }
  }
  return out;
}

std::string write_obj(const Mesh& mesh) {
  std::string out = "# cleftplate, millimetres\n";
  for (int i = 0; i < mesh.num_vertices(); ++i) {
    put_vertex_line(out, "v ", mesh, i);
    out += '\n';
  }
  for (int t = 0; t < mesh.num_triangles(); ++t)
    out += "f " + std::to_string(mesh.triangles(t, 0) + 1) + " " + std::to_string(mesh.triangles(t, 1) + 1) + " " +
           std::to_string(mesh.triangles(t, 2) + 1) + "\n";
  return out;
}

std::string write_off(const Mesh& mesh) {
  std::string out = "OFF\n" + std::to_string(mesh.num_vertices()) + " " + std::to_string(mesh.num_triangles()) + " 0\n";
  for (int i = 0; i < mesh.num_vertices(); ++i) {
    put_vertex_line(out, "", mesh, i);
    out += '\n';
  }
  for (int t = 0; t < mesh.num_triangles(); ++t)
    out += "3 " + std::to_string(mesh.triangles(t, 0)) + " " + std::to_string(mesh.triangles(t, 1)) + " " +
           std::to_string(mesh.triangles(t, 2)) + "\n";
  return out;
}

}  // namespace

MeshFormat format_from_path(const std::string& path) {
  const std::string extension = lower(std::filesystem::path(path).extension().string());
  if (extension == ".stl") return MeshFormat::Stl;
  if (extension == ".ply") return MeshFormat::Ply;
  if (extension == ".obj") return MeshFormat::Obj;
  if (extension == ".off") return MeshFormat::Off;
  throw InputError(path + ": unknown mesh format '" + extension +
                   "'; cleftplate reads and writes .stl, .ply, .obj and .off");
}

Mesh parse_mesh(std::string_view bytes, MeshFormat format, const std::string& source) {
  if (bytes.empty()) fail(source, "the file is empty");
  Mesh mesh;
  switch (format) {
    case MeshFormat::Stl: mesh = parse_stl(bytes, source); break;
    case MeshFormat::Ply: mesh = parse_ply(bytes, source); break;
    case MeshFormat::Obj: mesh = parse_obj(bytes, source); break;
    case MeshFormat::Off: mesh = parse_off(bytes, source); break;
  }
  validate(mesh, source);
  return mesh;
}

Mesh read_mesh(const std::string& path) {
  const MeshFormat format = format_from_path(path);
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) throw InputError(path + ": no such file");
  if (std::filesystem::is_directory(status)) throw InputError(path + ": is a directory, not a mesh file");
  std::ifstream file(path, std::ios::binary);
  if (!file) throw InputError(path + ": cannot be opened for reading (permissions?)");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw InputError(path + ": cannot be read");
  if (size > kMaxFileBytes)
    throw InputError(path + ": the file is " + std::to_string(size >> 20) + " MiB, more than the 2048 MiB accepted");
  std::string bytes(size, '\0');
  if (size > 0 && !file.read(bytes.data(), static_cast<std::streamsize>(size)))
    throw InputError(path + ": reading the file failed");
  return parse_indexed_mesh(bytes, format, path);
}

Mesh parse_indexed_mesh(std::string_view bytes, MeshFormat format, const std::string& source) {
  Mesh mesh = parse_mesh(bytes, format, source);
  if (format == MeshFormat::Stl) merge_duplicate_vertices(mesh);
  return mesh;
}

std::string serialize_mesh(const Mesh& mesh, MeshFormat format, const WriteOptions& options) {
  switch (format) {
    case MeshFormat::Stl: return write_stl(mesh, options.binary);
    case MeshFormat::Ply: return write_ply(mesh, options.binary);
    case MeshFormat::Obj: return write_obj(mesh);
    case MeshFormat::Off: return write_off(mesh);
  }
  return {};
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot be read");
  std::stringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

void write_file_atomically(const std::string& path, std::string_view contents) {
  const std::string partial = path + ".partial";
  {
    std::ofstream file(partial, std::ios::binary | std::ios::trunc);
    if (!file) throw InputError(path + ": cannot be written (does the folder exist?)");
    file.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    file.close();
    if (!file) {
      std::filesystem::remove(partial);
      throw InputError(path + ": writing failed (disk full?)");
    }
  }
  std::error_code ec;
  std::filesystem::rename(partial, path, ec);
  if (ec) {
    std::filesystem::remove(partial);
    throw InputError(path + ": cannot be written: " + ec.message());
  }
}

void write_mesh(const Mesh& mesh, const std::string& path, const WriteOptions& options) {
  write_file_atomically(path, serialize_mesh(mesh, format_from_path(path), options));
}

}  // namespace cleftplate
