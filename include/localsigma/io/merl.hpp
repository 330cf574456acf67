// localsigma — the MERL BRDF database file format (Matusik, Pfister, Brand, McMillan 2003,
// "A data-driven reflectance model", ACM TOG 22(3)): reader and writer of MerlTable<T>
// (bsdf/merl_table.hpp has the table, its layout and the reference indexing; this header
// includes it).
//
// File layout (all little-endian):
//   int32 dims[3] = {90, 90, 180}            (θh, θd, φd resolutions)
//   float64 values[3·n], n = 90·90·180 = 1,458,000, in MerlTable's channel-major order
// File size 34,992,012 bytes. The values are stored raw (unscaled); negative values mean "no data".
//
// Errors: read_merl / write_merl throw MerlError (a std::runtime_error) whose what() is
// "<source>: byte <offset>: <reason>" and which carries kind(), source(), offset(). The reader
// checks the header and — on a seekable stream — the size before it allocates anything (a
// non-seekable stream grows the table with the data actually received); the largest allocation it
// ever makes is the fixed table size (3·n values), never a size read from the file. docs/merl.md
// lists every check and message.
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <istream>
#include <limits>
#include <memory>
#include <numbers>
#include <ostream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "../bsdf/merl_table.hpp"

namespace localsigma {

namespace merl {

inline constexpr std::size_t kHeaderBytes = 12;                       ///< three int32 dims
inline constexpr std::size_t kDataBytes = kValues * 8;                ///< 34,992,000
inline constexpr std::size_t kFileBytes = kHeaderBytes + kDataBytes;  ///< 34,992,012

}  // namespace merl

/// What went wrong while reading or writing a MERL file.
enum class MerlErrorKind {
    open_failed,        ///< the file could not be opened
    io_error,           ///< the stream failed (bad bit) while reading or writing
    short_header,       ///< fewer than 12 bytes
    wrong_dims,         ///< dims are not 90, 90, 180
    wrong_endianness,   ///< dims are 90, 90, 180 byte-swapped: a big-endian file
    truncated,          ///< fewer data bytes than the dims require
    trailing_data,      ///< more bytes than the dims require
    not_finite,         ///< a NaN or infinite value
    negative_value,     ///< a negative ("no data") value with MerlNegative::error
    not_representable,  ///< a value outside the range of the storage type (float)
    empty_table,        ///< write_merl of a default-constructed (empty) table
};

constexpr const char* to_string(MerlErrorKind k) {
    switch (k) {
        case MerlErrorKind::open_failed:
            return "open_failed";
        case MerlErrorKind::io_error:
            return "io_error";
        case MerlErrorKind::short_header:
            return "short_header";
        case MerlErrorKind::wrong_dims:
            return "wrong_dims";
        case MerlErrorKind::wrong_endianness:
            return "wrong_endianness";
        case MerlErrorKind::truncated:
            return "truncated";
        case MerlErrorKind::trailing_data:
            return "trailing_data";
        case MerlErrorKind::not_finite:
            return "not_finite";
        case MerlErrorKind::negative_value:
            return "negative_value";
        case MerlErrorKind::not_representable:
            return "not_representable";
        case MerlErrorKind::empty_table:
            return "empty_table";
    }
    return "unknown";
}

/// A malformed MERL file (or a failed write). what() = "<source>: byte <offset>: <reason>"
/// ("<source>: <reason>" when no offset applies, e.g. open_failed).
class MerlError : public std::runtime_error {
public:
    static constexpr std::uint64_t no_offset = std::numeric_limits<std::uint64_t>::max();

