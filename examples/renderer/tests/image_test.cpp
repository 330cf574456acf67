// Tests of the lsr image layer (examples/renderer/image.hpp): EXR round trip and
// hostile input, PNG encoding against the sRGB formula, CIELAB against published
// values, the comparison metrics against closed forms, the false-colour ramp and
// the progress bar.
#include "image.hpp"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfOutputFile.h>
#include <half.h>
#include <png.h>

#include <catch2/catch.hpp>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <thread>
#include <vector>

namespace {

namespace fs = std::filesystem;

// Each TEST_CASE runs as its own process under ctest, possibly in parallel, so
// every file name carries the test's own tag.
std::string tmp_path(const std::string& name) {
    const fs::path dir = fs::path(LSR_TEST_BINARY_DIR) / "image_test_tmp";
    fs::create_directories(dir);
    return (dir / name).string();
}

std::vector<char> read_bytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const std::string& path, const std::vector<char>& bytes) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// The sRGB encoding written out again from IEC 61966-2-1, independently of image.cpp.
int expected_srgb8(double linear) {
    double v = linear;
    if (v < 0) v = 0;
    if (v > 1) v = 1;
    const double c = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055;
    return static_cast<int>(std::lround(255 * c));
}

struct Png {
    int width = 0, height = 0;
    std::vector<std::uint8_t> rgb;
};

Png read_png(const std::string& path) {
    png_image img;
    std::memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    REQUIRE(png_image_begin_read_from_file(&img, path.c_str()) != 0);
    img.format = PNG_FORMAT_RGB;
    Png out;
    out.width = static_cast<int>(img.width);
    out.height = static_cast<int>(img.height);
    out.rgb.resize(PNG_IMAGE_SIZE(img));
    REQUIRE(png_image_finish_read(&img, nullptr, out.rgb.data(), 0, nullptr) != 0);
    return out;
}

// Patches the four int32 of the dataWindow attribute of an EXR in memory.
void patch_data_window(std::vector<char>& bytes, std::int32_t x0, std::int32_t y0, std::int32_t x1, std::int32_t y1) {
    const std::string key("dataWindow\0box2i\0", 17);
    const auto it = std::search(bytes.begin(), bytes.end(), key.begin(), key.end());
    REQUIRE(it != bytes.end());
    auto pos = static_cast<std::size_t>(it - bytes.begin()) + key.size() + 4;  // skip the size field
    for (std::int32_t v : {x0, y0, x1, y1}) {
        const auto u = static_cast<std::uint32_t>(v);
        for (int i = 0; i < 4; ++i) bytes[pos++] = static_cast<char>((u >> (8 * i)) & 0xffu);
    }
}

lsr::Image random_image(int w, int h, unsigned seed, float lo = 0.0f, float hi = 1.0f) {
    lsr::Image im(w, h);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(lo, hi);
    for (float& v : im.rgb) v = u(rng);
    return im;
}

}  // namespace

TEST_CASE("Image: construction and accessors and size checks") {
    lsr::Image im(4, 3);
    CHECK(im.width == 4);
    CHECK(im.height == 3);
    CHECK(im.rgb.size() == 36);
    for (float v : im.rgb) CHECK(v == 0.0f);
    im.set(3, 2, 1.0f, 2.0f, 3.0f);
    CHECK(im.rgb[3 * (2 * 4 + 3) + 0] == 1.0f);
    CHECK(im.rgb[3 * (2 * 4 + 3) + 2] == 3.0f);
    CHECK(im.at(3, 2)[1] == 2.0f);
    CHECK(im.at(3, 2, 2) == 3.0f);
    im.at(0, 1, 0) = 5.0f;
    CHECK(im.rgb[3 * 4] == 5.0f);
    CHECK_THROWS_AS(im.at(4, 0), std::out_of_range);
    CHECK_THROWS_AS(im.at(0, 3), std::out_of_range);
    CHECK_THROWS_AS(im.at(-1, 0), std::out_of_range);
    CHECK_THROWS_AS(im.at(0, 0, 3), std::out_of_range);
    CHECK_THROWS_AS(lsr::Image(-1, 2), lsr::ImageError);
    CHECK_THROWS_AS(lsr::Image(1 << 15, 1 << 14), lsr::ImageError);  // 2^29 pixels
    CHECK(im.consistent());
    im.rgb.pop_back();
    CHECK_FALSE(im.consistent());
    CHECK_THROWS_AS(im.check(), lsr::ImageError);
    CHECK_THROWS_AS(lsr::write_exr(tmp_path("inconsistent.exr"), im), lsr::ImageError);
}

