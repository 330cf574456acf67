// MERL file format: round trips, every malformed-file case, storage and memory (docs/merl.md).
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "../support/merl_test_support.hpp"

using namespace localsigma;
using namespace lsmerl;

namespace {

/// Read from bytes through a seekable stream (istringstream); returns the error or rethrows.
template <class T = double>
MerlError read_error(std::string_view bytes, const MerlReadOptions& opt = {}) {
    MemBuf buf(bytes);
    std::istream in(&buf);
    try {
        (void)read_merl<T>(in, opt, "test.binary");
    } catch (const MerlError& e) {
        return e;
    }
    FAIL("no MerlError thrown");
    throw std::logic_error("unreachable");
}

/// A non-seekable stream over a string: the reader must stream and validate as it goes.
class PipeBuf : public std::streambuf {
public:
    explicit PipeBuf(std::string_view s) : s_(s) {}

protected:
    int_type underflow() override {
        if (pos_ >= s_.size()) return traits_type::eof();
        const std::size_t n = std::min<std::size_t>(4096, s_.size() - pos_);
        std::memcpy(buf_, s_.data() + pos_, n);
        pos_ += n;
        setg(buf_, buf_, buf_ + n);
        return traits_type::to_int_type(buf_[0]);
    }
    pos_type seekoff(off_type, std::ios_base::seekdir, std::ios_base::openmode) override {
        return pos_type(off_type(-1));
    }
    pos_type seekpos(pos_type, std::ios_base::openmode) override { return pos_type(off_type(-1)); }

private:
    std::string_view s_;
    std::size_t pos_ = 0;
    char buf_[4096];
};

MerlError pipe_error(std::string_view bytes, const MerlReadOptions& opt = {}) {
    PipeBuf buf(bytes);
    std::istream in(&buf);
    try {
        (void)read_merl<double>(in, opt, "pipe");
    } catch (const MerlError& e) {
        return e;
    }
    FAIL("no MerlError thrown");
    throw std::logic_error("unreachable");
}

std::string header_only(std::int32_t a, std::int32_t b, std::int32_t c) {
    std::string s(12, '\0');
    const std::int32_t d[3] = {a, b, c};
    for (int k = 0; k < 3; ++k)
        for (int i = 0; i < 4; ++i)
            s[4 * k + i] = static_cast<char>((static_cast<std::uint32_t>(d[k]) >> (8 * i)) & 0xff);
    return s;
}

/// One shared full-size image (values 2.5) followed by 3 extra bytes "abc"; views of it give the
/// valid file, its truncations and trailing-data variants without copying 35 MB. Tests poke a
/// value and restore it.
std::string& image_storage() {
    static std::string s = valid_file_bytes(2.5) + "abc";
    return s;
}
std::string_view valid_image() { return std::string_view(image_storage()).substr(0, merl::kFileBytes); }
std::string_view image_prefix(std::size_t n) { return std::string_view(image_storage()).substr(0, n); }
struct Poke {
    std::size_t index;
    explicit Poke(std::size_t i, double v) : index(i) { poke_value(image_storage(), i, v); }
    ~Poke() { poke_value(image_storage(), index, 2.5); }
};
template <class T = double>
MerlTable<T> read_bytes(std::string_view bytes, const MerlReadOptions& opt = {}) {
    MemBuf buf(bytes);
    std::istream in(&buf);
    return read_merl<T>(in, opt);
}

}  // namespace

TEST_CASE("format constants match the published layout", "[merl][format]") {
    STATIC_REQUIRE(merl::kBins == 1458000);
    STATIC_REQUIRE(merl::kFileBytes == 34992012);
    CHECK(merl::kScale[0] == 1.0 / 1500.0);
    CHECK(merl::kScale[1] == 1.15 / 1500.0);
    CHECK(merl::kScale[2] == 1.66 / 1500.0);
    CHECK(merl::bin(0, 0, 1) == 1);
    CHECK(merl::bin(0, 1, 0) == 180);
    CHECK(merl::bin(1, 0, 0) == 180 * 90);
    CHECK(merl::bin(89, 89, 179) == merl::kBins - 1);
}