    MerlError(MerlErrorKind kind, const std::string& source, std::uint64_t offset, const std::string& reason)
        : std::runtime_error(source + (offset == no_offset ? std::string() : ": byte " + std::to_string(offset)) +
                             ": " + reason),
          kind_(kind),
          source_(source),
          offset_(offset),
          reason_(reason) {}
    MerlErrorKind kind() const noexcept { return kind_; }
    const std::string& source() const noexcept { return source_; }
    /// Byte offset in the file where the problem is (no_offset if none applies).
    std::uint64_t offset() const noexcept { return offset_; }
    const std::string& reason() const noexcept { return reason_; }

private:
    MerlErrorKind kind_;
    std::string source_;
    std::uint64_t offset_;
    std::string reason_;
};

/// How the reader treats negative ("no data") values.
enum class MerlNegative {
    keep,   ///< store them as read (default: the format's own convention; lookups treat them as 0)
    zero,   ///< store 0 instead (pbrt-v2's behaviour at load)
    error,  ///< throw MerlError (kind negative_value) at the first one
};

struct MerlReadOptions {
    MerlNegative negative = MerlNegative::keep;
};

namespace detail::merl_io {

inline std::uint32_t load_le32(const unsigned char* p) {
    return std::uint32_t(p[0]) | (std::uint32_t(p[1]) << 8) | (std::uint32_t(p[2]) << 16) | (std::uint32_t(p[3]) << 24);
}
inline std::uint64_t load_le64(const unsigned char* p) {
    std::uint64_t v = 0;
    if constexpr (std::endian::native == std::endian::little) {
        std::memcpy(&v, p, 8);
    } else {
        for (int k = 7; k >= 0; --k) v = (v << 8) | p[k];
    }
    return v;
}
inline void store_le32(unsigned char* p, std::uint32_t v) {
    for (int k = 0; k < 4; ++k) p[k] = static_cast<unsigned char>(v >> (8 * k));
}
inline void store_le64(unsigned char* p, std::uint64_t v) {
    if constexpr (std::endian::native == std::endian::little) {
        std::memcpy(p, &v, 8);
    } else {
        for (int k = 0; k < 8; ++k) p[k] = static_cast<unsigned char>(v >> (8 * k));
    }
}
inline std::uint32_t byteswap32(std::uint32_t v) {
    return (v >> 24) | ((v >> 8) & 0xff00u) | ((v << 8) & 0xff0000u) | (v << 24);
}
inline std::string describe_value(double v) {
    if (std::isnan(v)) return "NaN";
    if (std::isinf(v)) return v > 0 ? "+inf" : "-inf";
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}
/// "channel G, bin (θh 3, θd 17, φd 151)" of a value index in the channel-major array.
inline std::string describe_bin(std::size_t index) {
    static constexpr const char* names[3] = {"R", "G", "B"};
    const std::size_t c = index / merl::kBins, b = index % merl::kBins;
    const std::size_t ip = b % merl::kPhiDRes, id = (b / merl::kPhiDRes) % merl::kThetaDRes,
                      ih = b / (std::size_t(merl::kPhiDRes) * merl::kThetaDRes);
    return std::string("channel ") + names[c] + ", bin (theta_h " + std::to_string(ih) + ", theta_d " +
           std::to_string(id) + ", phi_d " + std::to_string(ip) + ")";
}

/// Bytes left in a seekable stream from the current position, or -1 if it cannot seek.
inline std::int64_t remaining_bytes(std::istream& in) {
    const std::streampos here = in.tellg();
    if (here == std::streampos(-1)) {
        in.clear();
        return -1;
    }
    in.seekg(0, std::ios::end);
    const std::streampos end = in.tellg();
    in.clear();
    in.seekg(here);
    if (end == std::streampos(-1) || !in) {
        in.clear();
        return -1;
    }
    return static_cast<std::int64_t>(end - here);
}

template <class T>
MerlTable<T> read(std::istream& in, const MerlReadOptions& opt, const std::string& source) {
    using merl::kBins;
    // 1. header
    unsigned char header[merl::kHeaderBytes];
    in.read(reinterpret_cast<char*>(header), merl::kHeaderBytes);
    const auto got = static_cast<std::uint64_t>(in.gcount());
    if (in.bad()) throw MerlError(MerlErrorKind::io_error, source, got, "read error in the header");
    if (got < merl::kHeaderBytes)
        throw MerlError(
            MerlErrorKind::short_header, source, got,
            "file ends after " + std::to_string(got) + " bytes; a MERL header is 12 bytes (three int32 dims)");
    std::uint32_t u[3];
    std::int32_t dims[3];
    for (int k = 0; k < 3; ++k) {
        u[k] = load_le32(header + 4 * k);
        dims[k] = static_cast<std::int32_t>(u[k]);
    }
    const std::string dims_text =
        std::to_string(dims[0]) + " x " + std::to_string(dims[1]) + " x " + std::to_string(dims[2]);
    if (dims[0] != merl::kThetaHRes || dims[1] != merl::kThetaDRes || dims[2] != merl::kPhiDRes) {
        if (byteswap32(u[0]) == std::uint32_t(merl::kThetaHRes) &&
            byteswap32(u[1]) == std::uint32_t(merl::kThetaDRes) && byteswap32(u[2]) == std::uint32_t(merl::kPhiDRes))
            throw MerlError(MerlErrorKind::wrong_endianness, source, 0,
                            "dims read as " + dims_text +
                                " are 90 x 90 x 180 byte-swapped: a big-endian file (MERL files are little-endian)");
        const double claimed = static_cast<double>(dims[0]) * dims[1] * dims[2];
        char buf[48];
        std::snprintf(buf, sizeof buf, std::abs(claimed) < 1e15 ? "%.0f" : "%.6g", claimed);
        throw MerlError(
            MerlErrorKind::wrong_dims, source, 0,
            "dims are " + dims_text + " (" + buf +
                " values per channel); the MERL format has 90 x 90 x 180 (theta_h, theta_d, phi_d) = 1458000");
    }
    // 2. size, before any allocation (seekable streams; others are checked while streaming)
    const std::int64_t rest = remaining_bytes(in);
    if (rest >= 0) {
        const auto r = static_cast<std::uint64_t>(rest);
        if (r < merl::kDataBytes)
            throw MerlError(MerlErrorKind::truncated, source, merl::kHeaderBytes + r,
                            "truncated: " + std::to_string(r) +
                                " data bytes after the header, the dims 90 x 90 x 180 need " +
                                std::to_string(merl::kDataBytes) + " (3 channels x 1458000 float64)");
        if (r > merl::kDataBytes)
            throw MerlError(MerlErrorKind::trailing_data, source, merl::kFileBytes,
                            std::to_string(r - merl::kDataBytes) + " unexpected bytes after the " +
                                std::to_string(merl::kDataBytes) + " data bytes");
    }
    // 3. values, streamed in chunks and validated one by one
    // Seekable: the size is verified, reserve the fixed table size. Otherwise grow with the data
    // actually received, so that a short stream never costs a full-size allocation.
    std::vector<T> data;
    data.reserve(rest >= 0 ? merl::kValues : std::size_t(8192));
    constexpr std::size_t chunk = 8192;
    std::vector<unsigned char> buf(chunk * 8);
    std::size_t done = 0;
    while (done < merl::kValues) {
        const std::size_t want = std::min(chunk, merl::kValues - done);
        in.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(want * 8));
        const auto bytes = static_cast<std::size_t>(in.gcount());
        if (in.bad())
            throw MerlError(MerlErrorKind::io_error, source, merl::kHeaderBytes + done * 8 + bytes, "read error");
        const std::size_t n = bytes / 8;
        for (std::size_t k = 0; k < n; ++k) {
            const double v = std::bit_cast<double>(load_le64(buf.data() + 8 * k));
            const std::size_t index = done + k;
            const std::uint64_t offset = merl::kHeaderBytes + index * 8;
            if (!std::isfinite(v))
                throw MerlError(MerlErrorKind::not_finite, source, offset,
                                "value " + describe_value(v) + " (" + describe_bin(index) + ") is not finite");
            double stored = v;
            if (v < 0) {
                if (opt.negative == MerlNegative::error)
                    throw MerlError(
                        MerlErrorKind::negative_value, source, offset,
                        "negative value " + describe_value(v) + " (" + describe_bin(index) +
                            "); the format uses negative values for 'no data' (MerlNegative::keep accepts them)");
                if (opt.negative == MerlNegative::zero) stored = 0;
            }
            if constexpr (std::is_same_v<T, float>) {
                if (std::abs(stored) > double(std::numeric_limits<float>::max()))
                    throw MerlError(
                        MerlErrorKind::not_representable, source, offset,
                        "value " + describe_value(v) + " (" + describe_bin(index) + ") overflows float storage");
            }
            data.push_back(static_cast<T>(stored));
        }
        if (n < want) {
            const std::uint64_t have = merl::kHeaderBytes + (done + n) * 8 + (bytes % 8);
            throw MerlError(MerlErrorKind::truncated, source, have,
                            "truncated: the file ends after " + std::to_string(have) +
                                " bytes, the dims 90 x 90 x 180 need " + std::to_string(merl::kFileBytes));
        }
        done += n;
    }
    if (rest < 0 && in.peek() != std::char_traits<char>::eof())
        throw MerlError(MerlErrorKind::trailing_data, source, merl::kFileBytes, "unexpected bytes after the data");
    return MerlTable<T>(std::move(data));
}

template <class T>
void write(const MerlTable<T>& table, std::ostream& out, const std::string& source) {
    if (table.empty())
        throw MerlError(MerlErrorKind::empty_table, source, MerlError::no_offset, "cannot write an empty table");
    unsigned char header[merl::kHeaderBytes];
    store_le32(header + 0, std::uint32_t(merl::kThetaHRes));
    store_le32(header + 4, std::uint32_t(merl::kThetaDRes));
    store_le32(header + 8, std::uint32_t(merl::kPhiDRes));
    // Validate everything before the first byte goes out: a written file is always readable.
    const auto& data = table.data();
    for (std::size_t k = 0; k < data.size(); ++k)
        if (!std::isfinite(data[k]))
            throw MerlError(MerlErrorKind::not_finite, source, merl::kHeaderBytes + k * 8,
                            "value " + describe_value(double(data[k])) + " (" + describe_bin(k) + ") is not finite");
    out.write(reinterpret_cast<const char*>(header), merl::kHeaderBytes);
    constexpr std::size_t chunk = 8192;
    std::vector<unsigned char> buf(chunk * 8);
    for (std::size_t done = 0; done < data.size() && out; done += chunk) {
        const std::size_t n = std::min(chunk, data.size() - done);
        for (std::size_t k = 0; k < n; ++k)
            store_le64(buf.data() + 8 * k, std::bit_cast<std::uint64_t>(double(data[done + k])));
        out.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(n * 8));
    }
    out.flush();
    if (!out) throw MerlError(MerlErrorKind::io_error, source, MerlError::no_offset, "write failed");
}

}  // namespace detail::merl_io