TEST_CASE("EXR: round trip is bit-exact for arbitrary float bit patterns") {
    for (const auto& [w, h] : {std::pair{1, 1}, std::pair{7, 5}, std::pair{64, 33}}) {
        lsr::Image im(w, h);
        std::mt19937 rng(1234u + static_cast<unsigned>(w));
        for (float& v : im.rgb) v = std::bit_cast<float>(static_cast<std::uint32_t>(rng()));
        // Make sure the extremes are present.
        const float specials[] = {0.0f,
                                  -0.0f,
                                  std::numeric_limits<float>::denorm_min(),
                                  std::numeric_limits<float>::min(),
                                  std::numeric_limits<float>::max(),
                                  -std::numeric_limits<float>::max(),
                                  1e-30f,
                                  3e38f,
                                  1.0f,
                                  std::numeric_limits<float>::infinity()};
        for (std::size_t i = 0; i < std::size(specials) && i < im.rgb.size(); ++i) im.rgb[i] = specials[i];
        const std::string path = tmp_path("roundtrip_" + std::to_string(w) + ".exr");
        lsr::write_exr(path, im);
        const lsr::Image back = lsr::read_exr(path);
        REQUIRE(back.width == w);
        REQUIRE(back.height == h);
        REQUIRE(back.rgb.size() == im.rgb.size());
        std::size_t mismatches = 0;
        for (std::size_t i = 0; i < im.rgb.size(); ++i)
            mismatches += std::bit_cast<std::uint32_t>(im.rgb[i]) != std::bit_cast<std::uint32_t>(back.rgb[i]);
        CHECK(mismatches == 0);
        // Row order: top row first.
        CHECK(std::bit_cast<std::uint32_t>(back.at(w - 1, h - 1, 2)) == std::bit_cast<std::uint32_t>(im.rgb.back()));
    }
    CHECK_THROWS_AS(lsr::write_exr(tmp_path("empty.exr"), lsr::Image(0, 3)), lsr::ImageError);
    CHECK_THROWS_AS(lsr::write_exr("/nonexistent-dir/x.exr", lsr::Image(1, 1)), lsr::ImageError);
}

TEST_CASE("EXR: HALF channels and an offset data window are read") {
    const std::string path = tmp_path("half.exr");
    {
        // 3 x 2 data window at (10, 20) inside a larger display window.
        Imf::Header header(Imath::Box2i({0, 0}, {99, 99}), Imath::Box2i({10, 20}, {12, 21}));
        for (const char* c : {"R", "G", "B", "A"}) header.channels().insert(c, Imf::Channel(Imf::HALF));
        std::vector<half> px(4 * 6);
        for (int i = 0; i < 6; ++i) {
            px[4 * i + 0] = half(0.5f * static_cast<float>(i));
            px[4 * i + 1] = half(0.25f);
            px[4 * i + 2] = half(-2.0f);
            px[4 * i + 3] = half(1.0f);
        }
        Imf::OutputFile file(path.c_str(), header);
        Imf::FrameBuffer fb;
        char* base = reinterpret_cast<char*>(px.data());
        const Imath::Box2i dw = header.dataWindow();
        const char* names[] = {"R", "G", "B", "A"};
        for (int c = 0; c < 4; ++c)
            fb.insert(names[c],
                      Imf::Slice::Make(Imf::HALF, base + c * sizeof(half), dw, 4 * sizeof(half), 12 * sizeof(half)));
        file.setFrameBuffer(fb);
        file.writePixels(2);
    }
    const lsr::Image im = lsr::read_exr(path);
    REQUIRE(im.width == 3);
    REQUIRE(im.height == 2);
    for (int i = 0; i < 6; ++i) {
        CHECK(im.rgb[3 * i + 0] == 0.5f * static_cast<float>(i));
        CHECK(im.rgb[3 * i + 1] == 0.25f);
        CHECK(im.rgb[3 * i + 2] == -2.0f);
    }
}

