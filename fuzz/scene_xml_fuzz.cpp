// libFuzzer target for the renderer's Mitsuba XML reader (examples/renderer/scene_xml.hpp).
// scripts/fuzz.sh builds it with clang++ -fsanitize=fuzzer,address,undefined and runs it bounded.
//
// Every input either translates into a JSON scene — which parse_scene then builds or rejects
// with SceneError — or throws SceneError whose message starts with the file name; anything else
// is a bug. Includes and meshes resolve against a directory that does not exist, so an include
// of the input itself, cycles and deep nesting are exercised through the limits alone. A
// translation whose materials ask for a computation (lsfuzz::costly) is not built.
#include "scene_fuzz_support.hpp"
#include "scene_xml.hpp"

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    lsr::XmlSceneJson x;
    try {
        x = lsr::xml_text_to_scene_json(text, "fuzz.xml", "/nonexistent-localsigma-fuzz-dir");
    } catch (const lsr::SceneError& e) {
        if (std::string(e.what()).rfind("fuzz.xml", 0) != 0) std::abort();
        return 0;
    }
    if (x.shape_origin.size() != x.scene["shapes"].size()) std::abort();
    if (lsfuzz::costly(x.scene)) return 0;
    try {
        (void)lsr::parse_scene(x.scene, "/nonexistent-localsigma-fuzz-dir");
    } catch (const lsr::SceneError&) {}
    return 0;
}
