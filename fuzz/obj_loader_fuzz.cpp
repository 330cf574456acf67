// libFuzzer target for the renderer's OBJ loader (examples/renderer/mesh.hpp, load_obj_text).
// scripts/fuzz.sh builds it with clang++ -fsanitize=fuzzer,address,undefined and runs it bounded.
//
// Every input either loads — then every index is in range, the normals are unit and at least one
// triangle is left — or throws MeshError; anything else (another exception, a crash, a sanitizer
// report, a time-out) is a bug.
#include "mesh.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    try {
        const lsr::TriangleMesh m = lsr::load_obj_text(text, "fuzz.obj");
        if (m.tri.empty()) std::abort();
        for (const auto& t : m.tri)
            for (const auto i : t)
                if (i >= m.positions.size()) std::abort();
        for (const auto& t : m.tri_n)
            for (const auto i : t)
                if (i < -1 || (i >= 0 && std::size_t(i) >= m.normals.size())) std::abort();
        for (const auto& t : m.tri_uv)
            for (const auto i : t)
                if (i < -1 || (i >= 0 && std::size_t(i) >= m.texcoords.size())) std::abort();
        for (const auto& n : m.normals)
            if (!(std::abs(n.x * n.x + n.y * n.y + n.z * n.z - 1) < 1e-6)) std::abort();
        for (const auto& p : m.positions)
            if (!std::isfinite(p.x + p.y + p.z)) std::abort();
    } catch (const lsr::MeshError&) {}
    return 0;
}
