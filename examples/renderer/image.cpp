// lsr image layer; see image.hpp and docs/renderer_images.md.
#include "image.hpp"

#include <ImathBox.h>
#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <png.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <exception>
#include <fstream>
#include <limits>
#include <sstream>

namespace lsr {

namespace {

[[noreturn]] void fail(const std::string& message) { throw ImageError(message); }

std::string quoted(const std::string& path) { return "\"" + path + "\""; }

bool finite3(const float* p) noexcept { return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]); }

}  // namespace

// ===========================================================================
// Image
// ===========================================================================

Image::Image(int w, int h) {
    if (w < 0 || h < 0) fail("Image: negative size " + std::to_string(w) + " x " + std::to_string(h));
    if (static_cast<std::int64_t>(w) * h > kMaxPixels)
        fail("Image: " + std::to_string(w) + " x " + std::to_string(h) + " exceeds the limit of 2^28 pixels");
    width = w;
    height = h;
    rgb.assign(3 * pixel_count(), 0.0f);
}

bool Image::consistent() const noexcept {
    return width >= 0 && height >= 0 && static_cast<std::int64_t>(width) * height <= kMaxPixels &&
           rgb.size() == 3 * pixel_count();
}

void Image::check(const char* what) const {
    if (!consistent())
        fail(std::string(what) + ": inconsistent image (" + std::to_string(width) + " x " + std::to_string(height) +
             " with " + std::to_string(rgb.size()) + " floats)");
}

namespace {
std::size_t pixel_index(const Image& im, int x, int y) {
    if (x < 0 || y < 0 || x >= im.width || y >= im.height)
        throw std::out_of_range("Image::at(" + std::to_string(x) + ", " + std::to_string(y) + ") outside " +
                                std::to_string(im.width) + " x " + std::to_string(im.height));
    return 3 * (static_cast<std::size_t>(y) * static_cast<std::size_t>(im.width) + static_cast<std::size_t>(x));
}
void check_channel(int c) {
    if (c < 0 || c > 2) throw std::out_of_range("Image::at: channel " + std::to_string(c) + " not in 0..2");
}
}  // namespace

std::span<float, 3> Image::at(int x, int y) { return std::span<float, 3>(rgb.data() + pixel_index(*this, x, y), 3); }
std::span<const float, 3> Image::at(int x, int y) const {
    return std::span<const float, 3>(rgb.data() + pixel_index(*this, x, y), 3);
}
float& Image::at(int x, int y, int c) {
    check_channel(c);
    return rgb[pixel_index(*this, x, y) + static_cast<std::size_t>(c)];
}
float Image::at(int x, int y, int c) const {
    check_channel(c);
    return rgb[pixel_index(*this, x, y) + static_cast<std::size_t>(c)];
}
void Image::set(int x, int y, float r, float g, float b) {
    const std::span<float, 3> p = at(x, y);
    p[0] = r;
    p[1] = g;
    p[2] = b;
}

// ===========================================================================
// OpenEXR
// ===========================================================================

void write_exr(const std::string& path, const Image& image) {
    image.check("write_exr");
    if (image.empty()) fail("write_exr: " + quoted(path) + ": an EXR cannot hold an empty image");
    try {
        Imf::Header header(image.width, image.height);
        header.compression() = Imf::ZIP_COMPRESSION;
        header.channels().insert("R", Imf::Channel(Imf::FLOAT));
        header.channels().insert("G", Imf::Channel(Imf::FLOAT));
        header.channels().insert("B", Imf::Channel(Imf::FLOAT));
        Imf::OutputFile file(path.c_str(), header);
        // OpenEXR's FrameBuffer takes non-const pointers even for writing; it only reads them.
        char* base = reinterpret_cast<char*>(const_cast<float*>(image.rgb.data()));
        const std::size_t xs = 3 * sizeof(float), ys = xs * static_cast<std::size_t>(image.width);
        Imf::FrameBuffer fb;
        fb.insert("R", Imf::Slice(Imf::FLOAT, base + 0 * sizeof(float), xs, ys));
        fb.insert("G", Imf::Slice(Imf::FLOAT, base + 1 * sizeof(float), xs, ys));
        fb.insert("B", Imf::Slice(Imf::FLOAT, base + 2 * sizeof(float), xs, ys));
        file.setFrameBuffer(fb);
        file.writePixels(image.height);
    } catch (const std::exception& e) {
        fail("write_exr: " + quoted(path) + ": " + e.what());
    }
}

