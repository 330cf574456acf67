// localsigma — material descriptions in JSON → AnyBsdf<double>.
//
// OPTIONAL HEADER: it needs nlohmann/json 3.x (Debian: nlohmann-json3-dev; CMake:
// find_package(nlohmann_json 3) and link nlohmann_json::nlohmann_json). The core library —
// everything the umbrella header localsigma.hpp includes — does not depend on nlohmann/json and
// does not include this header; include it yourself when you want JSON materials.
//
// The schema (every key, unit, range and default) is in docs/materials.md. In short:
//   {"type":"lambert", "reflectance":0.5 | [r,g,b]}
//   {"type":"beckmann"|"ggx", "alpha":a | "alpha_x":ax,"alpha_y":ay,
//    "fresnel":{...}, "masking":"height_correlated"|"separable"|"none"}
//   {"type":"beckmann_ndf"|"ggx_ndf", "alpha":a | "alpha_x":ax,"alpha_y":ay}
//   {"type":"mix", "lobes":[{"weight":w, "bsdf":{lambert|beckmann|ggx}}, ...]}
//   {"type":"layered", "coat":{"alpha":a,"eta":η,"distribution":...}, "absorption":..,
//    "thickness":d, "internal_reflections":true|false, "base":{any material}}
//   {"type":"merl", "path":"file.binary", "lookup":..., "negative":...}
//   {"type":"blend", "weight":w, "bsdfs":[{any material}, {any material}]}   ((1 − w)·first + w·second)
//   {"type":"principled", "base_color":c | [r,g,b], "metallic":m, "roughness":r, "anisotropic":a,
//    "specular":s, "specular_tint":…, "sheen":…, "sheen_tint":…, "clearcoat":…, "clearcoat_gloss":…,
//    "specular_transmission":…, "ior":η}   (Disney/pbrt-v3; every key optional)
//   {"type":"dielectric", "eta":η, "alpha":a | "alpha_x":ax,"alpha_y":ay,
//    "distribution":"beckmann"|"ggx", "masking":...}   (a rough interface that transmits)
//   {"type":"ctd", "preset":NAME, "beta":β, "p":p, "fresnel":{...}, "masking":...,
//    "sigma_s_um":σs, "corr_length_um":b, "spectrum_c":c, "wavelengths_um":λ | [r,g,b],
//    "diffuse":ρ | [r,g,b]}   (every key optional; explicit keys override the preset)
//   fresnel: {"type":"none"} | {"type":"dielectric","eta":1.5} |
//            {"type":"conductor","eta":[r,g,b],"k":[r,g,b]} | {"type":"conductor","preset":"gold"} |
//            {"type":"schlick","f0":0.04 | [r,g,b]}
// Every object also accepts an optional informational "name" string. Unknown keys, duplicate
// keys, wrong types, out-of-range or non-finite numbers are errors: parse_material throws
// MaterialError whose message starts with the JSON path of the problem, e.g.
//   material.lobes[1].bsdf.alpha: expected a number in (0, 4], got -1
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "../bsdf/any.hpp"
#include "merl.hpp"

