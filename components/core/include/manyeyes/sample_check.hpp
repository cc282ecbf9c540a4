#pragma once
// Validation of a sample where it enters a component: each check names the field, and the
// first that fails is the refusal (a `malformed_sample` alarm). NaN and inf fail every range.
#include <cmath>
#include <sstream>
#include <string>
#include <string_view>
#include <type_traits>

#include "manyeyes/time.hpp"

namespace manyeyes {

class SampleCheck {
 public:
  explicit SampleCheck(std::string type) : type_(std::move(type)) {}

  // Every check costs only its comparison when it passes (it runs on every Alter, at 250 Hz):
  // the field name is a view and the message is built on failure.
  SampleCheck& range(std::string_view field, double v, double lo, double hi, const char* unit = "") {
    if (failed_ || (std::isfinite(v) && v >= lo && v <= hi)) return *this;
    std::ostringstream s;
    s << field << " = " << v << unit << ", allowed [" << lo << ", " << hi << "]" << unit;
    return fail(field, s.str());
  }
  SampleCheck& finite(std::string_view field, const double* v, int n) {
    for (int i = 0; i < n && !failed_; ++i)
      if (!std::isfinite(v[i])) {
        const std::string f = std::string(field) + "[" + std::to_string(i) + "]";
        fail(f, f + " is " + std::to_string(v[i]));
      }
    return *this;
  }
  // A stamp on the shared clock: at most `max_future` ahead of `now`, at most `max_age` behind.
  SampleCheck& stamp(std::string_view field, TimeNs stamp, TimeNs now, TimeNs max_future, TimeNs max_age) {
    if (failed_ || (stamp > 0 && stamp <= now + max_future && now - stamp <= max_age)) return *this;
    std::ostringstream s;
    if (stamp <= 0)
      s << field << " = " << stamp << ": no stamp";
    else if (stamp > now + max_future)
      s << field << " is " << ns_to_ms(stamp - now) << " ms in the future (at most " << ns_to_ms(max_future) << " ms)";
    else
      s << field << " is " << ns_to_ms(now - stamp) << " ms old (at most " << ns_to_ms(max_age) << " ms)";
    return fail(field, s.str());
  }
  SampleCheck& that(bool ok, std::string_view field, const std::string& what) {
    if (!failed_ && !ok) fail(field, what);
    return *this;
  }
  // The same with the message built only when the check fails: `what()` returns it.
  template <class What, class = std::enable_if_t<std::is_invocable_r_v<std::string, What>>>
  SampleCheck& that(bool ok, std::string_view field, What&& what) {
    if (!failed_ && !ok) fail(field, what());
    return *this;
  }

  bool ok() const { return !failed_; }
  const std::string& field() const { return field_; }
  // "<Type>.<field>: <what>"
  std::string message() const { return type_ + "." + field_ + ": " + what_; }

 private:
  SampleCheck& fail(std::string_view field, const std::string& what) {
    failed_ = true;
    field_ = std::string(field);
    what_ = what;
    return *this;
  }
  std::string type_, field_, what_;
  bool failed_ = false;
};

}  // namespace manyeyes