TEST_CASE("write then read is exact (double and float storage, stream and file)", "[merl][format]") {
    // A table with awkward values: subnormal, huge, negative zero, negatives (no data), pi.
    std::vector<double> raw(merl::kValues);
    for (std::size_t k = 0; k < raw.size(); ++k) raw[k] = std::ldexp(double(k % 9973) + 0.1, int(k % 61) - 30);
    raw[0] = std::numeric_limits<double>::denorm_min();
    raw[1] = 1e30;
    raw[2] = -0.0;
    raw[3] = -1.0;
    raw[4] = 3.141592653589793;
    const MerlTable<double> t(raw);
    REQUIRE(t.count_negative() == 1);

    StringSink sink;
    {
        std::ostream out(&sink);
        write_merl(t, out);
    }
    REQUIRE(sink.str().size() == merl::kFileBytes);
    {
        const MerlTable<double> back = read_bytes<double>(sink.str());
        CHECK(back == t);
        CHECK(std::signbit(back.raw(0, std::size_t(2))));
    }
    // a double file read as float rounds each value to nearest
    {
        const MerlTable<float> rounded = read_bytes<float>(sink.str());
        CHECK(rounded.raw(0, std::size_t(4)) == float(3.141592653589793));
        CHECK(rounded.raw(0, std::size_t(1)) == 1e30f);
    }
    // float: values representable as float round-trip exactly through the float64 file
    {
        std::vector<float> rawf(merl::kValues);
        for (std::size_t k = 0; k < rawf.size(); ++k) rawf[k] = float(k % 1000) * 0.37f - 10.0f;
        const MerlTable<float> tf(std::move(rawf));
        StringSink sf;
        std::ostream out(&sf);
        write_merl(tf, out);
        CHECK(read_bytes<float>(sf.str()) == tf);
    }

    // one real file on disk (35 MB), removed afterwards
    const auto path = (temp_dir() / "roundtrip.binary").string();
    write_merl(t, path);
    CHECK(std::filesystem::file_size(path) == merl::kFileBytes);
    CHECK(read_merl<double>(path) == t);
    std::filesystem::remove(path);
}

TEST_CASE("memory is reported per storage type", "[merl][format]") {
    const auto d = MerlTable<double>::filled(1.0);
    const auto f = MerlTable<float>::filled(1.0f);
    CHECK(d.memory_bytes() >= merl::kValues * 8);
    CHECK(d.memory_bytes() < merl::kValues * 8 + 1024);
    CHECK(f.memory_bytes() >= merl::kValues * 4);
    CHECK(f.memory_bytes() < merl::kValues * 4 + 1024);
    CHECK(MerlTable<double>().memory_bytes() < 1024);
    CHECK_THROWS_AS(MerlTable<double>(std::vector<double>(10)), std::invalid_argument);
}