namespace {

// A bounded pre-scan of an EXR header (the file layout of the OpenEXR
// specification, "OpenEXR File Layout"): everything read is checked against the
// file size, so a corrupt or hostile header is rejected before OpenEXR itself
// allocates the offset table or we allocate the pixels.
struct ExrPrescan {
    std::int64_t min_x = 0, min_y = 0, max_x = -1, max_y = -1;
    bool have_window = false, tiled = false;
    bool have_r = false, have_g = false, have_b = false;
    int compression = 0;
    std::uint32_t tile_x = 0, tile_y = 0;
};

class ByteReader {
public:
    ByteReader(const std::string& path, const std::vector<char>& bytes) : path_(path), b_(bytes) {}
    [[nodiscard]] std::size_t pos() const { return pos_; }
    [[nodiscard]] std::size_t remaining() const { return b_.size() - pos_; }
    void need(std::size_t n, const char* what) const {
        if (n > remaining()) fail("read_exr: " + quoted(path_) + ": truncated header (" + what + ")");
    }
    std::uint8_t u8(const char* what) {
        need(1, what);
        return static_cast<std::uint8_t>(b_[pos_++]);
    }
    std::uint32_t u32(const char* what) {
        need(4, what);
        std::uint32_t v = 0;
        for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(static_cast<std::uint8_t>(b_[pos_ + i])) << (8 * i);
        pos_ += 4;
        return v;
    }
    std::int32_t i32(const char* what) {
        const std::uint32_t u = u32(what);
        std::int32_t v;
        std::memcpy(&v, &u, sizeof v);
        return v;
    }
    std::string name(std::size_t max_len, const char* what) {
        std::string s;
        while (true) {
            const char c = static_cast<char>(u8(what));
            if (c == '\0') return s;
            if (s.size() >= max_len) fail("read_exr: " + quoted(path_) + ": " + what + " too long");
            s.push_back(c);
        }
    }
    void skip(std::size_t n, const char* what) {
        need(n, what);
        pos_ += n;
    }

private:
    const std::string& path_;
    const std::vector<char>& b_;
    std::size_t pos_ = 0;
};

// Scan lines per chunk of each compression method (OpenEXR specification).
int lines_per_chunk(int compression) {
    switch (compression) {
        case 0:
        case 1:
        case 2:
            return 1;  // none, RLE, ZIPS
        case 3:
        case 5:
            return 16;  // ZIP, PXR24
        case 4:
        case 6:
        case 7:
        case 8:
            return 32;  // PIZ, B44, B44A, DWAA
        case 9:
            return 256;  // DWAB
        default:
            return -1;
    }
}

ExrPrescan prescan_exr(const std::string& path, std::int64_t file_size) {
    // The header precedes the offset table; read at most 16 MiB of it.
    const std::int64_t header_cap = std::min<std::int64_t>(file_size, std::int64_t{16} << 20);
    std::vector<char> bytes(static_cast<std::size_t>(header_cap));
    {
        std::ifstream in(path, std::ios::binary);
        if (!in) fail("read_exr: cannot open " + quoted(path) + ": " + std::strerror(errno));
        in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        if (in.gcount() != static_cast<std::streamsize>(bytes.size()))
            fail("read_exr: " + quoted(path) + ": read error");
    }
    ByteReader r(path, bytes);
    if (file_size < 8) fail("read_exr: " + quoted(path) + " is not an OpenEXR file (too short)");
    const std::uint32_t magic = r.u32("magic number");
    if (magic != 20000630u) fail("read_exr: " + quoted(path) + " is not an OpenEXR file (bad magic number)");
    const std::uint32_t version = r.u32("version");
    if ((version & 0xffu) != 2u)
        fail("read_exr: " + quoted(path) + ": unsupported OpenEXR version " + std::to_string(version & 0xffu));
    if (version & 0x1000u) fail("read_exr: " + quoted(path) + ": multi-part EXR files are not supported");
    if (version & 0x800u) fail("read_exr: " + quoted(path) + ": deep EXR files are not supported");
    ExrPrescan h;
    h.tiled = (version & 0x200u) != 0;
    const std::size_t max_name = (version & 0x400u) ? 255 : 31;

    bool have_compression = false;
    while (true) {
        const std::string attr = r.name(max_name, "attribute name");
        if (attr.empty()) break;  // end of header
        const std::string type = r.name(max_name, "attribute type");
        const std::int32_t size = r.i32("attribute size");
        if (size < 0) fail("read_exr: " + quoted(path) + ": negative size of attribute \"" + attr + "\"");
        r.need(static_cast<std::size_t>(size), "attribute value");
        const std::size_t end = r.pos() + static_cast<std::size_t>(size);
        if (attr == "dataWindow" && type == "box2i" && size == 16) {
            h.min_x = r.i32("dataWindow");
            h.min_y = r.i32("dataWindow");
            h.max_x = r.i32("dataWindow");
            h.max_y = r.i32("dataWindow");
            h.have_window = true;
        } else if (attr == "compression" && type == "compression" && size == 1) {
            h.compression = r.u8("compression");
            have_compression = true;
        } else if (attr == "tiles" && type == "tiledesc" && size == 9) {
            h.tile_x = r.u32("tiles");
            h.tile_y = r.u32("tiles");
            r.skip(1, "tiles");
        } else if (attr == "channels" && type == "chlist") {
            while (r.pos() < end) {
                const std::string ch = r.name(max_name, "channel name");
                if (ch.empty()) break;
                r.skip(8, "channel");  // pixel type, pLinear, reserved
                const std::int32_t xs = r.i32("channel"), ys = r.i32("channel");
                const bool rgb_channel = ch == "R" || ch == "G" || ch == "B";
                if (rgb_channel && (xs != 1 || ys != 1))
                    fail("read_exr: " + quoted(path) + ": channel " + ch + " is subsampled (" + std::to_string(xs) +
                         ", " + std::to_string(ys) + "); only full-resolution R, G, B are supported");
                h.have_r |= ch == "R";
                h.have_g |= ch == "G";
                h.have_b |= ch == "B";
            }
        }
        if (r.pos() > end) fail("read_exr: " + quoted(path) + ": malformed attribute \"" + attr + "\"");
        r.skip(end - r.pos(), "attribute value");
    }
    if (!h.have_window) fail("read_exr: " + quoted(path) + ": header has no dataWindow");
    if (!have_compression) fail("read_exr: " + quoted(path) + ": header has no compression");
    if (!(h.have_r && h.have_g && h.have_b)) {
        std::string missing;
        if (!h.have_r) missing += " R";
        if (!h.have_g) missing += " G";
        if (!h.have_b) missing += " B";
        fail("read_exr: " + quoted(path) + ": missing channel(s)" + missing + " (R, G and B are required)");
    }
    const std::int64_t w = h.max_x - h.min_x + 1, hh = h.max_y - h.min_y + 1;
    if (w <= 0 || hh <= 0) fail("read_exr: " + quoted(path) + ": empty or inverted data window");
    if (w > kMaxPixels || hh > kMaxPixels || w * hh > kMaxPixels)
        fail("read_exr: " + quoted(path) + ": data window " + std::to_string(w) + " x " + std::to_string(hh) +
             " exceeds the limit of 2^28 pixels");
    // Each chunk has an 8-byte entry in the offset table, which must fit in the file.
    std::int64_t chunks = 0;
    if (h.tiled) {
        if (h.tile_x == 0 || h.tile_y == 0) fail("read_exr: " + quoted(path) + ": tiled file without valid tiles");
        chunks = ((w + h.tile_x - 1) / h.tile_x) * ((hh + h.tile_y - 1) / h.tile_y);
    } else {
        const int lpc = lines_per_chunk(h.compression);
        if (lpc < 0) fail("read_exr: " + quoted(path) + ": unknown compression " + std::to_string(h.compression));
        chunks = (hh + lpc - 1) / lpc;
    }
    if (chunks > (file_size - static_cast<std::int64_t>(r.pos())) / 8)
        fail("read_exr: " + quoted(path) + ": file too short for its " + std::to_string(w) + " x " +
             std::to_string(hh) + " data window (truncated?)");
    return h;
}

}  // namespace

