// localsigma-render — the example renderer's command line (docs/renderer.md).
#include "hslt_move.hpp"
#include "image.hpp"
#include "integrator.hpp"
#include "scene.hpp"

#include <nlohmann/json.hpp>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>

namespace {

std::atomic<bool> g_interrupt{false};

extern "C" void on_sigint(int) {
    g_interrupt.store(true);
    std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends the program at once
}

const char* kHelp = R"(localsigma-render — path tracer and Metropolis light transport with local-σ
half-vector perturbations (docs/renderer.md).

Usage: localsigma-render [options]

Scene
  --scene NAME|FILE       built-in scene (ring, coated, ctd, null) or a JSON scene file [ring]
  --width W, --height H   override the camera's resolution (pixels)
  --max-depth N           maximum number of scattering vertices [the scene's max_depth]
  --indirect-only         count only paths with at least two scattering vertices
  --write-scene FILE      write the scene's JSON text (built-in scenes) to FILE and exit
Integrator
  --integrator pt|mlt     path tracer with NEE + MIS (reference) or MLT [pt]
  --spp N                 pt: samples per pixel [16; unlimited when only --time is given]
  --mpp N                 mlt: mutations per pixel, all chains together [64; unlimited when only
                          --time is given]
  --time SECONDS          stop after this wall time (including set-up); 0 = no limit [0]
  --threads N             worker threads; mlt runs one chain per thread [hardware threads]
  --seed N                random seed; results are deterministic per seed and thread count
                          when no time limit stops the run [1]
MLT (--integrator mlt)
  --sigma local|global    half-vector step from local σ per vertex or one global σ per
                          material [local]
  --small-step hslt|retrace   small step: the HSLT manifold move (every inner half vector
                          perturbed, endpoints held, Newton walk) or the retrace move with the
                          caustic move [retrace]
  --hslt-footprint F      hslt: image-space budget of a step, F·max(W, H) pixels [0.02]
  --hslt-iterations N     hslt: Newton iterations per walk [50]
  --large-step P          probability of an independent (large) step [0.3]
  --bootstrap N           independent samples for the normalisation and chain seeds [100000]
  --pixel-step F          film-point step: std. deviation F·max(W, H) pixels [0.01]
  --caustic-prob P        probability that a small step is the light-side (caustic) move
                          when the path ends in diffuse–glossy…–light; 0 = eye side only [0.5]
  --step-scale C          multiplier of the half-vector step s = C·√(2/π)·σ [1]
  --s-min S, --s-max S    clamps of the step [1e-8, 1.7]
  --slice incident|difference   σ slice [incident]
  --measure slope|bsdf    σ measure [slope]
  --sigma-method analytic|dual|fd   σ estimator [analytic]
  --drop-proposal-ratio   TESTS ONLY: leave out T(y→x)/T(x→y); the result is biased
Output
  --out PREFIX            write PREFIX.exr (linear) and PREFIX.png (sRGB) [render]
  --exposure EV           exposure of the PNG [0]
  --stats FILE            write run statistics as JSON
  --no-progress           no progress bar (it is shown only when stderr is a terminal)
  --help                  this text

Ctrl-C stops the render and writes what it has (a second Ctrl-C exits at once).
Exit status: 0 success, 2 bad arguments or scene, 1 other errors.
)";

struct UsageError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

double parse_number(const std::string& flag, const std::string& v, double lo, double hi) {
    std::size_t pos = 0;
    double x = 0;
    try {
        x = std::stod(v, &pos);
    } catch (...) {
        pos = 0;
    }
    if (pos != v.size() || !std::isfinite(x) || x < lo || x > hi) {
        std::ostringstream s;
        s << flag << ": expected a number in [" << lo << ", " << hi << "], got \"" << v << "\"";
        throw UsageError(s.str());
    }
    return x;
}

}  // namespace

