// libFuzzer target for the renderer's JSON scene parser (examples/renderer/scene.hpp, parse_scene).
// scripts/fuzz.sh builds it with clang++ -fsanitize=fuzzer,address,undefined and runs it bounded.
//
// Every input that is JSON either parses into a scene — then it has a light, a finite camera
// and valid indices — or throws SceneError; anything else is a bug. File references resolve
// against a directory that does not exist. Inputs asking for "bake_merl" are skipped: a bake
// is a deliberate 1.4-million-entry computation per material, not a parsing path.
#include "scene.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    if (text.find("bake_merl") != std::string::npos) return 0;
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception&) {
        return 0;
    }
    try {
        const lsr::Scene s = lsr::parse_scene(j, "/nonexistent-localsigma-fuzz-dir");
        if (s.lights.empty() || s.light_cdf.size() != s.lights.size()) std::abort();
        for (const auto& sh : s.shapes)
            if (sh.material >= int(s.materials.size()) || sh.mesh >= int(s.meshes.size())) std::abort();
        if (!std::isfinite(s.camera.tan_half) || !(s.camera.focal_px > 0)) std::abort();
    } catch (const lsr::SceneError&) {}
    return 0;
}