Image read_exr(const std::string& path) {
    std::int64_t file_size = 0;
    {
        std::ifstream in(path, std::ios::binary | std::ios::ate);
        if (!in) fail("read_exr: cannot open " + quoted(path) + ": " + std::strerror(errno));
        file_size = static_cast<std::int64_t>(in.tellg());
        if (file_size < 0) fail("read_exr: cannot read " + quoted(path));
    }
    const ExrPrescan pre = prescan_exr(path, file_size);
    try {
        Imf::InputFile file(path.c_str());
        const Imath::Box2i dw = file.header().dataWindow();
        if (dw.min.x != pre.min_x || dw.min.y != pre.min_y || dw.max.x != pre.max_x || dw.max.y != pre.max_y)
            fail("read_exr: " + quoted(path) + ": inconsistent header");
        Image image;
        image.width = dw.max.x - dw.min.x + 1;
        image.height = dw.max.y - dw.min.y + 1;
        const std::size_t row_floats = 3 * static_cast<std::size_t>(image.width);
        const std::size_t total_floats = row_floats * static_cast<std::size_t>(image.height);
        // Normal files (float data rarely compresses beyond ~10:1) get their
        // pixels allocated at once. Otherwise the buffer grows band by band as
        // the data actually decodes, so a small corrupt file that claims a large
        // data window fails before much memory is touched.
        if (static_cast<double>(total_floats) * sizeof(float) <= 64.0 * static_cast<double>(file_size))
            image.rgb.reserve(total_floats);
        const std::size_t xs = 3 * sizeof(float), ys = xs * static_cast<std::size_t>(image.width);
        constexpr int kBandRows = 256;
        for (int y0 = dw.min.y; y0 <= dw.max.y;) {
            const int rows = static_cast<int>(std::min<std::int64_t>(kBandRows, std::int64_t{dw.max.y} - y0 + 1));
            const std::size_t start = image.rgb.size();
            image.rgb.resize(start + row_floats * static_cast<std::size_t>(rows), 0.0f);
            char* band = reinterpret_cast<char*>(image.rgb.data() + start);
            const Imath::V2i origin(dw.min.x, y0);
            Imf::FrameBuffer fb;
            fb.insert("R", Imf::Slice::Make(Imf::FLOAT, band + 0 * sizeof(float), origin, image.width, rows, xs, ys));
            fb.insert("G", Imf::Slice::Make(Imf::FLOAT, band + 1 * sizeof(float), origin, image.width, rows, xs, ys));
            fb.insert("B", Imf::Slice::Make(Imf::FLOAT, band + 2 * sizeof(float), origin, image.width, rows, xs, ys));
            file.setFrameBuffer(fb);
            file.readPixels(y0, y0 + rows - 1);
            y0 += rows;
        }
        return image;
    } catch (const ImageError&) {
        throw;
    } catch (const std::exception& e) {
        fail("read_exr: " + quoted(path) + ": " + e.what());
    }
}

