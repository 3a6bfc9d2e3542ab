#pragma once
// The project's exception for unusable input. The CLI turns it into one `error:` line and exit 1.
#include <stdexcept>
#include <string>

namespace cleftplate {

/// Thrown when an input cannot be used (unreadable file, not a mesh, wrong units, not a jaw).
/// The message is written for the person running the tool: it says what is wrong and, where
/// possible, what to do about it.
class InputError : public std::runtime_error {
public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace cleftplate
