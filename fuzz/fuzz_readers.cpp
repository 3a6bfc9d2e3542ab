// libFuzzer harness for the mesh readers: the first byte picks the format, the rest is the file.
// Anything but a clean InputError (a crash, a sanitizer report, a leak, a hang) is a finding.
#include "mesh/clean.h"
#include "mesh/error.h"
#include "mesh/io.h"

#include <cstddef>
#include <cstdint>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  using namespace cleftplate;
  const MeshFormat formats[] = {MeshFormat::Stl, MeshFormat::Ply, MeshFormat::Obj, MeshFormat::Off};
  const MeshFormat format = formats[data[0] % 4];
  try {
    Mesh mesh = parse_mesh(std::string_view(reinterpret_cast<const char*>(data + 1), size - 1), format);
    clean(mesh);
  } catch (const InputError&) {
  }
  return 0;
}