// ===========================================================================
// Display
// ===========================================================================

double srgb_encode(double v) noexcept { return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055; }

double display_linear(double linear, double exposure_ev) noexcept {
    const double v = linear * std::exp2(exposure_ev);
    if (!(v > 0)) return 0;  // also NaN
    return v < 1 ? v : 1;
}

std::uint8_t to_srgb8(double linear, double exposure_ev) noexcept {
    const double c = srgb_encode(display_linear(linear, exposure_ev));
    return static_cast<std::uint8_t>(std::clamp(std::floor(255.0 * c + 0.5), 0.0, 255.0));
}

std::size_t write_png(const std::string& path, const Image& image, const ToneMap& tone_map) {
    image.check("write_png");
    if (image.empty()) fail("write_png: " + quoted(path) + ": cannot write an empty image");
    if (!std::isfinite(tone_map.exposure_ev)) fail("write_png: exposure is not finite");
    const std::size_t n = image.pixel_count();
    std::vector<std::uint8_t> bytes(3 * n);
    std::size_t nonfinite = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const float* p = image.rgb.data() + 3 * i;
        std::uint8_t* q = bytes.data() + 3 * i;
        if (!finite3(p)) {
            q[0] = 255, q[1] = 0, q[2] = 255;
            ++nonfinite;
            continue;
        }
        for (int c = 0; c < 3; ++c) q[c] = to_srgb8(p[c], tone_map.exposure_ev);
    }
    png_image png;
    std::memset(&png, 0, sizeof png);
    png.version = PNG_IMAGE_VERSION;
    png.width = static_cast<png_uint_32>(image.width);
    png.height = static_cast<png_uint_32>(image.height);
    png.format = PNG_FORMAT_RGB;  // 8-bit, sRGB-encoded
    const png_int_32 stride = static_cast<png_int_32>(3 * image.width);
    if (png_image_write_to_file(&png, path.c_str(), 0, bytes.data(), stride, nullptr) == 0) {
        const std::string msg = png.message;
        png_image_free(&png);
        fail("write_png: " + quoted(path) + ": " + msg);
    }
    png_image_free(&png);
    return nonfinite;
}

