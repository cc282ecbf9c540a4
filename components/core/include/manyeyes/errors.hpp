#pragma once
#include <stdexcept>
#include <string>

namespace manyeyes {

// A user-input error (config, calibration, contract): names the file, field, value and what
// is allowed, so the message alone tells the user what to fix.
class InputError : public std::runtime_error {
 public:
  InputError(const std::string& file, const std::string& field, const std::string& value, const std::string& allowed)
      : std::runtime_error(file + ": " + field + " = " + value + ": " + allowed), file_(file), field_(field) {}
  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }

 private:
  std::string file_;
  std::string field_;
};

}  // namespace manyeyes