TEST_CASE("malformed headers: each a clear MerlError, no allocation from header values", "[merl][format][malformed]") {
    SECTION("empty file") {
        const MerlError e = read_error("");
        CHECK(e.kind() == MerlErrorKind::short_header);
        CHECK(e.offset() == 0);
        CHECK(std::string(e.what()) ==
              "test.binary: byte 0: file ends after 0 bytes; a MERL header is 12 bytes (three int32 dims)");
    }
    SECTION("short header") {
        const MerlError e = read_error(header_only(90, 90, 180).substr(0, 7));
        CHECK(e.kind() == MerlErrorKind::short_header);
        CHECK(e.offset() == 7);
    }
    SECTION("wrong dims") {
        for (auto [a, b, c] : {std::array<int, 3>{90, 90, 360},
                               {1, 1, 1},
                               {180, 90, 90},
                               {0, 90, 180},
                               {-90, -90, 180},
                               {2147483647, 2147483647, 2147483647}}) {
            INFO(a << " " << b << " " << c);
            const MerlError e = read_error(header_only(a, b, c) + std::string(64, '\0'));
            CHECK(e.kind() == MerlErrorKind::wrong_dims);
            CHECK(e.offset() == 0);
            CHECK_THAT(e.what(), Catch::Contains("dims are " + std::to_string(a)));
            CHECK_THAT(e.what(), Catch::Contains("90 x 90 x 180"));
        }
        // a header claiming 2^93 values is rejected before anything is allocated
        const MerlError huge = read_error(header_only(2147483647, 2147483647, 2147483647));
        CHECK_THAT(huge.what(), Catch::Contains("(9.90352e+27 values per channel)"));
    }
    SECTION("big-endian file") {
        std::string s = header_only(90, 90, 180);
        for (int k = 0; k < 3; ++k) std::swap(s[4 * k], s[4 * k + 3]), std::swap(s[4 * k + 1], s[4 * k + 2]);
        const MerlError e = read_error(s + std::string(800, '\0'));
        CHECK(e.kind() == MerlErrorKind::wrong_endianness);
        CHECK_THAT(e.what(), Catch::Contains("big-endian"));
    }
}

TEST_CASE("malformed sizes: truncated and trailing data, seekable and streamed", "[merl][format][malformed]") {
    SECTION("header only") {
        const MerlError e = read_error(header_only(90, 90, 180));
        CHECK(e.kind() == MerlErrorKind::truncated);
        CHECK(e.offset() == 12);
        CHECK_THAT(e.what(), Catch::Contains("0 data bytes after the header"));
        CHECK_THAT(e.what(), Catch::Contains("34992000"));
    }
    SECTION("truncated mid-value (small file on disk)") {
        const auto path = (temp_dir() / "truncated.binary").string();
        write_bytes(path, header_only(90, 90, 180) + std::string(8 * 1000 + 3, '\0'));
        try {
            (void)read_merl<double>(path);
            FAIL("no error");
        } catch (const MerlError& e) {
            CHECK(e.kind() == MerlErrorKind::truncated);
            CHECK(e.source() == path);
            CHECK(e.offset() == 12 + 8003);
            CHECK_THAT(e.what(), Catch::StartsWith(path + ": byte 8015: truncated"));
        }
        std::filesystem::remove(path);
    }
    SECTION("one byte short, full size minus 1") {
        const MerlError e = read_error(image_prefix(merl::kFileBytes - 1));  // (fails before reading)
        CHECK(e.kind() == MerlErrorKind::truncated);
        CHECK(e.offset() == merl::kFileBytes - 1);
    }
    SECTION("trailing bytes") {
        const MerlError e = read_error(image_prefix(merl::kFileBytes + 1));  // (fails before reading)
        CHECK(e.kind() == MerlErrorKind::trailing_data);
        CHECK(e.offset() == merl::kFileBytes);
        CHECK_THAT(e.what(), Catch::Contains("1 unexpected bytes"));
    }
    SECTION("non-seekable stream: truncation found while streaming, trailing data at the end") {
        const MerlError t = pipe_error(image_prefix(12 + 8 * 20000 + 5));
        CHECK(t.kind() == MerlErrorKind::truncated);
        CHECK(t.offset() == 12 + 8 * 20000 + 5);
        const MerlError tr = pipe_error(image_prefix(merl::kFileBytes + 3));
        CHECK(tr.kind() == MerlErrorKind::trailing_data);
        {
            PipeBuf buf(valid_image());
            std::istream in(&buf);
            const MerlTable<double> ok = read_merl<double>(in);
            CHECK(ok.raw(2, merl::kBins - 1) == 2.5);
        }
    }
    SECTION("missing file") {
        try {
            (void)read_merl<double>((temp_dir() / "does_not_exist.binary").string());
            FAIL("no error");
        } catch (const MerlError& e) {
            CHECK(e.kind() == MerlErrorKind::open_failed);
            CHECK(e.offset() == MerlError::no_offset);
            CHECK_THAT(e.what(), Catch::Contains("does_not_exist.binary: cannot open for reading: No such file"));
        }
    }
}

