// localsigma-imgcompare: error metrics of a test EXR against a reference EXR
// (mean CIE76 ΔE of the displayed images, RMSE, relMSE), an optional ΔE
// false-colour PNG, and EXR → PNG conversion. See docs/renderer_images.md.
#include "image.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace {

constexpr const char* kHelp = R"(localsigma-imgcompare: compare a rendered image with a reference.

Usage:
  localsigma-imgcompare TEST.exr REF.exr [--exposure EV] [--epsilon E]
                        [--delta-e-png FILE.png] [--delta-e-max D] [--json]
  localsigma-imgcompare --to-png IN.exr OUT.png [--exposure EV]
  localsigma-imgcompare --help

Compare mode prints, for TEST against REF (same size, RGB float EXRs):
  mean_delta_e  mean CIE76 Delta E over pixels of the *displayed* images: each
                image scaled by 2^EV and clamped to [0,1] (what the PNG shows),
                then linear sRGB -> XYZ (IEC 61966-2-1 matrix, D65) -> CIELAB
                (white = XYZ of sRGB white), Delta E = Euclidean distance in Lab.
  rmse          sqrt(mean over pixels and channels of (t - r)^2), linear values
                (no exposure, no clamp).
  relmse        mean over pixels and channels of (t - r)^2 / (r^2 + E), linear
                values (relative MSE, Rousselle et al. 2011).
  pixels        number of pixels of each image.
  nonfinite     pixels with a NaN/inf channel in TEST or REF; they are left out
                of the three means (which are nan/null if no pixel is left).
Text output is one "key: value" line each; --json prints one JSON object with
the keys mean_delta_e, rmse, relmse, pixels, nonfinite instead.

Options:
  --exposure EV        exposure in stops for Delta E and PNGs (finite; default 0)
  --epsilon E          relMSE epsilon (finite, > 0; default 0.01)
  --delta-e-png FILE   also write a false-colour PNG of the per-pixel Delta E
                       (ramp dark purple -> red -> orange -> pale yellow from 0 to
                       the maximum; magenta = non-finite pixel)
  --delta-e-max D      Delta E at the top of the ramp (finite, > 0; default 10)
  --json               print a JSON object instead of text lines
  --to-png             conversion mode: write IN.exr as an 8-bit sRGB PNG after
                       exposure and clamp; non-finite pixels become magenta and
                       are counted on stderr
  --help               print this help and exit
Options also accept the form --option=value.

Exit codes:
  0  success
  1  an output file (PNG) could not be written
  2  bad arguments, unreadable or invalid input files, or a size mismatch
)";

struct UsageError {
    std::string message;
};

double parse_number(const std::string& flag, const std::string& text, bool positive) {
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v) || (positive && !(v > 0)))
        throw UsageError{flag + ": expected a finite number" + (positive ? std::string(" > 0") : std::string()) +
                         ", got \"" + text + "\""};
    return v;
}

std::string json_number(double v) {
    if (!std::isfinite(v)) return "null";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.10g", v);
    return buf;
}

struct Args {
    bool help = false, json = false, to_png = false;
    std::optional<double> exposure, epsilon, delta_e_max;
    std::optional<std::string> delta_e_png;
    std::vector<std::string> positional;
};