// ===========================================================================
// Colour science
// ===========================================================================

namespace {
// IEC 61966-2-1:1999, linear sRGB → XYZ (D65).
constexpr double kM[3][3] = {{0.4124, 0.3576, 0.1805}, {0.2126, 0.7152, 0.0722}, {0.0193, 0.1192, 0.9505}};
// The white point is the XYZ of RGB (1, 1, 1): the row sums.
constexpr double kXn = kM[0][0] + kM[0][1] + kM[0][2];
constexpr double kYn = kM[1][0] + kM[1][1] + kM[1][2];
constexpr double kZn = kM[2][0] + kM[2][1] + kM[2][2];

double lab_f(double t) noexcept {
    constexpr double d = 6.0 / 29.0;
    return t > d * d * d ? std::cbrt(t) : t / (3 * d * d) + 4.0 / 29.0;
}
}  // namespace

Xyz linear_srgb_to_xyz(double r, double g, double b) noexcept {
    return {kM[0][0] * r + kM[0][1] * g + kM[0][2] * b, kM[1][0] * r + kM[1][1] * g + kM[1][2] * b,
            kM[2][0] * r + kM[2][1] * g + kM[2][2] * b};
}

Lab xyz_to_lab(const Xyz& xyz) noexcept {
    const double fx = lab_f(xyz.X / kXn), fy = lab_f(xyz.Y / kYn), fz = lab_f(xyz.Z / kZn);
    return {116 * fy - 16, 500 * (fx - fy), 200 * (fy - fz)};
}

Lab linear_srgb_to_lab(double r, double g, double b) noexcept { return xyz_to_lab(linear_srgb_to_xyz(r, g, b)); }

double delta_e76(const Lab& p, const Lab& q) noexcept {
    const double dl = p.L - q.L, da = p.a - q.a, db = p.b - q.b;
    return std::sqrt(dl * dl + da * da + db * db);
}

// ===========================================================================
// Comparison
// ===========================================================================

