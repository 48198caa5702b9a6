// libFuzzer target: the dataset manifest parser on arbitrary bytes. It must never crash, and
// whatever it accepts must be safe: an id of the allowed characters and paths that stay inside
// the manifest's folder.
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string_view>

#include "core/weather/dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto manifest = wxroute::ParseDatasetManifest(text, "fuzz.json");
  if (!manifest.ok()) return 0;
  if (manifest->id.empty() || manifest->id.find('/') != std::string::npos) std::abort();
  for (const auto& f : manifest->files) {
    const std::filesystem::path p(f.path);
    if (p.is_absolute()) std::abort();
    for (const auto& part : p.lexically_normal()) {
      if (part == "..") std::abort();
    }
  }
  return 0;
}