int main(int argc, char** argv) {
    lsr::RenderOptions opt;
    std::string scene_name = "ring", out = "render", stats_file, write_scene;
    double exposure = 0;
    int width = 0, height = 0;
    bool count_given = false;  // --spp or --mpp on the command line
    try {
        for (int a = 1; a < argc; ++a) {
            const std::string f = argv[a];
            auto value = [&]() -> std::string {
                if (a + 1 >= argc) throw UsageError(f + ": missing value");
                return argv[++a];
            };
            auto choice = [&](std::initializer_list<const char*> allowed) {
                const std::string v = value();
                for (const char* c : allowed)
                    if (v == c) return v;
                std::string list;
                for (const char* c : allowed) list += (list.empty() ? "" : ", ") + std::string(c);
                throw UsageError(f + ": expected one of " + list + ", got \"" + v + "\"");
            };
            if (f == "--help" || f == "-h") {
                std::cout << kHelp;
                return 0;
            } else if (f == "--scene")
                scene_name = value();
            else if (f == "--width")
                width = int(parse_number(f, value(), 1, 16384));
            else if (f == "--height")
                height = int(parse_number(f, value(), 1, 16384));
            else if (f == "--max-depth")
                opt.max_depth = int(parse_number(f, value(), 1, 64));
            else if (f == "--indirect-only")
                opt.indirect_only = true;
            else if (f == "--write-scene")
                write_scene = value();
            else if (f == "--integrator")
                opt.integrator = choice({"pt", "mlt"});
            else if (f == "--spp")
                opt.spp = parse_number(f, value(), 1, 1e9), count_given = true;
            else if (f == "--mpp")
                opt.mutations_per_pixel = parse_number(f, value(), 1e-6, 1e9), count_given = true;
            else if (f == "--time")
                opt.time_budget = parse_number(f, value(), 0, 1e7);
            else if (f == "--threads")
                opt.threads = int(parse_number(f, value(), 1, 1024));
            else if (f == "--seed")
                opt.seed = std::uint64_t(parse_number(f, value(), 0, 9e15));
            else if (f == "--sigma")
                opt.sigma = choice({"local", "global"}) == "local" ? lsr::SigmaSource::local : lsr::SigmaSource::global;
            else if (f == "--small-step")
                opt.small_step = choice({"hslt", "retrace"}) == "hslt" ? lsr::SmallStep::hslt : lsr::SmallStep::retrace;
            else if (f == "--hslt-footprint")
                opt.hslt.footprint = parse_number(f, value(), 1e-6, 10);
            else if (f == "--hslt-iterations")
                opt.hslt.max_iterations = int(parse_number(f, value(), 1, 1000));
            else if (f == "--large-step")
                opt.large_step_prob = parse_number(f, value(), 0, 1);
            else if (f == "--bootstrap")
                opt.bootstrap = std::size_t(parse_number(f, value(), 1, 1e9));
            else if (f == "--pixel-step")
                opt.pixel_step = parse_number(f, value(), 1e-6, 1);
            else if (f == "--caustic-prob")
                opt.caustic_prob = parse_number(f, value(), 0, 1);
            else if (f == "--step-scale")
                opt.step.scale = parse_number(f, value(), 1e-6, 1e6);
            else if (f == "--s-min")
                opt.step.s_min = parse_number(f, value(), 1e-12, 10);
            else if (f == "--s-max")
                opt.step.s_max = parse_number(f, value(), 1e-12, 10);
            else if (f == "--slice")
                opt.sigma_options.slice = choice({"incident", "difference"}) == "incident"
                                              ? localsigma::Slice::incident
                                              : localsigma::Slice::difference;
            else if (f == "--measure")
                opt.sigma_options.measure =
                    choice({"slope", "bsdf"}) == "slope" ? localsigma::Measure::slope : localsigma::Measure::bsdf;
            else if (f == "--sigma-method") {
                const std::string m = choice({"analytic", "dual", "fd"});
                opt.sigma_method = m == "analytic" ? localsigma::Method::analytic
                                   : m == "dual"   ? localsigma::Method::dual
                                                   : localsigma::Method::finite_difference;
            } else if (f == "--drop-proposal-ratio")
                opt.drop_proposal_ratio = true;
            else if (f == "--out")
                out = value();
            else if (f == "--exposure")
                exposure = parse_number(f, value(), -64, 64);
            else if (f == "--stats")
                stats_file = value();
            else if (f == "--no-progress")
                opt.progress = false;
            else
                throw UsageError("unknown option \"" + f + "\" (see --help)");
        }
        if (opt.step.s_min > opt.step.s_max) throw UsageError("--s-min must not exceed --s-max");
        // --time without --spp/--mpp: the time budget alone ends the run
        if (opt.time_budget > 0 && !count_given) opt.spp = opt.mutations_per_pixel = 1e9;
    } catch (const UsageError& e) {
        std::cerr << "localsigma-render: " << e.what() << "\n";
        return 2;
    }

    lsr::Scene scene;
    try {
        if (!write_scene.empty()) {
            std::ofstream o(write_scene);
            o << lsr::builtin_scene_json(scene_name) << "\n";
            if (!o) throw lsr::SceneError(write_scene + ": cannot write");
            return 0;
        }
        scene = lsr::load_scene(scene_name);
    } catch (const std::exception& e) {
        std::cerr << "localsigma-render: scene error: " << e.what() << "\n";
        return 2;
    }
    if (width > 0 || height > 0) {
        if (width > 0) scene.camera.width = width;
        if (height > 0) scene.camera.height = height;
        scene.camera.finalize();
    }

    std::signal(SIGINT, on_sigint);
    opt.interrupt = &g_interrupt;
    try {
        lsr::RenderStats stats;
        const lsr::Image img =
            opt.integrator == "pt" ? lsr::render_pt(scene, opt, stats) : lsr::render_mlt(scene, opt, stats);
        lsr::write_exr(out + ".exr", img);
        const std::size_t bad = lsr::write_png(out + ".png", img, lsr::ToneMap{exposure});
        const int threads = opt.threads > 0 ? opt.threads : int(std::max(1u, std::thread::hardware_concurrency()));
        nlohmann::json js;
        js["scene"] = scene.name;
        js["integrator"] = opt.integrator;
        js["sigma"] = opt.sigma == lsr::SigmaSource::local ? "local" : "global";
        js["seed"] = opt.seed;
        js["threads"] = threads;
        js["width"] = scene.camera.width;
        js["height"] = scene.camera.height;
        js["indirect_only"] = opt.indirect_only;
        js["seconds"] = stats.seconds;
        js["interrupted"] = stats.interrupted;
        js["nonfinite_pixels"] = bad;
        if (opt.integrator == "pt") {
            js["paths"] = stats.samples;
            js["paths_per_second_per_thread"] = stats.samples / std::max(1e-9, stats.seconds) / threads;
        } else {
            const double mut_s = std::max(1e-9, stats.seconds - stats.bootstrap_seconds);
            js["mutations"] = stats.samples;
            js["mutations_per_second_per_thread"] = stats.samples / mut_s / threads;
            js["bootstrap_seconds"] = stats.bootstrap_seconds;
            js["normalisation"] = stats.normalisation;
            js["large_steps"] = stats.large_steps;
            js["large_accepted"] = stats.large_accepted;
            js["small_steps"] = stats.small_steps;
            js["small_accepted"] = stats.small_accepted;
            js["small_invalid"] = stats.small_invalid;
            js["caustic_steps"] = stats.caustic_steps;
            js["caustic_accepted"] = stats.caustic_accepted;
            js["caustic_acceptance"] =
                double(stats.caustic_accepted) / std::max<double>(1, double(stats.caustic_steps));
            const double acc = double(stats.large_accepted + stats.small_accepted) / std::max(1.0, stats.samples);
            js["acceptance"] = acc;
            js["small_acceptance"] = double(stats.small_accepted) / std::max<double>(1, double(stats.small_steps));
            js["perturbed_vertices_per_small_step"] =
                double(stats.perturbed_vertices) / std::max<double>(1, double(stats.small_steps));
            if (opt.small_step == lsr::SmallStep::hslt) js["hslt"] = lsr::hslt_stats_json(stats.hslt);
            js["small_step"] = opt.small_step == lsr::SmallStep::hslt ? "hslt" : "retrace";
            nlohmann::json mats = nlohmann::json::array();
            for (std::size_t m = 0; m < scene.materials.size(); ++m) {
                const auto& mat = scene.materials[m];
                nlohmann::json jm{{"name", mat.name},
                                  {"vertex", mat.kind == lsr::VertexKind::glossy ? "glossy" : "diffuse"},
                                  {"global_sigma", mat.global_sigma},
                                  {"global_sigma_source", mat.global_sigma_source}};
                if (m < stats.sigma.size() && stats.sigma[m].count > 0) {
                    const auto& ss = stats.sigma[m];
                    jm["local_sigma_count"] = ss.count;
                    jm["local_sigma_p10"] = ss.quantile(0.1);
                    jm["local_sigma_p50"] = ss.quantile(0.5);
                    jm["local_sigma_p90"] = ss.quantile(0.9);
                }
                mats.push_back(jm);
            }
            js["materials"] = mats;
        }
        if (!stats_file.empty()) {
            std::ofstream o(stats_file);
            o << js.dump(2) << "\n";
            if (!o) throw std::runtime_error(stats_file + ": cannot write the statistics");
        }
        std::cerr << "localsigma-render: " << opt.integrator << " " << scene.name << " " << scene.camera.width << "x"
                  << scene.camera.height << ": " << stats.samples << (opt.integrator == "pt" ? " paths" : " mutations")
                  << " in " << stats.seconds << " s" << (stats.interrupted ? " (interrupted)" : "") << "; wrote " << out
                  << ".exr, " << out << ".png\n";
        if (bad > 0) std::cerr << "localsigma-render: warning: " << bad << " non-finite pixels (magenta in the PNG)\n";
    } catch (const std::exception& e) {
        std::cerr << "localsigma-render: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
