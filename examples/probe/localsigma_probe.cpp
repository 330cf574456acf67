// localsigma-probe — local Beckmann roughness σ of a JSON material at given configurations.
//
// Reads a material description (docs/materials.md), then prints one JSON line per query.
// docs/probe.md documents flags, query formats, output fields and exit codes; `--help` says the
// same in short.
#include <localsigma/io/material_json.hpp>
#include <localsigma/localsigma.hpp>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <iostream>
#include <new>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

namespace {

using localsigma::AnyBsdf;
using localsigma::MaterialError;
using localsigma::Vec3;
using nlohmann::json;

constexpr int kExitOk = 0;
constexpr int kExitInternal = 1;
constexpr int kExitBadInput = 2;

constexpr std::size_t kMaxMaterialFileBytes = 16u << 20;  // 16 MiB
constexpr std::size_t kMaxLineBytes = 1u << 20;           // 1 MiB per stdin line
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

constexpr const char* kHelp = R"(localsigma-probe — local Beckmann roughness sigma of a material at (i, o)

Usage:
  localsigma-probe --material JSON|@FILE [options] [--query ...]... [--query-angles ...]...
  localsigma-probe --help

Material:
  --material JSON|@FILE   the material description, inline JSON text or '@' followed by a
                          file name (schema: docs/materials.md), e.g.
                          '{"type":"beckmann","alpha":0.1,"fresnel":{"type":"conductor","preset":"gold"}}'
                          types: lambert, beckmann, ggx, beckmann_ndf, ggx_ndf, mix, layered,
                          merl, ctd (e.g. '{"type":"ctd","preset":"satin_gold"}'), blend,
                          principled (e.g. '{"type":"principled","metallic":1,"clearcoat":1}'), dielectric
                          (a rough interface that transmits: '{"type":"dielectric","eta":1.5,"alpha":0.1}')

Estimator options (defaults in brackets):
  --method M        analytic | dual | finite_difference | best                     [best]
                    (best = analytic: every built-in model has closed-form jets)
  --slice S         difference (rotate i and o rigidly with h: theta_d, phi_d fixed)
                    | incident (hold i, o = reflect(i, h))                         [difference]
  --measure M       slope (fit f*cos^4(theta_h): a Beckmann NDF gives sigma = alpha)
                    | bsdf (fit f itself)                                           [slope]
  --sigma-min X     lower clamp of sigma, finite, > 0                              [1e-05]
  --sigma-max X     upper clamp and fallback value of sigma, finite, >= sigma-min  [100]
  --channel C       RGB -> scalar: luminance (Rec. 709) | r | g | b                [luminance]

Queries (any number, in the order given; without any, queries are read from stdin):
  --query "ix,iy,iz;ox,oy,oz"
                    i and o in the shading frame (normal +z), both pointing away from
                    the surface; need not be unit length. For a dielectric either may be
                    below the surface (z < 0, inside the medium): o on the other side of i
                    is transmission, sliced along the generalised half vector
                    normalize(i + eta_o/eta_i * o) (docs/conventions.md section 3)
  --query-angles "theta_h,phi_h,theta_d,phi_d"
                    Rusinkiewicz half/difference angles in degrees
  --global          also print the material's global sigma (one Gaussian fitted to the
                    whole lobe at theta_d = 0, same --measure/--channel/--sigma-*), first;
                    with --global and no --query, stdin is not read unless --stdin is given
  --global-fit F    the fit --global prints: least_squares (the Gaussian above) | ndf_moment
                    (sqrt of the second slope moment of the extracted NDF, Dupuy et al. 2015;
                    docs/math.md section 6)                                   [least_squares]
  --stdin           read queries from stdin even when --global is given

Stdin queries: one JSON object per line (blank lines are skipped):
  {"i":[x,y,z],"o":[x,y,z]}
  {"theta_h":deg,"phi_h":deg,"theta_d":deg,"phi_d":deg}
  either may carry "id": a string or number echoed as the first output field.
  A bad line prints {"line":N,"error":"..."} in its place on stdout (so output lines stay
  aligned with non-blank input lines), a message on stderr, and processing goes on;
  the exit code is then 2.

Output: one JSON line per query
  {"sigma":..,"sigma2":..,"k":..,"ln_k":..,"t":..,"theta_h_deg":..,"status":"ok","method":"analytic"}
  sigma        local Beckmann roughness (clamped to [sigma-min, sigma-max]; sigma-max
               for fallbacks, see status)
  sigma2       sigma^2
  k, ln_k      amplitude of the local Gaussian k*exp(-t^2/sigma^2) in the chosen measure
  t            tan(theta_h) of the configuration
  theta_h_deg  theta_h in degrees
  status       ok | clamped_min | clamped_max | not_decreasing | invalid_direction |
               below_horizon | zero_value | non_finite | unsupported_method | invalid_options
  method       the method used
  Non-finite numbers (and t, theta_h_deg when the directions were unusable) print as null.
  --global prints {"global_sigma":..,"ln_k":..,"status":..,"samples_used":N}.

