// localsigma._core — the compiled half of the Python module `localsigma` (python/localsigma/).
//
// Every function here takes C-contiguous float64 arrays whose shapes python/localsigma/__init__.py
// has already broadcast and flattened ((M, 3) directions, (M, 2) slopes, (M,) scalars), loops over
// the rows in C++ with the GIL released, and returns new arrays. Per-row problems (NaN or
// zero-length directions, directions below the horizon) are per-row results, never exceptions;
// malformed descriptions and options raise ValueError with the library's message.
#include <localsigma/hslt.hpp>
#include <localsigma/io/material_json.hpp>
#include <localsigma/localsigma.hpp>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

namespace py = pybind11;
namespace ls = localsigma;

namespace {

using InArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// A bad argument (shape, option value): raised as ValueError.
struct ArgumentError : std::invalid_argument {
    using std::invalid_argument::invalid_argument;
};

/// The number of rows of `a`, which must be (M, cols) (cols = 0: one-dimensional (M,)).
py::ssize_t rows_of(const InArray& a, py::ssize_t cols, const char* name) {
    if (cols == 0) {
        if (a.ndim() != 1) throw ArgumentError(std::string(name) + ": expected a one-dimensional array");
        return a.shape(0);
    }
    if (a.ndim() != 2 || a.shape(1) != cols)
        throw ArgumentError(std::string(name) + ": expected an array of shape (M, " + std::to_string(cols) + ")");
    return a.shape(0);
}

void same_rows(py::ssize_t a, py::ssize_t b, const char* what) {
    if (a != b) throw ArgumentError(std::string(what) + ": the arrays have different numbers of rows");
}

template <class T>
py::array_t<T> new_array(py::ssize_t rows, py::ssize_t cols = 0) {
    if (cols == 0) return py::array_t<T>(rows);
    return py::array_t<T>({rows, cols});
}

ls::Vec3<double> vec3_at(const double* p, py::ssize_t n) { return {p[3 * n], p[3 * n + 1], p[3 * n + 2]}; }
ls::Vec2<double> vec2_at(const double* p, py::ssize_t n) { return {p[2 * n], p[2 * n + 1]}; }

/// The unit vector along v, or nothing when v has a non-finite component or zero length.
std::optional<ls::Vec3<double>> unit(const ls::Vec3<double>& v) {
    const double len2 = v.x * v.x + v.y * v.y + v.z * v.z;
    if (!std::isfinite(len2) || !(len2 > 0)) return std::nullopt;
    return v * (1.0 / std::sqrt(len2));
}

ls::Method method_of(const std::string& s) {
    if (s == "best") return ls::best_method<ls::AnyBsdf<double>>();
    if (s == "analytic") return ls::Method::analytic;
    if (s == "dual") return ls::Method::dual;
    if (s == "finite_difference") return ls::Method::finite_difference;
    throw ArgumentError("method: unknown method '" + s + "' (best, analytic, dual, finite_difference)");
}
ls::Slice slice_of(const std::string& s) {
    if (s == "difference") return ls::Slice::difference;
    if (s == "incident") return ls::Slice::incident;
    throw ArgumentError("slice: unknown slice '" + s + "' (difference, incident)");
}
ls::Measure measure_of(const std::string& s) {
    if (s == "slope") return ls::Measure::slope;
    if (s == "bsdf") return ls::Measure::bsdf;
    throw ArgumentError("measure: unknown measure '" + s + "' (slope, bsdf)");
}
ls::GlobalFit fit_of(const std::string& s) {
    if (s == "least_squares") return ls::GlobalFit::least_squares;
    if (s == "ndf_moment") return ls::GlobalFit::ndf_moment;
    throw ArgumentError("fit: unknown fit '" + s + "' (least_squares, ndf_moment)");
}
ls::Rgb<double> weights_of(const std::array<double, 3>& w) { return {w[0], w[1], w[2]}; }

/// A material built from its JSON description (docs/materials.md).
struct Material {
    ls::AnyBsdf<double> model;
    std::string description;
    explicit Material(const std::string& text) : model(ls::parse_material(std::string_view(text))), description(text) {}
};

/// f(i, o) per row, RGB; NaN rows where a direction is NaN/inf or of zero length.
py::array_t<double> eval_batch(const Material& m, const InArray& wi, const InArray& wo) {
    const py::ssize_t n = rows_of(wi, 3, "wi");
    same_rows(n, rows_of(wo, 3, "wo"), "eval");
    auto out = new_array<double>(n, 3);
    const double *pi = wi.data(), *po = wo.data();
    double* pf = out.mutable_data();
    {
        py::gil_scoped_release release;
        for (py::ssize_t k = 0; k < n; ++k) {
            const auto i = unit(vec3_at(pi, k)), o = unit(vec3_at(po, k));
            ls::Rgb<double> f(std::numeric_limits<double>::quiet_NaN());
            if (i && o) f = m.model.eval(*i, *o);
            pf[3 * k] = f.x;
            pf[3 * k + 1] = f.y;
            pf[3 * k + 2] = f.z;
        }
    }
    return out;
}

/// The estimator's options from the keyword arguments, validated once (ValueError otherwise).
ls::CheckedSigmaOptions sigma_options(const std::string& slice, const std::string& measure, double sigma_min,
                                      double sigma_max, const std::array<double, 3>& weights) {
    ls::SigmaOptions o;
    o.slice = slice_of(slice);
    o.measure = measure_of(measure);
    o.sigma_min = sigma_min;
    o.sigma_max = sigma_max;
    o.channel_weights = weights_of(weights);
    const ls::CheckedSigmaOptions c = o.checked();
    if (!c.valid())
        throw ArgumentError(
            "sigma options: expected 0 < sigma_min <= sigma_max < inf and finite channel weights >= 0, not all 0");
    return c;
}

/// local σ per row: (sigma, sigma2_raw, k, ln_k, t, status codes, method name).
py::tuple local_sigma_batch(const Material& m, const InArray& wi, const InArray& wo, const std::string& method_name,
                            const std::string& slice, const std::string& measure, double sigma_min, double sigma_max,
                            const std::array<double, 3>& weights) {
    const py::ssize_t n = rows_of(wi, 3, "wi");
    same_rows(n, rows_of(wo, 3, "wo"), "local_sigma");
    const ls::Method method = method_of(method_name);
    const ls::CheckedSigmaOptions opt = sigma_options(slice, measure, sigma_min, sigma_max, weights);
    auto sigma = new_array<double>(n), raw = new_array<double>(n), k = new_array<double>(n),
         ln_k = new_array<double>(n), t = new_array<double>(n);
    auto status = new_array<std::uint8_t>(n);
    const double *pi = wi.data(), *po = wo.data();
    double *ps = sigma.mutable_data(), *pr = raw.mutable_data(), *pk = k.mutable_data(), *pl = ln_k.mutable_data(),
           *pt = t.mutable_data();
    std::uint8_t* pst = status.mutable_data();
    {
        py::gil_scoped_release release;
        for (py::ssize_t r = 0; r < n; ++r) {
            const ls::LocalSigma s = ls::local_sigma(m.model, vec3_at(pi, r), vec3_at(po, r), method, opt);
            ps[r] = s.sigma;
            pr[r] = s.sigma2_raw;
            pk[r] = s.k;
            pl[r] = s.ln_k;
            pt[r] = s.t;
            pst[r] = static_cast<std::uint8_t>(s.status);
        }
    }
    return py::make_tuple(sigma, raw, k, ln_k, t, status, std::string(ls::to_string(method)));
}

/// The material's global σ: (sigma, ln_k, status code, samples_used).
py::tuple global_sigma_of(const Material& m, const std::string& fit, const std::string& measure, double theta_d,
                          double t_max, int samples, int azimuths, double sigma_min, double sigma_max,
                          const std::array<double, 3>& weights) {
    ls::GlobalFitOptions g;
    g.fit = fit_of(fit);
    g.measure = measure_of(measure);
    g.theta_d = theta_d;
    g.t_max = t_max;
    g.samples = samples;
    g.azimuths = azimuths;
    g.sigma_min = sigma_min;
    g.sigma_max = sigma_max;
    g.channel_weights = weights_of(weights);
    if (!ls::detail::global_fit_options_valid(g))
        throw ArgumentError(
            "global_sigma options: expected 0 <= theta_d < pi/2, 0 < t_max < inf, 2 <= samples <= 1000000, "
            "1 <= azimuths <= 4096, 0 < sigma_min <= sigma_max < inf, channel weights >= 0, not all 0");
    ls::GlobalSigma r;
    {
        py::gil_scoped_release release;
        r = ls::global_sigma(m.model, g);
    }
    return py::make_tuple(r.sigma, r.ln_k, static_cast<std::uint8_t>(r.status), r.samples_used);
}

/// The roughness of the lobe responsible per row; NaN rows where a direction is not a direction.
py::array_t<double> lobe_roughness_batch(const Material& m, const InArray& wi, const InArray& wo, double diffuse,
                                         double table_sigma, const std::array<double, 3>& weights) {
    const py::ssize_t n = rows_of(wi, 3, "wi");
    same_rows(n, rows_of(wo, 3, "wo"), "lobe_roughness");
    if (!(diffuse > 0) || !std::isfinite(diffuse)) throw ArgumentError("diffuse: expected a finite number > 0");
    if (!std::isnan(table_sigma) && !(table_sigma > 0 && std::isfinite(table_sigma)))
        throw ArgumentError("table_sigma: expected a finite number > 0 or None");
    ls::LobeRoughnessOptions opt;
    opt.diffuse = diffuse;
    opt.table_sigma = table_sigma;
    opt.channel_weights = weights_of(weights);
    auto out = new_array<double>(n);
    const double *pi = wi.data(), *po = wo.data();
    double* p = out.mutable_data();
    {
        py::gil_scoped_release release;
        for (py::ssize_t r = 0; r < n; ++r) {
            const auto i = unit(vec3_at(pi, r)), o = unit(vec3_at(po, r));
            p[r] = i && o ? ls::lobe_roughness(m.model, *i, *o, opt) : std::numeric_limits<double>::quiet_NaN();
        }
    }
    return out;
}

ls::hslt::VertexType vertex_type(std::optional<double> eta) {
    if (!eta) return ls::hslt::VertexType::reflect();
    if (!(*eta > 0) || !std::isfinite(*eta) || *eta == 1.0)
        throw ArgumentError(
            "eta: expected a finite relative index > 0 and != 1 for refraction, or None for reflection");
    return ls::hslt::VertexType::refract(*eta);
}

/// Slope-space half vectors per row: (h (M, 2), ok (M,)); h is NaN where ok is false.
py::tuple half_vector_slope_batch(const InArray& wi, const InArray& wo, std::optional<double> eta) {
    const py::ssize_t n = rows_of(wi, 3, "wi");
    same_rows(n, rows_of(wo, 3, "wo"), "half_vector_slope");
    const ls::hslt::VertexType v = vertex_type(eta);
    auto h = new_array<double>(n, 2);
    auto ok = new_array<bool>(n);
    const double *pi = wi.data(), *po = wo.data();
    double* ph = h.mutable_data();
    bool* pok = ok.mutable_data();
    {
        py::gil_scoped_release release;
        for (py::ssize_t r = 0; r < n; ++r) {
            const auto i = unit(vec3_at(pi, r)), o = unit(vec3_at(po, r));
            std::optional<ls::Vec2<double>> s;
            if (i && o) s = ls::hslt::half_vector_slope(*i, *o, v);
            pok[r] = s.has_value();
            ph[2 * r] = s ? s->x : std::numeric_limits<double>::quiet_NaN();
            ph[2 * r + 1] = s ? s->y : std::numeric_limits<double>::quiet_NaN();
        }
    }
    return py::make_tuple(h, ok);
}

/// The inverse map per row: (wo (M, 3), failure codes); wo is NaN where the map failed.
py::tuple outgoing_from_slope_batch(const InArray& wi, const InArray& h, std::optional<double> eta) {
    const py::ssize_t n = rows_of(wi, 3, "wi");
    same_rows(n, rows_of(h, 2, "h"), "outgoing_from_slope");
    const ls::hslt::VertexType v = vertex_type(eta);
    auto wo = new_array<double>(n, 3);
    auto failure = new_array<std::uint8_t>(n);
    const double *pi = wi.data(), *ph = h.data();
    double* po = wo.mutable_data();
    std::uint8_t* pf = failure.mutable_data();
    {
        py::gil_scoped_release release;
        for (py::ssize_t r = 0; r < n; ++r) {
            const auto i = unit(vec3_at(pi, r));
            ls::hslt::InverseResult res;
            res.failure = ls::hslt::InverseFailure::invalid_input;
            if (i) res = ls::hslt::outgoing_from_slope(*i, vec2_at(ph, r), v);
            const double nan = std::numeric_limits<double>::quiet_NaN();
            po[3 * r] = res.ok() ? res.o.x : nan;
            po[3 * r + 1] = res.ok() ? res.o.y : nan;
            po[3 * r + 2] = res.ok() ? res.o.z : nan;
            pf[r] = static_cast<std::uint8_t>(res.failure);
        }
    }
    return py::make_tuple(wo, failure);
}

/// Steps from σ per row: (s, vertex class codes).
py::tuple step_from_sigma_batch(const InArray& sigma, double c, double scale, double s_min, double s_max,
                                double sigma_specular, double sigma_diffuse) {
    const py::ssize_t n = rows_of(sigma, 0, "sigma");
    const bool ok = std::isfinite(c) && c > 0 && std::isfinite(scale) && scale > 0 && std::isfinite(s_min) &&
                    s_min >= 0 && std::isfinite(s_max) && s_max >= s_min && std::isfinite(sigma_specular) &&
                    sigma_specular >= 0 && std::isfinite(sigma_diffuse) && sigma_diffuse > sigma_specular;
    if (!ok)
        throw ArgumentError(
            "step options: expected c > 0, scale > 0, 0 <= s_min <= s_max, 0 <= sigma_specular < sigma_diffuse, "
            "all finite");
    ls::hslt::StepOptions opt;
    opt.c = c;
    opt.scale = scale;
    opt.s_min = s_min;
    opt.s_max = s_max;
    opt.sigma_specular = sigma_specular;
    opt.sigma_diffuse = sigma_diffuse;
    auto s = new_array<double>(n);
    auto kind = new_array<std::uint8_t>(n);
    const double* p = sigma.data();
    double* ps = s.mutable_data();
    std::uint8_t* pk = kind.mutable_data();
    {
        py::gil_scoped_release release;
        for (py::ssize_t r = 0; r < n; ++r) {
            const ls::hslt::VertexStep v = ls::hslt::step_from_sigma(p[r], opt);
            ps[r] = v.s;
            pk[r] = static_cast<std::uint8_t>(v.kind);
        }
    }
    return py::make_tuple(s, kind);
}

/// ln q(to | from; s) per row (isotropic Gaussian step s in slope space).
py::array_t<double> log_proposal_density_batch(const InArray& to, const InArray& from, const InArray& s) {
    const py::ssize_t n = rows_of(to, 2, "to");
    same_rows(n, rows_of(from, 2, "frm"), "log_proposal_density");
    same_rows(n, rows_of(s, 0, "s"), "log_proposal_density");
    auto out = new_array<double>(n);
    const double *pt = to.data(), *pf = from.data(), *ps = s.data();
    double* p = out.mutable_data();
    {
        py::gil_scoped_release release;
        for (py::ssize_t r = 0; r < n; ++r)
            p[r] = ls::hslt::log_proposal_density(vec2_at(pt, r), vec2_at(pf, r), ps[r]);
    }
    return out;
}

/// ln[T(y → x)/T(x → y)] per row for moves x → y with steps s_x (forward) and s_y (reverse).
py::array_t<double> log_proposal_ratio_batch(const InArray& hx, const InArray& hy, const InArray& sx,
                                             const InArray& sy) {
    const py::ssize_t n = rows_of(hx, 2, "h_x");
    same_rows(n, rows_of(hy, 2, "h_y"), "log_proposal_ratio");
    same_rows(n, rows_of(sx, 0, "s_x"), "log_proposal_ratio");
    same_rows(n, rows_of(sy, 0, "s_y"), "log_proposal_ratio");
    auto out = new_array<double>(n);
    const double *px = hx.data(), *py_ = hy.data(), *psx = sx.data(), *psy = sy.data();
    double* p = out.mutable_data();
    {
        py::gil_scoped_release release;
        for (py::ssize_t r = 0; r < n; ++r)
            p[r] = ls::hslt::log_proposal_ratio(vec2_at(px, r), vec2_at(py_, r), psx[r], psy[r]);
    }
    return out;
}

// The names of the HSLT enumerations, in their C++ order (the static_asserts hold the order).
static_assert(static_cast<int>(ls::hslt::VertexClass::specular) == 0 &&
              static_cast<int>(ls::hslt::VertexClass::glossy) == 1 &&
              static_cast<int>(ls::hslt::VertexClass::diffuse) == 2);
static_assert(static_cast<int>(ls::hslt::InverseFailure::none) == 0 &&
              static_cast<int>(ls::hslt::InverseFailure::invalid_input) == 1 &&
              static_cast<int>(ls::hslt::InverseFailure::back_facing) == 2 &&
              static_cast<int>(ls::hslt::InverseFailure::total_internal_reflection) == 3 &&
              static_cast<int>(ls::hslt::InverseFailure::wrong_side) == 4);

py::list status_names() {
    py::list l;
    for (int s = 0; s <= static_cast<int>(ls::Status::not_concave); ++s)
        l.append(py::str(std::string(ls::to_string(static_cast<ls::Status>(s)))));
    return l;
}

}  // namespace

