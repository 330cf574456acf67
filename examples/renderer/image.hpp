// lsr (localsigma renderer) image layer: a linear RGB float image, OpenEXR
// input/output, tone-mapped 8-bit sRGB PNG output, image comparison (mean
// CIE76 ΔE on the displayed image, RMSE, relMSE), a ΔE false-colour image and a
// text progress bar. Definitions and sources: docs/renderer_images.md.
//
// Errors of the image layer are reported by throwing lsr::ImageError; nothing
// here calls exit() or aborts on bad input.
#pragma once

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace lsr {

/// Every failure of the image layer (I/O, format, size mismatch, bad argument).
class ImageError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Largest image the layer creates or reads: 2^28 pixels (3 GiB of RGB floats).
inline constexpr std::int64_t kMaxPixels = std::int64_t{1} << 28;

/// Linear, scene-referred RGB radiance (sRGB/Rec. 709 primaries), 3 floats per
/// pixel, row-major, top row first: pixel (x, y) is rgb[3 * (y * width + x) + c].
struct Image {
    int width = 0, height = 0;
    std::vector<float> rgb;

    Image() = default;
    /// A w × h image filled with zeros. Throws ImageError if w or h is negative
    /// or w·h exceeds kMaxPixels.
    Image(int w, int h);

    [[nodiscard]] std::size_t pixel_count() const noexcept {
        return static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
    }
    [[nodiscard]] bool empty() const noexcept { return width == 0 || height == 0; }
    /// True iff the dimensions are non-negative and rgb.size() == 3·w·h.
    [[nodiscard]] bool consistent() const noexcept;
    /// Throws ImageError (naming `what`) unless consistent().
    void check(const char* what = "image") const;

    /// The three channels of pixel (x, y). Throws std::out_of_range outside the image.
    [[nodiscard]] std::span<float, 3> at(int x, int y);
    [[nodiscard]] std::span<const float, 3> at(int x, int y) const;
    /// One channel c ∈ {0, 1, 2} of pixel (x, y); throws std::out_of_range.
    [[nodiscard]] float& at(int x, int y, int c);
    [[nodiscard]] float at(int x, int y, int c) const;
    void set(int x, int y, float r, float g, float b);
};

// ---------------------------------------------------------------------------
// OpenEXR
// ---------------------------------------------------------------------------

/// Writes a single-part scanline EXR with FLOAT channels R, G, B (ZIP
/// compression, lossless: the float bits round-trip exactly). Throws ImageError
/// on an inconsistent or empty image or when the file cannot be written.
void write_exr(const std::string& path, const Image& image);

/// Reads the data window of a single-part, flat (not deep) scanline or tiled
/// EXR. Channels R, G, B must exist (HALF, FLOAT or UINT; converted to float)
/// with sampling 1; other channels are ignored. The header is validated by a
/// bounded pre-scan before OpenEXR allocates anything (≤ kMaxPixels, offset
/// table no larger than the file). Throws ImageError with a message naming the
/// file for every failure: missing/unreadable file, not an EXR, multi-part or
/// deep, missing channels, absurd dimensions, truncated or corrupt data.
[[nodiscard]] Image read_exr(const std::string& path);

// ---------------------------------------------------------------------------
// Display: exposure, clamp, sRGB encoding
// ---------------------------------------------------------------------------

struct ToneMap {
    double exposure_ev = 0;  ///< displayed = clamp(linear · 2^exposure_ev, 0, 1)
};

/// sRGB OETF of IEC 61966-2-1 on v ∈ [0, 1]: 12.92·v for v ≤ 0.0031308,
/// else 1.055·v^(1/2.4) − 0.055.
[[nodiscard]] double srgb_encode(double v) noexcept;
/// Its inverse (the sRGB EOTF): c/12.92 for c ≤ 0.04045, else ((c + 0.055)/1.055)^2.4.
[[nodiscard]] inline double srgb_decode(double c) noexcept {
    return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}
/// clamp(linear · 2^ev, 0, 1), the value shown on screen in linear light. NaN → 0.
[[nodiscard]] double display_linear(double linear, double exposure_ev) noexcept;
/// The 8-bit PNG code of a linear value: round(255 · srgb_encode(display_linear(v, ev))).
[[nodiscard]] std::uint8_t to_srgb8(double linear, double exposure_ev) noexcept;

/// Writes an 8-bit RGB sRGB PNG (libpng): each channel through to_srgb8. A
/// pixel with any NaN or ±inf channel is written magenta (255, 0, 255).
/// Returns the number of such pixels. Throws ImageError on an inconsistent or
/// empty image, a non-finite exposure, or when the file cannot be written.
std::size_t write_png(const std::string& path, const Image& image, const ToneMap& tone_map);

// ---------------------------------------------------------------------------
// Colour science: linear sRGB → XYZ (D65) → CIELAB, CIE76 ΔE
// ---------------------------------------------------------------------------

struct Lab {
    double L = 0, a = 0, b = 0;
};
struct Xyz {
    double X = 0, Y = 0, Z = 0;
};

/// Linear sRGB → CIE XYZ with the IEC 61966-2-1 matrix (D65, Y of white = 1).
[[nodiscard]] Xyz linear_srgb_to_xyz(double r, double g, double b) noexcept;
/// CIE XYZ → CIELAB (CIE 15:2004) relative to the sRGB white
/// (Xn, Yn, Zn) = (0.9505, 1, 1.0890), the XYZ of linear sRGB (1, 1, 1).
[[nodiscard]] Lab xyz_to_lab(const Xyz& xyz) noexcept;
[[nodiscard]] Lab linear_srgb_to_lab(double r, double g, double b) noexcept;
/// CIE76 colour difference: the Euclidean distance in CIELAB.
[[nodiscard]] double delta_e76(const Lab& p, const Lab& q) noexcept;

// ---------------------------------------------------------------------------
// Image comparison
// ---------------------------------------------------------------------------

struct CompareOptions {
    double exposure_ev = 0;        ///< exposure of the displayed images ΔE is computed on
    double relmse_epsilon = 1e-2;  ///< ε in (t − r)² / (r² + ε)
};

struct ImageErrors {
    double mean_delta_e = 0;    ///< mean CIE76 ΔE of the displayed (exposed, clamped) images
    double rmse = 0;            ///< sqrt(mean over pixels, channels of (t − r)²), linear values
    double relmse = 0;          ///< mean over pixels, channels of (t − r)² / (r² + ε), linear values
    std::size_t pixels = 0;     ///< pixels in each image
    std::size_t nonfinite = 0;  ///< pixels skipped: a NaN/inf channel in test or ref
};

/// Compares `test` against `ref`. Pixels with a non-finite channel in either
/// image are counted in `nonfinite` and left out of all three means (the means
/// are NaN if no pixel is left). Throws ImageError if the sizes differ, an image
/// is empty or inconsistent, or the options are not finite (ε must be > 0).
[[nodiscard]] ImageErrors compare(const Image& test, const Image& ref, const CompareOptions& options);

/// The false-colour ramp of delta_e_false_colour at s ∈ [0, 1] (clamped; NaN → 0),
/// as 8-bit sRGB codes before decoding; see docs/renderer_images.md.
struct Srgb8 {
    std::uint8_t r = 0, g = 0, b = 0;
};
[[nodiscard]] Srgb8 false_colour_ramp(double s) noexcept;

/// Per-pixel ΔE (as in compare) mapped through false_colour_ramp(ΔE / max_delta_e),
/// stored as linear values (srgb_decode of the ramp's codes), so write_png at
/// exposure 0 shows the ramp's colours exactly. Pixels with a non-finite channel
/// in either image are magenta (linear (1, 0, 1)). Throws ImageError like
/// compare, and if max_delta_e is not finite and > 0.
[[nodiscard]] Image delta_e_false_colour(const Image& test, const Image& ref, const CompareOptions& options,
                                         double max_delta_e);

// ---------------------------------------------------------------------------
// Progress bar
// ---------------------------------------------------------------------------

/// A one-line text progress bar ("label [#####.....]  42.0%  elapsed 1:03  ETA 1:27"),
/// redrawn in place with '\r'.
///
/// Output happens only if `enabled` and (`force` or the stream is a terminal,
/// isatty); so by default nothing is printed when stderr is redirected to a file
/// or pipe. Redraws are rate-limited to at most one per 100 ms (≤ 10 per second).
/// update() and add() may be called concurrently from any number of threads
/// (the count is an atomic; one thread at a time draws, the others skip).
/// finish() draws the final state once and ends the line; the destructor calls it.
class Progress {
public:
    Progress(std::string label, double total, bool enabled, bool force = false, std::FILE* out = stderr);
    ~Progress();
    Progress(const Progress&) = delete;
    Progress& operator=(const Progress&) = delete;

    /// Sets the amount done (absolute; the largest value seen wins, so
    /// out-of-order calls from several threads never move the bar backwards).
    void update(double done);
    /// Adds `delta` to the amount done.
    void add(double delta);
    void finish();

    [[nodiscard]] bool active() const noexcept { return active_; }
    [[nodiscard]] double done() const noexcept { return done_.load(std::memory_order_relaxed); }

    /// The text of one redraw (without '\r'), for given amounts and seconds; exposed for tests.
    [[nodiscard]] static std::string format_line(const std::string& label, double done, double total, double elapsed_s);

private:
    void maybe_draw();
    void draw(bool final_line);

    std::string label_;
    double total_;
    bool active_;
    std::FILE* out_;
    std::chrono::steady_clock::time_point start_;
    std::atomic<double> done_{0.0};
    std::atomic<std::int64_t> last_draw_ns_;
    std::atomic<bool> finished_{false};
    std::mutex draw_mutex_;
};

}  // namespace lsr
