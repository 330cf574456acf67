// Shared by the scene fuzz targets (fuzz/scene_json_fuzz.cpp, fuzz/scene_xml_fuzz.cpp).
#pragma once

#include <nlohmann/json.hpp>

#include <string>

namespace lsfuzz {

/// True if a material description anywhere in j asks for a computation rather than parsing:
/// "bake_merl" (a 1.4-million-entry table per material) or a "layered" coat over a base other
/// than lambert (its construction integrates the base numerically: seconds per material under
/// ASan). Such inputs are skipped by the scene fuzz targets; the library's tests cover both.
inline bool costly(const nlohmann::json& j, int depth = 0) {
    if (depth > 64) return true;
    if (j.is_object()) {
        if (j.contains("bake_merl")) return true;
        const auto t = j.find("type");
        if (t != j.end() && t->is_string() && *t == "layered") {
            const auto b = j.find("base");
            if (b != j.end() && !(b->is_object() && b->value("type", std::string()) == "lambert")) return true;
        }
        for (const auto& [k, v] : j.items())
            if (costly(v, depth + 1)) return true;
    } else if (j.is_array()) {
        for (const auto& v : j)
            if (costly(v, depth + 1)) return true;
    }
    return false;
}

}  // namespace lsfuzz