/// Read a MERL table from a stream. `source` names it in error messages. Throws MerlError.
/// The stream's exception mask is respected; a std::ios_base::failure it raises is rethrown as
/// MerlError(io_error).
template <class T = double>
MerlTable<T> read_merl(std::istream& in, const MerlReadOptions& opt = {}, const std::string& source = "<stream>") {
    try {
        return detail::merl_io::read<T>(in, opt, source);
    } catch (const std::ios_base::failure& e) {
        throw MerlError(MerlErrorKind::io_error, source, MerlError::no_offset,
                        std::string("stream failure: ") + e.what());
    }
}

/// Read a MERL file (e.g. "nickel.binary"). Throws MerlError.
template <class T = double>
MerlTable<T> read_merl(const std::string& path, const MerlReadOptions& opt = {}) {
    errno = 0;
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        const int err = errno;
        throw MerlError(
            MerlErrorKind::open_failed, path, MerlError::no_offset,
            std::string("cannot open for reading") + (err ? std::string(": ") + std::strerror(err) : std::string()));
    }
    return read_merl<T>(in, opt, path);
}

/// Write a table in the MERL format (little-endian, values as float64). Throws MerlError
/// (empty_table, not_finite — checked before anything is written —, io_error).
template <class T>
void write_merl(const MerlTable<T>& table, std::ostream& out, const std::string& source = "<stream>") {
    detail::merl_io::write(table, out, source);
}

template <class T>
void write_merl(const MerlTable<T>& table, const std::string& path) {
    if (table.empty())
        throw MerlError(MerlErrorKind::empty_table, path, MerlError::no_offset, "cannot write an empty table");
    errno = 0;
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    if (!out) {
        const int err = errno;
        throw MerlError(
            MerlErrorKind::open_failed, path, MerlError::no_offset,
            std::string("cannot open for writing") + (err ? std::string(": ") + std::strerror(err) : std::string()));
    }
    detail::merl_io::write(table, out, path);
}

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20
