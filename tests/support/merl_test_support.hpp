// localsigma tests — helpers shared by the MERL tests: baked tables (each baked once per test
// executable), synthetic tables, an in-memory valid file image and temp paths.
#pragma once

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <string_view>

#include <unistd.h>

#include <localsigma/bsdf/merl.hpp>
#include <localsigma/io/merl.hpp>
#include <localsigma/io/merl_bake.hpp>
#include <localsigma/localsigma.hpp>

namespace lsmerl {

using namespace localsigma;

/// Complex IOR of nickel at roughly 630, 532, 465 nm — illustrative ("nickel-like"), not a fit.
inline Fresnel<double> nickel_fresnel() { return Fresnel<double>::conductor({1.99, 1.73, 1.61}, {3.74, 3.30, 2.99}); }

/// Beckmann conductor of roughness alpha (height-correlated Smith, nickel-like Fresnel).
inline Beckmann<double> beckmann_conductor(double alpha) { return Beckmann<double>(alpha, nickel_fresnel()); }

/// The two-lobe nickel-like material of docs/merl.md: a narrow and a wide Beckmann lobe.
inline Mixture<double> nickel_like() {
    return Mixture<double>(
        {{0.7, Beckmann<double>(0.035, nickel_fresnel())}, {0.3, Beckmann<double>(0.25, nickel_fresnel())}});
}

/// A baked table, shared (baked at most once per key per executable).
template <class M>
std::shared_ptr<const MerlTable<double>> baked(const M& model) {
    return std::make_shared<const MerlTable<double>>(bake_merl<double>(model));
}

/// Raw value b + 0.25·c in channel c at bin b: every bin distinguishable.
inline MerlTable<double> index_coded_table() {
    std::vector<double> raw(merl::kValues);
    for (int c = 0; c < 3; ++c)
        for (std::size_t b = 0; b < merl::kBins; ++b) raw[c * merl::kBins + b] = double(b) + 0.25 * c;
    return MerlTable<double>(std::move(raw));
}

/// Little-endian bytes of a valid MERL file whose raw values are all `value`.
inline std::string valid_file_bytes(double value = 1.0) {
    std::string s(merl::kFileBytes, '\0');
    const std::int32_t dims[3] = {90, 90, 180};
    for (int k = 0; k < 3; ++k)
        for (int b = 0; b < 4; ++b)
            s[4 * k + b] = static_cast<char>((static_cast<std::uint32_t>(dims[k]) >> (8 * b)) & 0xff);
    std::uint64_t u;
    std::memcpy(&u, &value, 8);
    for (std::size_t k = 0; k < merl::kValues; ++k)
        for (int b = 0; b < 8; ++b) s[merl::kHeaderBytes + 8 * k + b] = static_cast<char>((u >> (8 * b)) & 0xff);
    return s;
}

/// Overwrite value number `index` (channel-major) of a file image with `value` (little-endian).
inline void poke_value(std::string& bytes, std::size_t index, double value) {
    std::uint64_t u;
    std::memcpy(&u, &value, 8);
    for (int b = 0; b < 8; ++b) bytes[merl::kHeaderBytes + 8 * index + b] = static_cast<char>((u >> (8 * b)) & 0xff);
}

/// A seekable input stream buffer over existing bytes (no copy: full-size images are 35 MB and
/// every allocation of that size costs page faults).
class MemBuf : public std::streambuf {
public:
    explicit MemBuf(std::string_view s) {
        char* p = const_cast<char*>(s.data());
        setg(p, p, p + s.size());
    }

protected:
    pos_type seekoff(off_type off, std::ios_base::seekdir dir, std::ios_base::openmode) override {
        char* target = dir == std::ios_base::beg   ? eback() + off
                       : dir == std::ios_base::cur ? gptr() + off
                                                   : egptr() + off;
        if (target < eback() || target > egptr()) return pos_type(off_type(-1));
        setg(eback(), target, egptr());
        return pos_type(target - eback());
    }
    pos_type seekpos(pos_type pos, std::ios_base::openmode m) override {
        return seekoff(off_type(pos), std::ios_base::beg, m);
    }
};

/// An output stream buffer appending to a string reserved at the full file size.
class StringSink : public std::streambuf {
public:
    StringSink() { s_.reserve(merl::kFileBytes); }
    std::string& str() { return s_; }

protected:
    int_type overflow(int_type c) override {
        if (c != traits_type::eof()) s_.push_back(static_cast<char>(c));
        return c;
    }
    std::streamsize xsputn(const char* p, std::streamsize n) override {
        s_.append(p, static_cast<std::size_t>(n));
        return n;
    }

private:
    std::string s_;
};

/// A fresh temporary directory for this test process, removed with everything in it at exit.
inline std::filesystem::path temp_dir() {
    struct Dir {
        std::filesystem::path path;
        Dir() : path(std::filesystem::temp_directory_path() / ("localsigma_merl_test_" + std::to_string(::getpid()))) {
            std::filesystem::create_directories(path);
        }
        ~Dir() {
            std::error_code ec;
            std::filesystem::remove_all(path, ec);
        }
    };
    static const Dir dir;
    return dir.path;
}

inline void write_bytes(const std::filesystem::path& p, const std::string& bytes) {
    std::FILE* f = std::fopen(p.string().c_str(), "wb");
    if (!f) throw std::runtime_error("cannot write " + p.string());
    std::fwrite(bytes.data(), 1, bytes.size(), f);
    std::fclose(f);
}

}  // namespace lsmerl