PYBIND11_MODULE(_core, m) {
    m.doc() = "localsigma's compiled core; use the package `localsigma` (docs/python.md)";
    py::register_exception<ls::MaterialError>(m, "MaterialError", PyExc_ValueError);
    py::register_exception<ls::MerlError>(m, "MerlError", PyExc_ValueError);
    py::register_exception<ArgumentError>(m, "ArgumentError", PyExc_ValueError);

    py::class_<Material>(m, "Material")
        .def(py::init<const std::string&>(), py::arg("text"))
        .def_readonly("description", &Material::description)
        .def("transmits", [](const Material& mat) { return mat.model.transmission_eta() > 0; });
    m.def("eval", &eval_batch);
    m.def("local_sigma", &local_sigma_batch);
    m.def("global_sigma", &global_sigma_of);
    m.def("lobe_roughness", &lobe_roughness_batch);
    m.def("half_vector_slope", &half_vector_slope_batch);
    m.def("outgoing_from_slope", &outgoing_from_slope_batch);
    m.def("step_from_sigma", &step_from_sigma_batch);
    m.def("log_proposal_density", &log_proposal_density_batch);
    m.def("log_proposal_ratio", &log_proposal_ratio_batch);
    m.def("status_names", &status_names);
    m.attr("vertex_class_names") = py::make_tuple("specular", "glossy", "diffuse");
    m.attr("inverse_failure_names") =
        py::make_tuple("none", "invalid_input", "back_facing", "total_internal_reflection", "wrong_side");
    m.attr("default_step_c") = ls::hslt::StepOptions{}.c;
    m.attr("default_s_min") = ls::hslt::StepOptions{}.s_min;
    m.attr("default_s_max") = ls::hslt::StepOptions{}.s_max;
    m.attr("default_sigma_specular") = ls::hslt::StepOptions{}.sigma_specular;
    m.attr("default_sigma_diffuse") = ls::hslt::StepOptions{}.sigma_diffuse;
    m.attr("luminance") = std::array<double, 3>{ls::kLuminanceR, ls::kLuminanceG, ls::kLuminanceB};
}
