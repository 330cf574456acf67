// libFuzzer target for the renderer's JSON scene parser (examples/renderer/scene.hpp, parse_scene).
// scripts/fuzz.sh builds it with clang++ -fsanitize=fuzzer,address,undefined and runs it bounded.
//
// Every input that is JSON either parses into a scene — then it has a light, a finite camera
// and valid indices — or throws SceneError; anything else is a bug. File references resolve
// against a directory that does not exist. Inputs whose materials ask for a computation rather
// than parsing (lsfuzz::costly: "bake_merl", a layered coat over a non-Lambert base) are skipped.
#include "scene.hpp"
#include "scene_fuzz_support.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception&) {
        return 0;
    }
    if (lsfuzz::costly(j)) return 0;
    try {
        const lsr::Scene s = lsr::parse_scene(j, "/nonexistent-localsigma-fuzz-dir");
        if (s.lights.empty() || s.light_cdf.size() != s.lights.size()) std::abort();
        for (const auto& sh : s.shapes)
            if (sh.material >= int(s.materials.size()) || sh.mesh >= int(s.meshes.size())) std::abort();
        if (!std::isfinite(s.camera.tan_half) || !(s.camera.focal_px > 0)) std::abort();
    } catch (const lsr::SceneError&) {}
    return 0;
}
