// examples/cli.hpp — what the example programs' command lines share: a
// one-line error with exit status 2, finite numbers, comma-separated lists.
// Each program names itself once (cli::program = "coat_panel").
#pragma once

#include <array>
#include <cerrno>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace cli {

inline const char* program = "pvcoat";

[[noreturn]] inline void fail(const std::string& msg) {
  std::fprintf(stderr, "%s: %s\n", program, msg.c_str());
  std::exit(2);
}

/// The whole of `s` as a finite number, or fail() naming the flag.
inline double number(const std::string& flag, const std::string& s) {
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end == s.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(v)) {
    fail(flag + " needs a finite number, got '" + s + "'");
  }
  return v;
}

/// Exactly N comma-separated finite numbers.
template <std::size_t N>
std::array<double, N> numbers(const std::string& flag, const std::string& s) {
  std::array<double, N> out{};
  std::size_t pos = 0;
  for (std::size_t i = 0; i < N; ++i) {
    const std::size_t comma = s.find(',', pos);
    const bool last = i + 1 == N;
    if (last != (comma == std::string::npos)) {
      fail(flag + " needs " + std::to_string(N) + " comma-separated numbers, got '" + s + "'");
    }
    out[i] = number(flag, s.substr(pos, last ? std::string::npos : comma - pos));
    pos = comma + 1;
  }
  return out;
}

}  // namespace cli
