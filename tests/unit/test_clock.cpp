#include <gtest/gtest.h>

#include <thread>

#include "manyeyes/time.hpp"

using namespace manyeyes;

TEST(SimulatedClock, SleepWakesExactlyWhenTimeIsSet) {
  SimulatedClock clock(1000);
  TimeNs woke_at = 0;
  std::thread sleeper([&] {
    ASSERT_TRUE(clock.sleep_until(5000));
    woke_at = clock.now();
  });
  clock.set(3000);
  clock.set(5000);
  sleeper.join();
  EXPECT_EQ(woke_at, 5000);
}

TEST(SimulatedClock, RefusesToGoBackwards) {
  SimulatedClock clock(10);
  EXPECT_THROW(clock.set(9), std::logic_error);
}

TEST(SimulatedClock, StopReleasesSleepers) {
  SimulatedClock clock(0);
  bool result = true;
  std::thread sleeper([&] { result = clock.sleep_until(1'000'000); });
  clock.stop();
  sleeper.join();
  EXPECT_FALSE(result);
}

TEST(SteadyClock, IsMonotonicAndNearTheSystemClock) {
  SteadyClock clock;
  const TimeNs a = clock.now(), b = clock.now();
  EXPECT_LE(a, b);
  const TimeNs sys =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  EXPECT_LT(std::llabs(sys - b), 50 * kNsPerMs);
}

// It stays on the system clock (the one Fast DDS stamps receptions with) however long it
// runs: a clock anchored once drifted 5 ms a second from it on this VM. And sleep_until
// returns once now() has reached the time.
TEST(SteadyClock, StaysOnTheSystemClockAndSleepsUntilTheTime) {
  SteadyClock clock;
  for (int i = 0; i < 4; ++i) {
    const TimeNs t = clock.now() + 500 * kNsPerMs;
    ASSERT_TRUE(clock.sleep_until(t));
    EXPECT_GE(clock.now(), t);
  }
  const TimeNs sys =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  EXPECT_LT(std::llabs(sys - clock.now()), 2 * kNsPerMs);
}
