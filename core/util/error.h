// SPDX-License-Identifier: Apache-2.0
// Error types shared by every specden library: user mistakes vs broken invariants.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace specden {

/// A problem the user can fix: a bad file, channel, option or value. The message
/// names the culprit (file, tensor, channel) and says what was expected.
class Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// A run stopped because its progress callback asked it to (the user cancelled).
/// The caller's output is left as it was.
class Cancelled : public Error {
public:
    Cancelled() : Error("cancelled") {}
};

namespace detail {
template <typename... Args>
std::string concat(const Args&... args)
{
    std::ostringstream s;
    (s << ... << args);
    return s.str();
}
}  // namespace detail

}  // namespace specden

/// Throws specden::Error with the streamed arguments as message.
#define SPECDEN_ERROR(...) throw ::specden::Error(::specden::detail::concat(__VA_ARGS__))

/// A programmer invariant; failing it is a bug in specden, not in the input.
#define SPECDEN_CHECK(cond)                                                          \
    do {                                                                             \
        if (!(cond))                                                                 \
            throw std::logic_error(::specden::detail::concat(                        \
                __FILE__, ":", __LINE__, ": check failed: ", #cond));                \
    } while (0)