TEST_CASE("malformed values: NaN, inf, negative (by policy), float overflow", "[merl][format][malformed]") {
    const std::string_view bytes = valid_image();
    // channel R, early in the file: the reader stops at the first bad value
    const std::size_t index = merl::bin(3, 17, 151);
    const std::uint64_t offset = 12 + 8 * index;
    SECTION("NaN") {
        const Poke p(index, std::numeric_limits<double>::quiet_NaN());
        const MerlError e = read_error(bytes);
        CHECK(e.kind() == MerlErrorKind::not_finite);
        CHECK(e.offset() == offset);
        CHECK(std::string(e.what()) ==
              "test.binary: byte " + std::to_string(offset) +
                  ": value NaN (channel R, bin (theta_h 3, theta_d 17, phi_d 151)) is not finite");
        CHECK(pipe_error(bytes).kind() == MerlErrorKind::not_finite);
    }
    SECTION("inf") {
        const Poke p(index, -std::numeric_limits<double>::infinity());
        const MerlError e = read_error(bytes);
        CHECK(e.kind() == MerlErrorKind::not_finite);
        CHECK_THAT(e.what(), Catch::Contains("value -inf"));
    }
    SECTION("negative: kept by default, zeroed or an error on request") {
        const Poke p(index, -1.0);
        {
            const MerlTable<double> kept = read_bytes<double>(bytes);
            CHECK(kept.raw(0, merl::bin(3, 17, 151)) == -1.0);
            CHECK(kept.count_negative() == 1);
        }
        {
            const MerlTable<double> zeroed = read_bytes<double>(bytes, {MerlNegative::zero});
            CHECK(zeroed.raw(0, merl::bin(3, 17, 151)) == 0.0);
            CHECK(zeroed.count_negative() == 0);
        }
        const MerlError e = read_error(bytes, {MerlNegative::error});
        CHECK(e.kind() == MerlErrorKind::negative_value);
        CHECK(e.offset() == offset);
        CHECK_THAT(e.what(), Catch::Contains("negative value -1"));
    }
    SECTION("float storage overflow") {
        const Poke p(index, 1e300);
        const MerlError e = read_error<float>(bytes);
        CHECK(e.kind() == MerlErrorKind::not_representable);
        CHECK_THAT(e.what(), Catch::Contains("overflows float storage"));
    }
}

TEST_CASE("writer refuses what the reader would refuse", "[merl][format]") {
    std::stringstream ss;
    try {
        write_merl(MerlTable<double>(), ss);
        FAIL("no error");
    } catch (const MerlError& e) {
        CHECK(e.kind() == MerlErrorKind::empty_table);
    }
    auto t = MerlTable<double>::filled(1.0);
    t.raw(2, std::size_t(5)) = std::numeric_limits<double>::quiet_NaN();
    std::stringstream s2;
    try {
        write_merl(t, s2);
        FAIL("no error");
    } catch (const MerlError& e) {
        CHECK(e.kind() == MerlErrorKind::not_finite);
        CHECK(e.offset() == 12 + 8 * (2 * merl::kBins + 5));
    }
    CHECK(s2.str().empty());  // nothing written
    try {
        write_merl(MerlTable<double>::filled(1.0), (temp_dir() / "no_such_dir" / "x.binary").string());
        FAIL("no error");
    } catch (const MerlError& e) {
        CHECK(e.kind() == MerlErrorKind::open_failed);
    }
}

TEST_CASE("a stream with exceptions enabled still reports MerlError", "[merl][format][malformed]") {
    std::istringstream in(header_only(90, 90, 180).substr(0, 5));
    in.exceptions(std::ios::failbit | std::ios::badbit);
    CHECK_THROWS_AS(read_merl<double>(in), MerlError);
}