TEST_CASE("EXR: missing and garbage and truncated and absurd files throw ImageError") {
    auto throws_with = [](const std::string& path, const std::string& fragment) {
        try {
            (void)lsr::read_exr(path);
            FAIL("no exception for " << path);
        } catch (const lsr::ImageError& e) {
            INFO("message: " << e.what());
            CHECK(std::string(e.what()).find(fragment) != std::string::npos);
        }
    };
    throws_with(tmp_path("does_not_exist.exr"), "cannot open");

    write_bytes(tmp_path("text.exr"), {'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd', '\n'});
    throws_with(tmp_path("text.exr"), "not an OpenEXR file");
    write_bytes(tmp_path("zero.exr"), {});
    throws_with(tmp_path("zero.exr"), "not an OpenEXR file");

    // A valid file, then every kind of truncation and corruption of it.
    const std::string good = tmp_path("good.exr");
    lsr::write_exr(good, random_image(64, 48, 7));
    const std::vector<char> bytes = read_bytes(good);
    REQUIRE(bytes.size() > 400);
    std::mt19937 rng(99);
    std::vector<std::size_t> cuts = {1, 4, 7, 8, 12, 40, 100, 200, 300, bytes.size() / 2, bytes.size() - 1};
    for (int i = 0; i < 40; ++i) cuts.push_back(rng() % bytes.size());
    for (std::size_t cut : cuts) {
        INFO("truncated to " << cut << " of " << bytes.size() << " bytes");
        write_bytes(tmp_path("cut.exr"), std::vector<char>(bytes.begin(), bytes.begin() + static_cast<long>(cut)));
        CHECK_THROWS_AS(lsr::read_exr(tmp_path("cut.exr")), lsr::ImageError);
    }
    // Random garbage after a valid magic number and version.
    for (int trial = 0; trial < 40; ++trial) {
        std::vector<char> junk(8 + rng() % 2000);
        for (char& c : junk) c = static_cast<char>(rng());
        std::copy(bytes.begin(), bytes.begin() + 8, junk.begin());
        write_bytes(tmp_path("junk.exr"), junk);
        CHECK_THROWS_AS(lsr::read_exr(tmp_path("junk.exr")), lsr::ImageError);
    }
    // Random byte flips in the header: either an ImageError or an image, never a crash.
    for (int trial = 0; trial < 200; ++trial) {
        std::vector<char> flipped = bytes;
        for (int k = 0; k < 3; ++k) flipped[8 + rng() % 330] = static_cast<char>(rng());
        write_bytes(tmp_path("flip.exr"), flipped);
        try {
            const lsr::Image im = lsr::read_exr(tmp_path("flip.exr"));
            CHECK(im.consistent());
        } catch (const lsr::ImageError&) {}
    }

    // Absurd and inverted data windows are rejected before any allocation.
    std::vector<char> huge = bytes;
    patch_data_window(huge, 0, 0, 2'000'000'000, 2'000'000'000);
    write_bytes(tmp_path("huge.exr"), huge);
    throws_with(tmp_path("huge.exr"), "exceeds the limit");
    patch_data_window(huge, -2'000'000'000, -2'000'000'000, 2'000'000'000, 2'000'000'000);
    write_bytes(tmp_path("huge2.exr"), huge);
    throws_with(tmp_path("huge2.exr"), "exceeds the limit");
    patch_data_window(huge, 0, 0, 16383, 16383);  // 2^28 pixels: allowed size, but the file is far too short
    write_bytes(tmp_path("short.exr"), huge);
    throws_with(tmp_path("short.exr"), "short.exr");  // caught by the offset-table bound or by OpenEXR
    patch_data_window(huge, 10, 0, 0, 10);
    write_bytes(tmp_path("inverted.exr"), huge);
    throws_with(tmp_path("inverted.exr"), "inverted");

    // A valid EXR without R, G, B.
    const std::string lum = tmp_path("luminance.exr");
    {
        Imf::Header header(2, 2);
        header.channels().insert("Y", Imf::Channel(Imf::FLOAT));
        std::vector<float> y(4, 0.5f);
        Imf::OutputFile file(lum.c_str(), header);
        Imf::FrameBuffer fb;
        fb.insert("Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(y.data()), sizeof(float), 2 * sizeof(float)));
        file.setFrameBuffer(fb);
        file.writePixels(2);
    }
    throws_with(lum, "missing channel(s) R G B");
}

TEST_CASE("PNG: 8-bit values follow the sRGB formula and non-finite pixels are magenta") {
    // Known values: linear 0.5 -> 188, 18% grey -> 118, 1 -> 255, 0 -> 0, and the linear segment.
    CHECK(expected_srgb8(0.5) == 188);
    CHECK(expected_srgb8(0.18) == 118);
    CHECK(expected_srgb8(0.001) == 3);  // 12.92 * 0.001 * 255 = 3.29
    const double values[] = {0.0, 0.001, 0.0031308, 0.01, 0.18, 0.214, 0.5, 0.73, 1.0, 1.5, -0.3, 1e-6};
    const int n = static_cast<int>(std::size(values));
    lsr::Image im(n + 2, 2);
    for (int i = 0; i < n; ++i) {
        const auto v = static_cast<float>(values[i]);
        im.set(i, 0, v, v, v);
        im.set(i, 1, v, 0.25f, 0.5f * v);  // channels are independent
    }
    im.set(n, 0, std::numeric_limits<float>::quiet_NaN(), 0.5f, 0.5f);
    im.set(n + 1, 0, 0.5f, std::numeric_limits<float>::infinity(), 0.5f);
    im.set(n, 1, 0.5f, 0.5f, -std::numeric_limits<float>::infinity());
    im.set(n + 1, 1, 0.5f, 0.5f, 0.5f);
    const std::string path = tmp_path("tone.png");
    CHECK(lsr::write_png(path, im, lsr::ToneMap{0.0}) == 3);
    const Png png = read_png(path);
    REQUIRE(png.width == n + 2);
    REQUIRE(png.height == 2);
    auto px = [&](int x, int y, int c) { return static_cast<int>(png.rgb[3 * (y * png.width + x) + c]); };
    for (int i = 0; i < n; ++i) {
        INFO("linear value " << values[i]);
        const auto v = static_cast<double>(static_cast<float>(values[i]));
        CHECK(px(i, 0, 0) == expected_srgb8(v));
        CHECK(px(i, 0, 1) == expected_srgb8(v));
        CHECK(px(i, 1, 0) == expected_srgb8(v));
        CHECK(px(i, 1, 1) == expected_srgb8(0.25));
        CHECK(px(i, 1, 2) == expected_srgb8(static_cast<double>(0.5f * static_cast<float>(values[i]))));
        CHECK(static_cast<int>(lsr::to_srgb8(v, 0.0)) == expected_srgb8(v));
    }
    CHECK(px(6, 0, 0) == 188);
    for (const auto& [x, y] : {std::pair{n, 0}, std::pair{n + 1, 0}, std::pair{n, 1}}) {
        CHECK(px(x, y, 0) == 255);
        CHECK(px(x, y, 1) == 0);
        CHECK(px(x, y, 2) == 255);
    }
    CHECK(px(n + 1, 1, 0) == 188);

    // Exposure: +1 EV doubles, -2 EV quarters, before the clamp.
    lsr::Image e(3, 1);
    e.set(0, 0, 0.25f, 0.25f, 0.25f);
    e.set(1, 0, 0.6f, 0.6f, 0.6f);
    e.set(2, 0, 2.0f, 2.0f, 2.0f);
    CHECK(lsr::write_png(tmp_path("ev.png"), e, lsr::ToneMap{1.0}) == 0);
    const Png pe = read_png(tmp_path("ev.png"));
    CHECK(static_cast<int>(pe.rgb[0]) == 188);
    CHECK(static_cast<int>(pe.rgb[3]) == expected_srgb8(static_cast<double>(0.6f) * 2));
    CHECK(static_cast<int>(pe.rgb[6]) == 255);
    CHECK(lsr::write_png(tmp_path("ev2.png"), e, lsr::ToneMap{-2.0}) == 0);
    CHECK(static_cast<int>(read_png(tmp_path("ev2.png")).rgb[6]) == 188);

    CHECK_THROWS_AS(lsr::write_png(tmp_path("x.png"), lsr::Image(0, 0), {}), lsr::ImageError);
    CHECK_THROWS_AS(lsr::write_png("/nonexistent-dir/x.png", e, {}), lsr::ImageError);
    CHECK_THROWS_AS(lsr::write_png(tmp_path("x.png"), e, lsr::ToneMap{std::nan("")}), lsr::ImageError);

    // Decoding then encoding every 8-bit code is the identity (so the false-colour
    // image, stored as decoded values, shows its exact codes).
    for (int c = 0; c < 256; ++c) CHECK(static_cast<int>(lsr::to_srgb8(lsr::srgb_decode(c / 255.0), 0.0)) == c);
}

TEST_CASE("CIELAB: published reference values of the sRGB primaries and white") {
    // Published CIELAB (D65) values of the sRGB primaries (e.g. B. Lindbloom's
    // calculator, colormine.org). They were computed with the unrounded matrix and
    // white (0.95047, 1, 1.08883); the 4-digit IEC matrix differs by < 0.03.
    struct Ref {
        double r, g, b, L, a, bb;
    };
    const Ref refs[] = {
        {1, 0, 0, 53.2408, 80.0925, 67.2032},
        {0, 1, 0, 87.7347, -86.1827, 83.1793},
        {0, 0, 1, 32.2970, 79.1875, -107.8602},
        {1, 1, 1, 100, 0, 0},
        {0, 0, 0, 0, 0, 0},
    };
    for (const Ref& ref : refs) {
        INFO("rgb " << ref.r << " " << ref.g << " " << ref.b);
        const lsr::Lab lab = lsr::linear_srgb_to_lab(ref.r, ref.g, ref.b);
        CHECK(lab.L == Approx(ref.L).margin(0.01));
        CHECK(lab.a == Approx(ref.a).margin(0.03));
        CHECK(lab.b == Approx(ref.bb).margin(0.03));
    }
    // White is exactly (100, 0, 0): the white point is the XYZ of sRGB white.
    const lsr::Lab w = lsr::linear_srgb_to_lab(1, 1, 1);
    CHECK(w.L == Approx(100).margin(1e-12));
    CHECK(w.a == Approx(0).margin(1e-12));
    CHECK(w.b == Approx(0).margin(1e-12));
    // Neutral greys have a* = b* = 0 and L* from the CIE formula for Y:
    // Y = 0.18: L* = 116·0.18^(1/3) − 16 = 49.496; Y = 0.001 (linear branch): L* = (29/3)^3·Y = 0.9033.
    const lsr::Lab g18 = lsr::linear_srgb_to_lab(0.18, 0.18, 0.18);
    CHECK(g18.L == Approx(116 * std::cbrt(0.18) - 16).epsilon(1e-9));
    CHECK(g18.L == Approx(49.496).margin(1e-3));
    CHECK(g18.a == Approx(0).margin(1e-9));
    CHECK(lsr::linear_srgb_to_lab(0.001, 0.001, 0.001).L == Approx(std::pow(29.0 / 3.0, 3) * 0.001).epsilon(1e-9));
    // The XYZ of the IEC matrix: Y of the primaries is the Rec. 709 luminance.
    CHECK(lsr::linear_srgb_to_xyz(1, 0, 0).Y == Approx(0.2126));
    CHECK(lsr::linear_srgb_to_xyz(0, 1, 0).Y == Approx(0.7152));
    CHECK(lsr::linear_srgb_to_xyz(0, 0, 1).Z == Approx(0.9505));
}

TEST_CASE("CIE76: delta E between known colours") {
    CHECK(lsr::delta_e76({50, 0, 0}, {53, 4, 0}) == Approx(5.0));
    CHECK(lsr::delta_e76({50, 2.6772, -79.7751}, {50, 0, -82.7485}) ==
          Approx(std::sqrt(2.6772 * 2.6772 + 2.9734 * 2.9734)));
    // Red against blue from their published Lab values (see the previous test):
    // sqrt(20.9438² + 0.9050² + 175.0634²) = 176.31.
    const double expected =
        std::sqrt(std::pow(53.2408 - 32.2970, 2) + std::pow(80.0925 - 79.1875, 2) + std::pow(67.2032 + 107.8602, 2));
    CHECK(expected == Approx(176.31).margin(0.01));
    lsr::Image red(1, 1), blue(1, 1);
    red.set(0, 0, 1, 0, 0);
    blue.set(0, 0, 0, 0, 1);
    const lsr::ImageErrors e = lsr::compare(red, blue, {});
    CHECK(e.mean_delta_e == Approx(expected).margin(0.05));
    // Symmetric.
    CHECK(lsr::compare(blue, red, {}).mean_delta_e == Approx(e.mean_delta_e).epsilon(1e-12));
}

TEST_CASE("compare: identical images give zero and sizes must match") {
    const lsr::Image a = random_image(17, 9, 3, 0.0f, 4.0f);
    const lsr::ImageErrors e = lsr::compare(a, a, {});
    CHECK(e.mean_delta_e == 0.0);
    CHECK(e.rmse == 0.0);
    CHECK(e.relmse == 0.0);
    CHECK(e.pixels == 17 * 9);
    CHECK(e.nonfinite == 0);
    CHECK_THROWS_AS(lsr::compare(a, random_image(9, 17, 3), {}), lsr::ImageError);
    CHECK_THROWS_AS(lsr::compare(a, random_image(17, 8, 3), {}), lsr::ImageError);
    CHECK_THROWS_AS(lsr::compare(lsr::Image(), lsr::Image(), {}), lsr::ImageError);
    CHECK_THROWS_AS(lsr::compare(a, a, {0.0, 0.0}), lsr::ImageError);        // epsilon 0
    CHECK_THROWS_AS(lsr::compare(a, a, {INFINITY, 0.01}), lsr::ImageError);  // exposure inf
    CHECK_THROWS_AS(lsr::delta_e_false_colour(a, a, {}, 0.0), lsr::ImageError);
    CHECK_THROWS_AS(lsr::delta_e_false_colour(a, random_image(1, 1, 1), {}, 10.0), lsr::ImageError);
}

TEST_CASE("compare: RMSE and relMSE equal their closed forms and delta E uses the displayed values") {
    // ref p0 = (0.5, 0.5, 0.5), p1 = (0, 1, 2); test p0 = (0.625, 0.5, 0.5), p1 = (0.25, 0.5, 3)
    // (all exactly representable). Differences: 0.125, 0, 0, 0.25, −0.5, 1.
    lsr::Image ref(2, 1), test(2, 1);
    ref.set(0, 0, 0.5f, 0.5f, 0.5f);
    ref.set(1, 0, 0.0f, 1.0f, 2.0f);
    test.set(0, 0, 0.625f, 0.5f, 0.5f);
    test.set(1, 0, 0.25f, 0.5f, 3.0f);
    const double eps = 0.01;
    const double mse = (0.125 * 0.125 + 0.25 * 0.25 + 0.5 * 0.5 + 1.0) / 6;
    const double relmse = (0.015625 / (0.25 + eps) + 0.0625 / (0 + eps) + 0.25 / (1 + eps) + 1.0 / (4 + eps)) / 6;
    const lsr::ImageErrors e = lsr::compare(test, ref, {0.0, eps});
    CHECK(e.rmse == Approx(std::sqrt(mse)).epsilon(1e-12));
    CHECK(e.rmse == Approx(0.4704829).epsilon(1e-6));
    CHECK(e.relmse == Approx(relmse).epsilon(1e-12));
    CHECK(e.relmse == Approx(1.1344996).epsilon(1e-6));
    // Another epsilon changes relMSE only.
    const lsr::ImageErrors e2 = lsr::compare(test, ref, {0.0, 1.0});
    CHECK(e2.relmse == Approx((0.015625 / 1.25 + 0.0625 / 1 + 0.25 / 2 + 1.0 / 5) / 6).epsilon(1e-12));
    CHECK(e2.rmse == e.rmse);

    // ΔE: p1 clamps to (0.25, 0.5, 1) vs (0, 1, 1) — computed by hand from Lab.
    const double de0 = lsr::delta_e76(lsr::linear_srgb_to_lab(0.625, 0.5, 0.5), lsr::linear_srgb_to_lab(0.5, 0.5, 0.5));
    const double de1 = lsr::delta_e76(lsr::linear_srgb_to_lab(0.25, 0.5, 1), lsr::linear_srgb_to_lab(0, 1, 1));
    CHECK(e.mean_delta_e == Approx((de0 + de1) / 2).epsilon(1e-12));

    // Values above 1 that both clamp to white: ΔE 0 though RMSE is 1; exposure −2 EV reveals them.
    lsr::Image hi_t(1, 1), hi_r(1, 1);
    hi_t.set(0, 0, 2, 2, 2);
    hi_r.set(0, 0, 3, 3, 3);
    CHECK(lsr::compare(hi_t, hi_r, {}).mean_delta_e == 0.0);
    CHECK(lsr::compare(hi_t, hi_r, {}).rmse == Approx(1.0));
    const double de_ev = lsr::compare(hi_t, hi_r, {-2.0, eps}).mean_delta_e;
    CHECK(de_ev ==
          Approx(lsr::delta_e76(lsr::linear_srgb_to_lab(0.5, 0.5, 0.5), lsr::linear_srgb_to_lab(0.75, 0.75, 0.75))));
    CHECK(de_ev > 10);
}

TEST_CASE("compare: non-finite pixels are counted and left out") {
    lsr::Image ref(3, 1), test(3, 1);
    ref.set(0, 0, 1, 1, 1);
    ref.set(1, 0, 1, 1, 1);
    ref.set(2, 0, std::numeric_limits<float>::quiet_NaN(), 1, 1);
    test.set(0, 0, 1, 1, 1);
    test.set(1, 0, 0.5f, 1, std::numeric_limits<float>::infinity());
    test.set(2, 0, 0, 0, 0);
    const lsr::ImageErrors e = lsr::compare(test, ref, {});
    CHECK(e.pixels == 3);
    CHECK(e.nonfinite == 2);
    CHECK(e.rmse == 0.0);
    CHECK(e.mean_delta_e == 0.0);
    lsr::Image all_nan(1, 1);
    all_nan.set(0, 0, NAN, NAN, NAN);
    const lsr::ImageErrors n = lsr::compare(all_nan, all_nan, {});
    CHECK(n.nonfinite == 1);
    CHECK(std::isnan(n.rmse));
    CHECK(std::isnan(n.mean_delta_e));
}

TEST_CASE("false colour: ramp ends and monotone lightness and magenta for NaN") {
    const lsr::Srgb8 lo = lsr::false_colour_ramp(0), hi = lsr::false_colour_ramp(1);
    CHECK((lo.r == 0 && lo.g == 0 && lo.b == 4));
    CHECK((hi.r == 250 && hi.g == 250 && hi.b == 165));
    CHECK(lsr::false_colour_ramp(-1).b == lo.b);
    CHECK(lsr::false_colour_ramp(7).b == hi.b);
    CHECK(lsr::false_colour_ramp(std::nan("")).b == lo.b);
    const lsr::Srgb8 mid = lsr::false_colour_ramp(0.125);  // halfway between the first two knots
    CHECK(static_cast<int>(mid.r) == 45);
    CHECK(static_cast<int>(mid.g) == 10);
    CHECK(static_cast<int>(mid.b) == 57);
    double prev_l = -1;
    for (int i = 0; i <= 100; ++i) {
        const lsr::Srgb8 c = lsr::false_colour_ramp(i / 100.0);
        const double l = lsr::linear_srgb_to_lab(lsr::srgb_decode(c.r / 255.0), lsr::srgb_decode(c.g / 255.0),
                                                 lsr::srgb_decode(c.b / 255.0))
                             .L;
        CHECK(l > prev_l);
        prev_l = l;
    }

    lsr::Image ref(3, 1), test(3, 1);
    ref.set(0, 0, 0.5f, 0.5f, 0.5f);
    test.set(0, 0, 0.5f, 0.5f, 0.5f);  // ΔE 0
    ref.set(1, 0, 0, 0, 0);
    test.set(1, 0, 1, 1, 1);  // ΔE 100 > max
    test.set(2, 0, NAN, 0, 0);
    const lsr::Image fc = lsr::delta_e_false_colour(test, ref, {}, 10.0);
    const std::string path = tmp_path("false_colour.png");
    CHECK(lsr::write_png(path, fc, {}) == 0);  // magenta is finite
    const Png png = read_png(path);
    CHECK((png.rgb[0] == lo.r && png.rgb[1] == lo.g && png.rgb[2] == lo.b));
    CHECK((png.rgb[3] == hi.r && png.rgb[4] == hi.g && png.rgb[5] == hi.b));
    CHECK((png.rgb[6] == 255 && png.rgb[7] == 0 && png.rgb[8] == 255));
}

TEST_CASE("Progress: line format and rate limit and silence when not forced and threads") {
    CHECK(lsr::Progress::format_line("render", 0, 10, 0) ==
          "render [..............................]   0.0%  elapsed 0:00  ETA --:--");
    CHECK(lsr::Progress::format_line("render", 5, 10, 63) ==
          "render [###############...............]  50.0%  elapsed 1:03  ETA 1:03");
    CHECK(lsr::Progress::format_line("r", 10, 10, 3725) ==
          "r [##############################] 100.0%  elapsed 1:02:05  ETA 0:00");
    CHECK_THROWS_AS(lsr::Progress("x", 0, true), std::invalid_argument);

    auto capture = [](bool enabled, bool force, auto&& body) {
        std::FILE* f = std::tmpfile();
        REQUIRE(f != nullptr);
        {
            lsr::Progress p("job", 100, enabled, force, f);
            body(p);
        }
        std::rewind(f);
        std::string text;
        for (int c; (c = std::fgetc(f)) != EOF;) text.push_back(static_cast<char>(c));
        std::fclose(f);
        return text;
    };
    // Forced: many quick updates draw at most a few times (first draw + final line).
    const std::string forced = capture(true, true, [](lsr::Progress& p) {
        for (int i = 0; i <= 100; ++i) p.update(i);
    });
    const auto draws = std::count(forced.begin(), forced.end(), '\r');
    CHECK(draws >= 1);
    CHECK(draws <= 3);
    CHECK(forced.find("100.0%") != std::string::npos);
    CHECK(forced.back() == '\n');
    // A file is not a terminal: without force nothing is written; disabled never writes.
    CHECK(capture(true, false, [](lsr::Progress& p) { p.update(50); }).empty());
    CHECK(capture(false, true, [](lsr::Progress& p) { p.update(50); }).empty());

    // Concurrent add() loses nothing; update() never goes backwards.
    std::FILE* f = std::tmpfile();
    REQUIRE(f != nullptr);
    {
        lsr::Progress p("threads", 4000, true, true, f);
        std::vector<std::thread> pool;
        for (int t = 0; t < 4; ++t)
            pool.emplace_back([&p] {
                for (int i = 0; i < 1000; ++i) p.add(1);
            });
        for (auto& th : pool) th.join();
        CHECK(p.done() == 4000);
        p.update(10);
        CHECK(p.done() == 4000);
        p.finish();
        p.finish();  // idempotent
    }
    std::fclose(f);
}