Args parse(int argc, char** argv) {
    Args a;
    for (int i = 1; i < argc; ++i) {
        std::string arg = argv[i];
        if (arg.size() < 2 || arg.compare(0, 2, "--") != 0 || arg == "--") {
            if (arg == "--") throw UsageError{"unexpected argument \"--\""};
            a.positional.push_back(arg);
            continue;
        }
        std::optional<std::string> inline_value;
        if (const auto eq = arg.find('='); eq != std::string::npos) {
            inline_value = arg.substr(eq + 1);
            arg.resize(eq);
        }
        auto flag_only = [&](bool& dst) {
            if (inline_value) throw UsageError{arg + " takes no value"};
            if (dst) throw UsageError{arg + " given more than once"};
            dst = true;
        };
        auto value = [&]() -> std::string {
            if (inline_value) return *inline_value;
            if (i + 1 >= argc) throw UsageError{arg + " needs a value"};
            return argv[++i];
        };
        auto once = [&](const auto& opt) {
            if (opt) throw UsageError{arg + " given more than once"};
        };
        if (arg == "--help") {
            flag_only(a.help);
        } else if (arg == "--json") {
            flag_only(a.json);
        } else if (arg == "--to-png") {
            flag_only(a.to_png);
        } else if (arg == "--exposure") {
            once(a.exposure);
            a.exposure = parse_number(arg, value(), false);
        } else if (arg == "--epsilon") {
            once(a.epsilon);
            a.epsilon = parse_number(arg, value(), true);
        } else if (arg == "--delta-e-max") {
            once(a.delta_e_max);
            a.delta_e_max = parse_number(arg, value(), true);
        } else if (arg == "--delta-e-png") {
            once(a.delta_e_png);
            a.delta_e_png = value();
            if (a.delta_e_png->empty()) throw UsageError{"--delta-e-png: empty file name"};
        } else {
            throw UsageError{"unknown option \"" + arg + "\" (see --help)"};
        }
    }
    if (a.help) return a;
    if (a.positional.size() != 2)
        throw UsageError{std::string(a.to_png ? "--to-png needs IN.exr OUT.png" : "expected TEST.exr REF.exr") +
                         ", got " + std::to_string(a.positional.size()) + " file argument(s) (see --help)"};
    if (a.to_png && (a.json || a.epsilon || a.delta_e_max || a.delta_e_png))
        throw UsageError{"--to-png accepts only --exposure"};
    if (a.delta_e_max && !a.delta_e_png) throw UsageError{"--delta-e-max needs --delta-e-png"};
    return a;
}

int to_png(const Args& a) {
    lsr::Image image;
    try {
        image = lsr::read_exr(a.positional[0]);
    } catch (const lsr::ImageError& e) {
        std::fprintf(stderr, "localsigma-imgcompare: %s\n", e.what());
        return 2;
    }
    try {
        const std::size_t bad = lsr::write_png(a.positional[1], image, lsr::ToneMap{a.exposure.value_or(0.0)});
        if (bad > 0) std::fprintf(stderr, "localsigma-imgcompare: %zu non-finite pixel(s) written as magenta\n", bad);
    } catch (const lsr::ImageError& e) {
        std::fprintf(stderr, "localsigma-imgcompare: %s\n", e.what());
        return 1;
    }
    return 0;
}

int compare(const Args& a) {
    lsr::CompareOptions opt;
    opt.exposure_ev = a.exposure.value_or(0.0);
    opt.relmse_epsilon = a.epsilon.value_or(1e-2);
    lsr::Image test, ref;
    lsr::ImageErrors err;
    try {
        test = lsr::read_exr(a.positional[0]);
        ref = lsr::read_exr(a.positional[1]);
        err = lsr::compare(test, ref, opt);
    } catch (const lsr::ImageError& e) {
        std::fprintf(stderr, "localsigma-imgcompare: %s\n", e.what());
        return 2;
    }
    if (a.delta_e_png) {
        try {
            const lsr::Image fc = lsr::delta_e_false_colour(test, ref, opt, a.delta_e_max.value_or(10.0));
            (void)lsr::write_png(*a.delta_e_png, fc, lsr::ToneMap{0.0});
        } catch (const lsr::ImageError& e) {
            std::fprintf(stderr, "localsigma-imgcompare: %s\n", e.what());
            return 1;
        }
    }
    if (a.json) {
        std::printf("{\"mean_delta_e\":%s,\"rmse\":%s,\"relmse\":%s,\"pixels\":%zu,\"nonfinite\":%zu}\n",
                    json_number(err.mean_delta_e).c_str(), json_number(err.rmse).c_str(),
                    json_number(err.relmse).c_str(), err.pixels, err.nonfinite);
    } else {
        std::printf("mean_delta_e: %.10g\nrmse: %.10g\nrelmse: %.10g\npixels: %zu\nnonfinite: %zu\n", err.mean_delta_e,
                    err.rmse, err.relmse, err.pixels, err.nonfinite);
    }
    if (err.nonfinite > 0)
        std::fprintf(stderr, "localsigma-imgcompare: warning: %zu pixel(s) with NaN/inf left out\n", err.nonfinite);
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    try {
        const Args a = parse(argc, argv);
        if (a.help) {
            std::fputs(kHelp, stdout);
            return 0;
        }
        return a.to_png ? to_png(a) : compare(a);
    } catch (const UsageError& e) {
        std::fprintf(stderr, "localsigma-imgcompare: %s\n", e.message.c_str());
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "localsigma-imgcompare: %s\n", e.what());
        return 2;
    }
}
