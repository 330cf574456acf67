// localsigma example renderer — scene parsing and the built-in scenes (docs/renderer.md §2).
#include "scene.hpp"

#include "mesh_accel.hpp"
#include "mesh_gen.hpp"
#include "scene_xml.hpp"

#include <localsigma/io/material_json.hpp>
#include <localsigma/io/merl_bake.hpp>
#include <localsigma/sigma/global.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <map>
#include <optional>
#include <set>
#include <sstream>

namespace lsr {

namespace ls = localsigma;
using json = nlohmann::json;

double luminance(const Rgb& c) { return ls::kLuminanceR * c.x + ls::kLuminanceG * c.y + ls::kLuminanceB * c.z; }

std::optional<ls::BsdfSample> Material::sample(const V3& i, double u1, double u2, double u3, bool inside) const {
    if (transmissive()) {
        auto s = bsdf.sample(mirror_if(i, inside), u1, u2, u3);
        if (!s || !(s->pdf > 0)) return std::nullopt;
        s->o = mirror_if(s->o, inside);
        // a transmission from i's side (index η_i) to the other (η_o): f(o → i) = f(i → o)·(η_i/η_o)²
        // (Veach 1997, Eq. 5.14; the library's reciprocity test, tests/bsdf/dielectric_test.cpp)
        if (s->o.z < 0) s->weight *= inside ? eta * eta : 1 / (eta * eta);
        return s;
    }
    if (!sampler) return bsdf.sample(i, u1, u2, u3);
    auto s = sampler->sample(i, u1, u2, u3);
    if (!s || !(s->pdf > 0)) return std::nullopt;
    s->weight = bsdf.eval(i, s->o) * (s->o.z / s->pdf);
    return s;
}

// ---------------------------------------------------------------------------------------------
// Queries
// ---------------------------------------------------------------------------------------------
std::optional<Scene::Hit> Scene::intersect(const Ray& r, double tmax) const {
    std::optional<Hit> best;
    double t_best = tmax;
    for (std::size_t k = 0; k < shapes.size(); ++k) {
        if (shapes[k].mesh >= 0) continue;
        if (auto h = lsr::intersect(shapes[k].geometry, r, epsilon, t_best)) {
            t_best = h->t;
            best = Hit{h->t, r.o + r.d * h->t, h->n, int(k), h->n, -1};
        }
    }
    if (accel) {
        if (const auto m = accel->intersect(r, epsilon, t_best); m && m->t < t_best) {
            const MeshInstance& mi = meshes[std::size_t(m->instance)];
            const TriangleFrame f = triangle_frame(mi, m->prim);
            const V2 b(m->b1, m->b2);
            best = Hit{m->t, r.o + r.d * m->t, f.ng, mi.shape, mesh_shading_normal(mi, m->prim, f, b), int(m->prim)};
        }
    }
    return best;
}

bool Scene::visible(const V3& a, const V3& b) const {
    const V3 d = b - a;
    const double len = glm::length(d);
    if (!(len > 2 * epsilon)) return false;
    const Ray r{a, d / len};
    for (const auto& s : shapes)
        if (s.mesh < 0 && lsr::intersect(s.geometry, r, epsilon, len - epsilon)) return false;
    return !(accel && accel->occluded(r, epsilon, len - epsilon));
}

std::optional<Scene::LightSample> Scene::sample_light(double u_pick, double u1, double u2) const {
    if (lights.empty()) return std::nullopt;
    const auto it = std::upper_bound(light_cdf.begin(), light_cdf.end(), u_pick);
    const std::size_t k = std::min<std::size_t>(std::size_t(it - light_cdf.begin()), lights.size() - 1);
    const int shape = lights[k];
    const AreaSample a = sample_area(shapes[std::size_t(shape)].geometry, u1, u2);
    return LightSample{shape, a.p, a.n, light_pdf_area(shape)};
}

double Scene::light_pdf_area(int shape) const {
    if (shape < 0 || std::size_t(shape) >= shapes.size()) return 0;
    return light_pick[std::size_t(shape)] / area(shapes[std::size_t(shape)].geometry);
}

// ---------------------------------------------------------------------------------------------
// Parsing
// ---------------------------------------------------------------------------------------------
namespace {

// The checked readers of the material descriptions (io/material_json.hpp): their errors are
// MaterialError "<path>: <message>", turned into SceneError by parse_scene.
using ls::json_check::check_keys;
using ls::json_check::describe;
using ls::json_check::fail;
using ls::json_check::integer_in;
using ls::json_check::key_path;
using ls::json_check::number_in;
using ls::json_check::Range;
using ls::json_check::require_object;
using ls::json_check::required;
using ls::json_check::vec3_in;

constexpr double kCoordMax = 1e6;
constexpr Range kCoordRange{-kCoordMax, kCoordMax, false, false};
constexpr Range kLengthRange{0, kCoordMax, true, false};
constexpr Range kEmissionRange{0, 1e9, false, false};

/// A non-zero vector, normalised.
V3 unit(const json& v, const std::string& path) {
    const V3 d = vec3_in(v, path, kCoordRange);
    const double l = glm::length(d);
    if (!(l > 1e-12)) fail(path, "expected a non-zero vector");
    return d / l;
}

/// obj[key]: a non-zero vector, normalised.
V3 direction(const json& obj, const std::string& path, const char* key) {
    return unit(required(obj, path, key), key_path(path, key));
}

/// obj[key]: a point (coordinates in [−1e6, 1e6]).
V3 point(const json& obj, const std::string& path, const char* key) {
    return vec3_in(required(obj, path, key), key_path(path, key), kCoordRange);
}

/// obj[key]: a length in (0, 1e6].
double positive_length(const json& obj, const std::string& path, const char* key) {
    return number_in(required(obj, path, key), key_path(path, key), kLengthRange);
}

std::string string_at(const json& v, const std::string& path) { return ls::json_check::string_of(v, path, "a string"); }

/// Rewrites relative "path" values of merl descriptions (anywhere in the tree) against base.
void resolve_merl_paths(json& j, const std::filesystem::path& base) {
    if (j.is_object()) {
        const auto t = j.find("type");
        if (t != j.end() && t->is_string() && *t == "merl") {
            const auto p = j.find("path");
            if (p != j.end() && p->is_string()) {
                const std::filesystem::path f(p->get<std::string>());
                if (f.is_relative()) *p = (base / f).lexically_normal().string();
            }
        }
        for (auto& [k, v] : j.items()) resolve_merl_paths(v, base);
    } else if (j.is_array()) {
        for (auto& v : j) resolve_merl_paths(v, base);
    }
}

ls::AnyBsdf<double> parse_bsdf(const json& v, const std::string& path, const std::filesystem::path& base) {
    json copy = v;
    resolve_merl_paths(copy, base);
    return ls::parse_material(copy, path);
}

Material parse_material_entry(const std::string& name, const json& v, const std::string& path,
                              const std::filesystem::path& base) {
    require_object(v, path);
    Material m;
    m.name = name;
    const json* desc = nullptr;
    bool bake = false;
    std::optional<double> given_sigma;
    std::optional<localsigma::hslt::VertexClass> kind;
    if (v.contains("type")) {
        desc = &v;
    } else {
        check_keys(v, path, {"bsdf", "bake_merl", "vertex", "global_sigma"});
        const bool has_bsdf = v.contains("bsdf"), has_bake = v.contains("bake_merl");
        if (has_bsdf == has_bake)
            fail(path, "expected exactly one of \"bsdf\" or \"bake_merl\" (or a material description with \"type\")");
        desc = has_bsdf ? &v["bsdf"] : &v["bake_merl"];
        bake = has_bake;
        if (v.contains("vertex")) {
            kind = parse<localsigma::hslt::VertexClass>(string_at(v["vertex"], path + ".vertex"));
            if (!kind) fail(path + ".vertex", "expected \"glossy\" or \"diffuse\", got " + describe(v["vertex"]));
        }
        if (v.contains("global_sigma"))
            given_sigma = number_in(v["global_sigma"], path + ".global_sigma", Range{1e-5, 100, false, false});
    }
    const std::string desc_path = desc == &v ? path : path + (bake ? ".bake_merl" : ".bsdf");
    ls::AnyBsdf<double> source = parse_bsdf(*desc, desc_path, base);
    // A transmitting material (the rough dielectric) is evaluated as it is: a MERL table holds
    // one hemisphere of reflection only.
    m.eta = source.transmission_eta();
    if (bake && m.transmissive())
        fail(desc_path,
             "a dielectric (transmitting) material cannot be baked into a MERL table (it holds reflection only)");
    if (bake) {
        try {
            m.bsdf = ls::MerlBsdf<double>(ls::bake_merl<double>(source));
        } catch (const std::exception& e) {
            fail(desc_path, std::string("cannot bake a MERL table: ") + e.what());
        }
        m.sampler = source;
    } else {
        m.bsdf = source;
    }
    const bool lambert = std::holds_alternative<ls::Lambert<double>>(m.bsdf.variant());
    m.kind = kind.value_or(lambert ? localsigma::hslt::VertexClass::diffuse : localsigma::hslt::VertexClass::glossy);
    if (given_sigma) {
        m.global_sigma = *given_sigma;
        m.global_sigma_source = GlobalSigmaSource::scene;
    } else {
        // the second slope moment of the extracted NDF (docs/math.md §6.1: the renderer's default fit)
        ls::GlobalFitOptions fit;
        fit.fit = ls::GlobalFit::ndf_moment;
        const auto g = ls::global_sigma(m.bsdf, fit);
        m.global_sigma = g.sigma;
        m.global_sigma_source = GlobalSigmaSource::fit;
    }
    return m;
}

/// The affine transform of a mesh shape: an array of operations applied in order (docs/renderer.md §2).
glm::dmat4 parse_transform(const json& v, const std::string& path) {
    if (!v.is_array())
        fail(path,
             "expected an array of operations: {\"translate\": [x, y, z]}, {\"scale\": s | [sx, sy, sz]}, "
             "{\"rotate\": {\"axis\": [x, y, z], \"angle_deg\": a}}, {\"matrix\": [16 numbers, row-major]}");
    if (v.size() > 64) fail(path, "at most 64 operations");
    std::vector<TransformOp> ops;
    for (std::size_t k = 0; k < v.size(); ++k) {
        const std::string p = path + "[" + std::to_string(k) + "]";
        const json& e = require_object(v[k], p);
        if (e.size() != 1) fail(p, "expected exactly one of \"translate\", \"scale\", \"rotate\", \"matrix\"");
        const std::string key = e.begin().key();
        const json& a = e.begin().value();
        const std::string pk = key_path(p, key);
        TransformOp op;
        if (key == "translate") {
            op.kind = TransformOp::translate;
            op.v = vec3_in(a, pk, kCoordRange);
        } else if (key == "scale") {
            op.kind = TransformOp::scale;
            op.v = a.is_number() ? V3(number_in(a, pk, kCoordRange)) : vec3_in(a, pk, kCoordRange);
            if (!(std::abs(op.v.x) >= 1e-9 && std::abs(op.v.y) >= 1e-9 && std::abs(op.v.z) >= 1e-9))
                fail(pk, "a scale factor is zero (|s| < 1e-9)");
        } else if (key == "rotate") {
            op.kind = TransformOp::rotate;
            require_object(a, pk);
            check_keys(a, pk, {"axis", "angle_deg"});
            op.v = direction(a, pk, "axis");
            op.angle = number_in(required(a, pk, "angle_deg"), pk + ".angle_deg", Range{-36000, 36000, false, false});
        } else if (key == "matrix") {
            op.kind = TransformOp::matrix;
            if (!a.is_array() || a.size() != 16) fail(pk, "expected 16 numbers (a 4×4 matrix, row by row)");
            for (int i = 0; i < 16; ++i)
                op.m[i % 4][i / 4] =
                    number_in(a[std::size_t(i)], pk + "[" + std::to_string(i) + "]", Range{-1e12, 1e12, false, false});
        } else {
            fail(p, "unknown transform operation \"" + key + "\" (expected translate, scale, rotate or matrix)");
        }
        ops.push_back(op);
    }
    return compose(ops);
}

/// What parsing mesh shapes needs: the scene file's directory, the meshes read so far (a file
/// used by several shapes is read once) and the scene's instances.
struct MeshLoader {
    std::filesystem::path base;
    std::map<std::string, std::shared_ptr<const TriangleMesh>> cache;
    std::vector<MeshInstance>& out;
};

Shape parse_shape(const json& v, const std::string& path, const std::map<std::string, int>& materials, MeshLoader& ml,
                  int index) {
    require_object(v, path);
    const std::string type = string_at(required(v, path, "type"), path + ".type");
    Shape s;
    auto keys = [&](std::initializer_list<std::string_view> extra) {
        std::vector<std::string_view> all{"type", "name", "material", "emission"};
        all.insert(all.end(), extra.begin(), extra.end());
        check_keys(v, path, all);
    };
    if (type == "sphere") {
        keys({"center", "radius"});
        s.geometry = Sphere{point(v, path, "center"), positive_length(v, path, "radius")};
    } else if (type == "quad") {
        keys({"origin", "edge_u", "edge_v"});
        Quad q{point(v, path, "origin"), point(v, path, "edge_u"), point(v, path, "edge_v")};
        if (!(area(q) > 1e-12)) fail(path, "degenerate quad (edge_u × edge_v = 0)");
        s.geometry = q;
    } else if (type == "disk") {
        keys({"center", "normal", "radius"});
        s.geometry = Disk{point(v, path, "center"), direction(v, path, "normal"), positive_length(v, path, "radius")};
    } else if (type == "cylinder") {
        keys({"base", "axis", "radius", "height"});
        s.geometry = Cylinder{point(v, path, "base"), direction(v, path, "axis"), positive_length(v, path, "radius"),
                              positive_length(v, path, "height")};
    } else if (type == "mesh") {
        keys({"file", "generate", "transform"});
        if (v.contains("file") == v.contains("generate"))
            fail(path, "a mesh has exactly one of \"file\" (an OBJ file) or \"generate\" (a mesh generator)");
        // one mesh per generator or file, read once: its cache key, where errors point, and how to make it
        std::string key, where;
        std::optional<MeshGenerator> generator;
        if (v.contains("generate")) {
            // a generated mesh: its OBJ text read by the OBJ loader (mesh_gen.hpp)
            where = path + ".generate";
            generator = parse_mesh_generator(v["generate"], where);
            key = "generate:" + generator->key();
        } else {
            where = path + ".file";
            std::filesystem::path file(string_at(required(v, path, "file"), where));
            if (file.is_relative()) file = ml.base / file;
            key = file.lexically_normal().string();
        }
        auto it = ml.cache.find(key);
        if (it == ml.cache.end()) {
            try {
                it = ml.cache
                         .emplace(key, std::make_shared<const TriangleMesh>(generator ? generated_mesh(*generator)
                                                                                      : load_obj(key)))
                         .first;
            } catch (const MeshError& e) {
                fail(where, e.what());
            }
        }
        const glm::dmat4 m =
            v.contains("transform") ? parse_transform(v["transform"], path + ".transform") : glm::dmat4(1.0);
        try {
            ml.out.emplace_back(it->second, m, index);
        } catch (const MeshError& e) {
            fail(path + ".transform", e.what());
        }
        s.mesh = int(ml.out.size()) - 1;
    } else {
        fail(path + ".type",
             "unknown shape type " + describe(v["type"]) + " (expected sphere, quad, disk, cylinder or mesh)");
    }
    if (v.contains("name")) s.name = string_at(v["name"], path + ".name");
    const bool has_m = v.contains("material"), has_e = v.contains("emission");
    if (has_m == has_e) fail(path, "a shape has exactly one of \"material\" (a surface) or \"emission\" (a light)");
    if (has_m) {
        const std::string mn = string_at(v["material"], path + ".material");
        const auto it = materials.find(mn);
        if (it == materials.end()) fail(path + ".material", "no material named \"" + mn + "\" in \"materials\"");
        s.material = it->second;
    } else {
        if (type == "cylinder") fail(path + ".emission", "cylinder bands cannot be lights (use sphere, quad or disk)");
        if (type == "mesh") fail(path + ".emission", "meshes cannot be lights (use sphere, quad or disk)");
        const json& e = v["emission"];
        s.emission = ls::json_check::rgb_in(e, path + ".emission", kEmissionRange);
        if (!(luminance(s.emission) > 0)) fail(path + ".emission", "a light needs a positive emission");
    }
    return s;
}

Scene parse_scene_checked(const json& j, const std::filesystem::path& base_dir) {
    const std::string root = "scene";
    require_object(j, root);
    check_keys(j, root, {"name", "camera", "materials", "shapes", "max_depth"});
    Scene sc;
    if (j.contains("name")) sc.name = string_at(j["name"], root + ".name");
    // camera
    {
        const std::string p = root + ".camera";
        const json& c = require_object(required(j, root, "camera"), p);
        check_keys(c, p, {"position", "look_at", "up", "fov_y_deg", "width", "height"});
        Camera& cam = sc.camera;
        cam.position = point(c, p, "position");
        const V3 target = point(c, p, "look_at");
        const V3 up = c.contains("up") ? unit(c["up"], p + ".up") : V3(0, 1, 0);
        if (!(glm::length(target - cam.position) > 1e-9)) fail(p + ".look_at", "look_at equals position");
        cam.forward = glm::normalize(target - cam.position);
        const V3 r = glm::cross(cam.forward, up);
        if (!(glm::length(r) > 1e-9)) fail(p + ".up", "up is parallel to the viewing direction");
        cam.right = glm::normalize(r);
        cam.up = glm::cross(cam.right, cam.forward);
        if (c.contains("fov_y_deg"))
            cam.fov_y_deg = number_in(c["fov_y_deg"], p + ".fov_y_deg", Range{1, 170, false, false});
        if (c.contains("width")) cam.width = int(integer_in(c["width"], p + ".width", 1, 16384));
        if (c.contains("height")) cam.height = int(integer_in(c["height"], p + ".height", 1, 16384));
        cam.finalize();
    }
    if (j.contains("max_depth")) sc.max_depth = int(integer_in(j["max_depth"], root + ".max_depth", 1, 64));
    // materials
    std::map<std::string, int> index;
    {
        const std::string p = root + ".materials";
        const json& ms = require_object(required(j, root, "materials"), p);
        if (ms.size() > 256) fail(p, "at most 256 materials");
        for (auto it = ms.begin(); it != ms.end(); ++it) {
            index[it.key()] = int(sc.materials.size());
            sc.materials.push_back(parse_material_entry(it.key(), it.value(), key_path(p, it.key()), base_dir));
        }
    }
    // shapes
    {
        const std::string p = root + ".shapes";
        const json& ss = required(j, root, "shapes");
        if (!ss.is_array() || ss.empty()) fail(p, "expected a non-empty array of shapes");
        if (ss.size() > 100000) fail(p, "at most 100000 shapes");
        // the distinct generated meshes' triangles in all, before any is generated (the shapes'
        // own errors are reported by parse_shape below)
        std::set<std::string> keys;
        std::size_t generated = 0;
        for (std::size_t k = 0; k < ss.size(); ++k) {
            if (!ss[k].is_object() || !ss[k].contains("generate")) continue;
            MeshGenerator g;
            try {
                g = parse_mesh_generator(ss[k]["generate"], "generate");
            } catch (const ls::MaterialError&) {
                continue;
            }
            if (keys.insert(g.key()).second && (generated += g.triangles()) > kMaxSceneGeneratedTriangles)
                fail(p + "[" + std::to_string(k) + "].generate", "the scene's generated meshes exceed " +
                                                                     std::to_string(kMaxSceneGeneratedTriangles) +
                                                                     " triangles in all");
        }
        MeshLoader ml{base_dir, {}, sc.meshes};
        for (std::size_t k = 0; k < ss.size(); ++k)
            sc.shapes.push_back(parse_shape(ss[k], p + "[" + std::to_string(k) + "]", index, ml, int(k)));
        if (!sc.meshes.empty()) {
            try {
                sc.accel = std::make_shared<const MeshAccel>(sc.meshes);
            } catch (const MeshError& e) {
                fail(p, e.what());
            }
        }
    }
    // lights and scale
    double power = 0, extent = 0;
    sc.light_pick.assign(sc.shapes.size(), 0.0);
    for (std::size_t k = 0; k < sc.shapes.size(); ++k) {
        const Shape& s = sc.shapes[k];
        if (s.mesh >= 0) {
            const MeshInstance& mi = sc.meshes[std::size_t(s.mesh)];
            extent = std::max(extent, glm::length(glm::max(glm::abs(mi.lo), glm::abs(mi.hi))));
            continue;  // meshes are never lights
        }
        std::visit(
            [&](const auto& g) {
                using G = std::decay_t<decltype(g)>;
                if constexpr (std::is_same_v<G, Sphere>)
                    extent = std::max(extent, glm::length(g.center) + g.radius);
                else if constexpr (std::is_same_v<G, Quad>)
                    extent = std::max(extent, glm::length(g.origin) + glm::length(g.edge_u) + glm::length(g.edge_v));
                else if constexpr (std::is_same_v<G, Disk>)
                    extent = std::max(extent, glm::length(g.center) + g.radius);
                else
                    extent = std::max(extent, glm::length(g.base) + g.height + g.radius);
            },
            s.geometry);
        if (!s.is_light()) continue;
        sc.lights.push_back(int(k));
        const double pw = std::numbers::pi * area(s.geometry) * luminance(s.emission);
        power += pw;
        sc.light_cdf.push_back(power);
        sc.light_pick[k] = pw;
    }
    if (sc.lights.empty()) fail(root + ".shapes", "the scene has no light (a shape with \"emission\")");
    for (double& c : sc.light_cdf) c /= power;
    for (double& q : sc.light_pick) q /= power;
    sc.epsilon = 1e-7 * std::max(1.0, extent);
    return sc;
}

}  // namespace

Scene parse_scene(const json& j, const std::filesystem::path& base_dir) {
    try {
        return parse_scene_checked(j, base_dir);
    } catch (const ls::MaterialError& e) {
        throw SceneError(e.what());
    }
}

std::string read_scene_text(const std::filesystem::path& file, const std::string& what) {
    std::ifstream in(file, std::ios::binary);
    if (!in) throw SceneError(file.string() + ": cannot open the " + what);
    std::ostringstream ss;
    ss << in.rdbuf();
    if (ss.str().size() > kMaxSceneFileBytes) throw SceneError(file.string() + ": " + what + " larger than 64 MiB");
    return std::move(ss).str();
}

Scene load_scene_file(const std::filesystem::path& file) {
    const std::string text = read_scene_text(file, "scene file");
    json j;
    try {
        j = json::parse(text);
    } catch (const json::exception& e) {
        throw SceneError(file.string() + ": not valid JSON: " + e.what());
    }
    try {
        return parse_scene(j, file.parent_path());
    } catch (const SceneError& e) {
        throw SceneError(file.string() + ": " + e.what());
    }
}

// ---------------------------------------------------------------------------------------------
// The scene's "generate" object
// ---------------------------------------------------------------------------------------------
namespace {

namespace jc = localsigma::json_check;
constexpr jc::Range kGenLength{0, 1e6, true, false};

// A generator's optional parameters, read in the order given; each keeps its default when absent.
struct LengthField {
    const char* key;
    double* value;
};
struct IntField {
    const char* key;
    int* value;
    int lo, hi;
};
void read_lengths(const nlohmann::json& v, const std::string& path, std::initializer_list<LengthField> fields) {
    for (const LengthField& f : fields)
        if (v.contains(f.key)) *f.value = jc::number_in(v[f.key], jc::key_path(path, f.key), kGenLength);
}
void read_ints(const nlohmann::json& v, const std::string& path, std::initializer_list<IntField> fields) {
    for (const IntField& f : fields)
        if (v.contains(f.key)) *f.value = int(jc::integer_in(v[f.key], jc::key_path(path, f.key), f.lo, f.hi));
}

}  // namespace

MeshGenerator parse_mesh_generator(const nlohmann::json& v, const std::string& path) {
    jc::require_object(v, path);
    const std::string kind = jc::string_of(jc::required(v, path, "kind"), jc::key_path(path, "kind"),
                                           "a string (lathe_ring, vase or car_body)");
    MeshGenerator g;
    std::size_t tris = 0;
    if (kind == "lathe_ring") {
        jc::check_keys(v, path, {"kind", "radius", "width", "thickness", "corner", "segments", "corner_segments"});
        g.kind = MeshGenerator::lathe_ring;
        LatheRingParams& p = g.ring;
        read_lengths(v, path,
                     {{"radius", &p.radius}, {"width", &p.width}, {"thickness", &p.thickness}, {"corner", &p.corner}});
        read_ints(v, path, {{"segments", &p.segments, 3, 4096}, {"corner_segments", &p.corner_segments, 1, 256}});
        if (!(p.thickness < 2 * p.radius))
            jc::fail(jc::key_path(path, "thickness"), "the thickness must be less than 2·radius (an inner radius > 0)");
        if (!(p.corner < 0.5 * std::min(p.width, p.thickness)))
            jc::fail(jc::key_path(path, "corner"), "the corner radius must be less than min(width, thickness)/2");
        tris = lathe_ring_triangles(p);
    } else if (kind == "vase") {
        jc::check_keys(v, path, {"kind", "radius", "height", "segments", "rings"});
        g.kind = MeshGenerator::vase;
        VaseParams& p = g.vase_params;
        read_lengths(v, path, {{"radius", &p.radius}, {"height", &p.height}});
        read_ints(v, path, {{"segments", &p.segments, 3, 4096}, {"rings", &p.rings, 2, 4096}});
        tris = vase_triangles(p);
    } else if (kind == "car_body") {
        jc::check_keys(v, path, {"kind", "length", "width", "height", "clearance", "segments", "rings"});
        g.kind = MeshGenerator::car_body;
        CarBodyParams& p = g.car;
        read_lengths(v, path, {{"length", &p.length}, {"width", &p.width}, {"height", &p.height}});
        if (v.contains("clearance"))
            p.clearance =
                jc::number_in(v["clearance"], jc::key_path(path, "clearance"), jc::Range{0, 1e6, false, false});
        if (!(p.clearance < p.height))
            jc::fail(jc::key_path(path, "clearance"), "the clearance must be below the height");
        read_ints(v, path, {{"segments", &p.segments, 4, 4096}, {"rings", &p.rings, 2, 4096}});
        tris = car_body_triangles(p);
    } else {
        jc::fail(jc::key_path(path, "kind"),
                 "unknown mesh generator " + jc::describe(v["kind"]) + " (expected lathe_ring, vase or car_body)");
    }
    if (tris > kMaxGeneratedTriangles)
        jc::fail(path, "the parameters ask for " + std::to_string(tris) + " triangles, more than " +
                           std::to_string(kMaxGeneratedTriangles));
    return g;
}

// Built-in scenes: builtin_scene_names and builtin_scene_json are generated from
// examples/scenes/<name>.json by embed_scenes.cmake (docs/renderer.md, "Built-in scenes").

Scene load_scene(const std::string& name_or_path) {
    const auto& names = builtin_scene_names();
    if (std::find(names.begin(), names.end(), name_or_path) != names.end()) {
        return parse_scene(json::parse(builtin_scene_json(name_or_path)), std::filesystem::current_path());
    }
    if (is_xml_scene_path(name_or_path)) return load_xml_scene(name_or_path);
    return load_scene_file(name_or_path);
}

}  // namespace lsr
