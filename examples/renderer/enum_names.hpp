// localsigma example renderer — names of enum values: one table per enum, read by to_string and
// parse (the command line, the scene files and the statistics JSON spell modes the same way).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

namespace lsr {

/// (value, name) pairs of an enum.
template <class E, std::size_t N>
using NameTable = std::array<std::pair<E, std::string_view>, N>;

/// Specialise with `static constexpr NameTable<E, N> values`.
template <class E>
struct EnumNames;

template <class E>
concept NamedEnum = requires {
    EnumNames<E>::values;
};

/// The value named `name` in table t, or nullopt.
template <class E, std::size_t N>
constexpr std::optional<E> find_name(const NameTable<E, N>& t, std::string_view name) {
    for (const auto& [v, n] : t)
        if (n == name) return v;
    return std::nullopt;
}

/// The names of table t, joined by `sep` ("pt, mlt").
template <class E, std::size_t N>
std::string join_names(const NameTable<E, N>& t, std::string_view sep = ", ") {
    std::string r;
    for (const auto& [v, n] : t) {
        if (!r.empty()) r += sep;
        r += n;
    }
    return r;
}

/// The name of e ("?" for a value the table lacks).
template <NamedEnum E>
constexpr std::string_view to_string(E e) {
    for (const auto& [v, name] : EnumNames<E>::values)
        if (v == e) return name;
    return "?";
}

/// The value named `name`, or nullopt.
template <NamedEnum E>
constexpr std::optional<E> parse(std::string_view name) {
    return find_name(EnumNames<E>::values, name);
}

}  // namespace lsr
