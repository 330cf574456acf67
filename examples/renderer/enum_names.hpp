// localsigma example renderer — names of enum values: one table per enum, read by to_string and
// parse (the command line, the scene files and the statistics JSON spell modes the same way).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

namespace lsr {

/// Specialise with `static constexpr std::array<std::pair<E, std::string_view>, N> values`.
template <class E>
struct EnumNames;

template <class E>
concept NamedEnum = requires {
    EnumNames<E>::values;
};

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
    for (const auto& [v, n] : EnumNames<E>::values)
        if (n == name) return v;
    return std::nullopt;
}

/// The names of all values, joined by `sep` ("pt, mlt").
template <NamedEnum E>
std::string enum_names(std::string_view sep = ", ") {
    std::string r;
    for (const auto& [v, n] : EnumNames<E>::values) {
        if (!r.empty()) r += sep;
        r += n;
    }
    return r;
}

}  // namespace lsr
