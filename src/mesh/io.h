#pragma once
// Reading and writing meshes: STL (ASCII and binary), PLY (ASCII, binary little and big endian),
// OBJ and OFF. Every reader checks what it reads and throws InputError with a message that names
// the file and the problem; none allocates more than the file's size can justify.
#include "mesh/mesh.h"

#include <string>
#include <string_view>

namespace cleftplate {

enum class MeshFormat { Stl, Ply, Obj, Off };

/// The format named by a path's extension (case-insensitive). Throws InputError for any other.
MeshFormat format_from_path(const std::string& path);

/// Parses a mesh from bytes in the given format. STL triangles come as a soup: three vertices per
/// triangle, to be merged by `merge_duplicate_vertices`. Throws InputError on malformed data, on
/// non-finite coordinates, on out-of-range indices and on a mesh without triangles.
/// `source` names the data in messages.
Mesh parse_mesh(std::string_view bytes, MeshFormat format, const std::string& source = "input");

/// Parses a mesh from bytes as `read_mesh` reads a file: STL duplicates are merged, so every
/// format gives an indexed mesh. Throws InputError as `parse_mesh` does.
Mesh parse_indexed_mesh(std::string_view bytes, MeshFormat format, const std::string& source = "input");

/// Reads a mesh file. STL duplicates are merged, so every format gives an indexed mesh.
/// Throws InputError when the file is missing, unreadable, empty, too large or malformed.
Mesh read_mesh(const std::string& path);

struct WriteOptions {
  bool binary = true;  // STL and PLY: binary (PLY little endian) or ASCII
};

/// Writes a mesh, its format taken from the extension. The file appears complete or not at all:
/// data go to a temporary file beside it that is renamed at the end. Throws InputError when the
/// file cannot be written.
void write_mesh(const Mesh& mesh, const std::string& path, const WriteOptions& options = {});

/// The bytes `write_mesh` would write.
std::string serialize_mesh(const Mesh& mesh, MeshFormat format, const WriteOptions& options = {});

/// Writes text to a file atomically (temporary file, then rename). Throws InputError on failure.
void write_file_atomically(const std::string& path, std::string_view contents);

/// The whole content of a file. Throws InputError when it cannot be read.
std::string read_file(const std::string& path);

}  // namespace cleftplate