Exit codes:
  0  success (whatever the per-query status)
  2  bad command line, unreadable or invalid material, bad query (message on stderr)
  1  internal error (e.g. out of memory, write error)
)";

/// A bad command line or input: message on stderr, exit 2.
struct UsageError {
    std::string message;
};

std::string number(double v) {
    if (!std::isfinite(v)) return "null";
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

std::string json_string(std::string_view s) {
    return json(std::string(s)).dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string_view trim(std::string_view s) {
    const auto ws = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
    while (!s.empty() && ws(s.front())) s.remove_prefix(1);
    while (!s.empty() && ws(s.back())) s.remove_suffix(1);
    return s;
}

/// A finite decimal number, the whole of `s` (surrounding blanks allowed).
std::optional<double> parse_double(std::string_view s) {
    s = trim(s);
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    if (s.empty()) return std::nullopt;
    double v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec != std::errc() || r.ptr != s.data() + s.size() || !std::isfinite(v)) return std::nullopt;
    return v;
}

std::vector<std::string_view> split(std::string_view s, char sep) {
    std::vector<std::string_view> out;
    for (;;) {
        const auto p = s.find(sep);
        out.push_back(s.substr(0, p));
        if (p == std::string_view::npos) break;
        s.remove_prefix(p + 1);
    }
    return out;
}

/// One configuration to probe.
struct Query {
    Vec3<double> i{0.0}, o{0.0};
    std::string id_json;  ///< "" or the dumped "id" value
};

Query from_angles(double th, double ph, double td, double pd) {
    Query q;
    localsigma::from_half_diff({th * kDeg, ph * kDeg, td * kDeg, pd * kDeg}, q.i, q.o);
    return q;
}

Query parse_query_vectors(std::string_view arg) {
    const auto halves = split(arg, ';');
    if (halves.size() != 2)
        throw UsageError{"--query " + json_string(arg) +
                         ": expected \"ix,iy,iz;ox,oy,oz\" (two vectors separated by ';')"};
    double v[6];
    for (int h = 0; h < 2; ++h) {
        const auto comps = split(halves[h], ',');
        if (comps.size() != 3)
            throw UsageError{"--query " + json_string(arg) + ": " + (h == 0 ? "i" : "o") +
                             " needs 3 comma-separated numbers"};
        for (int c = 0; c < 3; ++c) {
            const auto d = parse_double(comps[c]);
            if (!d)
                throw UsageError{"--query " + json_string(arg) + ": " + (h == 0 ? "i" : "o") + " component " +
                                 std::to_string(c) + " is not a finite number: " + json_string(trim(comps[c]))};
            v[3 * h + c] = *d;
        }
    }
    Query q;
    q.i = Vec3<double>(v[0], v[1], v[2]);
    q.o = Vec3<double>(v[3], v[4], v[5]);
    return q;
}

Query parse_query_angles(std::string_view arg) {
    const auto comps = split(arg, ',');
    if (comps.size() != 4)
        throw UsageError{"--query-angles " + json_string(arg) +
                         ": expected \"theta_h,phi_h,theta_d,phi_d\" (4 numbers, degrees)"};
    double v[4];
    static constexpr const char* names[4] = {"theta_h", "phi_h", "theta_d", "phi_d"};
    for (int c = 0; c < 4; ++c) {
        const auto d = parse_double(comps[c]);
        if (!d)
            throw UsageError{"--query-angles " + json_string(arg) + ": " + names[c] +
                             " is not a finite number: " + json_string(trim(comps[c]))};
        v[c] = *d;
    }
    return from_angles(v[0], v[1], v[2], v[3]);
}

/// A stdin line → Query; throws MaterialError with a path rooted at "query".
Query parse_query_json(std::string_view line) {
    namespace m = localsigma::detail::material_json;
    const std::string root = "query";
    const json j = localsigma::parse_json_strict(line, root);
    m::require_object(j, root);
    Query q;
    const bool has_vec = j.contains("i") || j.contains("o");
    const bool has_ang = j.contains("theta_h") || j.contains("phi_h") || j.contains("theta_d") || j.contains("phi_d");
    if (has_vec && has_ang) m::fail(root, "give either \"i\"/\"o\" or the four angles, not both");
    if (has_vec) {
        m::check_keys(j, root, {"i", "o", "id"});
        Vec3<double> v[2];
        const char* names[2] = {"i", "o"};
        for (int n = 0; n < 2; ++n) {
            const std::string p = m::key_path(root, names[n]);
            const json* a = m::find(j, names[n]);
            if (!a) m::fail(root, std::string("missing key \"") + names[n] + "\" (an array of 3 numbers)");
            if (!a->is_array() || a->size() != 3) m::fail(p, "expected an array of 3 numbers, got " + m::describe(*a));
            const m::Range any{-m::kInf, m::kInf, true, true};
            for (std::size_t c = 0; c < 3; ++c)
                v[n][static_cast<int>(c)] = m::number_in((*a)[c], m::index_path(p, c), any);
        }
        q.i = v[0];
        q.o = v[1];
    } else if (has_ang) {
        m::check_keys(j, root, {"theta_h", "phi_h", "theta_d", "phi_d", "id"});
        double a[4];
        static constexpr const char* names[4] = {"theta_h", "phi_h", "theta_d", "phi_d"};
        for (int n = 0; n < 4; ++n) {
            const json* x = m::find(j, names[n]);
            if (!x) m::fail(root, std::string("missing key \"") + names[n] + "\" (degrees)");
            const m::Range any{-m::kInf, m::kInf, true, true};
            a[n] = m::number_in(*x, m::key_path(root, names[n]), any);
        }
        q = from_angles(a[0], a[1], a[2], a[3]);
    } else {
        m::check_keys(j, root, {"id"});
        m::fail(root,
                "expected {\"i\":[x,y,z],\"o\":[x,y,z]} or {\"theta_h\":..,\"phi_h\":..,\"theta_d\":..,\"phi_d\":..}");
    }
    if (const json* id = m::find(j, "id")) {
        if (!id->is_string() && !id->is_number())
            m::fail(m::key_path(root, "id"), "expected a string or a number, got " + m::describe(*id));
        if (id->is_string() && id->get_ref<const std::string&>().size() > 256)
            m::fail(m::key_path(root, "id"), "longer than 256 bytes");
        q.id_json = id->dump(-1, ' ', false, json::error_handler_t::replace);
    }
    return q;
}

struct Options {
    std::optional<std::string> material;
    std::optional<localsigma::Method> method;  ///< nullopt: best
    localsigma::SigmaOptions sigma;
    bool global = false;
    localsigma::GlobalFit global_fit = localsigma::GlobalFit::least_squares;
    bool force_stdin = false;
    std::vector<Query> queries;
};

std::string read_material_text(const std::string& arg) {
    if (arg.empty() || arg.front() != '@') return arg;
    const std::string file = arg.substr(1);
    if (file.empty()) throw UsageError{"--material @FILE: missing file name after '@'"};
    std::ifstream in(file, std::ios::binary);
    if (!in) throw UsageError{"--material: cannot open " + json_string(file)};
    std::string text;
    char buf[65536];
    while (in.read(buf, sizeof buf) || in.gcount() > 0) {
        text.append(buf, static_cast<std::size_t>(in.gcount()));
        if (text.size() > kMaxMaterialFileBytes)
            throw UsageError{"--material: " + json_string(file) + " is larger than 16 MiB"};
    }
    if (in.bad()) throw UsageError{"--material: error reading " + json_string(file)};
    return text;
}

Options parse_args(int argc, char** argv, bool& help) {
    Options o;
    bool seen_method = false, seen_slice = false, seen_measure = false, seen_min = false, seen_max = false,
         seen_channel = false;
    std::vector<std::string> args(argv + 1, argv + argc);
    for (std::size_t n = 0; n < args.size(); ++n) {
        std::string flag = args[n];
        std::optional<std::string> inline_value;
        if (flag.rfind("--", 0) == 0) {
            if (const auto eq = flag.find('='); eq != std::string::npos) {
                inline_value = flag.substr(eq + 1);
                flag.erase(eq);
            }
        }
        auto value = [&]() -> std::string {
            if (inline_value) return *inline_value;
            if (n + 1 >= args.size()) throw UsageError{"option " + flag + " needs a value (see --help)"};
            return args[++n];
        };
        auto once = [&](bool& seen) {
            if (seen) throw UsageError{"option " + flag + " given more than once"};
            seen = true;
        };
        auto no_value = [&]() {
            if (inline_value) throw UsageError{"option " + flag + " takes no value"};
        };
        if (flag == "--help" || flag == "-h") {
            no_value();
            help = true;
            return o;
        } else if (flag == "--material") {
            if (o.material) throw UsageError{"option --material given more than once"};
            o.material = value();
        } else if (flag == "--method") {
            once(seen_method);
            const std::string v = value();
            if (v == "analytic")
                o.method = localsigma::Method::analytic;
            else if (v == "dual")
                o.method = localsigma::Method::dual;
            else if (v == "finite_difference")
                o.method = localsigma::Method::finite_difference;
            else if (v == "best")
                o.method.reset();
            else
                throw UsageError{"--method: unknown method " + json_string(v) +
                                 " (analytic, dual, finite_difference, best)"};
        } else if (flag == "--slice") {
            once(seen_slice);
            const std::string v = value();
            if (v == "difference")
                o.sigma.slice = localsigma::Slice::difference;
            else if (v == "incident")
                o.sigma.slice = localsigma::Slice::incident;
            else
                throw UsageError{"--slice: unknown slice " + json_string(v) + " (difference, incident)"};
        } else if (flag == "--measure") {
            once(seen_measure);
            const std::string v = value();
            if (v == "slope")
                o.sigma.measure = localsigma::Measure::slope;
            else if (v == "bsdf")
                o.sigma.measure = localsigma::Measure::bsdf;
            else
                throw UsageError{"--measure: unknown measure " + json_string(v) + " (slope, bsdf)"};
        } else if (flag == "--sigma-min" || flag == "--sigma-max") {
            once(flag == "--sigma-min" ? seen_min : seen_max);
            const std::string v = value();
            const auto d = parse_double(v);
            if (!d || !(*d > 0)) throw UsageError{flag + ": expected a finite number > 0, got " + json_string(v)};
            (flag == "--sigma-min" ? o.sigma.sigma_min : o.sigma.sigma_max) = *d;
        } else if (flag == "--channel") {
            once(seen_channel);
            const std::string v = value();
            if (v == "luminance")
                o.sigma.channel_weights = {localsigma::kLuminanceR, localsigma::kLuminanceG, localsigma::kLuminanceB};
            else if (v == "r")
                o.sigma.channel_weights = {1.0, 0.0, 0.0};
            else if (v == "g")
                o.sigma.channel_weights = {0.0, 1.0, 0.0};
            else if (v == "b")
                o.sigma.channel_weights = {0.0, 0.0, 1.0};
            else
                throw UsageError{"--channel: unknown channel " + json_string(v) + " (luminance, r, g, b)"};
        } else if (flag == "--global") {
            no_value();
            o.global = true;
        } else if (flag == "--global-fit") {
            const std::string v = value();
            if (v == "least_squares")
                o.global_fit = localsigma::GlobalFit::least_squares;
            else if (v == "ndf_moment")
                o.global_fit = localsigma::GlobalFit::ndf_moment;
            else
                throw UsageError{"--global-fit: unknown fit " + json_string(v) + " (least_squares, ndf_moment)"};
        } else if (flag == "--stdin") {
            no_value();
            o.force_stdin = true;
        } else if (flag == "--query") {
            o.queries.push_back(parse_query_vectors(value()));
        } else if (flag == "--query-angles") {
            o.queries.push_back(parse_query_angles(value()));
        } else if (flag.rfind("-", 0) == 0) {
            throw UsageError{"unknown option " + json_string(flag) + " (see --help)"};
        } else {
            throw UsageError{"unexpected argument " + json_string(flag) + " (see --help)"};
        }
    }
    if (!o.material) throw UsageError{"--material is required (see --help)"};
    if (!(o.sigma.sigma_max >= o.sigma.sigma_min))
        throw UsageError{"--sigma-max (" + number(o.sigma.sigma_max) + ") must be >= --sigma-min (" +
                         number(o.sigma.sigma_min) + ")"};
    if (o.force_stdin && !o.queries.empty()) throw UsageError{"--stdin cannot be combined with --query/--query-angles"};
    return o;
}

std::string result_line(const localsigma::LocalSigma& r, const std::string& id_json) {
    using localsigma::Status;
    const bool geometry = !(r.status == Status::invalid_direction || r.status == Status::below_horizon ||
                            r.status == Status::invalid_options || r.status == Status::unsupported_method);
    std::string s = "{";
    if (!id_json.empty()) s += "\"id\":" + id_json + ",";
    s += "\"sigma\":" + number(r.sigma);
    s += ",\"sigma2\":" + number(r.sigma2);
    s += ",\"k\":" + number(r.k);
    s += ",\"ln_k\":" + number(r.ln_k);
    s += ",\"t\":" + (geometry ? number(r.t) : std::string("null"));
    s += ",\"theta_h_deg\":" + (geometry ? number(std::atan(r.t) / kDeg) : std::string("null"));
    s += ",\"status\":\"" + std::string(localsigma::to_string(r.status)) + "\"";
    s += ",\"method\":\"" + std::string(localsigma::to_string(r.method)) + "\"}";
    return s;
}

/// Reads one line (without '\n'; a trailing '\r' is dropped) from `sb`, keeping at most `max`
/// bytes; `too_long` reports a cut. Returns false at end of input with nothing read.
bool read_line(std::streambuf* sb, std::string& line, bool& too_long) {
    line.clear();
    too_long = false;
    bool any = false;
    for (;;) {
        const int c = sb->sbumpc();
        if (c == std::char_traits<char>::eof()) break;
        any = true;
        if (c == '\n') break;
        if (line.size() < kMaxLineBytes)
            line.push_back(static_cast<char>(c));
        else
            too_long = true;
    }
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return any;
}

int run(int argc, char** argv) {
    bool help = false;
    Options opt;
    AnyBsdf<double> model;
    try {
        opt = parse_args(argc, argv, help);
        if (help) {
            std::cout << kHelp;
            std::cout.flush();
            return std::cout ? kExitOk : kExitInternal;
        }
        model = localsigma::parse_material(std::string_view(read_material_text(*opt.material)));
    } catch (const UsageError& e) {
        std::cerr << "localsigma-probe: " << e.message << "\n";
        return kExitBadInput;
    } catch (const MaterialError& e) {
        std::cerr << "localsigma-probe: invalid --material: " << e.what() << "\n";
        return kExitBadInput;
    }

    const localsigma::Method method = opt.method.value_or(localsigma::best_method<AnyBsdf<double>>());
    auto probe = [&](const Query& q) {
        return result_line(localsigma::local_sigma(model, q.i, q.o, method, opt.sigma), q.id_json);
    };

    if (opt.global) {
        localsigma::GlobalFitOptions g;
        g.measure = opt.sigma.measure;
        g.channel_weights = opt.sigma.channel_weights;
        g.sigma_min = opt.sigma.sigma_min;
        g.sigma_max = opt.sigma.sigma_max;
        g.fit = opt.global_fit;
        const localsigma::GlobalSigma r = localsigma::global_sigma(model, g);
        std::cout << "{\"global_sigma\":" << number(r.sigma) << ",\"ln_k\":" << number(r.ln_k) << ",\"status\":\""
                  << localsigma::to_string(r.status) << "\",\"samples_used\":" << r.samples_used << "}\n";
    }
    for (const Query& q : opt.queries) std::cout << probe(q) << "\n";

    int rc = kExitOk;
    const bool read_stdin = opt.queries.empty() && (!opt.global || opt.force_stdin);
    if (read_stdin) {
        std::cout.flush();
        std::streambuf* in = std::cin.rdbuf();
        std::string line;
        bool too_long = false;
        std::size_t line_no = 0, bad = 0;
        while (read_line(in, line, too_long)) {
            ++line_no;
            if (!too_long && trim(line).empty()) continue;
            std::string err;
            if (too_long) {
                err = "line longer than 1 MiB";
            } else {
                try {
                    std::cout << probe(parse_query_json(line)) << "\n";
                } catch (const MaterialError& e) {
                    err = e.what();
                }
            }
            if (!err.empty()) {
                ++bad;
                std::cerr << "localsigma-probe: stdin line " << line_no << ": " << err << "\n";
                std::cout << "{\"line\":" << line_no << ",\"error\":" << json_string(err) << "}\n";
            }
            std::cout.flush();  // one answer per line, promptly: usable as a co-process
            if (!std::cout) break;
        }
        if (bad > 0) {
            std::cerr << "localsigma-probe: " << bad << " bad stdin line" << (bad == 1 ? "" : "s") << " (of " << line_no
                      << ")\n";
            rc = kExitBadInput;
        }
    }
    std::cout.flush();
    if (!std::cout) {
        std::cerr << "localsigma-probe: error writing to stdout\n";
        return kExitInternal;
    }
    return rc;
}

}  // namespace

int main(int argc, char** argv) {
    std::ios::sync_with_stdio(false);
    try {
        return run(argc, argv);
    } catch (const std::bad_alloc&) {
        std::cerr << "localsigma-probe: out of memory\n";
    } catch (const std::exception& e) {
        std::cerr << "localsigma-probe: internal error: " << e.what() << "\n";
    } catch (...) {
        std::cerr << "localsigma-probe: internal error\n";
    }
    return kExitInternal;
}
