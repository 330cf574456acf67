// libFuzzer target for the MERL reader (include/localsigma/io/merl.hpp). scripts/fuzz.sh builds it
// with clang++ -fsanitize=fuzzer,address,undefined and runs it bounded.
//
// Every input is read four ways — seekable and non-seekable stream, double and float storage —
// with the negative-value policy chosen by the input's length. Each read must either return a
// full table (then the input was exactly a MERL file) or throw MerlError with a message and a
// plausible offset; anything else (another exception, a crash, a sanitizer report) is a bug.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <istream>
#include <streambuf>
#include <string>

#include <localsigma/io/merl.hpp>

namespace {

using namespace localsigma;

class SeekBuf : public std::streambuf {
public:
    SeekBuf(const char* p, std::size_t n) {
        char* q = const_cast<char*>(p);
        setg(q, q, q + n);
    }

protected:
    pos_type seekoff(off_type off, std::ios_base::seekdir dir, std::ios_base::openmode) override {
        char* t = dir == std::ios_base::beg ? eback() + off : dir == std::ios_base::cur ? gptr() + off : egptr() + off;
        if (t < eback() || t > egptr()) return pos_type(off_type(-1));
        setg(eback(), t, egptr());
        return pos_type(t - eback());
    }
    pos_type seekpos(pos_type p, std::ios_base::openmode m) override {
        return seekoff(off_type(p), std::ios_base::beg, m);
    }
};

/// Non-seekable: hands out the bytes in pieces of 7 (odd, so values straddle refills).
class PipeBuf : public std::streambuf {
public:
    PipeBuf(const char* p, std::size_t n) : p_(p), n_(n) {}

protected:
    int_type underflow() override {
        if (pos_ >= n_) return traits_type::eof();
        const std::size_t k = std::min<std::size_t>(7, n_ - pos_);
        std::memcpy(buf_, p_ + pos_, k);
        pos_ += k;
        setg(buf_, buf_, buf_ + k);
        return traits_type::to_int_type(buf_[0]);
    }

private:
    const char* p_;
    std::size_t n_, pos_ = 0;
    char buf_[7];
};

template <class T>
void read_one(std::streambuf& sb, std::size_t size, MerlNegative policy) {
    std::istream in(&sb);
    try {
        const MerlTable<T> t = read_merl<T>(in, {policy}, "fuzz");
        if (size != merl::kFileBytes || t.data().size() != merl::kValues) __builtin_trap();
    } catch (const MerlError& e) {
        if (e.reason().empty() || std::strlen(e.what()) == 0) __builtin_trap();
        if (e.offset() != MerlError::no_offset && e.offset() > merl::kFileBytes && e.offset() > size) __builtin_trap();
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const char* p = reinterpret_cast<const char*>(data);
    const MerlNegative policy = static_cast<MerlNegative>(size % 3);
    {
        SeekBuf b(p, size);
        read_one<double>(b, size, policy);
    }
    {
        SeekBuf b(p, size);
        read_one<float>(b, size, policy);
    }
    {
        PipeBuf b(p, size);
        read_one<double>(b, size, policy);
    }
    {
        PipeBuf b(p, size);
        read_one<float>(b, size, policy);
    }
    return 0;
}