namespace localsigma {

/// A malformed material description. what() is "<path>: <message>"; path() is the JSON path
/// alone ("material", "material.fresnel.eta[2]", ...).
class MaterialError : public std::runtime_error {
public:
    MaterialError(const std::string& path, const std::string& message)
        : std::runtime_error(path + ": " + message), path_(path), message_(message) {}
    const std::string& path() const noexcept { return path_; }
    const std::string& message() const noexcept { return message_; }

private:
    std::string path_;
    std::string message_;
};

/// A named conductor: complex IOR η + iκ at the RGB wavelengths 630, 532 and 465 nm.
struct ConductorPreset {
    std::string_view name;
    std::array<double, 3> eta, k;
};

/// The conductor presets of {"type":"conductor","preset":NAME}. Values: linear interpolation in
/// wavelength of the tables of the refractiveindex.info database (docs/materials.md has the
/// sources): Johnson & Christy 1972 (Au, Ag, Cu), Rakić 1995 (Al), Johnson & Christy 1974 (Cr).
inline constexpr std::array<ConductorPreset, 5> kConductorPresets{{
    {"gold", {0.188, 0.544, 1.332}, {3.403, 2.231, 1.869}},
    {"silver", {0.057, 0.054, 0.047}, {4.254, 3.429, 2.803}},
    {"copper", {0.275, 1.116, 1.247}, {3.373, 2.596, 2.456}},
    {"aluminium", {1.430, 0.939, 0.686}, {7.508, 6.420, 5.635}},
    {"chrome", {3.145, 3.034, 2.456}, {3.312, 3.330, 3.210}},
}};

/// The preset called `name`, if any.
inline std::optional<ConductorPreset> find_conductor_preset(std::string_view name) {
    for (const auto& p : kConductorPresets)
        if (p.name == name) return p;
    return std::nullopt;
}

/// A named CTD parameter set (bsdf/ctd.hpp, docs/ctd.md §8): {"type":"ctd","preset":NAME}.
struct CtdPreset {
    std::string_view name;
    CtdParams<double> (*params)();
};

/// The CTD presets, in the order of docs/ctd.md §8.
inline constexpr std::array<CtdPreset, 4> kCtdPresets{{
    {"polished_aluminium", &ctd_presets::polished_aluminium<double>},
    {"glossy_plastic", &ctd_presets::glossy_plastic<double>},
    {"satin_gold", &ctd_presets::satin_gold<double>},
    {"rough_ceramic", &ctd_presets::rough_ceramic<double>},
}};

/// The CTD preset called `name`, if any.
inline std::optional<CtdPreset> find_ctd_preset(std::string_view name) {
    for (const auto& p : kCtdPresets)
        if (p.name == name) return p;
    return std::nullopt;
}

namespace detail::material_json {

using json = nlohmann::json;

/// Nesting deeper than this is rejected by the text parser (the schema needs 6 levels).
inline constexpr std::size_t kMaxDepth = 64;
/// At most this many lobes in a mixture.
inline constexpr std::size_t kMaxLobes = 64;

/// Shortest round-trip decimal form of a double ("nan", "inf", "-inf" for non-finite values).
inline std::string format_number(double v) {
    if (std::isnan(v)) return "nan";
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

/// A JSON string literal of s (at most `max_chars` bytes of it, then "..."); invalid UTF-8 is
/// replaced, so this never throws on hostile bytes.
inline std::string quote(std::string_view s, std::size_t max_chars = 40) {
    const bool cut = s.size() > max_chars;
    std::string head(cut ? s.substr(0, max_chars) : s);
    std::string out = json(std::move(head)).dump(-1, ' ', false, json::error_handler_t::replace);
    if (cut) out.insert(out.size() - 1, "...");
    return out;
}

/// A short description of a value for "got ..." (never recursive: nesting cannot blow the stack).
inline std::string describe(const json& v) {
    switch (v.type()) {
        case json::value_t::null:
            return "null";
        case json::value_t::boolean:
            return v.get<bool>() ? "true" : "false";
        case json::value_t::number_integer:
            return std::to_string(v.get<std::int64_t>());
        case json::value_t::number_unsigned:
            return std::to_string(v.get<std::uint64_t>());
        case json::value_t::number_float:
            return format_number(v.get<double>());
        case json::value_t::string:
            return quote(v.get_ref<const std::string&>());
        case json::value_t::array:
            return v.empty() ? "an empty array" : "an array of " + std::to_string(v.size()) + " elements";
        case json::value_t::object:
            return v.empty() ? "an empty object" : "an object";
        default:
            return "a value of type " + std::string(v.type_name());
    }
}

inline bool is_identifier(std::string_view k) {
    if (k.empty() || k.size() > 64) return false;
    for (std::size_t n = 0; n < k.size(); ++n) {
        const char c = k[n];
        const bool alpha = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
        const bool digit = c >= '0' && c <= '9';
        if (!(alpha || (digit && n > 0))) return false;
    }
    return true;
}
/// parent.key, or parent["weird key"] when the key is not an identifier.
inline std::string key_path(const std::string& parent, std::string_view key) {
    if (is_identifier(key)) return parent + "." + std::string(key);
    return parent + "[" + quote(key, 64) + "]";
}
inline std::string index_path(const std::string& parent, std::size_t index) {
    return parent + "[" + std::to_string(index) + "]";
}

[[noreturn]] inline void fail(const std::string& path, const std::string& message) {
    throw MaterialError(path, message);
}

/// A closed/open interval for range checks and their messages.
struct Range {
    double lo, hi;
    bool lo_open, hi_open;
    bool contains(double v) const { return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi); }
    std::string str() const {
        return std::string(lo_open ? "(" : "[") + format_number(lo) + ", " + format_number(hi) + (hi_open ? ")" : "]");
    }
};

inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline constexpr Range kAlphaRange{0.0, 4.0, true, false};
inline constexpr Range kUnitRange{0.0, 1.0, false, false};
inline constexpr Range kEtaRange{0.0, 100.0, true, false};
inline constexpr Range kKappaRange{0.0, 100.0, false, false};
inline constexpr Range kWeightRange{0.0, kInf, false, true};
inline constexpr Range kCoatEtaRange{1.0, 4.0, true, false};
inline constexpr Range kAbsorptionRange{0.0, 1e6, false, false};
// CTD ranges: those the Ctd constructor enforces (docs/ctd.md §7).
inline constexpr Range kCtdBetaRange{1e-3, 2.0, false, false};
inline constexpr Range kCtdShapeRange{0.2, 5.0, false, false};
inline constexpr Range kCtdSigmaSRange{0.0, 0.05, false, false};
inline constexpr Range kCtdCorrLengthRange{0.1, 1000.0, false, false};
inline constexpr Range kCtdSpectrumCRange{1.01, 101.0, false, false};
inline constexpr Range kCtdWavelengthRange{0.3, 1.0, false, false};
inline constexpr Range kCtdDielectricEtaRange{1.0001, 4.0, false, false};
/// Layered materials nest at most this deep (coat over coat over …).
inline constexpr std::size_t kMaxCoats = 16;
inline constexpr std::size_t kMaxBlendModels = 64;

inline std::string join(std::span<const std::string_view> names) {
    std::string s;
    for (auto n : names) {
        if (!s.empty()) s += ", ";
        s += n;
    }
    return s;
}
inline std::string join(std::initializer_list<std::string_view> names) {
    return join(std::span<const std::string_view>(names.begin(), names.size()));
}

inline const json& require_object(const json& v, const std::string& path) {
    if (!v.is_object()) fail(path, "expected an object, got " + describe(v));
    return v;
}

/// Reject keys outside `allowed`, naming the first offender.
inline void check_keys(const json& obj, const std::string& path, std::span<const std::string_view> allowed) {
    for (auto it = obj.begin(); it != obj.end(); ++it) {
        const std::string& k = it.key();
        if (std::find(allowed.begin(), allowed.end(), std::string_view(k)) == allowed.end())
            fail(key_path(path, k), "unknown key " + quote(k, 64) + " (allowed here: " + join(allowed) + ")");
    }
}
inline void check_keys(const json& obj, const std::string& path, std::initializer_list<std::string_view> allowed) {
    check_keys(obj, path, std::span<const std::string_view>(allowed.begin(), allowed.size()));
}

inline const json* find(const json& obj, std::string_view key) {
    const auto it = obj.find(std::string(key));
    return it == obj.end() ? nullptr : &*it;
}

/// obj[key], which must exist ("missing key" at `path`, the object's path, otherwise).
inline const json& required(const json& obj, const std::string& path, std::string_view key) {
    const json* v = find(obj, key);
    if (!v) fail(path, "missing key " + quote(key, 64));
    return *v;
}

inline double number_in(const json& v, const std::string& path, const Range& r) {
    if (!v.is_number()) fail(path, "expected a number in " + r.str() + ", got " + describe(v));
    const double d = v.get<double>();
    if (!std::isfinite(d) || !r.contains(d)) fail(path, "expected a number in " + r.str() + ", got " + describe(v));
    return d;
}

/// An integer (a JSON number without fraction or exponent) in [lo, hi].
inline std::int64_t integer_in(const json& v, const std::string& path, std::int64_t lo, std::int64_t hi) {
    const auto out_of_range = [&] {
        fail(path,
             "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + describe(v));
    };
    if (!v.is_number_integer()) out_of_range();
    if (v.is_number_unsigned() && v.get<std::uint64_t>() > std::uint64_t(std::numeric_limits<std::int64_t>::max()))
        out_of_range();
    const std::int64_t x = v.get<std::int64_t>();
    if (x < lo || x > hi) out_of_range();
    return x;
}

/// An array of exactly three numbers, each in r (a point or a direction).
inline Vec3<double> vec3_in(const json& v, const std::string& path, const Range& r) {
    if (!v.is_array() || v.size() != 3)
        fail(path, "expected an array of 3 numbers in " + r.str() + ", got " + describe(v));
    return {number_in(v[0], index_path(path, 0), r), number_in(v[1], index_path(path, 1), r),
            number_in(v[2], index_path(path, 2), r)};
}

/// A number (all channels equal) or an array of exactly three numbers, each in r.
inline Rgb<double> rgb_in(const json& v, const std::string& path, const Range& r) {
    if (v.is_number()) {
        if (!std::isfinite(v.get<double>()) || !r.contains(v.get<double>()))
            fail(path, "expected a number in " + r.str() + " or an array of 3 such numbers, got " + describe(v));
        return Rgb<double>(v.get<double>());
    }
    if (!v.is_array() || v.size() != 3)
        fail(path, "expected a number in " + r.str() + " or an array of 3 such numbers, got " + describe(v));
    return {number_in(v[0], index_path(path, 0), r), number_in(v[1], index_path(path, 1), r),
            number_in(v[2], index_path(path, 2), r)};
}

inline std::string string_of(const json& v, const std::string& path, std::string_view what) {
    if (!v.is_string()) fail(path, "expected " + std::string(what) + ", got " + describe(v));
    return v.get<std::string>();
}

/// The "type" of an object, checked against `allowed`.
inline std::string type_of(const json& obj, const std::string& path, std::initializer_list<std::string_view> allowed,
                           std::string_view what) {
    const json* t = find(obj, "type");
    if (!t) fail(path, "missing key \"type\" (one of: " + join(allowed) + ")");
    const std::string tp = key_path(path, "type");
    const std::string s = string_of(*t, tp, "a string (one of: " + join(allowed) + ")");
    if (std::find(allowed.begin(), allowed.end(), std::string_view(s)) == allowed.end())
        fail(tp, "unknown " + std::string(what) + " type " + quote(s) + " (expected one of: " + join(allowed) + ")");
    return s;
}

inline void check_name(const json& obj, const std::string& path) {
    if (const json* n = find(obj, "name")) string_of(*n, key_path(path, "name"), "a string");
}

/// "alpha", or "alpha_x" together with "alpha_y".
inline std::pair<double, double> alphas(const json& obj, const std::string& path) {
    const json* a = find(obj, "alpha");
    const json* ax = find(obj, "alpha_x");
    const json* ay = find(obj, "alpha_y");
    if (a) {
        if (ax) fail(key_path(path, "alpha_x"), "\"alpha_x\" cannot be combined with \"alpha\"");
        if (ay) fail(key_path(path, "alpha_y"), "\"alpha_y\" cannot be combined with \"alpha\"");
        const double v = number_in(*a, key_path(path, "alpha"), kAlphaRange);
        return {v, v};
    }
    if (!ax && !ay) fail(path, "missing key \"alpha\" (or both \"alpha_x\" and \"alpha_y\")");
    if (!ay) fail(path, "\"alpha_x\" given without \"alpha_y\"");
    if (!ax) fail(path, "\"alpha_y\" given without \"alpha_x\"");
    return {number_in(*ax, key_path(path, "alpha_x"), kAlphaRange),
            number_in(*ay, key_path(path, "alpha_y"), kAlphaRange)};
}

inline Fresnel<double> parse_fresnel(const json& v, const std::string& path) {
    require_object(v, path);
    const std::string type = type_of(v, path, {"none", "dielectric", "conductor", "schlick"}, "fresnel");
    if (type == "none") {
        check_keys(v, path, {"type"});
        return Fresnel<double>::none();
    }
    if (type == "dielectric") {
        check_keys(v, path, {"type", "eta"});
        const json* eta = find(v, "eta");
        if (!eta) fail(path, "missing key \"eta\" (relative index of refraction, in " + kEtaRange.str() + ")");
        return Fresnel<double>::dielectric(number_in(*eta, key_path(path, "eta"), kEtaRange));
    }
    if (type == "schlick") {
        check_keys(v, path, {"type", "f0"});
        const json* f0 = find(v, "f0");
        if (!f0) fail(path, "missing key \"f0\" (reflectance at normal incidence, in [0, 1])");
        return Fresnel<double>::schlick(rgb_in(*f0, key_path(path, "f0"), kUnitRange));
    }
    // conductor
    check_keys(v, path, {"type", "eta", "k", "preset"});
    const json* preset = find(v, "preset");
    const json* eta = find(v, "eta");
    const json* k = find(v, "k");
    if (preset) {
        if (eta) fail(key_path(path, "eta"), "\"eta\" cannot be combined with \"preset\"");
        if (k) fail(key_path(path, "k"), "\"k\" cannot be combined with \"preset\"");
        std::string names;
        for (const auto& p : kConductorPresets) names += (names.empty() ? "" : ", ") + std::string(p.name);
        const std::string pp = key_path(path, "preset");
        const std::string name = string_of(*preset, pp, "a string (one of: " + names + ")");
        const auto found = find_conductor_preset(name);
        if (!found) fail(pp, "unknown conductor preset " + quote(name) + " (expected one of: " + names + ")");
        return Fresnel<double>::conductor(Rgb<double>(found->eta[0], found->eta[1], found->eta[2]),
                                          Rgb<double>(found->k[0], found->k[1], found->k[2]));
    }
    if (!eta) fail(path, "missing key \"eta\" (or a \"preset\")");
    if (!k) fail(path, "missing key \"k\" (or a \"preset\")");
    return Fresnel<double>::conductor(rgb_in(*eta, key_path(path, "eta"), kEtaRange),
                                      rgb_in(*k, key_path(path, "k"), kKappaRange));
}

inline Masking parse_masking(const json& v, const std::string& path) {
    const std::string s = string_of(v, path, "a string (one of: height_correlated, separable, none)");
    if (s == "height_correlated") return Masking::height_correlated;
    if (s == "separable") return Masking::separable;
    if (s == "none") return Masking::none;
    fail(path, "unknown masking " + quote(s) + " (expected one of: height_correlated, separable, none)");
}

inline Lambert<double> parse_lambert(const json& v, const std::string& path) {
    check_keys(v, path, {"type", "name", "reflectance"});
    check_name(v, path);
    const json* r = find(v, "reflectance");
    return Lambert<double>(r ? rgb_in(*r, key_path(path, "reflectance"), kUnitRange) : Rgb<double>(0.5));
}

template <template <class> class Distribution>
MicrofacetReflection<double, Distribution> parse_microfacet(const json& v, const std::string& path) {
    check_keys(v, path, {"type", "name", "alpha", "alpha_x", "alpha_y", "fresnel", "masking"});
    check_name(v, path);
    const auto [ax, ay] = alphas(v, path);
    const json* f = find(v, "fresnel");
    const json* m = find(v, "masking");
    return MicrofacetReflection<double, Distribution>(
        Distribution<double>{ax, ay}, f ? parse_fresnel(*f, key_path(path, "fresnel")) : Fresnel<double>::none(),
        m ? parse_masking(*m, key_path(path, "masking")) : Masking::height_correlated);
}

template <template <class> class Distribution>
NdfLobe<double, Distribution> parse_ndf(const json& v, const std::string& path) {
    check_keys(v, path, {"type", "name", "alpha", "alpha_x", "alpha_y"});
    check_name(v, path);
    const auto [ax, ay] = alphas(v, path);
    return NdfLobe<double, Distribution>(Distribution<double>{ax, ay});
}

inline Mixture<double> parse_mix(const json& v, const std::string& path) {
    check_keys(v, path, {"type", "name", "lobes"});
    check_name(v, path);
    const json* lobes = find(v, "lobes");
    if (!lobes) fail(path, "missing key \"lobes\" (an array of {\"weight\": w, \"bsdf\": {...}})");
    const std::string lp = key_path(path, "lobes");
    if (!lobes->is_array() || lobes->empty())
        fail(lp, "expected a non-empty array of {\"weight\": w, \"bsdf\": {...}}, got " + describe(*lobes));
    if (lobes->size() > kMaxLobes)
        fail(lp, "at most " + std::to_string(kMaxLobes) + " lobes are supported, got " + std::to_string(lobes->size()));
    std::vector<Mixture<double>::Component> comps;
    double sum = 0;
    for (std::size_t n = 0; n < lobes->size(); ++n) {
        const std::string ep = index_path(lp, n);
        const json& e = require_object((*lobes)[n], ep);
        check_keys(e, ep, {"weight", "bsdf"});
        const json* w = find(e, "weight");
        const json* b = find(e, "bsdf");
        if (!w) fail(ep, "missing key \"weight\" (a number >= 0)");
        if (!b) fail(ep, "missing key \"bsdf\" (a lambert, beckmann or ggx object)");
        const double weight = number_in(*w, key_path(ep, "weight"), kWeightRange);
        const std::string bp = key_path(ep, "bsdf");
        require_object(*b, bp);
        const json* t = find(*b, "type");
        if (t && t->is_string()) {
            const std::string& s = t->get_ref<const std::string&>();
            if (s == "mix" || s == "beckmann_ndf" || s == "ggx_ndf" || s == "layered" || s == "merl" || s == "ctd" ||
                s == "dielectric" || s == "blend")
                fail(key_path(bp, "type"),
                     "type " + quote(s) + " is not allowed in a mixture lobe (allowed: lambert, beckmann, ggx)");
        }
        const std::string type = type_of(*b, bp, {"lambert", "beckmann", "ggx"}, "mixture lobe");
        Lobe<double> lobe = type == "lambert"    ? Lobe<double>(parse_lambert(*b, bp))
                            : type == "beckmann" ? Lobe<double>(parse_microfacet<BeckmannDistribution>(*b, bp))
                                                 : Lobe<double>(parse_microfacet<GgxDistribution>(*b, bp));
        comps.push_back({weight, std::move(lobe)});
        sum += weight;
    }
    if (!(sum > 0)) fail(lp, "the lobe weights must have a positive sum");
    if (!std::isfinite(sum)) fail(lp, "the sum of the lobe weights overflows");
    return Mixture<double>(std::move(comps));
}

AnyBsdf<double> parse_any(const json& j, const std::string& path, std::size_t depth);

/// {"type":"layered","coat":{"alpha":a,"eta":η,"distribution":"beckmann"|"ggx"},
///  "absorption":σa | [r,g,b], "thickness":d, "internal_reflections":true|false (default true),
///  "form":"localsigma"|"mitsuba_roughcoating"|"mitsuba_roughplastic"|"mitsuba_roughplastic_nonlinear",
///  "base":{any material}}
inline Layered<double, AnyBsdf<double>> parse_layered(const json& v, const std::string& path, std::size_t depth) {
    check_keys(v, path, {"type", "name", "coat", "base", "absorption", "thickness", "internal_reflections", "form"});
    check_name(v, path);
    const json* coat = find(v, "coat");
    const json* base = find(v, "base");
    if (!coat) fail(path, "missing key \"coat\" (an object {\"alpha\": a, \"eta\": n})");
    if (!base) fail(path, "missing key \"base\" (a material)");
    const std::string cp = key_path(path, "coat");
    require_object(*coat, cp);
    check_keys(*coat, cp, {"alpha", "eta", "distribution"});
    const json* a = find(*coat, "alpha");
    const json* e = find(*coat, "eta");
    if (!a) fail(cp, "missing key \"alpha\" (a number in (0, 4])");
    if (!e) fail(cp, "missing key \"eta\" (a number in (1, 4])");
    const double alpha = number_in(*a, key_path(cp, "alpha"), kAlphaRange);
    const double eta = number_in(*e, key_path(cp, "eta"), kCoatEtaRange);
    bool ggx = false;
    if (const json* d = find(*coat, "distribution")) {
        const std::string dist = string_of(*d, key_path(cp, "distribution"), "\"beckmann\" or \"ggx\"");
        if (dist == "ggx")
            ggx = true;
        else if (dist != "beckmann")
            fail(key_path(cp, "distribution"), "expected \"beckmann\" or \"ggx\", got " + quote(dist));
    }
    Rgb<double> sigma_a(0.0);
    if (const json* s = find(v, "absorption")) sigma_a = rgb_in(*s, key_path(path, "absorption"), kAbsorptionRange);
    double thickness = 0;
    if (const json* t = find(v, "thickness")) thickness = number_in(*t, key_path(path, "thickness"), kAbsorptionRange);
    InternalReflections internal = InternalReflections::on;
    if (const json* r = find(v, "internal_reflections")) {
        if (!r->is_boolean())
            fail(key_path(path, "internal_reflections"), "expected true or false, got " + describe(*r));
        internal = r->get<bool>() ? InternalReflections::on : InternalReflections::off;
    }
    CoatForm form = CoatForm::localsigma;
    if (const json* f = find(v, "form")) {
        const std::string fp = key_path(path, "form");
        constexpr const char* forms =
            "\"localsigma\", \"mitsuba_roughcoating\", \"mitsuba_roughplastic\" or \"mitsuba_roughplastic_nonlinear\"";
        const std::string name = string_of(*f, fp, forms);
        if (name == "mitsuba_roughcoating")
            form = CoatForm::mitsuba_roughcoating;
        else if (name == "mitsuba_roughplastic")
            form = CoatForm::mitsuba_roughplastic;
        else if (name == "mitsuba_roughplastic_nonlinear")
            form = CoatForm::mitsuba_roughplastic_nonlinear;
        else if (name != "localsigma")
            fail(fp, std::string("expected ") + forms + ", got " + quote(name));
        if (form != CoatForm::localsigma && find(v, "internal_reflections"))
            fail(key_path(path, "internal_reflections"),
                 "Mitsuba's forms define their own internal reflections (none in roughcoating, the F_dr "
                 "normalisation in roughplastic); leave the key out");
        const bool plastic = is_mitsuba_plastic(form);
        if (plastic && sigma_a != Rgb<double>(0.0))
            fail(key_path(path, "absorption"), "Mitsuba's roughplastic has no absorption (use mitsuba_roughcoating)");
        if (plastic && !(base->is_object() && find(*base, "type") && find(*base, "type")->is_string() &&
                         find(*base, "type")->get_ref<const std::string&>() == "lambert"))
            fail(key_path(path, "base"), "Mitsuba's roughplastic needs a lambert base");
    }
    if (base->is_object())
        if (const json* bt = find(*base, "type");
            bt && bt->is_string() && bt->get_ref<const std::string&>() == "dielectric")
            fail(key_path(key_path(path, "base"), "type"),
                 "a dielectric interface transmits; it cannot be the base of a coat (a reflection model is needed)");
    auto b = std::make_shared<const AnyBsdf<double>>(parse_any(*base, key_path(path, "base"), depth + 1));
    if (b->transmission_eta() > 0)
        fail(key_path(path, "base"),
             "a transmitting material (a principled one with specular_transmission > 0) cannot be the base of a coat");
    if (form != CoatForm::localsigma)
        return Layered<double, AnyBsdf<double>>(std::move(b), alpha, eta, sigma_a, thickness, ggx, form);
    return Layered<double, AnyBsdf<double>>(std::move(b), alpha, eta, sigma_a, thickness, ggx, internal);
}

/// {"type":"blend","weight":w,"bsdfs":[A, B]}: (1 − w)·A + w·B, A and B any reflection materials
/// (blends and coats nest; both count towards the nesting limit).
inline Blend<double, AnyBsdf<double>> parse_blend(const json& v, const std::string& path, std::size_t depth) {
    check_keys(v, path, {"type", "name", "weight", "bsdfs"});
    check_name(v, path);
    const json* w = find(v, "weight");
    const json* b = find(v, "bsdfs");
    if (!w) fail(path, "missing key \"weight\" (the second material's share, in [0, 1])");
    if (!b) fail(path, "missing key \"bsdfs\" (an array of two materials)");
    const double weight = number_in(*w, key_path(path, "weight"), kUnitRange);
    const std::string bp = key_path(path, "bsdfs");
    if (!b->is_array() || b->size() != 2) fail(bp, "expected an array of two materials, got " + describe(*b));
    // Blends branch: 16 levels could hold 2^16 coats, each built at parse time. A description
    // holds at most kMaxBlendModels models under a blend (counted through "bsdfs" and "base").
    std::size_t models = 0;
    const auto count = [&](const auto& self, const json& m) -> void {
        if (!m.is_object() || ++models > kMaxBlendModels) return;
        if (const json* base = find(m, "base")) self(self, *base);
        if (const json* parts = find(m, "bsdfs"); parts && parts->is_array())
            for (const json& e : *parts) self(self, e);
    };
    count(count, v);
    if (models > kMaxBlendModels)
        fail(bp, "a blend may hold at most " + std::to_string(kMaxBlendModels) +
                     " models in all (blends and coats nested)");
    std::shared_ptr<const AnyBsdf<double>> m[2];
    for (std::size_t k = 0; k < 2; ++k) {
        const std::string kp = bp + "[" + std::to_string(k) + "]";
        const json& e = (*b)[k];
        if (e.is_object())
            if (const json* t = find(e, "type");
                t && t->is_string() && t->get_ref<const std::string&>() == "dielectric")
                fail(key_path(kp, "type"), "a dielectric interface transmits; a blend holds reflection models");
        m[k] = std::make_shared<const AnyBsdf<double>>(parse_any(e, kp, depth + 1));
        if (m[k]->transmission_eta() > 0)
            fail(kp,
                 "a transmitting material (a principled one with specular_transmission > 0); a blend holds "
                 "reflection models");
    }
    return Blend<double, AnyBsdf<double>>(m[0], m[1], weight);
}

/// {"type":"dielectric","eta":η,"alpha":a | "alpha_x":ax,"alpha_y":ay,"distribution":"beckmann"|"ggx",
///  "masking":"height_correlated"|"separable"|"none","multiple_scattering":true|false}: RoughDielectric
///  (bsdf/dielectric.hpp), η = n_below/n_above in (1, 4] (required), distribution beckmann by
///  default, multiple_scattering true by default (the energy-compensated interface; false: Walter
///  2007's single-scattering model).
inline RoughDielectric<double> parse_dielectric(const json& v, const std::string& path) {
    check_keys(
        v, path,
        {"type", "name", "eta", "alpha", "alpha_x", "alpha_y", "distribution", "masking", "multiple_scattering"});
    check_name(v, path);
    const json* e = find(v, "eta");
    if (!e) fail(path, "missing key \"eta\" (a number in (1, 4]: the index below the surface over the one above)");
    const double eta = number_in(*e, key_path(path, "eta"), kCoatEtaRange);
    const auto [ax, ay] = alphas(v, path);
    MicrofacetDistribution dist = MicrofacetDistribution::beckmann;
    if (const json* d = find(v, "distribution")) {
        const std::string name = string_of(*d, key_path(path, "distribution"), "\"beckmann\" or \"ggx\"");
        if (name == "ggx")
            dist = MicrofacetDistribution::ggx;
        else if (name != "beckmann")
            fail(key_path(path, "distribution"), "expected \"beckmann\" or \"ggx\", got " + quote(name));
    }
    const json* m = find(v, "masking");
    MultipleScattering multiple = MultipleScattering::compensated;
    if (const json* ms = find(v, "multiple_scattering")) {
        if (!ms->is_boolean())
            fail(key_path(path, "multiple_scattering"), "expected true or false, got " + describe(*ms));
        multiple = ms->get<bool>() ? MultipleScattering::compensated : MultipleScattering::off;
    }
    return RoughDielectric<double>(
        ax, ay, eta, dist, m ? parse_masking(*m, key_path(path, "masking")) : Masking::height_correlated, multiple);
}

/// {"type":"principled", "base_color":c | [r,g,b], "metallic":…, …} (Principled, pbrt-v3's
/// defaults; docs/materials.md): every key optional, each number in [0, 1], ior in (1, 4].
inline Principled<double> parse_principled(const json& v, const std::string& path) {
    check_keys(v, path,
               {"type", "name", "base_color", "metallic", "roughness", "anisotropic", "specular", "specular_tint",
                "sheen", "sheen_tint", "clearcoat", "clearcoat_gloss", "specular_transmission", "ior"});
    check_name(v, path);
    PrincipledParams<double> p;
    if (const json* c = find(v, "base_color")) p.base_color = rgb_in(*c, key_path(path, "base_color"), kUnitRange);
    const auto unit = [&](std::string_view key, double& out) {
        if (const json* x = find(v, key)) out = number_in(*x, key_path(path, key), kUnitRange);
    };
    unit("metallic", p.metallic);
    unit("roughness", p.roughness);
    unit("anisotropic", p.anisotropic);
    unit("specular", p.specular);
    unit("specular_tint", p.specular_tint);
    unit("sheen", p.sheen);
    unit("sheen_tint", p.sheen_tint);
    unit("clearcoat", p.clearcoat);
    unit("clearcoat_gloss", p.clearcoat_gloss);
    unit("specular_transmission", p.specular_transmission);
    if (const json* e = find(v, "ior")) p.ior = number_in(*e, key_path(path, "ior"), kCoatEtaRange);
    return Principled<double>(p);
}

/// {"type":"merl","path":P,"lookup":"interpolated"|"nearest","negative":"keep"|"zero"|"error"}:
/// the table is read at parse time (a relative path is relative to the working directory);
/// read errors become MaterialError at ".path" with the MerlError message.
inline MerlBsdf<double> parse_merl(const json& v, const std::string& path) {
    check_keys(v, path, {"type", "name", "path", "lookup", "negative"});
    check_name(v, path);
    const json* p = find(v, "path");
    if (!p) fail(path, "missing key \"path\" (the MERL .binary file)");
    const std::string file = string_of(*p, key_path(path, "path"), "a file path");
    MerlLookup lookup = MerlLookup::interpolated;
    if (const json* l = find(v, "lookup")) {
        const std::string s = string_of(*l, key_path(path, "lookup"), "\"interpolated\" or \"nearest\"");
        if (s == "nearest")
            lookup = MerlLookup::nearest;
        else if (s != "interpolated")
            fail(key_path(path, "lookup"), "expected \"interpolated\" or \"nearest\", got " + quote(s));
    }
    MerlReadOptions opt;
    if (const json* n = find(v, "negative")) {
        const std::string s = string_of(*n, key_path(path, "negative"), "\"keep\", \"zero\" or \"error\"");
        if (s == "zero")
            opt.negative = MerlNegative::zero;
        else if (s == "error")
            opt.negative = MerlNegative::error;
        else if (s != "keep")
            fail(key_path(path, "negative"), "expected \"keep\", \"zero\" or \"error\", got " + quote(s));
    }
    try {
        return MerlBsdf<double>(read_merl<double>(file, opt), lookup);
    } catch (const MerlError& e) {
        fail(key_path(path, "path"), e.what());
    }
}

/// {"type":"ctd","preset":NAME,"beta":β,"p":p,"fresnel":{...},"masking":M,"sigma_s_um":σs,
///  "corr_length_um":b,"spectrum_c":c,"wavelengths_um":λ|[r,g,b],"diffuse":ρ|[r,g,b]}: every key
/// optional; without a preset the CtdParams defaults apply, and keys given next to a preset
/// override it. The ranges are those the Ctd constructor enforces, checked here first so that the
/// error names the JSON path (a dielectric Fresnel needs η in [1.0001, 4] here).
inline Ctd<double> parse_ctd(const json& v, const std::string& path) {
    check_keys(v, path,
               {"type", "name", "preset", "beta", "p", "fresnel", "masking", "sigma_s_um", "corr_length_um",
                "spectrum_c", "wavelengths_um", "diffuse"});
    check_name(v, path);
    CtdParams<double> q;
    if (const json* pr = find(v, "preset")) {
        std::string names;
        for (const auto& p : kCtdPresets) names += (names.empty() ? "" : ", ") + std::string(p.name);
        const std::string pp = key_path(path, "preset");
        const std::string name = string_of(*pr, pp, "a string (one of: " + names + ")");
        const auto found = find_ctd_preset(name);
        if (!found) fail(pp, "unknown CTD preset " + quote(name) + " (expected one of: " + names + ")");
        q = found->params();
    }
    if (const json* b = find(v, "beta")) q.beta = number_in(*b, key_path(path, "beta"), kCtdBetaRange);
    if (const json* p = find(v, "p")) q.p = number_in(*p, key_path(path, "p"), kCtdShapeRange);
    if (const json* f = find(v, "fresnel")) {
        const std::string fp = key_path(path, "fresnel");
        q.fresnel = parse_fresnel(*f, fp);
        if (q.fresnel.kind == Fresnel<double>::Kind::dielectric) {
            const double eta = q.fresnel.eta.x;
            if (!kCtdDielectricEtaRange.contains(eta))
                fail(key_path(fp, "eta"), "expected a number in " + kCtdDielectricEtaRange.str() +
                                              " (a CTD dielectric), got " + format_number(eta));
        }
    }
    if (const json* m = find(v, "masking")) q.masking = parse_masking(*m, key_path(path, "masking"));
    if (const json* s = find(v, "sigma_s_um")) q.sigma_s = number_in(*s, key_path(path, "sigma_s_um"), kCtdSigmaSRange);
    if (const json* b = find(v, "corr_length_um"))
        q.corr_b = number_in(*b, key_path(path, "corr_length_um"), kCtdCorrLengthRange);
    if (const json* c = find(v, "spectrum_c"))
        q.corr_c = number_in(*c, key_path(path, "spectrum_c"), kCtdSpectrumCRange);
    if (const json* w = find(v, "wavelengths_um"))
        q.wavelength = rgb_in(*w, key_path(path, "wavelengths_um"), kCtdWavelengthRange);
    if (const json* d = find(v, "diffuse")) q.diffuse = rgb_in(*d, key_path(path, "diffuse"), kUnitRange);
    try {
        return Ctd<double>(q);
    } catch (const std::invalid_argument& e) {  // unreachable after the checks above; kept as a guard
        fail(path, e.what());
    }
}

inline AnyBsdf<double> parse_any(const json& j, const std::string& path, std::size_t depth) {
    if (depth > kMaxCoats) fail(path, "at most " + std::to_string(kMaxCoats) + " nested layers are supported");
    require_object(j, path);
    const std::string type = type_of(j, path,
                                     {"lambert", "beckmann", "ggx", "beckmann_ndf", "ggx_ndf", "mix", "layered", "merl",
                                      "ctd", "dielectric", "blend", "principled"},
                                     "material");
    if (type == "lambert") return parse_lambert(j, path);
    if (type == "beckmann") return parse_microfacet<BeckmannDistribution>(j, path);
    if (type == "ggx") return parse_microfacet<GgxDistribution>(j, path);
    if (type == "beckmann_ndf") return parse_ndf<BeckmannDistribution>(j, path);
    if (type == "ggx_ndf") return parse_ndf<GgxDistribution>(j, path);
    if (type == "layered") return parse_layered(j, path, depth);
    if (type == "merl") return parse_merl(j, path);
    if (type == "ctd") return parse_ctd(j, path);
    if (type == "dielectric") return parse_dielectric(j, path);
    if (type == "blend") return parse_blend(j, path, depth);
    if (type == "principled") return parse_principled(j, path);
    return parse_mix(j, path);
}

/// First pass over the text: syntax, nesting depth and duplicate keys, with the JSON path of the
/// first problem. Stops at the first problem (SAX handler returning false), so hostile input
/// costs at most one linear scan.
class StrictSax {
public:
    explicit StrictSax(std::string root) : root_(std::move(root)) {}

    bool null() { return value(); }
    bool boolean(bool) { return value(); }
    bool number_integer(json::number_integer_t) { return value(); }
    bool number_unsigned(json::number_unsigned_t) { return value(); }
    bool number_float(json::number_float_t, const json::string_t&) { return value(); }
    bool string(json::string_t&) { return value(); }
    bool binary(json::binary_t&) { return value(); }
    bool start_object(std::size_t) { return open(true); }
    bool start_array(std::size_t) { return open(false); }
    bool end_object() { return close(); }
    bool end_array() { return close(); }
    bool key(json::string_t& k) {
        Frame& f = frames_.back();
        if (!f.keys.insert(k).second) return error(key_path(path(), k), "duplicate key " + quote(k, 64));
        f.key = k;
        return true;
    }
    template <class Exception>
    bool parse_error(std::size_t, const std::string&, const Exception& ex) {
        std::string msg = ex.what();
        // "[json.exception.parse_error.101] parse error at line 1, column 2: ..." → without the tag
        if (const auto p = msg.find("] "); p != std::string::npos && msg.rfind("[json.exception.", 0) == 0)
            msg.erase(0, p + 2);
        return error(root_, "invalid JSON: " + msg);
    }

    bool failed() const { return !error_path_.empty(); }
    [[noreturn]] void rethrow() const { throw MaterialError(error_path_, error_message_); }

private:
    struct Frame {
        bool object = false;
        std::size_t index = 0;       // arrays: number of elements started so far
        std::string key;             // objects: the current key
        std::set<std::string> keys;  // objects: the keys seen so far
    };

    std::string path() const {
        std::string p = root_;
        for (std::size_t n = 0; n < frames_.size(); ++n) {
            const Frame& f = frames_[n];
            if (n + 1 == frames_.size()) break;  // the innermost container's own path stops here
            p = f.object ? key_path(p, f.key) : index_path(p, f.index - 1);
        }
        return p;
    }
    /// Path of the element being started inside the innermost container.
    std::string child_path() const {
        if (frames_.empty()) return root_;
        const Frame& f = frames_.back();
        return f.object ? key_path(path(), f.key) : index_path(path(), f.index - 1);
    }
    void child_started() {
        if (!frames_.empty() && !frames_.back().object) ++frames_.back().index;
    }
    bool value() {
        child_started();
        return true;
    }
    bool open(bool object) {
        child_started();
        if (frames_.size() >= kMaxDepth)
            return error(child_path(), "nesting deeper than " + std::to_string(kMaxDepth) + " levels");
        frames_.push_back(Frame{});
        frames_.back().object = object;
        return true;
    }
    bool close() {
        if (!frames_.empty()) frames_.pop_back();
        return true;
    }
    bool error(std::string p, std::string m) {
        if (error_path_.empty()) {
            error_path_ = std::move(p);
            error_message_ = std::move(m);
        }
        return false;
    }

    std::string root_;
    std::vector<Frame> frames_;
    std::string error_path_, error_message_;
};

}  // namespace detail::material_json

/// Checked reading of JSON values with the messages parse_material gives ("<path>: expected …,
/// got …", thrown as MaterialError), for file formats that embed material descriptions (the
/// example renderer's scene files, examples/renderer/scene.cpp).
namespace json_check {
using detail::material_json::check_keys;
using detail::material_json::describe;
using detail::material_json::fail;
using detail::material_json::find;
using detail::material_json::index_path;
using detail::material_json::integer_in;
using detail::material_json::key_path;
using detail::material_json::number_in;
using detail::material_json::quote;
using detail::material_json::Range;
using detail::material_json::require_object;
using detail::material_json::required;
using detail::material_json::rgb_in;
using detail::material_json::string_of;
using detail::material_json::vec3_in;
}  // namespace json_check

/// Parse JSON text strictly: syntax errors (with line and column), nesting deeper than 64 levels
/// and duplicate object keys throw MaterialError, the first with path `root`, the others with
/// the path of the offending value. Numbers that overflow a double are syntax errors.
inline nlohmann::json parse_json_strict(std::string_view text, const std::string& root = "material") {
    using detail::material_json::json;
    detail::material_json::StrictSax sax(root);
    const bool ok = json::sax_parse(text.begin(), text.end(), &sax);
    if (sax.failed()) sax.rethrow();
    if (!ok) throw MaterialError(root, "invalid JSON");
    try {
        return json::parse(text.begin(), text.end());
    } catch (const json::exception& e) {  // unreachable after the strict pass; kept as a guard
        throw MaterialError(root, std::string("invalid JSON: ") + e.what());
    }
}

/// Build the model a material description names. `path` is the name of the root in error
/// messages. Throws MaterialError (docs/materials.md has the schema).
inline AnyBsdf<double> parse_material(const nlohmann::json& j, const std::string& path = "material") {
    return detail::material_json::parse_any(j, path, 0);
}

/// Parse a material from JSON text (parse_json_strict, then parse_material).
inline AnyBsdf<double> parse_material(std::string_view text) { return parse_material(parse_json_strict(text)); }
inline AnyBsdf<double> parse_material(const std::string& text) { return parse_material(std::string_view(text)); }
inline AnyBsdf<double> parse_material(const char* text) {
    if (!text) throw MaterialError("material", "no text (null pointer)");
    return parse_material(std::string_view(text));
}

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20
