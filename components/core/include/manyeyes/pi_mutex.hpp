#pragma once
// A mutex with priority inheritance (PTHREAD_PRIO_INHERIT): a real-time task that waits for it
// lifts the holder to its own priority, so a lower-priority thread holding it for a moment
// cannot keep the task waiting behind everything in between (priority inversion). For locks
// a control-rate task shares with a background worker. Use with std::unique_lock and
// std::condition_variable_any.
#include <pthread.h>

#include <system_error>

namespace manyeyes {

class PiMutex {
 public:
  PiMutex() {
    pthread_mutexattr_t attr;
    pthread_mutexattr_init(&attr);
    pthread_mutexattr_setprotocol(&attr, PTHREAD_PRIO_INHERIT);
    const int rc = pthread_mutex_init(&m_, &attr);
    pthread_mutexattr_destroy(&attr);
    if (rc != 0) throw std::system_error(rc, std::generic_category(), "pthread_mutex_init (priority inheritance)");
  }
  ~PiMutex() { pthread_mutex_destroy(&m_); }
  PiMutex(const PiMutex&) = delete;
  PiMutex& operator=(const PiMutex&) = delete;
  void lock() { pthread_mutex_lock(&m_); }
  bool try_lock() { return pthread_mutex_trylock(&m_) == 0; }
  void unlock() { pthread_mutex_unlock(&m_); }

 private:
  pthread_mutex_t m_;
};

}  // namespace manyeyes