namespace {

void check_pair(const Image& test, const Image& ref, const CompareOptions& o, const char* what) {
    test.check("test image");
    ref.check("reference image");
    if (test.width != ref.width || test.height != ref.height)
        fail(std::string(what) + ": size mismatch: test is " + std::to_string(test.width) + " x " +
             std::to_string(test.height) + ", reference is " + std::to_string(ref.width) + " x " +
             std::to_string(ref.height));
    if (test.empty()) fail(std::string(what) + ": empty images");
    if (!std::isfinite(o.exposure_ev)) fail(std::string(what) + ": exposure is not finite");
    if (!(std::isfinite(o.relmse_epsilon) && o.relmse_epsilon > 0))
        fail(std::string(what) + ": relMSE epsilon must be finite and > 0");
}

double pixel_delta_e(const float* t, const float* r, double ev) noexcept {
    const Lab lt = linear_srgb_to_lab(display_linear(t[0], ev), display_linear(t[1], ev), display_linear(t[2], ev));
    const Lab lr = linear_srgb_to_lab(display_linear(r[0], ev), display_linear(r[1], ev), display_linear(r[2], ev));
    return delta_e76(lt, lr);
}

}  // namespace

ImageErrors compare(const Image& test, const Image& ref, const CompareOptions& options) {
    check_pair(test, ref, options, "compare");
    ImageErrors e;
    e.pixels = test.pixel_count();
    double sum_de = 0, sum_se = 0, sum_rel = 0;
    for (std::size_t i = 0; i < e.pixels; ++i) {
        const float* t = test.rgb.data() + 3 * i;
        const float* r = ref.rgb.data() + 3 * i;
        if (!finite3(t) || !finite3(r)) {
            ++e.nonfinite;
            continue;
        }
        sum_de += pixel_delta_e(t, r, options.exposure_ev);
        for (int c = 0; c < 3; ++c) {
            const double d = static_cast<double>(t[c]) - static_cast<double>(r[c]);
            const double rc = r[c];
            sum_se += d * d;
            sum_rel += d * d / (rc * rc + options.relmse_epsilon);
        }
    }
    const std::size_t used = e.pixels - e.nonfinite;
    if (used == 0) {
        const double nan = std::numeric_limits<double>::quiet_NaN();
        e.mean_delta_e = e.rmse = e.relmse = nan;
        return e;
    }
    e.mean_delta_e = sum_de / static_cast<double>(used);
    e.rmse = std::sqrt(sum_se / (3.0 * static_cast<double>(used)));
    e.relmse = sum_rel / (3.0 * static_cast<double>(used));
    return e;
}

Srgb8 false_colour_ramp(double s) noexcept {
    // Our own five-knot, inferno-like ramp (dark → purple → red → orange → pale
    // yellow), piecewise linear in sRGB codes between knots at s = 0, ¼, ½, ¾, 1.
    // Lightness increases monotonically along it.
    static constexpr double knots[5][3] = {{0, 0, 4}, {90, 20, 110}, {190, 55, 80}, {250, 145, 20}, {250, 250, 165}};
    if (!(s > 0)) s = 0;
    if (s > 1) s = 1;
    const double u = s * 4;
    const int k = std::min(3, static_cast<int>(u));
    const double f = u - k;
    Srgb8 out;
    std::uint8_t* dst[3] = {&out.r, &out.g, &out.b};
    for (int c = 0; c < 3; ++c) {
        const double v = knots[k][c] + f * (knots[k + 1][c] - knots[k][c]);
        *dst[c] = static_cast<std::uint8_t>(std::clamp(std::floor(v + 0.5), 0.0, 255.0));
    }
    return out;
}

Image delta_e_false_colour(const Image& test, const Image& ref, const CompareOptions& options, double max_delta_e) {
    check_pair(test, ref, options, "delta_e_false_colour");
    if (!(std::isfinite(max_delta_e) && max_delta_e > 0)) fail("delta_e_false_colour: max ΔE must be finite and > 0");
    Image out(test.width, test.height);
    const std::size_t n = test.pixel_count();
    for (std::size_t i = 0; i < n; ++i) {
        const float* t = test.rgb.data() + 3 * i;
        const float* r = ref.rgb.data() + 3 * i;
        float* o = out.rgb.data() + 3 * i;
        if (!finite3(t) || !finite3(r)) {
            o[0] = 1, o[1] = 0, o[2] = 1;
            continue;
        }
        const Srgb8 c = false_colour_ramp(pixel_delta_e(t, r, options.exposure_ev) / max_delta_e);
        o[0] = static_cast<float>(srgb_decode(c.r / 255.0));
        o[1] = static_cast<float>(srgb_decode(c.g / 255.0));
        o[2] = static_cast<float>(srgb_decode(c.b / 255.0));
    }
    return out;
}

// ===========================================================================
// Progress
// ===========================================================================

namespace {
std::string clock_text(double seconds) {
    if (!std::isfinite(seconds) || seconds < 0) return "--:--";
    const auto s = static_cast<long long>(std::llround(std::min(seconds, 359999.0)));
    char buf[32];
    if (s >= 3600)
        std::snprintf(buf, sizeof buf, "%lld:%02lld:%02lld", s / 3600, (s / 60) % 60, s % 60);
    else
        std::snprintf(buf, sizeof buf, "%lld:%02lld", s / 60, s % 60);
    return buf;
}
constexpr std::int64_t kMinRedrawNs = 100'000'000;  // 100 ms → at most 10 redraws per second
}  // namespace

Progress::Progress(std::string label, double total, bool enabled, bool force, std::FILE* out)
    : label_(std::move(label)),
      total_(total),
      active_(enabled && out != nullptr && (force || ::isatty(::fileno(out)) == 1)),
      out_(out),
      start_(std::chrono::steady_clock::now()),
      last_draw_ns_(-kMinRedrawNs) {
    if (!(std::isfinite(total) && total > 0)) throw std::invalid_argument("Progress: total must be finite and > 0");
}

Progress::~Progress() { finish(); }

void Progress::update(double done) {
    if (!std::isfinite(done)) return;
    double cur = done_.load(std::memory_order_relaxed);
    while (done > cur && !done_.compare_exchange_weak(cur, done, std::memory_order_relaxed)) {}
    maybe_draw();
}

void Progress::add(double delta) {
    if (!std::isfinite(delta)) return;
    double cur = done_.load(std::memory_order_relaxed);
    while (!done_.compare_exchange_weak(cur, cur + delta, std::memory_order_relaxed)) {}
    maybe_draw();
}

void Progress::maybe_draw() {
    if (!active_ || finished_.load(std::memory_order_relaxed)) return;
    const std::int64_t now =
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start_).count();
    std::int64_t last = last_draw_ns_.load(std::memory_order_relaxed);
    if (now - last < kMinRedrawNs) return;
    // Claim this redraw slot; losers (concurrent callers) skip.
    if (!last_draw_ns_.compare_exchange_strong(last, now, std::memory_order_relaxed)) return;
    std::unique_lock lock(draw_mutex_, std::try_to_lock);
    if (!lock.owns_lock() || finished_.load(std::memory_order_relaxed)) return;
    draw(false);
}

void Progress::finish() {
    if (finished_.exchange(true)) return;
    if (!active_) return;
    std::lock_guard lock(draw_mutex_);
    draw(true);
}

void Progress::draw(bool final_line) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const std::string line = format_line(label_, done(), total_, elapsed);
    std::fprintf(out_, "\r%s%s", line.c_str(), final_line ? "\n" : "");
    std::fflush(out_);
}

std::string Progress::format_line(const std::string& label, double done, double total, double elapsed_s) {
    const double frac = std::clamp(total > 0 ? done / total : 0.0, 0.0, 1.0);
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(frac * kWidth);
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.append(static_cast<std::size_t>(kWidth - filled), '.');
    const double eta = frac >= 1 ? 0.0 : frac > 0 ? elapsed_s * (1 - frac) / frac : -1.0;
    char pct[16];
    std::snprintf(pct, sizeof pct, "%5.1f%%", 100 * frac);
    return label + " [" + bar + "] " + pct + "  elapsed " + clock_text(elapsed_s) + "  ETA " + clock_text(eta);
}

}  // namespace lsr
